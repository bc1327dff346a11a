//! The QP as a least-distance problem (Bemporad 2016). With `Q = P + εI = L Lᵀ` and the
//! constraint rows `G` (rows of A, then unit rows of the bounded variables), the substitution
//! `u = Lᵀz + L⁻¹c` turns `min ½zᵀQz + cᵀz s.t. Gz ≤ g` into `min ½‖u‖² s.t. Mu ≤ d` with
//! `Mᵀ = L⁻¹Gᵀ` and `d = g + M L⁻¹c`.
//!
//! Each row of `G` carries both of its bounds: candidate `2r` is `G_r z ≤ u_r` and candidate
//! `2r + 1` is `−G_r z ≤ −l_r`, so a two-sided row, an equality or a box is stored once (one
//! column of `Mᵀ`) rather than expanded into two dense rows. Rows of `M` are normalized to
//! unit length, and `d` is divided by `δ`, the largest violation of the unconstrained
//! minimizer (a lower bound on `‖u*‖`), so that the NNLS columns `[M_kᵀ; d_k]` all have norms
//! in `[1, √2]` for the constraints that matter, whatever the units of the problem.
//!
//! `M` is formed only when the active set needs it: if the unconstrained minimizer `−Q⁻¹c`
//! violates no row beyond the entering tolerance, it is the answer and no column is formed
//! (the common case in condensed MPC, where forming `M` was most of the setup: n²·rows/2
//! flops against one product with `G`). Otherwise every column is formed at once, by the
//! same blocked triangular solves as an up-front setup, so the numbers do not depend on
//! when that happens; the columns are kept for later solves.
//!
//! With a banded factor and a sparse A the columns are *lazy*: only the row norms are
//! computed for every row, as `ν_r² = G_r Q⁻¹ G_rᵀ` from the entries of `Q⁻¹` on each
//! short row's pattern (computed once per factor; a long row by a sparse banded solve), and
//! only for the rows whose values changed; the products with `M` go through
//! `G (L⁻ᵀ v)` ([`Ldp::m_times`]), and a column is formed when its candidate enters the
//! passive set ([`Ldp::ensure`]). A new A then costs the norms
//! and the few passive columns instead of all of `M` (IS-MPC with footstep variables, whose
//! constraint values change every tick: n = 332, 334 rows, three of them passive).

use crate::linalg::dense::solve_lower_blocked;
use crate::linalg::kernels::{dot, mat_t_vec};
use crate::linalg::DenseCholesky;
use crate::matrix::{CscMatrix, Matrix};
use crate::problem::{lower_bound, upper_bound};
use crate::watch::{Alarm, Watch, COPY_PER_POLL};
use crate::Problem;
use faer::{Mat, MatMut, Par};

/// Between these sizes the box columns come from faer's triangular inversion rather than from
/// one triangular solve on the unit columns: the solve measured faster up to n = 100 (16.7
/// against 19.9 µs of setup at n = 50, box-only QPs), level at 200–400. Above the upper one
/// the solves go by blocks, which a watch can interrupt (one inversion at n = 3000 is
/// 4.5·10⁹ flops in a single call).
const INVERT_MIN_N: usize = 128;
const INVERT_MAX_N: usize = 1024;

/// Floor of the entering thresholds, relative to the normalized data.
const WEIGHT_ROUNDING: f64 = 1e-13;
/// A's rows (column indices and values, in column order), for lazy columns: the pattern is
/// fixed at setup, the values copied at each new A.
#[derive(Clone)]
pub(super) struct SparseRows {
    ptr: Vec<usize>,
    col: Vec<usize>,
    /// Position of each entry among A's stored values.
    pos: Vec<usize>,
    val: Vec<f64>,
    /// The row norms' quadratic forms: for each row (from `pair_off[r]`), the nonzero
    /// `Q⁻¹[c_a, c_b]`, `a ≤ b`, of its pattern `c`, as positions `(a, b)` in the row and
    /// the entry doubled off the diagonal; and `Q⁻¹[j, j]` for each box variable.
    pairs: Vec<(u32, u32, f64)>,
    pair_off: Vec<usize>,
    qbox: Vec<f64>,
    /// Per row: its values changed since its norm and column were computed (a new A often
    /// changes a few rows: IS-MPC's stability rows, each as long as the horizon, never).
    changed: Vec<bool>,
}

impl SparseRows {
    /// A's rows and the quadratic forms of the short ones.
    fn new(a: &CscMatrix, chol: &DenseCholesky, box_var: &[usize]) -> Self {
        let (m, nnz) = (a.nrows(), a.nnz());
        let mut ptr = vec![0; m + 1];
        for &r in a.rowind() {
            ptr[r + 1] += 1;
        }
        for r in 0..m {
            ptr[r + 1] += ptr[r];
        }
        let mut next = ptr.clone();
        let (mut col, mut pos) = (vec![0; nnz], vec![0; nnz]);
        for j in 0..a.ncols() {
            for p in a.colptr()[j]..a.colptr()[j + 1] {
                let r = a.rowind()[p];
                col[next[r]] = j;
                pos[next[r]] = p;
                next[r] += 1;
            }
        }
        let mut rows = Self {
            ptr,
            col,
            pos,
            val: vec![0.0; nnz],
            pairs: Vec::new(),
            pair_off: Vec::new(),
            qbox: vec![0.0; box_var.len()],
            changed: vec![true; m],
        };
        rows.load(a);
        rows.inverse_entries(a, chol, box_var);
        rows
    }

    /// Whether row `r`'s norm comes from its quadratic form: rows of `s` entries with
    /// `s² ≤ n`, no dearer than one solve of length n; a longer row (IS-MPC's stability and
    /// walk-to rows span the horizon) is solved for instead ([`Ldp::solve_row`]).
    fn by_form(&self, r: usize, n: usize) -> bool {
        let s = self.ptr[r + 1] - self.ptr[r];
        s * s <= n
    }

    /// The entries of `Q⁻¹` the row norms need, a column `Q⁻¹e_p` at a time (two banded
    /// solves) for every column `p` that some row or box holds: into dense `s_r × s_r`
    /// blocks first, then kept where nonzero (a block-diagonal Q leaves a few per row).
    fn inverse_entries(&mut self, a: &CscMatrix, chol: &DenseCholesky, box_var: &[usize]) {
        let (n, m) = (a.ncols(), a.nrows());
        let bw = chol.band().expect("lazy columns have a banded factor");
        let mut off = Vec::with_capacity(m + 1);
        off.push(0);
        for r in 0..m {
            let s = self.ptr[r + 1] - self.ptr[r];
            off.push(off[r] + if self.by_form(r, n) { s * s } else { 0 });
        }
        let mut blocks = vec![0.0; off[m]];
        let mut boxes = vec![usize::MAX; n];
        for (k, &j) in box_var.iter().enumerate() {
            boxes[j] = k;
        }
        let mut y = vec![0.0; n];
        for p in 0..n {
            let entries = a.colptr()[p]..a.colptr()[p + 1];
            if entries.is_empty() && boxes[p] == usize::MAX {
                continue;
            }
            y.fill(0.0);
            y[p] = 1.0;
            chol.banded_l(bw, &mut y);
            chol.banded_lt(bw, &mut y);
            if boxes[p] != usize::MAX {
                self.qbox[boxes[p]] = y[p];
            }
            for &r in a.rowind()[entries].iter().filter(|&&r| self.by_form(r, n)) {
                let span = self.ptr[r]..self.ptr[r + 1];
                let s = span.len();
                let at = self.col[span.clone()].partition_point(|&c| c < p);
                let block = off[r] + at * s;
                for (q, &c) in blocks[block..block + s].iter_mut().zip(&self.col[span]) {
                    *q = y[c];
                }
            }
        }
        self.pair_off = Vec::with_capacity(m + 1);
        self.pair_off.push(0);
        for r in 0..m {
            let s = if self.by_form(r, n) {
                self.ptr[r + 1] - self.ptr[r]
            } else {
                0
            };
            for ia in 0..s {
                for ib in ia..s {
                    let q = blocks[off[r] + ia * s + ib];
                    if q != 0.0 {
                        let weight = if ia == ib { 1.0 } else { 2.0 };
                        self.pairs.push((ia as u32, ib as u32, weight * q));
                    }
                }
            }
            self.pair_off.push(self.pairs.len());
        }
    }

    /// `‖L⁻¹G_rᵀ‖` for row `r` of A, from its quadratic form ([`SparseRows::by_form`]).
    fn norm(&self, r: usize) -> f64 {
        let (_, val) = self.row(r);
        let sq: f64 = self.pairs[self.pair_off[r]..self.pair_off[r + 1]]
            .iter()
            .map(|&(a, b, q)| q * val[a as usize] * val[b as usize])
            .sum();
        sq.max(0.0).sqrt()
    }

    /// Copies A's values, marking the rows whose values changed.
    fn load(&mut self, a: &CscMatrix) {
        for r in 0..self.ptr.len() - 1 {
            for k in self.ptr[r]..self.ptr[r + 1] {
                let v = a.values()[self.pos[k]];
                if self.val[k] != v {
                    self.val[k] = v;
                    self.changed[r] = true;
                }
            }
        }
    }

    fn row(&self, r: usize) -> (&[usize], &[f64]) {
        let span = self.ptr[r]..self.ptr[r + 1];
        (&self.col[span.clone()], &self.val[span])
    }
}

#[derive(Clone)]
pub(super) struct Ldp {
    pub(super) n: usize,
    pub(super) m: usize,
    pub(super) box_var: Vec<usize>,
    pub(super) chol: DenseCholesky,
    /// `L`'s lower bandwidth when `M` is formed by banded solves (the factor's choice,
    /// [`DenseCholesky::band`]).
    band: Option<usize>,
    /// Columns `M_rᵀ/ν_r`, column-major `n × rows`, once [`Ldp::formed`] (with lazy
    /// columns, those marked `ready`); empty before.
    pub(super) mt: Vec<f64>,
    /// A's rows when the columns are lazy (banded factor, sparse A; see the module docs).
    pub(super) lazy: Option<SparseRows>,
    /// Per row, with lazy columns: whether its column of `mt` is formed.
    ready: Vec<bool>,
    /// Work vector of the lazy norms of long rows (length n, zero between uses).
    scratch: Vec<f64>,

    /// Whether `mt` holds `M` (see the module docs).
    pub(super) formed: bool,
    /// Per row: `G_r ≠ 0`.
    pub(super) nonzero: Vec<bool>,
    /// Row norms `ν_r = ‖M_r‖` once formed; zero for a zero row of A.
    pub(super) nu: Vec<f64>,
    /// Per candidate: `±bound` (infinite when the bound is), widened by `relaxation`.
    bound: Vec<f64>,
    /// Per candidate: how far its bound is widened for the current solve, for rows found
    /// inconsistent within the tolerance (`Nnls::relax`); zero otherwise.
    relaxation: Vec<f64>,
    /// Per candidate: `±bound/ν` once formed.
    pub(super) sb: Vec<f64>,
    /// Per candidate: a finite bound on a nonzero row.
    pub(super) allowed: Vec<bool>,
    /// The allowed candidates, in order (the active set's scans skip the others).
    pub(super) candidates: Vec<usize>,
    /// Per candidate: `d_k / δ`; before `M` is formed, the slack of `−Q⁻¹c` in the
    /// problem's units (`ν_r d_k`, with δ = 1).
    pub(super) d: Vec<f64>,
    pub(super) delta: f64,
    /// Per candidate: the violation, in the units of `d`, above which it enters the active
    /// set (see [`Ldp::set_linear`]); in the problem's units before `M` is formed.
    pub(super) thr: Vec<f64>,
    /// `L⁻¹c` for the current linear term `c`.
    pub(super) t: Vec<f64>,
    /// `M_r t / ν_r` per row (work vector of `set_linear`).
    mtt: Vec<f64>,
    /// `L⁻ᵀt = Q⁻¹c` from `set_linear` while `M` is not formed (then `−w` is the point);
    /// once it is, the work vector of [`Ldp::m_times`].
    w: Vec<f64>,
    /// The entering tolerance of the last `set_linear`.
    tol: f64,
}

#[inline]
pub(super) fn sign(k: usize) -> f64 {
    if k % 2 == 0 {
        1.0
    } else {
        -1.0
    }
}

/// `nonzero[r]`: row r of A has a nonzero entry.
fn mark_nonzero(problem: &Problem, nonzero: &mut [bool]) {
    match problem.a() {
        Matrix::Dense(a) => {
            for (r, nz) in nonzero.iter_mut().enumerate() {
                *nz = a.row(r).iter().any(|&v| v != 0.0);
            }
        }
        Matrix::Sparse(a) => {
            nonzero.fill(false);
            for j in 0..problem.n() {
                for (r, v) in a.col(j) {
                    nonzero[r] |= v != 0.0;
                }
            }
        }
    }
}

impl Ldp {
    /// The least-distance data for a factored `chol` (of `P + εI`), with `M` not formed
    /// yet ([`Ldp::form`]).
    pub(super) fn new(problem: &Problem, box_var: Vec<usize>, chol: DenseCholesky) -> Self {
        let (n, m) = (problem.n(), problem.m());
        let rows = m + box_var.len();
        let mut nonzero = vec![true; rows];
        mark_nonzero(problem, &mut nonzero[..m]);
        let band = chol.band();
        let lazy = match (band, problem.a()) {
            (Some(_), Matrix::Sparse(a)) => Some(SparseRows::new(a, &chol, &box_var)),
            _ => None,
        };
        let mut ldp = Self {
            n,
            m,
            box_var,
            chol,
            band,
            mt: Vec::new(),
            lazy,
            ready: vec![false; rows],
            scratch: vec![0.0; n],
            formed: false,
            nonzero,
            nu: vec![0.0; rows],
            bound: vec![0.0; 2 * rows],
            relaxation: vec![0.0; 2 * rows],
            sb: vec![0.0; 2 * rows],
            allowed: vec![false; 2 * rows],
            candidates: Vec::with_capacity(2 * rows),
            d: vec![0.0; 2 * rows],
            delta: 1.0,
            thr: vec![0.0; 2 * rows],
            t: vec![0.0; n],
            mtt: vec![0.0; rows],
            w: vec![0.0; n],
            tol: 0.0,
        };
        ldp.set_bounds_only(problem);
        ldp
    }

    /// New values of A (same shape): `M` is formed again when next needed, in the storage of
    /// the old one; the factor of `P + εI` stays.
    pub(super) fn set_matrix(&mut self, problem: &Problem) {
        mark_nonzero(problem, &mut self.nonzero[..self.m]);
        if let (Some(rows), Matrix::Sparse(a)) = (&mut self.lazy, problem.a()) {
            rows.load(a);
        }
        self.formed = false;
        if self.lazy.is_none() {
            self.nu.fill(0.0);
        }
        self.delta = 1.0;
        self.set_bounds_only(problem);
    }

    /// Forms `Mᵀ = L⁻¹Gᵀ` in `mt` and normalizes its columns, then the LDP data for the
    /// current linear term. Allocates `mt` (n × rows) once, at the start of the first
    /// subproblem that needs it; a new A reuses it. Large forms go by blocks of columns with
    /// `watch` polled between them; an alarm leaves `M` unformed.
    pub(super) fn form(&mut self, problem: &Problem, watch: &Watch) -> Result<(), Alarm> {
        if self.formed {
            return Ok(());
        }
        if self.lazy.is_some() {
            self.form_lazily();
            return Ok(());
        }
        let (n, m, rows) = (self.n, self.m, self.rows());
        let mut mt = std::mem::take(&mut self.mt);
        mt.clear();
        mt.reserve(n * rows);
        match problem.a() {
            // Row-major A is column-major Aᵀ: one copy, no zeroing first, polled (72 MB at
            // n = m = 3000).
            Matrix::Dense(a) => {
                for chunk in a.data().chunks(COPY_PER_POLL) {
                    mt.extend_from_slice(chunk);
                    if let Some(alarm) = watch.alarm() {
                        self.mt = mt;
                        return Err(alarm);
                    }
                }
            }
            Matrix::Sparse(a) => {
                mt.resize(n * m, 0.0);
                for j in 0..n {
                    for (r, v) in a.col(j) {
                        mt[r * n + j] = v;
                    }
                }
            }
        }
        mt.resize(n * rows, 0.0);
        for (k, &j) in self.box_var.iter().enumerate() {
            mt[(m + k) * n + j] = 1.0;
        }
        let solved = self.solve_columns(&mut mt, watch);
        self.mt = mt;
        solved?;
        let mt = &mut self.mt;
        for r in 0..rows {
            let col = &mut mt[r * n..(r + 1) * n];
            // A plain sum, not `dot`'s four accumulators: the faster sum rounds differently,
            // and QBORE3D and QGROW7 (objectives of 1e5–4e7 against qpbenchmark's absolute
            // 1e-9 gap) then end short of 1e-9 where this one reaches it.
            let norm = col.iter().map(|v| v * v).sum::<f64>().sqrt();
            if norm > f64::MIN_POSITIVE {
                let inv = 1.0 / norm;
                col.iter_mut().for_each(|v| *v *= inv);
                self.nu[r] = norm;
            }
        }
        self.formed = true;
        self.normalize_bounds();
        self.formed_entries();
        Ok(())
    }

    /// [`Ldp::form`] with lazy columns: the norms of the rows that changed (every row the
    /// first time), whose columns are formed again when needed.
    fn form_lazily(&mut self) {
        let (n, m, rows) = (self.n, self.m, self.rows());
        if self.mt.len() != n * rows {
            self.mt = vec![0.0; n * rows];
            self.ready.fill(false);
            let lazy = self.lazy.as_ref().expect("called with lazy columns");
            for (k, nu) in self.nu[m..].iter_mut().enumerate() {
                let norm = lazy.qbox[k].max(0.0).sqrt();
                *nu = if norm > f64::MIN_POSITIVE { norm } else { 0.0 };
            }
        }
        let mut x = std::mem::take(&mut self.scratch);
        for r in 0..m {
            let lazy = self.lazy.as_ref().expect("called with lazy columns");
            if !lazy.changed[r] {
                continue;
            }
            let norm = if lazy.by_form(r, n) {
                lazy.norm(r)
            } else {
                let (start, end) = self.solve_row(r, &mut x);
                let norm = x[start..end].iter().map(|v| v * v).sum::<f64>().sqrt();
                x[start..end].fill(0.0);
                norm
            };
            self.nu[r] = if norm > f64::MIN_POSITIVE { norm } else { 0.0 };
            self.ready[r] = false;
            self.lazy
                .as_mut()
                .expect("called with lazy columns")
                .changed[r] = false;
        }
        self.scratch = x;
        self.formed = true;
        self.normalize_bounds();
        self.formed_entries();
    }

    /// `x ← L⁻¹ G_rᵀ` for `x` zero on entry, by a banded solve that jumps over the stretches
    /// where the solution is zero; returns the range it wrote. The arithmetic of each entry
    /// is that of the formed columns' solve ([`DenseCholesky::solve_l_banded`]).
    fn solve_row(&self, r: usize, x: &mut [f64]) -> (usize, usize) {
        let bw = self.band.expect("lazy columns have a banded factor");
        let unit = [1.0];
        let (idx, val): (&[usize], &[f64]) = match &self.lazy {
            Some(rows) if r < self.m => rows.row(r),
            _ => (std::slice::from_ref(&self.box_var[r - self.m]), &unit),
        };
        let n = self.n;
        let Some(&first) = idx.first() else {
            return (0, 0);
        };
        let (mut next, mut reach, mut j) = (0, first, first);
        let inv_diag = self.chol.inv_diag();
        while j < n {
            while next < idx.len() && idx[next] == j {
                x[j] += val[next];
                next += 1;
            }
            let col = self.chol.col(j);
            let xj = x[j] * inv_diag[j];
            x[j] = xj;
            if xj != 0.0 {
                let end = n.min(j + bw + 1);
                for (xi, &lij) in x[j + 1..end].iter_mut().zip(&col[j + 1..end]) {
                    *xi -= lij * xj;
                }
                reach = reach.max(end);
            }
            j = if j + 1 < reach {
                j + 1
            } else if next < idx.len() {
                // Nothing carries past `reach`: the solution is zero up to the next entry.
                idx[next].max(j + 1)
            } else {
                break;
            };
        }
        (first, reach.max(first + 1))
    }

    /// Forms row `r`'s column of `mt` if the columns are lazy and it is not formed yet.
    pub(super) fn ensure(&mut self, r: usize) {
        if self.lazy.is_none() || self.ready[r] {
            return;
        }
        let n = self.n;
        let mut col = std::mem::take(&mut self.mt);
        let column = &mut col[r * n..(r + 1) * n];
        column.fill(0.0);
        let (start, end) = self.solve_row(r, column);
        if self.nu[r] > 0.0 {
            let inv = 1.0 / self.nu[r];
            column[start..end].iter_mut().for_each(|v| *v *= inv);
        }
        self.mt = col;
        self.ready[r] = true;
    }

    /// `mt ← L⁻¹ mt` (column-major `n × rows`: the rows of A, then the boxes' unit vectors).
    fn solve_columns(&self, mt: &mut [f64], watch: &Watch) -> Result<(), Alarm> {
        let (n, m) = (self.n, self.m);
        let chol = &self.chol;
        if let Some(bw) = self.band {
            // Every column alike: the rows of G and the boxes' unit vectors.
            chol.solve_l_banded(bw, mt);
            return Ok(());
        }
        let nb = self.box_var.len();
        let invert = 3 * nb >= n && (INVERT_MIN_N..=INVERT_MAX_N).contains(&n);
        let dense_cols = if invert { m } else { m + nb };
        let rhs = MatMut::from_column_major_slice_mut(&mut mt[..dense_cols * n], n, dense_cols);
        solve_lower_blocked(chol.l(), rhs, watch)?;
        if invert {
            // Box rows are unit vectors, so their columns are columns of L⁻¹: one triangular
            // inversion (n³/6 flops) instead of a solve per box (n² each).
            let mut inv = Mat::<f64>::zeros(n, n);
            faer::linalg::triangular_inverse::invert_lower_triangular(
                inv.as_mut(),
                chol.l(),
                Par::Seq,
            );
            for (k, &j) in self.box_var.iter().enumerate() {
                let col = &mut mt[(m + k) * n..(m + k + 1) * n];
                for (i, c) in col.iter_mut().enumerate().skip(j) {
                    *c = inv[(i, j)];
                }
            }
        }
        Ok(())
    }

    pub(super) fn rows(&self) -> usize {
        self.nu.len()
    }

    /// Normalized column `M_r/ν_r`.
    #[inline]
    pub(super) fn col(&self, r: usize) -> &[f64] {
        debug_assert!(
            self.lazy.is_none() || self.ready[r],
            "column {r} used before ensure"
        );
        &self.mt[r * self.n..(r + 1) * self.n]
    }

    /// Reads the bounds of the problem into the candidates.
    pub(super) fn set_bounds(&mut self, problem: &Problem) {
        self.set_bounds_only(problem);
        if self.formed {
            self.normalize_bounds();
        }
    }

    fn set_bounds_only(&mut self, problem: &Problem) {
        let m = self.m;
        for r in 0..self.rows() {
            let (lo, hi) = if r < m {
                (problem.l()[r], problem.u()[r])
            } else {
                let j = self.box_var[r - m];
                (problem.lb()[j], problem.ub()[j])
            };
            let (lo, hi) = (lower_bound(lo), upper_bound(hi));
            self.bound[2 * r] = hi + self.relaxation[2 * r];
            self.bound[2 * r + 1] = -lo + self.relaxation[2 * r + 1];
            self.allowed[2 * r] = self.nonzero[r] && hi.is_finite();
            self.allowed[2 * r + 1] = self.nonzero[r] && lo.is_finite();
        }
        self.candidates.clear();
        self.candidates
            .extend((0..self.allowed.len()).filter(|&k| self.allowed[k]));
    }

    /// Widens candidate `k`'s bound by `amount` more (in the problem's units) until
    /// [`Ldp::clear_relaxation`]; [`Ldp::set_bounds`] applies it.
    pub(super) fn relax(&mut self, k: usize, amount: f64) {
        self.relaxation[k] += amount;
    }

    /// Removes every relaxation (at the start of a solve).
    pub(super) fn clear_relaxation(&mut self, problem: &Problem) {
        if self.relaxation.iter().any(|&v| v != 0.0) {
            self.relaxation.fill(0.0);
            self.set_bounds(problem);
        }
    }

    fn normalize_bounds(&mut self) {
        for (k, sb) in self.sb.iter_mut().enumerate() {
            *sb = self.bound[k] / self.nu[k / 2];
        }
    }

    /// Sets the linear term `c`: computes `t = L⁻¹c`, `d`, the scale `δ` and the entering
    /// thresholds. A constraint `G_r z ≤ b` enters when violated by more than
    /// `tol·(1 + |b|)` in the problem's own units — `ν_r δ` times the violation in the
    /// normalized LDP — but never below `1e-13`, above the rounding level of `w` (sums of
    /// O(1) terms of the normalized data).
    ///
    /// Before `M` is formed, the test is on `−Q⁻¹c` in the problem's units (one product
    /// with A); if a row fails it, `M` is formed ([`Ldp::form`]), else nothing can enter
    /// and `d`, the thresholds and δ = 1 are left in those units.
    pub(super) fn set_linear(
        &mut self,
        problem: &Problem,
        c: &[f64],
        tol: f64,
        watch: &Watch,
    ) -> Result<(), Alarm> {
        self.tol = tol;
        // Polled between the passes over n × n and m × n data (each 5–8 ms at n = 3000).
        self.t.copy_from_slice(c);
        self.chol.solve_l(&mut self.t);
        watch.check()?;
        if self.formed {
            self.formed_entries();
            return Ok(());
        }
        self.w.copy_from_slice(&self.t);
        self.chol.solve_lt(&mut self.w);
        watch.check()?;
        let m = self.m;
        problem.a_mul(&self.w, &mut self.mtt[..m]);
        watch.check()?;
        for (g, &j) in self.mtt[m..].iter_mut().zip(&self.box_var) {
            *g = self.w[j];
        }
        self.delta = 1.0;
        let mut violated = false;
        for k in 0..self.d.len() {
            if self.allowed[k] {
                // ±bound ∓ G_r z at z = −Q⁻¹c = −w.
                self.d[k] = self.bound[k] + sign(k) * self.mtt[k / 2];
                self.thr[k] = tol * (1.0 + self.bound[k].abs());
                violated |= -self.d[k] > self.thr[k];
            } else {
                self.d[k] = 0.0;
                self.thr[k] = 0.0;
            }
        }
        if violated {
            return self.form(problem, watch);
        }
        Ok(())
    }

    /// `out_r = M_r v / ν_r` for every row: the columns of `mt` times `v`. With lazy
    /// columns as `G (L⁻ᵀ v) / ν` — a banded solve and a product with A, `O(n·b + nnz)`
    /// against the `O(n·rows)` of the formed columns (at n = 320, IS-MPC's rows: 3 against
    /// 20 µs); `work` (length n) holds `L⁻ᵀ v`.
    pub(super) fn m_times(&self, v: &[f64], out: &mut [f64], work: &mut [f64]) {
        let (Some(rows), Some(bw)) = (&self.lazy, self.band) else {
            return mat_t_vec(&self.mt, self.n, self.rows(), v, out);
        };
        work.copy_from_slice(v);
        self.chol.banded_lt(bw, work);
        for (r, o) in out[..self.m].iter_mut().enumerate() {
            let (idx, val) = rows.row(r);
            *o = idx.iter().zip(val).map(|(&j, a)| a * work[j]).sum();
        }
        for (o, &j) in out[self.m..].iter_mut().zip(&self.box_var) {
            *o = work[j];
        }
        for (o, &nu) in out.iter_mut().zip(&self.nu) {
            // A zero row's column is zero (its ν is 0).
            *o = if nu > 0.0 { *o / nu } else { 0.0 };
        }
    }

    /// `d`, δ and the thresholds from `t` and the formed `M`.
    fn formed_entries(&mut self) {
        let tol = self.tol;
        let mut worst = 0.0f64;
        let mut largest = 0.0f64;
        let mut mtt = std::mem::take(&mut self.mtt);
        let mut work = std::mem::take(&mut self.w);
        self.m_times(&self.t, &mut mtt, &mut work);
        (self.mtt, self.w) = (mtt, work);
        for r in 0..self.rows() {
            let mt = self.mtt[r];
            for k in [2 * r, 2 * r + 1] {
                if self.allowed[k] {
                    let d = self.sb[k] + sign(k) * mt;
                    self.d[k] = d;
                    worst = worst.max(-d);
                    largest = largest.max(d.abs());
                } else {
                    self.d[k] = 0.0;
                }
            }
        }
        // A tiny worst violation next to huge far-away bounds would blow the far columns up;
        // they never enter the active set, but keep them finite.
        self.delta = if worst > 0.0 {
            worst.max(1e-12 * largest)
        } else {
            1.0
        };
        let inv = 1.0 / self.delta;
        self.d.iter_mut().for_each(|d| *d *= inv);
        for k in 0..self.d.len() {
            let nu = self.nu[k / 2];
            self.thr[k] = if self.allowed[k] {
                (tol * (1.0 / nu + self.sb[k].abs()) * inv).max(WEIGHT_ROUNDING)
            } else {
                0.0
            };
        }
    }

    /// Gram entry `E_iᵀE_j` of the NNLS columns `E_k = [s_k M_kᵀ; d_k]`.
    #[inline]
    pub(super) fn gram(&self, i: usize, j: usize) -> f64 {
        sign(i) * sign(j) * dot(self.col(i / 2), self.col(j / 2)) + self.d[i] * self.d[j]
    }

    /// The QP point `z = L⁻ᵀ(u − t)` from the LDP point `u = −δ r_top / r_last`, in `x`.
    pub(super) fn primal(&mut self, r_top: &[f64], r_last: f64, x: &mut [f64]) {
        if !self.formed {
            // Nothing can have entered: u = 0 and z = −L⁻ᵀt, which set_linear computed (the
            // same operations up to an exact sign).
            for (x, w) in x.iter_mut().zip(&self.w) {
                *x = -w;
            }
            return;
        }
        let scale = -self.delta / r_last;
        for j in 0..self.n {
            x[j] = scale * r_top[j] - self.t[j];
        }
        self.chol.solve_lt(x);
    }

    /// Multipliers of the normalized constraints from the NNLS coefficients:
    /// `λ_k = δ y_k / r_last`.
    pub(super) fn multipliers(&self, coef: &[f64], r_last: f64, lam: &mut [f64]) {
        let scale = self.delta / r_last;
        for (l, c) in lam.iter_mut().zip(coef) {
            *l = scale * c;
        }
    }

    /// Multipliers of the original rows (OSQP signs) from those of the normalized
    /// candidates `set`: `±λ_k/ν`.
    pub(super) fn duals(&self, set: &[usize], lam: &[f64], y: &mut [f64], y_box: &mut [f64]) {
        y.fill(0.0);
        y_box.fill(0.0);
        for (&k, &l) in set.iter().zip(lam) {
            let r = k / 2;
            let v = sign(k) * l / self.nu[r];
            if r < self.m {
                y[r] += v;
            } else {
                y_box[self.box_var[r - self.m]] += v;
            }
        }
    }
}
