//! The canonical QP: minimize ½xᵀPx + qᵀx subject to l ≤ Ax ≤ u and lb ≤ x ≤ ub.
//! Construction and every update validate, so a [`Problem`] is always well formed.

use crate::error::{Error, Result};
use crate::linalg::kernels::{axpy, gemv};
use crate::linalg::{DenseCholesky, FactorError, LdlError, SparseLdl};
use crate::matrix::{CscMatrix, DenseMatrix, Matrix};
use crate::watch::Watch;

/// Which part of `P` the caller passes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Triangle {
    /// The whole symmetric matrix; symmetry is checked.
    Full,
    /// Only the upper triangle (with the diagonal); entries below it are rejected.
    Upper,
}

/// A validated convex QP. `P` is kept in full for dense input and as its upper triangle
/// for sparse input.
#[derive(Debug, Clone)]
pub struct Problem {
    pub(crate) p: Matrix,
    pub(crate) q: Vec<f64>,
    pub(crate) a: Matrix,
    pub(crate) l: Vec<f64>,
    pub(crate) u: Vec<f64>,
    pub(crate) lb: Vec<f64>,
    pub(crate) ub: Vec<f64>,
}

/// Bounds at or beyond this magnitude are infinite (the Maros–Meszaros convention).
const INFINITY_BOUND: f64 = 1e20;

/// A lower bound at or below −1e20 is −∞ (and only then: −1e20 as an upper bound is a real,
/// if extreme, bound).
pub(crate) fn lower_bound(v: f64) -> f64 {
    if v <= -INFINITY_BOUND {
        f64::NEG_INFINITY
    } else {
        v
    }
}

/// An upper bound at or above 1e20 is +∞.
pub(crate) fn upper_bound(v: f64) -> f64 {
    if v >= INFINITY_BOUND {
        f64::INFINITY
    } else {
        v
    }
}

/// Validates a warm-start vector of the expected length.
fn check_start(arg: &'static str, v: &[f64], len: usize) -> Result<()> {
    if v.len() != len {
        return Err(Error::problem(
            arg,
            format!("has length {}, expected {len}", v.len()),
        ));
    }
    if v.iter().any(|x| !x.is_finite()) {
        return Err(Error::problem(arg, "contains a non-finite value"));
    }
    Ok(())
}

const ROWS: &str = "the number of rows of A";
const VARS: &str = "the number of variables";

/// Relative tolerance of the symmetry check on a full `P`.
const SYMMETRY_TOL: f64 = 1e-9;
/// Side of the square tiles of the dense symmetry check.
const SYMMETRY_TILE: usize = 16;
/// Shift, relative to max|P|, under which a negative curvature is taken for rounding.
const CONVEXITY_SHIFT: f64 = 1e-8;

fn check_len(arg: &'static str, v: &[f64], n: usize, what: &str) -> Result<()> {
    if v.len() != n {
        return Err(Error::problem(
            arg,
            format!("has length {}, expected {n} ({what})", v.len()),
        ));
    }
    Ok(())
}

/// Bounds that cross by at most this many units of rounding (relative to their size) are
/// read as an equality at the lower bound: a difference below any tolerance, which the
/// arithmetic that produced them can leave either way.
const CROSSING_ULPS: f64 = 4.0;

/// Whether `lo > hi` only by rounding.
fn crossing_by_rounding(lo: f64, hi: f64) -> bool {
    lo - hi <= CROSSING_ULPS * f64::EPSILON * lo.abs().max(hi.abs()) + f64::MIN_POSITIVE
}

/// Checks a lower/upper bound pair: no NaN, no −inf upper or +inf lower, lower ≤ upper (or
/// above it by rounding only, then the upper bound is set to the lower one).
fn check_bounds(
    (lname, lo): (&'static str, &[f64]),
    (uname, hi): (&'static str, &mut [f64]),
) -> Result<()> {
    for (k, (&a, b)) in lo.iter().zip(hi.iter_mut()).enumerate() {
        let b = if a > *b && crossing_by_rounding(a, *b) {
            *b = a;
            a
        } else {
            *b
        };
        if a.is_nan() {
            return Err(Error::problem(lname, format!("entry {k} is NaN")));
        }
        if b.is_nan() {
            return Err(Error::problem(uname, format!("entry {k} is NaN")));
        }
        if a == f64::INFINITY {
            return Err(Error::problem(lname, format!("entry {k} is +inf")));
        }
        if b == f64::NEG_INFINITY {
            return Err(Error::problem(uname, format!("entry {k} is -inf")));
        }
        if a > b {
            return Err(Error::problem(
                lname,
                format!(
                    "entry {k} exceeds the upper bound: {lname}[{k}] = {a} > {uname}[{k}] = {b}"
                ),
            ));
        }
    }
    Ok(())
}

fn check_q(q: &[f64], n: usize) -> Result<()> {
    check_len("q", q, n, "the number of variables, from P")?;
    match q.iter().position(|v| !v.is_finite()) {
        Some(k) => Err(Error::problem(
            "q",
            format!("entry {k} is not finite ({})", q[k]),
        )),
        None => Ok(()),
    }
}

/// A validated lower/upper pair of length `len`; `None` sides are infinite.
fn bound_pair(
    (lname, lo): (&'static str, Option<&[f64]>),
    (uname, hi): (&'static str, Option<&[f64]>),
    len: usize,
    what: &str,
) -> Result<(Vec<f64>, Vec<f64>)> {
    let lo = lo.map_or_else(|| vec![f64::NEG_INFINITY; len], <[f64]>::to_vec);
    let mut hi = hi.map_or_else(|| vec![f64::INFINITY; len], <[f64]>::to_vec);
    check_len(lname, &lo, len, what)?;
    check_len(uname, &hi, len, what)?;
    check_bounds((lname, &lo), (uname, &mut hi))?;
    Ok((lo, hi))
}

fn max_abs(v: &[f64]) -> f64 {
    // Four running maxima: one is a chain of dependent comparisons.
    let mut acc = [0.0f64; 4];
    let mut chunks = v.chunks_exact(4);
    for c in &mut chunks {
        for (a, x) in acc.iter_mut().zip(c) {
            *a = a.max(x.abs());
        }
    }
    let tail = chunks
        .remainder()
        .iter()
        .fold(0.0f64, |m, x| m.max(x.abs()));
    acc.iter().fold(tail, |m, &a| m.max(a))
}

/// Brings `P` into its stored form (full dense or upper sparse), checking shape, triangle
/// and symmetry.
fn normalize_p(p: Matrix, triangle: Triangle) -> Result<Matrix> {
    let n = p.nrows();
    if p.ncols() != n {
        return Err(Error::problem(
            "P",
            format!("must be square, got {}×{}", n, p.ncols()),
        ));
    }
    // Needed only when an entry differs from its transpose (max|P| is a pass of its own).
    let tol = |p: &[f64]| SYMMETRY_TOL * max_abs(p);
    match (p, triangle) {
        (Matrix::Dense(mut d), Triangle::Full) => {
            // On the row-major slice: P[i,j] at i·n + j, compared with P[j,i] tile by tile
            // (a column walk over the whole matrix misses the cache on every entry: 12 % of
            // a whole NNLS solve at n = 100 before tiling).
            let data = d.data_mut();
            let mut tol_dense = None;
            for bi in (0..n).step_by(SYMMETRY_TILE) {
                for bj in (bi..n).step_by(SYMMETRY_TILE) {
                    for i in bi..n.min(bi + SYMMETRY_TILE) {
                        for j in bj.max(i + 1)..n.min(bj + SYMMETRY_TILE) {
                            let (a, b) = (data[i * n + j], data[j * n + i]);
                            if a == b {
                                continue;
                            }
                            let tol = *tol_dense.get_or_insert_with(|| tol(data));
                            if (a - b).abs() > tol {
                                return Err(Error::problem(
                                    "P",
                                    format!(
                                        "is not symmetric: P[{i},{j}] = {a} but P[{j},{i}] = {b}"
                                    ),
                                ));
                            }
                            let avg = 0.5 * (a + b);
                            data[i * n + j] = avg;
                            data[j * n + i] = avg;
                        }
                    }
                }
            }
            Ok(Matrix::Dense(d))
        }
        (Matrix::Dense(mut d), Triangle::Upper) => {
            for i in 0..n {
                for j in 0..i {
                    if d.get(i, j) != 0.0 {
                        return Err(Error::problem(
                            "P",
                            format!("was declared upper-triangular but P[{i},{j}] is nonzero"),
                        ));
                    }
                    let v = d.get(j, i);
                    d.row_mut(i)[j] = v;
                }
            }
            Ok(Matrix::Dense(d))
        }
        (Matrix::Sparse(s), Triangle::Full) => {
            let tol = tol(s.values());
            let t = s.transpose();
            for j in 0..n {
                let mut a = s.col(j).peekable();
                let mut b = t.col(j).peekable();
                loop {
                    let (i, va, vb) = match (a.peek().copied(), b.peek().copied()) {
                        (None, None) => break,
                        (Some((i, va)), None) => (i, va, 0.0),
                        (None, Some((i, vb))) => (i, 0.0, vb),
                        (Some((ia, va)), Some((ib, vb))) => {
                            if ia == ib {
                                (ia, va, vb)
                            } else if ia < ib {
                                (ia, va, 0.0)
                            } else {
                                (ib, 0.0, vb)
                            }
                        }
                    };
                    if a.peek().is_some_and(|e| e.0 == i) {
                        a.next();
                    }
                    if b.peek().is_some_and(|e| e.0 == i) {
                        b.next();
                    }
                    if (va - vb).abs() > tol {
                        return Err(Error::problem(
                            "P",
                            format!("is not symmetric: P[{i},{j}] = {va} but P[{j},{i}] = {vb}"),
                        ));
                    }
                }
            }
            Ok(Matrix::Sparse(s.upper_triangle()))
        }
        (Matrix::Sparse(s), Triangle::Upper) => {
            for j in 0..n {
                if let Some((i, _)) = s.col(j).find(|&(i, v)| i > j && v != 0.0) {
                    return Err(Error::problem(
                        "P",
                        format!("was declared upper-triangular but P[{i},{j}] is nonzero"),
                    ));
                }
            }
            Ok(Matrix::Sparse(s.upper_triangle()))
        }
    }
}

/// Rejects a `P` with a negative eigenvalue beyond rounding, by factoring `P + τI`.
pub(crate) fn check_convex(p: &Matrix) -> Result<()> {
    let n = p.nrows();
    let scale = max_abs(p.values());
    // A P whose shift would be subnormal is zero at the resolution of f64: convex, for
    // dense and sparse input alike (the two factorizations treat subnormal pivots apart).
    if scale * CONVEXITY_SHIFT < f64::MIN_POSITIVE {
        return Ok(());
    }
    let tau = CONVEXITY_SHIFT * scale;
    let ok = match p {
        Matrix::Dense(d) => {
            crate::memory::ensure_available(
                crate::memory::dense_bytes(n, n),
                "the convexity check of P",
            )?;
            let mut chol = DenseCholesky::new(n);
            let mut m = chol.matrix_mut();
            for i in 0..n {
                for j in 0..=i {
                    m[(i, j)] = d.get(i, j);
                }
                m[(i, i)] += tau;
            }
            match chol.factor(&Watch::untimed()) {
                Ok(()) => true,
                Err(FactorError::NotPositiveDefinite) => false,
                Err(FactorError::Alarm(_)) => return Err(Error::Interrupted),
            }
        }
        Matrix::Sparse(s) => {
            let shifted = with_diagonal(s, tau);
            let (mut ldl, map) = SparseLdl::analyze(&shifted);
            for (&k, &v) in map.iter().zip(shifted.values()) {
                ldl.values_mut()[k] = v;
            }
            match ldl.factor(&Watch::untimed()) {
                Ok(pos) => pos == n,
                Err(LdlError::ZeroPivot(_)) => false,
                Err(LdlError::Alarm(_)) => return Err(Error::Interrupted),
            }
        }
    };
    if ok {
        Ok(())
    } else {
        Err(Error::problem(
            "P",
            "is not positive semidefinite: the problem is not convex",
        ))
    }
}

/// Upper triangle `s + shift·I`, with every diagonal entry stored.
pub(crate) fn with_diagonal(s: &CscMatrix, shift: f64) -> CscMatrix {
    let n = s.ncols();
    let mut colptr = vec![0];
    let mut rowind = Vec::with_capacity(s.nnz() + n);
    let mut values = Vec::with_capacity(s.nnz() + n);
    for j in 0..n {
        let mut has_diag = false;
        for (i, v) in s.col(j) {
            rowind.push(i);
            values.push(if i == j { v + shift } else { v });
            has_diag |= i == j;
        }
        if !has_diag {
            rowind.push(j);
            values.push(shift);
        }
        colptr.push(rowind.len());
    }
    CscMatrix::new("P", n, n, colptr, rowind, values).expect("diagonal appended in order")
}

impl Problem {
    /// An unconstrained problem `min ½xᵀPx + qᵀx`; add constraints with
    /// [`Problem::with_constraints`] and [`Problem::with_bounds`]. Convexity is checked by
    /// the method at setup ([`Problem::check_convex`]), where a factorization of P may come
    /// for free.
    pub fn new(p: Matrix, triangle: Triangle, q: Vec<f64>) -> Result<Self> {
        let p = normalize_p(p, triangle)?;
        let n = p.nrows();
        check_q(&q, n)?;
        Ok(Self {
            a: Matrix::Dense(DenseMatrix::zeros(0, n)),
            p,
            q,
            l: vec![],
            u: vec![],
            lb: vec![f64::NEG_INFINITY; n],
            ub: vec![f64::INFINITY; n],
        })
    }

    /// Sets the constraints `l ≤ Ax ≤ u`; `None` bounds are infinite.
    pub fn with_constraints(
        mut self,
        a: Matrix,
        l: Option<Vec<f64>>,
        u: Option<Vec<f64>>,
    ) -> Result<Self> {
        if a.ncols() != self.n() {
            return Err(Error::problem(
                "A",
                format!(
                    "has {} columns, expected {} (the size of P)",
                    a.ncols(),
                    self.n()
                ),
            ));
        }
        let (l, u) = bound_pair(("l", l.as_deref()), ("u", u.as_deref()), a.nrows(), ROWS)?;
        self.a = a;
        self.l = l;
        self.u = u;
        Ok(self)
    }

    /// Sets the variable bounds `lb ≤ x ≤ ub`; `None` bounds are infinite.
    pub fn with_bounds(mut self, lb: Option<Vec<f64>>, ub: Option<Vec<f64>>) -> Result<Self> {
        let (lb, ub) = bound_pair(("lb", lb.as_deref()), ("ub", ub.as_deref()), self.n(), VARS)?;
        self.lb = lb;
        self.ub = ub;
        Ok(self)
    }

    /// Fails with an error naming `P` if P has a negative eigenvalue beyond rounding
    /// (a factorization of `P + τI`, τ = 1e-8·max|P|).
    pub fn check_convex(&self) -> Result<()> {
        check_convex(&self.p)
    }

    /// Whether variable `j` has a finite lower or upper bound.
    pub fn has_finite_bound(&self, j: usize) -> bool {
        lower_bound(self.lb[j]).is_finite() || upper_bound(self.ub[j]).is_finite()
    }

    /// Validates a warm start: `x` of length n and `y` (duals of the rows of A) of length
    /// m, both finite.
    pub(crate) fn check_warm_start(&self, x: Option<&[f64]>, y: Option<&[f64]>) -> Result<()> {
        if let Some(x) = x {
            check_start("x", x, self.n())?;
        }
        if let Some(y) = y {
            check_start("y", y, self.m())?;
        }
        Ok(())
    }

    pub fn n(&self) -> usize {
        self.q.len()
    }
    pub fn m(&self) -> usize {
        self.l.len()
    }
    pub fn p(&self) -> &Matrix {
        &self.p
    }
    pub fn a(&self) -> &Matrix {
        &self.a
    }
    pub fn q(&self) -> &[f64] {
        &self.q
    }
    pub fn l(&self) -> &[f64] {
        &self.l
    }
    pub fn u(&self) -> &[f64] {
        &self.u
    }
    pub fn lb(&self) -> &[f64] {
        &self.lb
    }
    pub fn ub(&self) -> &[f64] {
        &self.ub
    }

    /// Replaces q after validation.
    pub fn set_q(&mut self, q: &[f64]) -> Result<()> {
        check_q(q, self.n())?;
        self.q.copy_from_slice(q);
        Ok(())
    }

    /// Replaces l and/or u after validation against each other.
    pub fn set_constraint_bounds(&mut self, l: Option<&[f64]>, u: Option<&[f64]>) -> Result<()> {
        let (l, u) = bound_pair(
            ("l", Some(l.unwrap_or(&self.l))),
            ("u", Some(u.unwrap_or(&self.u))),
            self.m(),
            ROWS,
        )?;
        self.l = l;
        self.u = u;
        Ok(())
    }

    /// Replaces lb and/or ub after validation against each other.
    pub fn set_variable_bounds(&mut self, lb: Option<&[f64]>, ub: Option<&[f64]>) -> Result<()> {
        let (lb, ub) = bound_pair(
            ("lb", Some(lb.unwrap_or(&self.lb))),
            ("ub", Some(ub.unwrap_or(&self.ub))),
            self.n(),
            VARS,
        )?;
        self.lb = lb;
        self.ub = ub;
        Ok(())
    }

    /// Replaces the values of P, keeping its shape and sparsity pattern; the new P must be
    /// convex ([`Problem::check_convex`]).
    pub fn set_p(&mut self, p: Matrix, triangle: Triangle) -> Result<()> {
        let p = normalize_p(p, triangle)?;
        if !same_structure(&p, &self.p) {
            return Err(Error::problem(
                "P",
                "must keep the shape, storage kind and sparsity pattern of the original P",
            ));
        }
        // Every method needs a convex P; a rejected one leaves the problem as it was.
        check_convex(&p)?;
        self.p = p;
        Ok(())
    }

    /// Replaces the values of A, keeping its shape and sparsity pattern.
    /// New values of A in its stored order (row-major when dense, CSC order when sparse),
    /// written in place: the pattern stays.
    pub fn set_a_values(&mut self, values: &[f64]) -> Result<()> {
        let stored = self.a.values_mut();
        if values.len() != stored.len() {
            return Err(Error::problem(
                "A",
                format!(
                    "has {} values, expected {} (the stored entries of the original A)",
                    values.len(),
                    stored.len()
                ),
            ));
        }
        if !crate::matrix::all_finite(values) {
            return Err(Error::problem("A", "values must be finite"));
        }
        stored.copy_from_slice(values);
        Ok(())
    }

    pub fn set_a(&mut self, a: Matrix) -> Result<()> {
        if !same_structure(&a, &self.a) {
            return Err(Error::problem(
                "A",
                "must keep the shape, storage kind and sparsity pattern of the original A",
            ));
        }
        self.a = a;
        Ok(())
    }

    /// The measures of the shared status rule at a primal-dual point of this (unscaled)
    /// problem: primal residual, dual residual and duality gap (see the `termination`
    /// module); NaN for a point that is not finite.
    pub fn residuals(&self, x: &[f64], y: &[f64], y_box: &[f64]) -> Result<(f64, f64, f64)> {
        check_len("x", x, self.n(), VARS)?;
        check_len("y", y, self.m(), ROWS)?;
        check_len("y_box", y_box, self.n(), VARS)?;
        let mut w = crate::termination::GradeWork::new(self.n(), self.m());
        Ok(crate::termination::Grade::of(self, (x, y, y_box), &mut w)
            .map_or((f64::NAN, f64::NAN, f64::NAN), |g| {
                (g.prim_res, g.dual_res, g.gap)
            }))
    }

    /// `out = A x` (SIMD for dense A).
    pub(crate) fn a_mul(&self, x: &[f64], out: &mut [f64]) {
        gemv(&self.a, false, x, out);
    }

    /// `out = Aᵀ y` (SIMD for dense A). The multipliers of an active-set solution are
    /// mostly zero: with at most a quarter of them nonzero, the sum of those rows of a dense
    /// A (none at all when no constraint is active) costs less than the whole product.
    pub(crate) fn a_t_mul(&self, y: &[f64], out: &mut [f64]) {
        if let Matrix::Dense(d) = &self.a {
            if 4 * y.iter().filter(|&&v| v != 0.0).count() <= y.len() {
                out.fill(0.0);
                for (&yi, row) in y.iter().zip(d.data().chunks_exact(d.ncols().max(1))) {
                    if yi != 0.0 {
                        axpy(yi, row, out);
                    }
                }
                return;
            }
        }
        gemv(&self.a, true, y, out);
    }

    /// `out = |A|ᵀ|y|`: the size of `Aᵀy` before cancellation.
    pub(crate) fn a_abs_t_mul(&self, y: &[f64], out: &mut [f64]) {
        out.fill(0.0);
        match &self.a {
            Matrix::Dense(d) => {
                for (&yi, row) in y.iter().zip(d.data().chunks_exact(d.ncols().max(1))) {
                    if yi != 0.0 {
                        for (o, &a) in out.iter_mut().zip(row) {
                            *o += (a * yi).abs();
                        }
                    }
                }
            }
            Matrix::Sparse(sp) => {
                for (j, o) in out.iter_mut().enumerate() {
                    *o = sp.col(j).map(|(i, a)| (a * y[i]).abs()).sum();
                }
            }
        }
    }

    /// `out = P x` (SIMD for dense P, which is stored in full).
    pub(crate) fn p_mul(&self, x: &[f64], out: &mut [f64]) {
        match &self.p {
            Matrix::Dense(_) => gemv(&self.p, false, x, out),
            Matrix::Sparse(_) => self.p.sym_mul_vec(x, out),
        }
    }

    /// ½xᵀPx + qᵀx.
    pub fn objective(&self, x: &[f64], px: &mut [f64]) -> f64 {
        self.p.sym_mul_vec(x, px);
        x.iter()
            .zip(px.iter())
            .zip(&self.q)
            .map(|((x, px), q)| x * (0.5 * px + q))
            .sum()
    }
}

fn same_structure(a: &Matrix, b: &Matrix) -> bool {
    match (a, b) {
        (Matrix::Dense(x), Matrix::Dense(y)) => x.nrows() == y.nrows() && x.ncols() == y.ncols(),
        (Matrix::Sparse(x), Matrix::Sparse(y)) => x.same_pattern(y),
        _ => false,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dense(arg: &'static str, r: usize, c: usize, v: &[f64]) -> Matrix {
        Matrix::Dense(DenseMatrix::new(arg, r, c, v.to_vec()).unwrap())
    }

    fn arg_of(e: Error) -> &'static str {
        match e {
            Error::InvalidProblem { arg, .. } => arg,
            other => panic!("unexpected {other:?}"),
        }
    }

    #[test]
    fn validation_names_each_argument() {
        let p = || dense("P", 2, 2, &[2.0, 0.0, 0.0, 1.0]);
        let ok = || Problem::new(p(), Triangle::Full, vec![1.0, 1.0]).unwrap();
        let a = || dense("A", 1, 2, &[1.0, 1.0]);
        assert_eq!(
            arg_of(Problem::new(p(), Triangle::Full, vec![1.0]).unwrap_err()),
            "q"
        );
        assert_eq!(
            arg_of(Problem::new(p(), Triangle::Full, vec![f64::NAN, 0.0]).unwrap_err()),
            "q"
        );
        assert_eq!(
            arg_of(
                Problem::new(dense("P", 1, 2, &[1.0, 0.0]), Triangle::Full, vec![0.0]).unwrap_err()
            ),
            "P"
        );
        let nonsym = dense("P", 2, 2, &[2.0, 1.0, 0.0, 1.0]);
        assert!(Problem::new(nonsym, Triangle::Full, vec![0.0; 2])
            .unwrap_err()
            .to_string()
            .contains("symmetric"));
        let lower = dense("P", 2, 2, &[2.0, 0.0, 1.0, 1.0]);
        assert_eq!(
            arg_of(Problem::new(lower, Triangle::Upper, vec![0.0; 2]).unwrap_err()),
            "P"
        );
        let indef = dense("P", 2, 2, &[1.0, 0.0, 0.0, -1.0]);
        let e = Problem::new(indef, Triangle::Full, vec![0.0; 2])
            .unwrap()
            .check_convex();
        assert!(e.unwrap_err().to_string().contains("semidefinite"));
        let wrong_cols = dense("A", 1, 3, &[1.0, 1.0, 1.0]);
        assert_eq!(
            arg_of(ok().with_constraints(wrong_cols, None, None).unwrap_err()),
            "A"
        );
        assert_eq!(
            arg_of(
                ok().with_constraints(a(), Some(vec![1.0, 2.0]), None)
                    .unwrap_err()
            ),
            "l"
        );
        assert_eq!(
            arg_of(
                ok().with_constraints(a(), Some(vec![2.0]), Some(vec![1.0]))
                    .unwrap_err()
            ),
            "l"
        );
        assert_eq!(
            arg_of(
                ok().with_constraints(a(), None, Some(vec![f64::NAN]))
                    .unwrap_err()
            ),
            "u"
        );
        assert_eq!(
            arg_of(
                ok().with_constraints(a(), None, Some(vec![f64::NEG_INFINITY]))
                    .unwrap_err()
            ),
            "u"
        );
        assert_eq!(
            arg_of(
                ok().with_bounds(Some(vec![1.0, 1.0]), Some(vec![0.0, 2.0]))
                    .unwrap_err()
            ),
            "lb"
        );
        assert_eq!(
            arg_of(ok().with_bounds(None, Some(vec![1.0])).unwrap_err()),
            "ub"
        );
    }

    #[test]
    fn sparse_full_p_is_checked_and_stored_upper() {
        let full = DenseMatrix::new("P", 2, 2, vec![2.0, 1.0, 1.0, 3.0]).unwrap();
        let pr = Problem::new(
            Matrix::Sparse(CscMatrix::from_dense(&full)),
            Triangle::Full,
            vec![0.0; 2],
        )
        .unwrap();
        let Matrix::Sparse(s) = pr.p() else { panic!() };
        assert_eq!(s.nnz(), 3);
        let bad = DenseMatrix::new("P", 2, 2, vec![2.0, 1.0, 0.0, 3.0]).unwrap();
        let e = Problem::new(
            Matrix::Sparse(CscMatrix::from_dense(&bad)),
            Triangle::Full,
            vec![0.0; 2],
        )
        .unwrap_err();
        assert!(e.to_string().contains("symmetric"));
        let indef = DenseMatrix::new("P", 2, 2, vec![1.0, 2.0, 2.0, 1.0]).unwrap();
        let e = Problem::new(
            Matrix::Sparse(CscMatrix::from_dense(&indef)),
            Triangle::Full,
            vec![0.0; 2],
        )
        .unwrap()
        .check_convex()
        .unwrap_err();
        assert!(e.to_string().contains("semidefinite"));
    }

    #[test]
    fn semidefinite_p_is_convex() {
        let zero = dense("P", 3, 3, &[0.0; 9]);
        Problem::new(zero, Triangle::Full, vec![1.0; 3])
            .unwrap()
            .check_convex()
            .unwrap();
        let rank1 = dense("P", 2, 2, &[1.0, 1.0, 1.0, 1.0]);
        Problem::new(rank1, Triangle::Full, vec![1.0; 2])
            .unwrap()
            .check_convex()
            .unwrap();
    }

    #[test]
    fn updates_keep_structure() {
        let p = dense("P", 2, 2, &[2.0, 0.0, 0.0, 1.0]);
        let mut pr = Problem::new(p, Triangle::Full, vec![1.0, 1.0]).unwrap();
        let e = pr
            .set_p(
                Matrix::Sparse(CscMatrix::from_dense(&DenseMatrix::zeros(2, 2))),
                Triangle::Upper,
            )
            .unwrap_err();
        assert_eq!(arg_of(e), "P");
        pr.set_q(&[0.0, 2.0]).unwrap();
        assert_eq!(arg_of(pr.set_q(&[0.0]).unwrap_err()), "q");
        assert_eq!(
            arg_of(
                pr.set_variable_bounds(Some(&[1.0, 1.0]), Some(&[0.0, 0.0]))
                    .unwrap_err()
            ),
            "lb"
        );
    }
}
