//! Lawson–Hanson active set for `min ‖E y + f‖² s.t. y ≥ 0`, `E_k = [s_k M_kᵀ; d_k]`,
//! `f = [0; 1]` (Lawson & Hanson 1974, ch. 23), on the Gram factor of the passive columns.
//!
//! The normal equations square the conditioning of the passive columns, so a least-squares
//! solve on an ill-conditioned passive set takes one step of iterative refinement with the
//! residual computed from the columns themselves (corrected semi-normal equations); that
//! recovers QR accuracy at Cholesky cost. The dual vector `w = −Eᵀr` is, up to the factor
//! `r_last`, the constraint violation of the current LDP point, which is what the entering
//! tolerance is set against.

use super::gram::GramFactor;
use super::ldp::{sign, Ldp};
use crate::linalg::kernels::dot;
use crate::watch::{Alarm, Watch};

/// Relative decrease of the NNLS objective that counts as progress.
const PROGRESS: f64 = 1e-14;
/// The least-squares solves take their refinement step only when the Gram matrix's condition
/// number, estimated from its factor's diagonal, exceeds this: below it the normal
/// equations' relative error is about this times the unit roundoff (1e-12), and the step
/// was 12 % of a small MPC solve. The point the solve returns is refined against the true
/// constraints either way (`Nnls::refine`).
const REFINE_ABOVE_CONDITION: f64 = 1e4;
/// Times the blocked candidates are released when only they remain violated.
const MAX_RELEASES: usize = 3;

/// How the active-set loop ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Outcome {
    Optimal,
    IterationLimit,
    /// The watch rang (time limit or interrupt).
    Alarm(Alarm),
}

#[derive(Clone)]
pub(super) struct ActiveSet {
    gram: GramFactor,
    /// Candidates in the passive set, in factor order.
    pub(super) set: Vec<usize>,
    /// Their coefficients (all > 0 between iterations).
    pub(super) y: Vec<f64>,
    /// The `d` entries the Gram factor was built with, per position (see [`Self::shift`]).
    d_factor: Vec<f64>,
    z: Vec<f64>,
    col: Vec<f64>,
    in_set: Vec<bool>,
    blocked: Vec<bool>,
    /// Residual `E y + f`: the first n entries and the last one.
    pub(super) r_top: Vec<f64>,
    pub(super) r_last: f64,
    /// `M_r · r_top` per row.
    mr: Vec<f64>,
    /// Work vector of the products with M (length n).
    work: Vec<f64>,
    /// Active-set changes (additions and removals) so far.
    pub(super) changes: usize,
}

impl ActiveSet {
    pub(super) fn new(n: usize, rows: usize) -> Self {
        let cap = (n + 1).min(2 * rows);
        Self {
            gram: GramFactor::new(cap),
            set: Vec::with_capacity(cap),
            y: Vec::with_capacity(cap),
            d_factor: Vec::with_capacity(cap),
            z: vec![0.0; cap],
            col: vec![0.0; cap],
            in_set: vec![false; 2 * rows],
            blocked: vec![false; 2 * rows],
            r_top: vec![0.0; n],
            r_last: 1.0,
            mr: vec![0.0; rows],
            work: vec![0.0; n],
            changes: 0,
        }
    }

    /// Empties the passive set.
    pub(super) fn clear(&mut self) {
        for &k in &self.set {
            self.in_set[k] = false;
        }
        self.set.clear();
        self.y.clear();
        self.d_factor.clear();
        self.gram.clear();
    }

    /// Adds candidate `k` to the passive set (forming its column if lazy); false if it
    /// depends numerically on the passive columns.
    fn push(&mut self, ldp: &mut Ldp, k: usize) -> bool {
        ldp.ensure(k / 2);
        let len = self.set.len();
        for (c, &j) in self.col[..len].iter_mut().zip(&self.set) {
            *c = ldp.gram(j, k);
        }
        let diag = 1.0 + ldp.d[k] * ldp.d[k];
        if !self.gram.push(&mut self.col, diag) {
            return false;
        }
        self.set.push(k);
        self.y.push(0.0);
        self.d_factor.push(ldp.d[k]);
        self.in_set[k] = true;
        true
    }

    fn remove(&mut self, pos: usize) {
        self.gram.remove(pos);
        self.in_set[self.set[pos]] = false;
        self.set.remove(pos);
        self.y.remove(pos);
        self.d_factor.remove(pos);
    }

    /// Residual `r = E_set c + f` into `r_top`, `r_last`.
    fn residual(&mut self, ldp: &Ldp, from_z: bool) {
        let coef = if from_z {
            &self.z[..self.set.len()]
        } else {
            &self.y[..]
        };
        self.r_top.fill(0.0);
        let mut last = 1.0;
        for (&k, &c) in self.set.iter().zip(coef) {
            let sc = sign(k) * c;
            for (r, m) in self.r_top.iter_mut().zip(ldp.col(k / 2)) {
                *r += sc * m;
            }
            last += c * ldp.d[k];
        }
        self.r_last = last;
    }

    /// Least squares on the passive columns into `z`, with one refinement step when they are
    /// ill-conditioned (see [`REFINE_ABOVE_CONDITION`]).
    fn solve_ls(&mut self, ldp: &Ldp) {
        let len = self.set.len();
        for (z, &k) in self.z[..len].iter_mut().zip(&self.set) {
            *z = -ldp.d[k];
        }
        self.gram.solve(&mut self.z[..len]);
        if self.gram.condition_estimate() <= REFINE_ABOVE_CONDITION {
            return;
        }
        self.residual(ldp, true);
        for (c, &k) in self.col[..len].iter_mut().zip(&self.set) {
            let dot = dot(ldp.col(k / 2), &self.r_top);
            *c = -(sign(k) * dot + ldp.d[k] * self.r_last);
        }
        self.gram.solve(&mut self.col[..len]);
        for (z, c) in self.z[..len].iter_mut().zip(&self.col[..len]) {
            *z += c;
        }
    }

    /// Loads the candidates `start` (skipping disallowed and dependent ones) and makes the
    /// point feasible: the least-squares coefficients, with the non-positive ones dropped
    /// until none is left. Counts the changes relative to the previous passive set size.
    /// `M` must be formed if `start` holds an allowed candidate.
    pub(super) fn load(&mut self, ldp: &mut Ldp, start: &[usize]) {
        self.clear();
        if start.iter().any(|&k| ldp.allowed[k]) {
            debug_assert!(ldp.formed);
            self.gram.reserve();
        }
        for &k in start {
            if ldp.allowed[k] && !self.in_set[k] {
                self.push(ldp, k);
            }
        }
        self.restore(ldp);
    }

    /// Keeps the passive set across a change of `d` alone (a new proximal centre, or new
    /// q or bounds): the Gram matrix `S + ddᵀ` changes by `+d_new d_newᵀ − d_old d_oldᵀ`,
    /// two rank-1 modifications of the factor, O(len²) instead of a rebuild. A downdate
    /// that fails, or a passive set that is no longer the current one, falls back to
    /// [`Self::load`].
    pub(super) fn shift(&mut self, ldp: &mut Ldp, start: &[usize]) {
        let len = self.set.len();
        if self.set[..] != *start || len == 0 || self.set.iter().any(|&k| !ldp.allowed[k]) {
            self.load(ldp, start);
            return;
        }
        for (c, &k) in self.col[..len].iter_mut().zip(&self.set) {
            *c = ldp.d[k];
        }
        let mut ok = self.gram.rank1(&mut self.col[..len], 1.0);
        if ok {
            self.col[..len].copy_from_slice(&self.d_factor);
            ok = self.gram.rank1(&mut self.col[..len], -1.0);
        }
        if !ok {
            self.load(ldp, start);
            return;
        }
        for (d, &k) in self.d_factor.iter_mut().zip(&self.set) {
            *d = ldp.d[k];
        }
        self.restore(ldp);
    }

    /// Makes `y` the least-squares coefficients of the passive set, dropping the
    /// non-positive ones until all are positive.
    fn restore(&mut self, ldp: &Ldp) {
        while !self.set.is_empty() {
            self.solve_ls(ldp);
            let len = self.set.len();
            if self.z[..len].iter().all(|&z| z > 0.0) {
                self.y.copy_from_slice(&self.z[..len]);
                break;
            }
            for pos in (0..len).rev() {
                if self.z[pos] <= 0.0 {
                    self.remove(pos);
                    self.changes += 1;
                }
            }
        }
        self.residual(ldp, false);
    }

    /// Runs Lawson–Hanson from the current (feasible) passive set until no candidate violates
    /// its constraint by more than its threshold `ldp.thr`, the change budget `max_changes` is
    /// spent or the watch rings.
    ///
    /// Anti-cycling: the objective `‖Ey + f‖² = r_last` falls strictly at every
    /// non-degenerate step. A step that does not lower it below its value just before the
    /// step (a degenerate vertex, or rounding) blocks its entering candidate until one does;
    /// if only blocked candidates remain violated, they are released a bounded number of
    /// times before giving up. The comparison is with the value before the step, not the
    /// lowest so far: a failed exchange raises the objective, and measured against the old
    /// low every later step looked like no progress, so the run gave up with rows violated
    /// by 1e3 (QBRANDY, QCAPRI) and ε was raised for nothing.
    pub(super) fn run(&mut self, ldp: &mut Ldp, max_changes: usize, watch: &Watch) -> Outcome {
        self.blocked.fill(false);
        if ldp.formed {
            self.gram.reserve();
        }
        let mut releases = 0;
        // r of the current y; every path back to the loop's top leaves it current.
        self.residual(ldp, false);
        loop {
            if self.changes >= max_changes {
                return Outcome::IterationLimit;
            }
            if let Some(a) = watch.alarm() {
                return Outcome::Alarm(a);
            }
            if self.set.is_empty() {
                self.mr.fill(0.0); // r_top = 0
            } else {
                ldp.m_times(&self.r_top, &mut self.mr, &mut self.work);
            }
            let mut best = None;
            let mut best_w = 0.0;
            for &k in &ldp.candidates {
                if self.in_set[k] || self.blocked[k] {
                    continue;
                }
                let w = -(sign(k) * self.mr[k / 2] + ldp.d[k] * self.r_last);
                if w > ldp.thr[k] * self.r_last && w > best_w {
                    best_w = w;
                    best = Some(k);
                }
            }
            let Some(k) = best else {
                let stuck = ldp.candidates.iter().any(|&k| {
                    self.blocked[k]
                        && !self.in_set[k]
                        && -(sign(k) * self.mr[k / 2] + ldp.d[k] * self.r_last)
                            > ldp.thr[k] * self.r_last
                });
                if stuck && releases < MAX_RELEASES {
                    releases += 1;
                    self.blocked.fill(false);
                    continue;
                }
                return Outcome::Optimal;
            };
            let r_before = self.r_last;
            // An exchange counts its removal itself.
            if self.push(ldp, k) || self.exchange(ldp, k) {
                self.changes += 1;
            } else {
                self.blocked[k] = true;
                // An exchange that failed after its removal leaves y off the least-squares
                // point of the smaller set.
                self.restore(ldp); // ends with the residual
                continue;
            }
            self.inner(ldp, k);
            self.residual(ldp, false);
            if self.r_last < r_before * (1.0 - PROGRESS) {
                self.blocked.fill(false);
            } else {
                self.blocked[k] = true;
            }
        }
    }

    /// Solves `S x = b` in place for the Schur complement `S = M_set M_setᵀ` (signed rows) of
    /// the passive constraints, through the Gram factor of `S + ddᵀ` and Sherman–Morrison:
    /// `S⁻¹b = G⁻¹b − y (dᵀG⁻¹b)/r_last`, since `G⁻¹d = −y` and `1 − dᵀG⁻¹d = r_last`.
    pub(super) fn schur_solve(&self, ldp: &Ldp, b: &mut [f64]) {
        self.gram.solve(b);
        let da: f64 = self
            .set
            .iter()
            .zip(b.iter())
            .map(|(&k, a)| ldp.d[k] * a)
            .sum();
        let f = da / self.r_last;
        for (x, y) in b.iter_mut().zip(&self.y) {
            *x -= y * f;
        }
    }

    /// `k` is violated but (numerically) a combination `E_set α` of the passive columns: a
    /// degenerate vertex. As in a simplex pivot, move along `y_k = t`, `y_set −= tα` (which
    /// leaves the residual unchanged to first order) until the coefficient with the smallest
    /// ratio `y_j/α_j`, `α_j > 0`, reaches zero, and swap it for `k`. Returns false if no
    /// coefficient limits the move (then `w_k > 0` is rounding).
    fn exchange(&mut self, ldp: &mut Ldp, k: usize) -> bool {
        let len = self.set.len();
        self.gram.solve_upper(&mut self.col[..len]);
        // Ratios on coefficients at rounding level would pick a column the entering one
        // does not actually depend on.
        let amax = self.col[..len].iter().fold(0.0f64, |a, v| a.max(v.abs()));
        let mut t = f64::INFINITY;
        let mut leave = None;
        for pos in 0..len {
            let a = self.col[pos];
            if a > 1e-9 * amax && self.y[pos] / a < t {
                t = self.y[pos] / a;
                leave = Some(pos);
            }
        }
        let Some(leave) = leave else {
            return false;
        };
        for pos in 0..len {
            self.y[pos] = (self.y[pos] - t * self.col[pos]).max(0.0);
        }
        self.remove(leave);
        self.changes += 1;
        if !self.push(ldp, k) {
            return false;
        }
        *self.y.last_mut().expect("k was just pushed") = t;
        true
    }

    /// The inner loop after `k` entered: step towards the least-squares point, dropping the
    /// coefficients that reach zero, until it is positive.
    fn inner(&mut self, ldp: &Ldp, k: usize) {
        let mut first = true;
        loop {
            self.solve_ls(ldp);
            let len = self.set.len();
            if first && self.z[len - 1] <= 0.0 && self.y[len - 1] == 0.0 {
                // Rounding: w_k > 0 guarantees a positive entering coefficient in exact
                // arithmetic. Undo, and do not try k again before the next real change.
                self.remove(len - 1);
                self.changes += 1;
                self.blocked[k] = true;
                return;
            }
            first = false;
            if self.z[..len].iter().all(|&z| z > 0.0) {
                self.y.copy_from_slice(&self.z[..len]);
                return;
            }
            let mut alpha = f64::INFINITY;
            let mut arg = 0;
            for pos in 0..len {
                let (y, z) = (self.y[pos], self.z[pos]);
                if z <= 0.0 {
                    let a = y / (y - z);
                    if a < alpha {
                        alpha = a;
                        arg = pos;
                    }
                }
            }
            for pos in 0..len {
                self.y[pos] += alpha * (self.z[pos] - self.y[pos]);
            }
            self.y[arg] = 0.0;
            for pos in (0..len).rev() {
                if self.y[pos] <= 0.0 {
                    self.remove(pos);
                    self.changes += 1;
                }
            }
            if self.set.is_empty() {
                return;
            }
        }
    }
}
