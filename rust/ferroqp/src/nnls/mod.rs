//! Bemporad's QP solver by nonnegative least squares with proximal-point iterations
//! (Bemporad, IEEE TAC 2016; "A numerically stable solver for positive semidefinite quadratic
//! programs based on nonnegative least squares", IEEE TAC 2018). Dense, for small and medium
//! problems; sparse input is densified.
//!
//! Each proximal-point iteration solves `min ½zᵀPz + qᵀz + (ε/2)‖z − z_k‖² s.t. l ≤ Az ≤ u,
//! lb ≤ z ≤ ub` as a least-distance problem ([`ldp`]) by a Lawson–Hanson active set
//! ([`lawson_hanson`]) on an updated Cholesky factor of the passive Gram matrix ([`gram`]),
//! warm-started from the previous iteration's active set. Its solution satisfies the original
//! KKT conditions up to the stationarity residual `ε(z_{k+1} − z_k)`, so the iterations stop
//! once that is within the dual tolerance; complementarity and the multiplier signs hold by
//! construction.
//!
//! **The choice of ε.** If `P` has a Cholesky factor whose pivots satisfy
//! `min L_ii² ≥ 1e-10 · max P_jj`, then ε = 0: one NNLS solve gives the answer. Otherwise
//! (semidefinite, including `P = 0`, or ill-conditioned) ε = max(1e-6 · max P_jj,
//! 1e-4 · ‖q‖∞ / (1 + ‖finite bounds‖∞)), or 1e-6 if both are zero. The first term keeps
//! `P + εI` conditioned to about 1e6 while contracting the error on directions of curvature
//! ≥ 1e-4·max P_jj by 100× per iteration; the second makes the steps along directions of no
//! curvature (the LP part) long against the size of the feasible set, so they reach it in
//! a few iterations. If a subproblem stalls (more than 10·(n + rows) active-set changes) or
//! its least squares break down (an "optimal" active set that violates a row by more than
//! 1e-6 relative), ε is raised 100-fold (from 1e-8·max P_jj when it was 0) and the
//! subproblem restarted, at most 3 times per solve; the raised ε is kept for later solves.
//! `nnls_eps > 0` overrides the rule (and disables the raises).
//!
//! The centres follow Güler's accelerated proximal point (Nesterov momentum with adaptive
//! restart, [`Nnls::next_center`]): on LP-like problems a fixed active set otherwise drifts
//! along a face by the same short step `q̃/ε` for thousands of iterations. A solve that ends
//! outside the tolerances is polished in the problem's own space ([`Nnls::polish`]), which
//! removes the LDP's rounding (amplified by `1/√ε`) from the final point.
//!
//! Box bounds are not expanded into rows: a bounded variable is one column of `M` (a column
//! of `L⁻¹`) shared by both of its bounds, and the same holds for two-sided rows and
//! equalities (1.2–2.1× faster than the expanded form on the MPC benchmarks).
//!
//! Feasibility is judged with the tolerance of the residuals: an infeasibility certificate
//! from the NNLS coefficients (or from a zero row of A) stands only if the shared test
//! accepts it ([`crate::termination::primal_certificate`]); rows that are inconsistent by
//! less than the primal tolerance (duplicated rows whose bounds differ by rounding) are
//! relaxed by that amount and the subproblem is solved again. Every returned point is graded
//! by the shared status rule on the unscaled problem; a proximal run whose step test passes
//! at a point that is not yet solved goes on with a tighter step test.
//!
//! `iterations` counts active-set changes (additions plus removals) over all proximal
//! iterations; `max_iter` (by default `50·(n + rows)`, at least 4000) caps those plus the
//! proximal iterations.

mod gram;
mod lawson_hanson;
mod ldp;

use crate::error::{Error, Result};
use crate::linalg::{DenseCholesky, FactorError};
use crate::matrix::Matrix;
use crate::memory;
use crate::polish::{self, Active};
use crate::problem::{lower_bound, upper_bound};
use crate::termination::{self, Grade, GradeWork, Stop};
use crate::watch::{Alarm, Watch};
use crate::{
    Certificate, MethodInfo, PolishStatus, Problem, QpMethod, Settings, Solution, Status, Triangle,
};
use lawson_hanson::{ActiveSet, Outcome};
use ldp::Ldp;
use std::time::Instant;

/// `ε = 0` when the smallest Cholesky pivot of P, squared, is at least this fraction of the
/// largest diagonal entry.
const PIVOT_RATIO_MIN: f64 = 1e-10;
const EPS_P_FACTOR: f64 = 1e-6;
const EPS_Q_FACTOR: f64 = 1e-4;
/// `r_last` (the NNLS residual's last entry, `1/(1 + ‖u/δ‖²)` when feasible) below this
/// makes the coefficients a candidate infeasibility certificate.
const INFEASIBLE_R_LAST: f64 = 1e-9;
/// A subproblem that takes more than this many times (n + rows) active-set changes is
/// stalling (degenerate or ill-conditioned LDP); ε is then raised.
const STALL_FACTOR: usize = 10;
/// ε is raised at most this many times per solve, each time by `EPS_RAISE`.
const MAX_EPS_RAISES: usize = 3;
const EPS_RAISE: f64 = 100.0;
/// Relative violation of a row, after an "optimal" active set, that shows the least-squares
/// solves have broken down.
const BROKEN_VIOLATION: f64 = 1e-6;
/// Refinement steps on the final active set (each one O(n² + nnz(A))).
const REFINE_STEPS: usize = 2;
/// The automatic cap on active-set changes per variable and constraint row, and its floor.
const AUTO_CHANGES_PER_ROW: usize = 50;
const MIN_AUTO_CHANGES: usize = 4000;
/// Rows found inconsistent within the tolerance are relaxed at most this many times per
/// subproblem.
const MAX_RELAXATIONS: usize = 4;
/// A relaxation widens each row of the certificate by this many times the inconsistency it
/// proves (so that rounding does not leave the rows inconsistent again).
const RELAX_FACTOR: f64 = 2.0;
/// A proximal run that passes its step test at a point that misses the tolerances tightens
/// the test by this factor, at most `MAX_TIGHTENINGS` times, and settles for its best point
/// after `TIGHTENING_RUN` times the iterations it took to pass the test first (the gap of
/// problems with objective terms of 1e8 against an absolute 1e-9 is rounding, which more
/// iterations do not remove).
const TIGHTEN: f64 = 0.1;
const MAX_TIGHTENINGS: usize = 4;
const TIGHTENING_RUN: usize = 2;

fn box_vars(problem: &Problem) -> Vec<usize> {
    (0..problem.n())
        .filter(|&j| {
            lower_bound(problem.lb()[j]).is_finite() || upper_bound(problem.ub()[j]).is_finite()
        })
        .collect()
}

/// Writes the lower triangle of `P + shift·I` into the Cholesky storage.
fn load_p(chol: &mut DenseCholesky, p: &Matrix, shift: f64) {
    let n = p.nrows();
    let mut m = chol.matrix_mut();
    match p {
        Matrix::Dense(d) => {
            // Column j of the lower triangle is row j of the (symmetrized) P from j on: both
            // contiguous (faer stores by columns, DenseMatrix by rows).
            for j in 0..n {
                for (i, &v) in d.row(j).iter().enumerate().skip(j) {
                    m[(i, j)] = v;
                }
            }
        }
        Matrix::Sparse(s) => {
            for i in 0..n {
                for j in 0..=i {
                    m[(i, j)] = 0.0;
                }
            }
            for j in 0..n {
                for (i, v) in s.col(j) {
                    m[(j, i)] = v;
                }
            }
        }
    }
    for i in 0..n {
        m[(i, i)] += shift;
    }
}

fn diag_max(p: &Matrix) -> f64 {
    (0..p.nrows()).fold(0.0, |a: f64, j| a.max(p.diagonal(j)))
}

/// Factors the setup's matrix (interruptible, not timed): whether it was positive definite.
fn factored(chol: &mut DenseCholesky) -> Result<bool> {
    match chol.factor(&Watch::untimed()) {
        Ok(()) => Ok(true),
        Err(FactorError::NotPositiveDefinite) => Ok(false),
        Err(FactorError::Alarm(_)) => Err(Error::Interrupted),
    }
}

/// Factors `P + εI` with ε from the rule in the module docs; rejects a nonconvex P.
fn factor(problem: &Problem, eps_setting: f64) -> Result<(DenseCholesky, f64)> {
    let n = problem.n();
    let p = problem.p();
    let mut chol = DenseCholesky::new(n);
    let pmax = diag_max(p);
    if eps_setting == 0.0 {
        load_p(&mut chol, p, 0.0);
        if factored(&mut chol)? {
            let l = chol.l();
            let min_pivot = (0..n).fold(f64::INFINITY, |a, i| a.min(l[(i, i)] * l[(i, i)]));
            if n == 0 || min_pivot >= PIVOT_RATIO_MIN * pmax {
                return Ok((chol, 0.0));
            }
        } else {
            // Not positive definite: semidefinite is fine, indefinite is an error.
            problem.check_convex()?;
        }
    } else {
        problem.check_convex()?;
    }
    let eps = if eps_setting > 0.0 {
        eps_setting
    } else {
        let qmax = problem.q().iter().fold(0.0f64, |a, v| a.max(v.abs()));
        let lows = problem
            .l()
            .iter()
            .chain(problem.lb())
            .map(|&v| lower_bound(v));
        let highs = problem
            .u()
            .iter()
            .chain(problem.ub())
            .map(|&v| upper_bound(v));
        let bmax = lows
            .chain(highs)
            .filter(|v| v.is_finite())
            .fold(0.0f64, |a, v| a.max(v.abs()));
        let e = (EPS_P_FACTOR * pmax).max(EPS_Q_FACTOR * qmax / (1.0 + bmax));
        if e > 0.0 {
            e
        } else {
            EPS_P_FACTOR
        }
    };
    load_p(&mut chol, p, eps);
    if !factored(&mut chol)? {
        return Err(Error::problem(
            "P",
            format!("P + εI (ε = {eps:.1e}) could not be factored: P is not positive semidefinite"),
        ));
    }
    Ok((chol, eps))
}

/// A set-up NNLS solver: `P + εI` factored once, and `M` formed once, by the first solve
/// that needs it ([`ldp`]). Vector updates (q, bounds) cost nothing at update time; matrix
/// updates redo the setup.
#[derive(Clone)]
pub struct Nnls {
    problem: Problem,
    settings: Settings,
    ldp: Ldp,
    eps: f64,
    active: ActiveSet,
    /// Linear term of the current proximal subproblem.
    c: Vec<f64>,
    /// Proximal centre z_k, then the last solution.
    center: Vec<f64>,
    /// The previous subproblem's solution, for the momentum of the centres.
    prev: Vec<f64>,
    x: Vec<f64>,
    /// Multipliers of the normalized passive constraints, refined with `x`.
    lam: Vec<f64>,
    lam_step: Vec<f64>,
    /// Work vectors of the grading and of the refinement (`ax` m, `px`, `aty` n).
    work: GradeWork,
    res: Vec<f64>,
    /// Passive set to start the next solve from (warm start).
    start: Vec<usize>,
    primed: bool,
    setup_time: f64,
}

/// How the proximal iterations of one solve ended.
enum Ended {
    /// At a point (graded next), for this reason.
    Point(Stop),
    /// With an accepted certificate.
    Certificate(Status, Certificate),
    /// The iterates became non-finite.
    Breakdown,
    /// A limit or an interrupt stopped the solve before it had a point.
    Halted(Stop),
    /// At a point already graded solved (perhaps polished).
    Solution(Box<Solution>),
}

/// How one proximal subproblem ended.
enum Subproblem {
    /// Its active set is optimal, or a limit stopped it, at the point `x`.
    Solved(Outcome),
    /// The LDP is infeasible and its coefficients are an accepted certificate.
    Infeasible(Certificate),
    /// It must be solved again: ε was raised, or rows inconsistent within the tolerance
    /// were relaxed.
    Again,
    /// The point is not finite.
    Breakdown,
    /// The watch rang while `M` was formed: there is no point yet.
    Halted(Alarm),
}

/// Bytes the dense data of NNLS need for `n` variables and `rows` constraint rows: the factor
/// of `P + εI`, `M` and the Gram factor of the passive set.
fn dense_bytes(n: usize, rows: usize) -> usize {
    memory::dense_bytes(n, n)
        .saturating_add(memory::dense_bytes(n, rows))
        .saturating_add(memory::dense_bytes(n + 1, (n + 1).min(2 * rows)))
}

impl Nnls {
    /// Validates the settings, checks convexity through the factorization of `P + εI` and
    /// prepares the least-distance data. Fails with [`Error::OutOfMemory`] when the dense
    /// data would not fit (NNLS densifies sparse input).
    pub fn new(problem: Problem, settings: Settings) -> Result<Self> {
        settings.validate()?;
        let start = Instant::now();
        let boxed = box_vars(&problem);
        let rows = problem.m() + boxed.len();
        memory::ensure_available(dense_bytes(problem.n(), rows), "the dense NNLS data").map_err(
            |e| match e {
                Error::OutOfMemory { what, bytes, .. } => Error::OutOfMemory {
                    what,
                    bytes,
                    hint: "; NNLS is dense: use admm for large sparse problems",
                },
                e => e,
            },
        )?;
        let (chol, eps) = factor(&problem, settings.nnls.prox_eps)?;
        let ldp = Ldp::new(&problem, boxed, chol);
        let (n, m) = (problem.n(), problem.m());
        let active = ActiveSet::new(n, ldp.rows());
        Ok(Self {
            ldp,
            eps,
            active,
            c: vec![0.0; n],
            center: vec![0.0; n],
            prev: vec![0.0; n],
            x: vec![0.0; n],
            lam: Vec::with_capacity(n + 1),
            lam_step: Vec::with_capacity(n + 1),
            work: GradeWork::new(n, m),
            res: vec![0.0; n + 1],
            start: Vec::new(),
            primed: false,
            setup_time: start.elapsed().as_secs_f64(),
            problem,
            settings,
        })
    }

    /// After new values of A: the least-distance data are redone (M is formed again when a
    /// row is next needed), the factor of `P + εI` is kept.
    fn a_changed(&mut self) {
        let start = Instant::now();
        self.ldp.set_matrix(&self.problem);
        // The Gram factor belongs to the old M; the warm-start set and centre stay.
        self.active.clear();
        self.setup_time = start.elapsed().as_secs_f64();
    }

    /// Redoes the setup for new matrices, keeping the warm-start state.
    fn rebuild(&mut self) -> Result<()> {
        let mut fresh = Nnls::new(self.problem.clone(), self.settings.clone())?;
        if self.primed && fresh.problem.n() == self.problem.n() {
            fresh.center.copy_from_slice(&self.center);
            fresh.start = self
                .start
                .iter()
                .copied()
                .filter(|&k| k < fresh.ldp.allowed.len())
                .collect();
            fresh.primed = true;
        }
        *self = fresh;
        Ok(())
    }

    /// A zero row of A whose bounds exclude 0 by more than the tolerance makes the problem
    /// infeasible on its own (the LDP drops zero rows; one whose bounds exclude 0 only by
    /// rounding is satisfied by every point, within the tolerance).
    fn zero_row_certificate(&self) -> Option<Certificate> {
        let (n, m) = (self.problem.n(), self.problem.m());
        (0..m).filter(|&r| !self.ldp.nonzero[r]).find_map(|r| {
            let (l, u) = (self.problem.l()[r], self.problem.u()[r]);
            let side = if u < 0.0 {
                1.0
            } else if l > 0.0 {
                -1.0
            } else {
                return None;
            };
            let mut y = vec![0.0; m];
            y[r] = side;
            termination::primal_certificate(&self.problem, y, vec![0.0; n], &self.settings, 0.0)
        })
    }

    /// The NNLS coefficients as the rows' and bounds' multipliers of a Farkas certificate
    /// (`Gᵀλ = 0`, `gᵀλ < 0`), before normalization.
    fn certificate_candidate(&self) -> (Vec<f64>, Vec<f64>) {
        let (n, m) = (self.problem.n(), self.problem.m());
        let mut y = vec![0.0; m];
        let mut y_box = vec![0.0; n];
        self.ldp
            .duals(&self.active.set, &self.active.y, &mut y, &mut y_box);
        (y, y_box)
    }

    /// A candidate certificate that proves the rows inconsistent only by less than the
    /// primal tolerance: widens each of its rows (in the LDP, not the problem) by
    /// [`RELAX_FACTOR`] times the inconsistency it proves, so that the subproblem has a
    /// point; the returned point then violates them by at most that. False if the candidate
    /// proves no inconsistency at all (the coefficients are then rounding).
    fn relax(&mut self, y: &[f64], y_box: &[f64]) -> bool {
        let pr = &self.problem;
        let (m, norm) = (
            pr.m(),
            y.iter().chain(y_box).fold(0.0f64, |a, v| a.max(v.abs())),
        );
        if norm == 0.0 {
            return false;
        }
        let (mut support, mut l1) = (0.0, 0.0);
        let rows = (0..m).map(|i| (y[i], pr.l()[i], pr.u()[i]));
        let vars = (0..pr.n()).map(|j| (y_box[j], pr.lb()[j], pr.ub()[j]));
        for (v, lo, hi) in rows.chain(vars) {
            let v = v / norm;
            support += if v > 0.0 {
                v * upper_bound(hi)
            } else if v < 0.0 {
                v * lower_bound(lo)
            } else {
                0.0
            };
            l1 += v.abs();
        }
        if !(support < 0.0 && support.is_finite()) {
            return false;
        }
        let widen = RELAX_FACTOR * (-support / l1);
        for r in 0..self.ldp.rows() {
            let v = if r < m {
                y[r]
            } else {
                y_box[self.ldp.box_var[r - m]]
            };
            // y > 0 holds the upper side (candidate 2r), y < 0 the lower one.
            if v > 0.0 {
                self.ldp.relax(2 * r, widen);
            } else if v < 0.0 {
                self.ldp.relax(2 * r + 1, widen);
            }
        }
        self.ldp.set_bounds(&self.problem);
        true
    }

    /// A direction of unbounded descent from the last proximal step `dx = x − z_k`, if the
    /// shared test accepts it.
    fn unbounded_direction(&self) -> Option<Certificate> {
        let dx = self
            .x
            .iter()
            .zip(&self.center)
            .map(|(x, z)| x - z)
            .collect();
        termination::dual_certificate(
            &self.problem,
            dx,
            termination::inf_norm(&self.x),
            &self.settings,
        )
    }

    /// The current point with the duals of the passive set, graded by the shared rule.
    fn graded(&mut self, stop: Stop) -> (Solution, Option<Grade>) {
        let (n, m) = (self.problem.n(), self.problem.m());
        let mut y = vec![0.0; m];
        let mut y_box = vec![0.0; n];
        self.ldp
            .duals(&self.active.set, &self.lam, &mut y, &mut y_box);
        termination::graded(
            &self.problem,
            &self.settings,
            (self.x.clone(), y, y_box),
            stop,
            &mut self.work,
        )
    }

    /// Sets the starting centre and passive set: the previous solution's (warm) or zero.
    fn start_point(&mut self) {
        if !(self.settings.warm_start && self.primed) {
            self.center.fill(0.0);
            self.start.clear();
        }
        self.prev.copy_from_slice(&self.center);
    }

    /// One proximal subproblem from the current centre, within `budget` active-set changes
    /// (a stall budget first, while ε may still be raised).
    fn subproblem(
        &mut self,
        budget: usize,
        raises: &mut usize,
        relaxations: &mut usize,
        watch: &Watch,
    ) -> Subproblem {
        let s = &self.settings;
        let n = self.problem.n();
        for j in 0..n {
            self.c[j] = self.problem.q()[j] - self.eps * self.center[j];
        }
        let formed = self
            .ldp
            .set_linear(&self.problem, &self.c, s.nnls.entering_tol, watch)
            .and_then(|()| {
                if self.start.iter().any(|&k| self.ldp.allowed[k]) {
                    // A warm start needs the columns of M even where −Q⁻¹c is feasible.
                    self.ldp.form(&self.problem, watch)
                } else {
                    Ok(())
                }
            });
        if let Err(a) = formed {
            return Subproblem::Halted(a);
        }
        self.active.shift(&mut self.ldp, &self.start);
        // With an automatic ε, a subproblem gets a stall budget before ε is raised.
        let can_raise = s.nnls.prox_eps == 0.0 && *raises < MAX_EPS_RAISES;
        let stall = self.active.changes + STALL_FACTOR * (n + self.ldp.rows());
        let sub_budget = if can_raise { budget.min(stall) } else { budget };
        let outcome = self.active.run(&mut self.ldp, sub_budget, watch);
        let stalled = outcome == Outcome::IterationLimit && sub_budget < budget;
        self.start.clear();
        self.start.extend_from_slice(&self.active.set);
        if self.active.r_last <= INFEASIBLE_R_LAST {
            let (y, y_box) = self.certificate_candidate();
            let x_scale = self.x.iter().map(|v| v.abs()).sum();
            if let Some(cert) = termination::primal_certificate(
                &self.problem,
                y.clone(),
                y_box.clone(),
                &self.settings,
                x_scale,
            ) {
                return Subproblem::Infeasible(cert);
            }
            if *relaxations < MAX_RELAXATIONS && self.relax(&y, &y_box) {
                *relaxations += 1;
                return Subproblem::Again;
            }
        }
        self.ldp
            .primal(&self.active.r_top, self.active.r_last, &mut self.x);
        self.refine();
        // Without M the point is −Q⁻¹c, which set_linear has just checked against every
        // row at the (tighter) entering tolerance.
        let finite = self.x.iter().all(|v| v.is_finite());
        let broken = !finite
            || (outcome == Outcome::Optimal
                && self.ldp.formed
                && self.violation() > BROKEN_VIOLATION);
        if can_raise && (stalled || broken) {
            match self.raise_eps(watch) {
                // Restart the subproblem from the same centre and active set, better
                // conditioned; the time is a setup's.
                Ok(true) => {
                    *raises += 1;
                    return Subproblem::Again;
                }
                Ok(false) => {}
                Err(a) => return Subproblem::Solved(Outcome::Alarm(a)),
            }
        }
        if finite {
            Subproblem::Solved(outcome)
        } else {
            Subproblem::Breakdown
        }
    }

    /// The proximal-point iterations, until the subproblem's point solves the problem (at
    /// once with ε = 0), a certificate is found, or a limit stops them.
    fn iterate(&mut self, watch: &Watch) -> (Ended, usize) {
        let max_changes = self.max_changes();
        let (mut outer, mut momentum, mut raises, mut relaxations) = (0usize, 0usize, 0usize, 0);
        // Once the step test passes at a point the rule rejects: the tightened test, the best
        // point graded so far, and the iteration at which to settle for it.
        let (mut step_tol, mut tightenings) = (1.0, 0usize);
        let mut best: Option<(Solution, f64)> = None;
        let mut settle_at = usize::MAX;
        loop {
            outer += 1;
            let budget = max_changes.saturating_sub(outer);
            let outcome = match self.subproblem(budget, &mut raises, &mut relaxations, watch) {
                Subproblem::Again => {
                    outer -= 1;
                    continue;
                }
                Subproblem::Infeasible(cert) => {
                    return (Ended::Certificate(Status::PrimalInfeasible, cert), outer)
                }
                Subproblem::Breakdown => return (Ended::Breakdown, outer),
                Subproblem::Halted(a) => return (Ended::Halted(a.into()), outer),
                Subproblem::Solved(outcome) => outcome,
            };
            relaxations = 0;
            let stop = match outcome {
                Outcome::IterationLimit => Some(Stop::IterationLimit),
                Outcome::Alarm(a) => Some(a.into()),
                Outcome::Optimal if self.eps == 0.0 => Some(Stop::Converged),
                Outcome::Optimal => None,
            };
            if let Some(stop) = stop {
                return (Self::settled(best, Ended::Point(stop)), outer);
            }
            if self.prox_step_small(step_tol) {
                // The step test bounds the stationarity residual; the point must also pass
                // the shared rule (with large |x| or mixed scales the gap binds first), by
                // itself or polished on its active set. Short of it the run goes on with a
                // tightened test, for as many iterations again as it took to get here.
                let sol = self.graded_and_polished(watch);
                let grade = self.grade_of(&sol);
                let rounding = grade.is_some_and(|g| g.only_rounding_left(&self.settings));
                if sol.status == Status::Solved || rounding {
                    return (Ended::Solution(Box::new(sol)), outer);
                }
                let d = grade.map_or(f64::INFINITY, |g| g.distance(&self.settings));
                if best.as_ref().is_none_or(|(_, b)| d < *b) {
                    best = Some((sol, d));
                }
                if tightenings == MAX_TIGHTENINGS {
                    return (Self::settled(best, Ended::Breakdown), outer);
                }
                tightenings += 1;
                step_tol *= TIGHTEN;
                settle_at = settle_at.min(TIGHTENING_RUN * outer);
            }
            if outer >= settle_at {
                return (Self::settled(best, Ended::Breakdown), outer);
            }
            if outer > 2 {
                if let Some(cert) = self.unbounded_direction() {
                    return (Ended::Certificate(Status::DualInfeasible, cert), outer);
                }
            }
            if self.active.changes + outer >= max_changes {
                return (
                    Self::settled(best, Ended::Point(Stop::IterationLimit)),
                    outer,
                );
            }
            if let Some(a) = watch.alarm() {
                return (Self::settled(best, Ended::Point(a.into())), outer);
            }
            self.next_center(&mut momentum);
        }
    }

    /// How the iterations end: at the best graded point once the tightened run has one,
    /// else as `otherwise`.
    fn settled(best: Option<(Solution, f64)>, otherwise: Ended) -> Ended {
        best.map_or(otherwise, |(sol, _)| Ended::Solution(Box::new(sol)))
    }

    /// The shared rule's grade of `sol`'s point.
    fn grade_of(&mut self, sol: &Solution) -> Option<Grade> {
        Grade::of(&self.problem, (&sol.x, &sol.y, &sol.y_box), &mut self.work)
    }

    /// The current point graded by the shared rule and, when it is not solved, polished
    /// (when polishing is on); a polished point that is closer to the tolerances becomes the
    /// current point.
    fn graded_and_polished(&mut self, watch: &Watch) -> Solution {
        let (mut sol, grade) = self.graded(Stop::Converged);
        if self.settings.polish && !grade.is_some_and(|g| g.solved(&self.settings)) {
            sol.polish = self.polish(&mut sol, grade.as_ref(), Stop::Converged, watch);
        }
        sol
    }

    /// The proximal step test: the stationarity residual `ε‖x − z_k‖∞` and its share of the
    /// duality gap `ε|xᵀ(x − z_k)|` (complementarity is exact on the active set) within
    /// `scale` times the dual tolerance.
    fn prox_step_small(&mut self, scale: f64) -> bool {
        let (mut step, mut gap) = (0.0f64, 0.0f64);
        for (x, z) in self.x.iter().zip(&self.center) {
            step = step.max((x - z).abs());
            gap += x * (x - z);
        }
        let tol = scale * self.prox_tolerance();
        self.eps * step <= tol && self.eps * gap.abs() <= tol
    }

    /// Last resort for a point that misses the tolerances: the equality-constrained QP on
    /// its active set, solved in the problem's own space by the shared polish
    /// ([`polish::polish_repaired`]). The LDP reaches `x` through `L⁻ᵀ`, so with a small ε
    /// its rounding is amplified by `1/√ε` — rows violated at that level that the active set
    /// could not resolve (degenerate vertices), active rows off their bounds by it, and
    /// duality gaps of `|λ|` times it; the KKT solve has none of that. The polished point is
    /// graded by the shared rule and kept if it is closer to the tolerances. Allocates, but
    /// only runs for a solve that would otherwise end short of them.
    fn polish(
        &mut self,
        sol: &mut Solution,
        grade: Option<&Grade>,
        stop: Stop,
        watch: &Watch,
    ) -> PolishStatus {
        let pr = &self.problem;
        let (n, m) = (pr.n(), pr.m());
        let box_var = &self.ldp.box_var;
        let mut active = vec![Active::Inactive; m + box_var.len()];
        for &k in &self.active.set {
            active[k / 2] = if k % 2 == 0 {
                Active::Upper
            } else {
                Active::Lower
            };
        }
        let mut y = sol.y.clone();
        y.extend(box_var.iter().map(|&j| sol.y_box[j]));
        let s = &self.settings;
        let Some((x, mut y)) = polish::polish_repaired(pr, box_var, active, (&sol.x, &y), s, watch)
        else {
            return PolishStatus::Failed;
        };
        let mut y_box = vec![0.0; n];
        for (b, &j) in box_var.iter().enumerate() {
            y_box[j] = y[m + b];
        }
        y.truncate(m);
        let (cand, cand_grade) = termination::graded(pr, s, (x, y, y_box), stop, &mut self.work);
        let better = match (cand_grade, grade) {
            (Some(c), Some(g)) => c.distance(s) < g.distance(s),
            (Some(_), None) => true,
            (None, _) => false,
        };
        if !better {
            return PolishStatus::Failed;
        }
        self.x.copy_from_slice(&cand.x);
        let (iterations, certificate) = (sol.iterations, sol.certificate.take());
        *sol = Solution {
            iterations,
            certificate,
            ..cand
        };
        PolishStatus::Succeeded
    }

    /// The solution of a finished run: the graded point (polished when it misses the
    /// tolerances and no limit stopped the solve), or the certificate.
    fn conclude(&mut self, ended: Ended, watch: &Watch) -> Solution {
        match ended {
            Ended::Certificate(status, cert) => {
                termination::without_point(&self.problem, status, Some(cert))
            }
            Ended::Breakdown => {
                termination::without_point(&self.problem, Status::NumericalError, None)
            }
            Ended::Halted(stop) => termination::without_point(
                &self.problem,
                termination::status(None, &self.settings, stop),
                None,
            ),
            Ended::Solution(sol) => self.explained(*sol),
            Ended::Point(stop) => {
                // A limit ends the solve where it is: polishing costs a factorization.
                let sol = if stop == Stop::Converged {
                    self.graded_and_polished(watch)
                } else {
                    self.graded(stop).0
                };
                self.explained(sol)
            }
        }
    }

    /// `sol` with a message when its active set was optimal but the point misses the
    /// tolerances.
    fn explained(&mut self, mut sol: Solution) -> Solution {
        if sol.status != Status::Solved && sol.message.is_none() {
            let rounding = self
                .grade_of(&sol)
                .filter(|g| g.only_rounding_left(&self.settings));
            sol.message = match rounding {
                Some(g) => Some(format!(
                    "duality gap {:.1e} is at the rounding level of its terms (their sum {:.1e})",
                    g.gap, g.gap_terms
                )),
                None if sol.status == Status::NumericalError => Some(format!(
                    "the active set is optimal but rounding leaves residuals {:.1e} / {:.1e} and gap {:.1e}",
                    sol.prim_res, sol.dual_res, sol.gap
                )),
                None => None,
            };
        }
        sol
    }

    /// Iterative refinement of the subproblem solution on its active set. `x` comes out of
    /// `L⁻ᵀ(u − t)`, a difference of terms that can be far larger than `x` when `P + εI` is
    /// ill-conditioned, so the active constraints hold only to that rounding. The step
    /// `δx = −L⁻ᵀM_Wᵀ S⁻¹ρ`, `δλ = S⁻¹ρ` (ρ the true residuals of the active rows, `S` their
    /// Schur complement) zeroes them while keeping the subproblem's stationarity; δx is small,
    /// so its own rounding is negligible. A step that does not reduce the residuals (S is
    /// singular when the active normals are dependent) is undone.
    fn refine(&mut self) {
        let len = self.active.set.len();
        self.lam.resize(len, 0.0);
        self.ldp
            .multipliers(&self.active.y, self.active.r_last, &mut self.lam);
        if len == 0 {
            return;
        }
        let m = self.problem.m();
        self.problem.a_mul(&self.x, &mut self.work.ax);
        let mut last_worst = f64::INFINITY;
        for round in 0..=REFINE_STEPS {
            let mut worst = 0.0f64;
            for (pos, &k) in self.active.set.iter().enumerate() {
                let r = k / 2;
                let gx = if r < m {
                    self.work.ax[r]
                } else {
                    self.x[self.ldp.box_var[r - m]]
                };
                let rho = ldp::sign(k) * gx / self.ldp.nu[r] - self.ldp.sb[k];
                self.res[pos] = rho;
                worst = worst.max(rho.abs());
            }
            if worst >= last_worst {
                // Undo the last step: x −= δx, λ −= δλ (kept in px and lam_step).
                for (x, d) in self.x.iter_mut().zip(&self.work.px) {
                    *x -= d;
                }
                for (l, d) in self.lam.iter_mut().zip(&self.lam_step) {
                    *l -= d;
                }
                return;
            }
            if worst == 0.0 || round == REFINE_STEPS {
                return;
            }
            last_worst = worst;
            self.active.schur_solve(&self.ldp, &mut self.res[..len]);
            self.work.px.fill(0.0);
            for (pos, &k) in self.active.set.iter().enumerate() {
                let c = ldp::sign(k) * self.res[pos];
                for (p, v) in self.work.px.iter_mut().zip(self.ldp.col(k / 2)) {
                    *p -= c * v;
                }
                self.lam[pos] += self.res[pos];
            }
            self.lam_step.clear();
            self.lam_step.extend_from_slice(&self.res[..len]);
            self.ldp.chol.solve_lt(&mut self.work.px);
            for (x, d) in self.x.iter_mut().zip(&self.work.px) {
                *x += d;
            }
            self.problem.a_mul(&self.x, &mut self.work.ax);
        }
    }

    /// Largest violation of the rows by `x`, relative to `1 + |bound|`.
    fn violation(&mut self) -> f64 {
        let pr = &self.problem;
        pr.a_mul(&self.x, &mut self.work.ax);
        let rel = |v: f64, lo: f64, hi: f64| {
            let (lo, hi) = (lower_bound(lo), upper_bound(hi));
            ((lo - v) / (1.0 + lo.abs()))
                .max((v - hi) / (1.0 + hi.abs()))
                .max(0.0)
        };
        let rows = (0..pr.m()).map(|i| rel(self.work.ax[i], pr.l()[i], pr.u()[i]));
        let vars = (0..pr.n()).map(|j| rel(self.x[j], pr.lb()[j], pr.ub()[j]));
        rows.chain(vars).fold(0.0, f64::max)
    }

    /// Refactors `P + εI` with ε raised `EPS_RAISE`-fold (from `1e-8·max P_jj` when it was
    /// 0), for a subproblem whose active set stalled or broke down: a larger ε conditions
    /// the LDP better at the price of more proximal iterations. Allocates (a new setup); a
    /// watch alarm during the factorization leaves the current data as they were.
    fn raise_eps(&mut self, watch: &Watch) -> std::result::Result<bool, Alarm> {
        let p = self.problem.p();
        let eps = if self.eps > 0.0 {
            EPS_RAISE * self.eps
        } else {
            1e-8 * diag_max(p).max(f64::MIN_POSITIVE)
        };
        let mut chol = DenseCholesky::new(self.problem.n());
        load_p(&mut chol, p, eps);
        match chol.factor(watch) {
            Ok(()) => {}
            Err(FactorError::Alarm(a)) => return Err(a),
            Err(FactorError::NotPositiveDefinite) => return Ok(false),
        }
        let box_var = std::mem::take(&mut self.ldp.box_var);
        self.ldp = Ldp::new(&self.problem, box_var, chol);
        self.eps = eps;
        // The Gram factor belongs to the old M.
        self.active.clear();
        Ok(true)
    }

    /// The next proximal centre, by Güler's accelerated proximal point (Nesterov momentum):
    /// `z = x + β(x − x_prev)`, `β = k/(k + 3)`. Any centre keeps `ε(x − z)` the stationarity
    /// residual, so the stopping test is unchanged; what it buys is the LP-like case, where
    /// a fixed active set drifts along a face of zero curvature by the same step `q̃/ε` each
    /// iteration, and momentum covers the distance in √ of the iterations. The momentum
    /// restarts when the step turns against the last move (O'Donoghue & Candès).
    fn next_center(&mut self, k: &mut usize) {
        let mut turn = 0.0;
        for ((x, z), p) in self.x.iter().zip(&self.center).zip(&self.prev) {
            turn += (x - z) * (x - p);
        }
        *k = if turn < 0.0 { 0 } else { *k + 1 };
        let beta = *k as f64 / (*k as f64 + 3.0);
        for ((z, p), &x) in self
            .center
            .iter_mut()
            .zip(self.prev.iter_mut())
            .zip(&self.x)
        {
            *z = x + beta * (x - *p);
            *p = x;
        }
    }

    /// The cap on active-set changes plus proximal iterations (see the settings).
    fn max_changes(&self) -> usize {
        let s = &self.settings;
        let rows = self.problem.n() + self.ldp.rows();
        s.max_iter_or((AUTO_CHANGES_PER_ROW * rows).max(MIN_AUTO_CHANGES))
    }

    /// Dual-tolerance of the proximal stopping test on `ε‖x − z_k‖∞`.
    fn prox_tolerance(&mut self) -> f64 {
        let s = &self.settings;
        if s.eps_rel == 0.0 {
            return s.eps_abs;
        }
        self.problem.p_mul(&self.x, &mut self.work.px);
        let inf = |v: &[f64]| v.iter().fold(0.0f64, |a, x| a.max(x.abs()));
        s.eps_abs + s.eps_rel * inf(&self.work.px).max(inf(self.problem.q()))
    }
}

impl QpMethod for Nnls {
    fn problem(&self) -> &Problem {
        &self.problem
    }

    fn settings(&self) -> &Settings {
        &self.settings
    }

    /// Replaces the settings; a new `nnls_eps` redoes the setup.
    fn update_settings(&mut self, settings: Settings) -> Result<()> {
        settings.validate()?;
        let refactor = settings.nnls.prox_eps != self.settings.nnls.prox_eps;
        self.settings = settings;
        if refactor {
            self.rebuild()?;
        }
        Ok(())
    }

    /// New linear cost; nothing to refactor (d is formed at each solve).
    fn update_q(&mut self, q: &[f64]) -> Result<()> {
        self.problem.set_q(q)?;
        Ok(())
    }

    /// New constraint bounds; nothing to refactor.
    fn update_bounds(&mut self, l: Option<&[f64]>, u: Option<&[f64]>) -> Result<()> {
        self.problem.set_constraint_bounds(l, u)?;
        self.ldp.set_bounds(&self.problem);
        Ok(())
    }

    /// New variable bounds; a variable gaining its first finite bound adds a row to M, which
    /// redoes the setup (keeping the warm start).
    fn update_variable_bounds(&mut self, lb: Option<&[f64]>, ub: Option<&[f64]>) -> Result<()> {
        self.problem.set_variable_bounds(lb, ub)?;
        if box_vars(&self.problem) == self.ldp.box_var {
            self.ldp.set_bounds(&self.problem);
            Ok(())
        } else {
            self.start.clear();
            self.rebuild()
        }
    }

    /// New values for P: refactors and re-forms M.
    fn update_p(&mut self, p: Matrix, triangle: Triangle) -> Result<()> {
        self.problem.set_p(p, triangle)?;
        self.rebuild()
    }

    /// New values for A ([`Nnls::a_changed`]).
    fn update_a(&mut self, a: Matrix) -> Result<()> {
        self.problem.set_a(a)?;
        self.a_changed();
        Ok(())
    }

    /// New values of A, in place.
    fn update_a_values(&mut self, values: &[f64]) -> Result<()> {
        self.problem.set_a_values(values)?;
        self.a_changed();
        Ok(())
    }

    /// Warm start: `x` becomes the first proximal centre and, with `y` (duals of the rows of
    /// A), gives the starting active set: rows with `y_i ≠ 0` on the side of its sign, and
    /// variables of `x` at a bound.
    fn warm_start(&mut self, x: Option<&[f64]>, y: Option<&[f64]>) -> Result<()> {
        self.problem.check_warm_start(x, y)?;
        let m = self.problem.m();
        if !self.primed {
            self.center.fill(0.0);
            self.start.clear();
        }
        if let Some(x) = x {
            self.center.copy_from_slice(x);
            self.start.retain(|&k| k / 2 < m);
            let pr = &self.problem;
            for (b, &j) in self.ldp.box_var.iter().enumerate() {
                let r = m + b;
                let at = |bound: f64| (x[j] - bound).abs() <= 1e-9 * (1.0 + bound.abs());
                if at(upper_bound(pr.ub()[j])) {
                    self.start.push(2 * r);
                } else if at(lower_bound(pr.lb()[j])) {
                    self.start.push(2 * r + 1);
                }
            }
        }
        if let Some(y) = y {
            self.start.retain(|&k| k / 2 >= m);
            for (i, &v) in y.iter().enumerate() {
                if v > 0.0 {
                    self.start.push(2 * i);
                } else if v < 0.0 {
                    self.start.push(2 * i + 1);
                }
            }
        }
        self.primed = true;
        Ok(())
    }

    /// Scale-free NNLS solve: start, proximal iterations, grade, polish, report.
    fn solve(&mut self) -> Solution {
        let start = Instant::now();
        let watch = Watch::new(self.settings.time_limit);
        self.active.changes = 0;
        self.ldp.clear_relaxation(&self.problem);
        let (mut sol, outer) = match self.zero_row_certificate() {
            Some(cert) => (
                termination::without_point(&self.problem, Status::PrimalInfeasible, Some(cert)),
                0,
            ),
            None => {
                self.start_point();
                let (ended, outer) = self.iterate(&watch);
                (self.conclude(ended, &watch), outer)
            }
        };
        sol.iterations = self.active.changes;
        sol.setup_time = self.setup_time;
        sol.solve_time = start.elapsed().as_secs_f64();
        sol.info = MethodInfo::Nnls {
            prox_eps: self.eps,
            prox_iterations: outer,
        };
        self.primed = sol.status.has_solution();
        if self.primed {
            self.center.copy_from_slice(&self.x);
        }
        if self.settings.verbose {
            eprintln!(
                "ferroqp nnls: {} after {} active-set changes in {} proximal iterations (eps {:.1e}), objective {:.6e}, residuals {:.1e} / {:.1e}, gap {:.1e}, {:.1} us",
                sol.status, sol.iterations, outer, self.eps, sol.objective, sol.prim_res, sol.dual_res,
                sol.gap, 1e6 * (sol.setup_time + sol.solve_time)
            );
        }
        if sol.status == Status::MaxIterations {
            sol.message = Some(format!(
                "the cap of {} counts active-set changes plus proximal iterations",
                self.max_changes()
            ));
        }
        sol
    }
}

#[cfg(test)]
mod tests;
