//! Solution polishing, shared by the methods: guess the active set (from an ADMM iterate, or
//! an active-set method's own), solve the equality-constrained QP on it by a regularized KKT
//! factorization with iterative refinement, and let the caller keep the result only if the
//! status rule grades it better.

use crate::constraints::{self, Constraints};
use crate::linalg::{DenseCholesky, SparseLdl};
use crate::matrix::{CscMatrix, Matrix};
use crate::memory;
use crate::problem::{lower_bound, upper_bound};
use crate::watch::Watch;
use crate::{Problem, Settings};
use faer::Mat;

/// Rounds of [`polish_repaired`], each dropping the rows of wrong-signed multipliers or adding
/// the rows the last polished point violates.
const REPAIR_ROUNDS: usize = 4;

/// Which bound of a row the guess makes active.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Active {
    Inactive,
    Lower,
    Upper,
}

/// OSQP's guess: a row is active at a bound when its multiplier outweighs its slack there.
pub(crate) fn guess_active(z: &[f64], y: &[f64], l: &[f64], u: &[f64], out: &mut [Active]) {
    for i in 0..z.len() {
        out[i] = if l[i] == u[i] || z[i] - l[i] < -y[i] {
            Active::Lower
        } else if u[i] - z[i] < y[i] {
            Active::Upper
        } else {
            Active::Inactive
        };
    }
}

/// `order` (over `[x; rows]`) restricted to `x` and the active rows, renumbered as the reduced
/// KKT matrix numbers them: variables first, then the active rows in row order.
fn restrict_order(order: &[usize], n: usize, active: &[Active]) -> Vec<usize> {
    let mut index = vec![usize::MAX; active.len()];
    let mut k = n;
    for (r, a) in active.iter().enumerate() {
        if *a != Active::Inactive {
            index[r] = k;
            k += 1;
        }
    }
    order
        .iter()
        .filter_map(|&i| {
            if i < n {
                Some(i)
            } else {
                Some(index[i - n]).filter(|&v| v != usize::MAX)
            }
        })
        .collect()
}

/// A polished primal-dual point, in the scaled space.
pub(crate) struct Polished {
    pub x: Vec<f64>,
    pub y: Vec<f64>,
}

/// Entries of each row of Ā, as (column, value) lists.
fn rows_of(cons: &Constraints, n: usize) -> Vec<Vec<(usize, f64)>> {
    let m = cons.m();
    let mut rows: Vec<Vec<(usize, f64)>> = vec![Vec::new(); cons.rows()];
    match &cons.a {
        Matrix::Dense(d) => {
            for (i, row) in rows.iter_mut().enumerate().take(m) {
                row.extend(
                    d.row(i)
                        .iter()
                        .enumerate()
                        .filter(|(_, v)| **v != 0.0)
                        .map(|(j, v)| (j, *v)),
                );
            }
        }
        Matrix::Sparse(s) => {
            for j in 0..n {
                for (i, v) in s.col(j) {
                    rows[i].push((j, v));
                }
            }
        }
    }
    for (k, (&j, &c)) in cons.box_var.iter().zip(&cons.box_coef).enumerate() {
        rows[m + k].push((j, c));
    }
    rows
}

/// From this dimension of the reduced KKT system on, dense data is polished through the dense
/// normal form: the sparse LDLᵀ of a dense KKT matrix at n = 1000 took 2.4 s, at n = 3000
/// 40 s, against a dense Cholesky's fraction of a second.
const DENSE_MIN_DIM: usize = 400;

/// The regularized reduced KKT matrix `Kδ = [P + δI, Āᵀ; Ā, −δI]` (Ā: the active rows),
/// factored, with the unregularized `K0` for iterative refinement.
enum ReducedKkt<'a> {
    /// The upper triangle of Kδ, K0's values on the same pattern, and Kδ's LDLᵀ.
    Sparse {
        kreg: CscMatrix,
        k0: Vec<f64>,
        ldl: Box<SparseLdl>,
    },
    /// Kδ through its normal form `P + δI + ĀᵀĀ/δ` (dense P and A): `x` from the Cholesky
    /// factor, then `y = (Āx − b₂)/δ`; `rows` (all rows of Ā) and `cols` are scratch.
    Dense {
        p: &'a Matrix,
        cons: &'a Constraints,
        act: &'a [usize],
        delta: f64,
        chol: DenseCholesky,
        rows: Vec<f64>,
        cols: Vec<f64>,
    },
}

impl<'a> ReducedKkt<'a> {
    /// Factors Kδ for the active rows `act`; `None` when it is singular, memory is short, or
    /// the watch rang.
    fn factor(
        p: &'a Matrix,
        cons: &'a Constraints,
        act: &'a [usize],
        delta: f64,
        order: Option<Vec<usize>>,
        watch: &Watch,
    ) -> Option<Self> {
        let n = p.nrows();
        let dense = p.is_dense() && cons.a.is_dense() && n + act.len() >= DENSE_MIN_DIM;
        if dense {
            Self::factor_dense(p, cons, act, delta, watch)
        } else {
            Self::factor_sparse(p, cons, act, delta, order, watch)
        }
    }

    fn factor_dense(
        p: &'a Matrix,
        cons: &'a Constraints,
        act: &'a [usize],
        delta: f64,
        watch: &Watch,
    ) -> Option<Self> {
        let (n, m) = (p.nrows(), cons.m());
        memory::ensure_available(
            memory::dense_bytes(n, n) + memory::dense_bytes(m, n),
            "the polishing factorization",
        )
        .ok()?;
        let mut weights = vec![0.0; cons.rows()];
        act.iter().for_each(|&r| weights[r] = 1.0 / delta);
        let mut chol = DenseCholesky::new(n);
        let mut weighted = Mat::zeros(m, n);
        constraints::factor_normal_form(&mut chol, &mut weighted, p, cons, delta, &weights, watch)
            .ok()?;
        Some(Self::Dense {
            p,
            cons,
            act,
            delta,
            chol,
            rows: vec![0.0; cons.rows()],
            cols: vec![0.0; n],
        })
    }

    fn factor_sparse(
        p: &Matrix,
        cons: &Constraints,
        act: &[usize],
        delta: f64,
        order: Option<Vec<usize>>,
        watch: &Watch,
    ) -> Option<Self> {
        let n = p.nrows();
        let rows = rows_of(cons, n);
        let na = act.len();
        let dim = n + na;
        let p_up = match p {
            Matrix::Sparse(s) => s.clone(),
            Matrix::Dense(d) => CscMatrix::from_dense(d).upper_triangle(),
        };
        let mut colptr = vec![0];
        let mut rowind = Vec::with_capacity(p_up.nnz() + n + na);
        let mut k0 = Vec::with_capacity(p_up.nnz() + n + na);
        let mut reg = Vec::with_capacity(p_up.nnz() + n + na);
        for j in 0..n {
            let mut has_diag = false;
            for (i, v) in p_up.col(j) {
                rowind.push(i);
                k0.push(v);
                reg.push(if i == j { v + delta } else { v });
                has_diag |= i == j;
            }
            if !has_diag {
                rowind.push(j);
                k0.push(0.0);
                reg.push(delta);
            }
            colptr.push(rowind.len());
        }
        for (k, &r) in act.iter().enumerate() {
            for &(j, v) in &rows[r] {
                rowind.push(j);
                k0.push(v);
                reg.push(v);
            }
            rowind.push(n + k);
            k0.push(0.0);
            reg.push(-delta);
            colptr.push(rowind.len());
        }
        let kreg = CscMatrix::new("KKT", dim, dim, colptr, rowind, reg).ok()?;
        let (mut ldl, map) = match order {
            Some(order) => SparseLdl::analyze_ordered(&kreg, order),
            None => SparseLdl::analyze(&kreg),
        };
        for (&slot, &v) in map.iter().zip(kreg.values()) {
            ldl.values_mut()[slot] = v;
        }
        ldl.factor(watch).ok()?;
        let ldl = Box::new(ldl);
        Some(Self::Sparse { kreg, k0, ldl })
    }

    /// `b ← Kδ⁻¹ b`.
    fn solve(&mut self, b: &mut [f64]) {
        match self {
            Self::Sparse { ldl, .. } => ldl.solve(b),
            Self::Dense {
                cons,
                act,
                delta,
                chol,
                rows,
                cols,
                ..
            } => {
                let n = cols.len();
                let (b1, b2) = b.split_at_mut(n);
                rows.fill(0.0);
                act.iter()
                    .zip(b2.iter())
                    .for_each(|(&r, v)| rows[r] = v / *delta);
                cons.mul_t(rows, cols);
                b1.iter_mut().zip(cols.iter()).for_each(|(x, c)| *x += c);
                chol.solve(b1);
                cons.mul(b1, rows);
                for (y, &r) in b2.iter_mut().zip(act.iter()) {
                    *y = (rows[r] - *y) / *delta;
                }
            }
        }
    }

    /// `res ← res − K0 z`.
    fn subtract_k0_times(&mut self, z: &[f64], res: &mut [f64]) {
        match self {
            Self::Sparse { kreg, k0, .. } => {
                for j in 0..z.len() {
                    for t in kreg.colptr()[j]..kreg.colptr()[j + 1] {
                        let i = kreg.rowind()[t];
                        let v = k0[t];
                        res[i] -= v * z[j];
                        if i != j {
                            res[j] -= v * z[i];
                        }
                    }
                }
            }
            Self::Dense {
                p,
                cons,
                act,
                rows,
                cols,
                ..
            } => {
                let n = cols.len();
                let (x, y) = z.split_at(n);
                let (r1, r2) = res.split_at_mut(n);
                p.sym_mul_vec(x, cols);
                r1.iter_mut().zip(cols.iter()).for_each(|(r, v)| *r -= v);
                rows.fill(0.0);
                act.iter().zip(y).for_each(|(&r, &v)| rows[r] = v);
                cons.mul_t(rows, cols);
                r1.iter_mut().zip(cols.iter()).for_each(|(r, v)| *r -= v);
                cons.mul(x, rows);
                r2.iter_mut()
                    .zip(act.iter())
                    .for_each(|(r, &a)| *r -= rows[a]);
            }
        }
    }
}

/// Solves `min ½xᵀPx + qᵀx` s.t. the active rows at their bounds. `p` is the scaled P (full
/// dense or upper sparse). The regularized first solve is centred on the ADMM point
/// (`x0`, `y0`): where the active rows are dependent the multipliers are not unique, and
/// iterative refinement leaves that component where the first solve put it, so it stays near
/// ADMM's sign-correct multipliers instead of an arbitrary minimum-norm choice. Returns `None`
/// if the reduced KKT system is singular. `order`, the elimination order of a KKT matrix
/// over `[x; rows]` that contains this one (ADMM's), saves the fill-reducing ordering: the
/// reduced matrix is its principal submatrix on `x` and the active rows. A watch alarm
/// during the factorization is a failure.
#[allow(clippy::too_many_arguments)]
pub(crate) fn polish(
    p: &Matrix,
    q: &[f64],
    cons: &Constraints,
    l: &[f64],
    u: &[f64],
    active: &[Active],
    (x0, y0): (&[f64], &[f64]),
    delta: f64,
    refine_iter: usize,
    order: Option<&[usize]>,
    watch: &Watch,
) -> Option<Polished> {
    let n = q.len();
    let act: Vec<usize> = (0..active.len())
        .filter(|&i| active[i] != Active::Inactive)
        .collect();
    let dim = n + act.len();
    let order = order.map(|o| restrict_order(o, n, active));
    let mut kkt = ReducedKkt::factor(p, cons, &act, delta, order, watch)?;
    let mut rhs = vec![0.0; dim];
    for j in 0..n {
        rhs[j] = -q[j];
    }
    for (k, &r) in act.iter().enumerate() {
        rhs[n + k] = if active[r] == Active::Upper {
            u[r]
        } else {
            l[r]
        };
    }
    let mut sol = rhs.clone();
    for j in 0..n {
        sol[j] += delta * x0[j];
    }
    for (k, &r) in act.iter().enumerate() {
        sol[n + k] -= delta * y0[r];
    }
    kkt.solve(&mut sol);
    // Iterative refinement against the unregularized system removes the δ bias.
    let mut res = vec![0.0; dim];
    let mut best = f64::INFINITY;
    for _ in 0..refine_iter.max(1) * 4 {
        res.copy_from_slice(&rhs);
        kkt.subtract_k0_times(&sol, &mut res);
        let norm = res.iter().fold(0.0, |a: f64, v| a.max(v.abs()));
        if !norm.is_finite() || norm >= 0.9 * best || norm == 0.0 {
            break;
        }
        best = norm;
        kkt.solve(&mut res);
        for (s, d) in sol.iter_mut().zip(&res) {
            *s += d;
        }
    }
    if sol.iter().any(|v| !v.is_finite()) {
        return None;
    }
    let mut y = vec![0.0; active.len()];
    for (k, &r) in act.iter().enumerate() {
        y[r] = sol[n + k];
    }
    sol.truncate(n);
    Some(Polished { x: sol, y })
}

/// Polishes on `active` (over the rows of A, then the bounded variables `box_var`) in the
/// problem's own units, repairing the guess: the first round polishes on `active` alone;
/// each later one drops the rows whose multipliers came out of the wrong sign by more than
/// `eps_abs` (zeroing the smaller ones, so that the duality gap's support term does not pick
/// the far bound) or adds the rows the polished point violates by more than `eps_abs`, up to
/// [`REPAIR_ROUNDS`]. Returns `(x, y)`, `y` over the same rows, or `None` when a round fails
/// or the active set does not settle.
pub(crate) fn polish_repaired(
    pr: &Problem,
    box_var: &[usize],
    mut active: Vec<Active>,
    (x0, y0): (&[f64], &[f64]),
    s: &Settings,
    watch: &Watch,
) -> Option<(Vec<f64>, Vec<f64>)> {
    let m = pr.m();
    let rows = m + box_var.len();
    let (mut l, mut u) = (vec![0.0; rows], vec![0.0; rows]);
    for r in 0..rows {
        let (lo, hi) = if r < m {
            (pr.l()[r], pr.u()[r])
        } else {
            let j = box_var[r - m];
            (pr.lb()[j], pr.ub()[j])
        };
        (l[r], u[r]) = (lower_bound(lo), upper_bound(hi));
        if l[r] == u[r] {
            active[r] = Active::Lower;
        }
    }
    let cons = Constraints::new(pr.a().clone(), box_var.to_vec());
    let tol = s.eps_abs;
    let (mut x, mut y) = (x0.to_vec(), y0.to_vec());
    let mut gx = vec![0.0; rows];
    for _ in 0..REPAIR_ROUNDS {
        let pol = polish(
            pr.p(),
            pr.q(),
            &cons,
            &l,
            &u,
            &active,
            (&x, &y),
            s.delta,
            s.polish_refine_iter,
            None,
            watch,
        )?;
        (x, y) = (pol.x, pol.y);
        let mut changed = false;
        for r in 0..rows {
            let wrong = match active[r] {
                _ if l[r] == u[r] => 0.0,
                Active::Lower => y[r],
                Active::Upper => -y[r],
                Active::Inactive => 0.0,
            };
            if wrong > tol {
                active[r] = Active::Inactive;
                changed = true;
            } else if wrong > 0.0 {
                y[r] = 0.0;
            }
        }
        if changed {
            continue;
        }
        cons.mul(&x, &mut gx);
        for r in 0..rows {
            let side = if gx[r] < l[r] - tol {
                Active::Lower
            } else if gx[r] > u[r] + tol {
                Active::Upper
            } else {
                continue;
            };
            changed |= active[r] != side;
            active[r] = side;
        }
        if !changed {
            return Some((x, y));
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::matrix::DenseMatrix;
    use crate::test_util::{close, dense as dense_matrix, sparse};

    #[test]
    fn a_given_order_gives_the_same_point_as_amd() {
        #[rustfmt::skip]
        let p = DenseMatrix::new("P", 4, 4, vec![
            4.0, -1.0, 0.0, 0.0,
            -1.0, 4.0, -1.0, 0.0,
            0.0, -1.0, 4.0, -1.0,
            0.0, 0.0, -1.0, 4.0,
        ]).unwrap();
        let p = Matrix::Sparse(CscMatrix::from_dense(&p).upper_triangle());
        let a = sparse(
            3,
            4,
            &[1.0, 1.0, 0.0, 0.0, 0.0, 1.0, 1.0, 0.0, 0.0, 0.0, 1.0, 1.0],
        );
        let cons = Constraints::new(a, vec![3]);
        let (l, u) = ([0.5, -1e20, -1e20, -0.25], [1e20, 1e20, 0.8, 1e20]);
        let active = [
            Active::Lower,
            Active::Inactive,
            Active::Upper,
            Active::Lower,
        ];
        let q = [1.0, -2.0, 0.5, 0.0];
        let start = ([0.0; 4], [0.0; 4]);
        let run = |order| {
            polish(
                &p,
                &q,
                &cons,
                &l,
                &u,
                &active,
                (&start.0, &start.1),
                1e-7,
                3,
                order,
                &Watch::untimed(),
            )
            .unwrap()
        };
        let reference = run(None);
        // Any order over [x; rows] restricts to a valid order of the reduced system.
        let order: Vec<usize> = (0..8).rev().collect();
        assert_eq!(
            restrict_order(&order, 4, &active),
            vec![6, 5, 4, 3, 2, 1, 0]
        );
        let given = run(Some(&order));
        close(&given.x, &reference.x, 1e-12);
        close(&given.y, &reference.y, 1e-12);
        // The active rows hold at their bounds.
        assert!((reference.x[0] + reference.x[1] - 0.5).abs() < 1e-9);
        assert!((reference.x[2] + reference.x[3] - 0.8).abs() < 1e-9);
        assert!((reference.x[3] + 0.25).abs() < 1e-9);
    }

    #[test]
    fn dense_data_polish_through_the_normal_form_to_the_sparse_point() {
        // n = 300 with 150 active rows of 200 and 20 active bounds: past DENSE_MIN_DIM.
        let (n, m) = (300, 200);
        let mut seed = 7u64;
        let mut next = move || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        let g: Vec<f64> = (0..n * n).map(|_| next()).collect();
        let mut pv = vec![0.0; n * n];
        for i in 0..n {
            for j in 0..n {
                pv[i * n + j] = (0..n).map(|k| g[i * n + k] * g[j * n + k]).sum::<f64>();
            }
            pv[i * n + i] += 1.0;
        }
        let av: Vec<f64> = (0..m * n).map(|_| next()).collect();
        let q: Vec<f64> = (0..n).map(|_| next()).collect();
        let box_var: Vec<usize> = (0..20).collect();
        let rows = m + box_var.len();
        let mut active = vec![Active::Inactive; rows];
        (0..150).for_each(|r| active[r] = Active::Upper);
        (m..rows).for_each(|r| active[r] = Active::Lower);
        let (l, u) = (vec![-0.1; rows], vec![0.2; rows]);
        let start = (vec![0.0; n], vec![0.0; rows]);
        let run = |p: &Matrix, a: Matrix| {
            let cons = Constraints::new(a, box_var.clone());
            let (x0, y0) = (&start.0[..], &start.1[..]);
            polish(
                p,
                &q,
                &cons,
                &l,
                &u,
                &active,
                (x0, y0),
                1e-6,
                3,
                None,
                &Watch::untimed(),
            )
            .unwrap()
        };
        let p_dense = Matrix::Dense(DenseMatrix::new("P", n, n, pv.clone()).unwrap());
        let a_dense = Matrix::Dense(DenseMatrix::new("A", m, n, av.clone()).unwrap());
        let p_sparse = match &p_dense {
            Matrix::Dense(d) => Matrix::Sparse(CscMatrix::from_dense(d).upper_triangle()),
            Matrix::Sparse(_) => unreachable!(),
        };
        let dense = run(&p_dense, a_dense);
        let sparse_point = run(&p_sparse, sparse(m, n, &av));
        close(&dense.x, &sparse_point.x, 1e-8);
        close(&dense.y, &sparse_point.y, 1e-6);
        let cons = Constraints::new(dense_matrix(m, n, &av), box_var.clone());
        let mut ax = vec![0.0; rows];
        cons.mul(&dense.x, &mut ax);
        (0..150).for_each(|r| assert!((ax[r] - 0.2).abs() < 1e-9));
        (m..rows).for_each(|r| assert!((ax[r] + 0.1).abs() < 1e-9));
    }
}
