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

use crate::linalg::dense::solve_lower_blocked;
use crate::linalg::kernels::{dot, mat_t_vec};
use crate::linalg::DenseCholesky;
use crate::matrix::Matrix;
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

/// `M` is formed by banded solves when `L`'s lower bandwidth `b` is at least 1 and
/// `BAND_FACTOR·(b + 1) ≤ n`: IS-MPC's ZMP-difference cost has `b = 1` (form 0.9 → 0.2 ms
/// at n = 332). The margin keeps the dense blocked solve, faster per flop, wherever the band
/// saves less, and with it the rounding the Maros–Meszaros results at 1e-9 rest on (a
/// factor of 8 took QGROW7, b = 29 at n = 301, to a gap of 7e-9). A diagonal `L` keeps the
/// dense solve as well.
const BAND_FACTOR: usize = 32;

/// Floor of the entering thresholds, relative to the normalized data.
const WEIGHT_ROUNDING: f64 = 1e-13;

#[derive(Clone)]
pub(super) struct Ldp {
    pub(super) n: usize,
    pub(super) m: usize,
    pub(super) box_var: Vec<usize>,
    pub(super) chol: DenseCholesky,
    /// `L`'s lower bandwidth when `M` is formed by banded solves (see [`BAND_FACTOR`]).
    band: Option<usize>,
    /// Columns `M_rᵀ/ν_r`, column-major `n × rows`, once [`Ldp::formed`]; empty before.
    pub(super) mt: Vec<f64>,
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
    /// `L⁻ᵀt = Q⁻¹c` from `set_linear` while `M` is not formed (then `−w` is the point).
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
        let bw = chol.lower_bandwidth();
        let band = (bw >= 1 && BAND_FACTOR * (bw + 1) <= n).then_some(bw);
        let mut ldp = Self {
            n,
            m,
            box_var,
            chol,
            band,
            mt: Vec::new(),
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
        self.formed = false;
        self.nu.fill(0.0);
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

    /// `d`, δ and the thresholds from `t` and the formed `M`.
    fn formed_entries(&mut self) {
        let tol = self.tol;
        let mut worst = 0.0f64;
        let mut largest = 0.0f64;
        mat_t_vec(&self.mt, self.n, self.rows(), &self.t, &mut self.mtt);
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
