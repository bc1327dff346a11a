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
//! `iterations` counts active-set changes (additions plus removals) over all proximal
//! iterations; `nnls_max_changes` (or a `max_iter` changed from its default, or else
//! `50·(n + rows)`) caps those plus the proximal iterations; `rho` reports ε.

mod gram;
mod kernels;
mod lawson_hanson;
mod ldp;

use crate::admm::constraints::Constraints;
use crate::admm::polish::{self, Active};
use crate::error::{Error, Result};
use crate::linalg::DenseCholesky;
use crate::matrix::Matrix;
use crate::problem::{lower_bound, upper_bound, PointMeasures};
use crate::settings::DEFAULT_MAX_ITER;
use crate::{Certificate, PolishStatus, Problem, QpMethod, Settings, Solution, Status, Triangle};
use lawson_hanson::{ActiveSet, Outcome};
use ldp::Ldp;
use std::time::{Duration, Instant};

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
/// The automatic cap on active-set changes per variable and constraint row.
const AUTO_CHANGES_PER_ROW: usize = 50;
/// Polishing rounds, each dropping the rows of wrong-signed multipliers or adding the rows
/// the last polished point violates.
const POLISH_ROUNDS: usize = 4;

/// A set-up NNLS solver: `P + εI` factored once, and `M` formed once, by the first solve
/// that needs it ([`ldp`]). Vector updates (q, bounds) cost nothing at update time; matrix
/// updates redo the setup.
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
    /// Work vectors.
    px: Vec<f64>,
    ax: Vec<f64>,
    aty: Vec<f64>,
    res: Vec<f64>,
    /// Measures of the point the last `finish` returned.
    meas: PointMeasures,
    /// Passive set to start the next solve from (warm start).
    start: Vec<usize>,
    primed: bool,
    setup_time: f64,
}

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
    let n = p.nrows();
    match p {
        Matrix::Dense(d) => (0..n).fold(0.0, |a: f64, i| a.max(d.get(i, i))),
        Matrix::Sparse(s) => (0..n).fold(0.0, |a: f64, j| {
            s.col(j)
                .filter(|&(i, _)| i == j)
                .fold(a, |a, (_, v)| a.max(v))
        }),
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
        if chol.factor().is_ok() {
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
    if chol.factor().is_err() {
        return Err(Error::problem(
            "P",
            format!("P + εI (ε = {eps:.1e}) could not be factored: P is not positive semidefinite"),
        ));
    }
    Ok((chol, eps))
}

impl Nnls {
    /// Validates the settings, checks convexity through the factorization of `P + εI` and
    /// forms the least-distance data.
    pub fn new(problem: Problem, settings: Settings) -> Result<Self> {
        settings.validate()?;
        let start = Instant::now();
        let (chol, eps) = factor(&problem, settings.nnls_eps)?;
        let ldp = Ldp::new(&problem, box_vars(&problem), chol);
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
            px: vec![0.0; n],
            ax: vec![0.0; m],
            aty: vec![0.0; n],
            res: vec![0.0; n + 1],
            meas: PointMeasures::default(),
            start: Vec::new(),
            primed: false,
            setup_time: start.elapsed().as_secs_f64(),
            problem,
            settings,
        })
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

    /// A zero row of A with `0 ∉ [l, u]` makes the problem infeasible on its own (the LDP
    /// drops such rows).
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
            Some(Certificate::PrimalInfeasible {
                y,
                y_box: vec![0.0; n],
            })
        })
    }

    /// The NNLS coefficients as a Farkas certificate (`Gᵀλ = 0`, `gᵀλ < 0`), if they are one.
    fn infeasibility_certificate(&self) -> Option<Certificate> {
        let (n, m) = (self.problem.n(), self.problem.m());
        let mut y = vec![0.0; m];
        let mut y_box = vec![0.0; n];
        // Any positive multiple of the coefficients will do (δ/r_last would overflow).
        self.ldp
            .duals(&self.active.set, &self.active.y, &mut y, &mut y_box);
        let norm = y.iter().chain(&y_box).fold(0.0f64, |a, v| a.max(v.abs()));
        if norm == 0.0 {
            return None;
        }
        y.iter_mut()
            .chain(y_box.iter_mut())
            .for_each(|v| *v /= norm);
        let mut aty = vec![0.0; n];
        self.problem.a_t_mul(&y, &mut aty);
        let residual = aty
            .iter()
            .zip(&y_box)
            .fold(0.0f64, |a, (u, v)| a.max((u + v).abs()));
        let s = self.problem.bound_support(&y, &y_box);
        let eps = self.settings.eps_prim_inf;
        (s.is_finite() && s < -eps && residual <= eps * (-s).max(1.0))
            .then_some(Certificate::PrimalInfeasible { y, y_box })
    }

    /// A direction of unbounded descent from the last proximal step `dx = x − z_k`, OSQP's
    /// test: `P dx ≈ 0`, `qᵀdx < 0`, `A dx` in the recession cone of [l, u] (and of the box).
    fn unbounded_direction(&mut self) -> Option<Certificate> {
        let pr = &self.problem;
        let eps = self.settings.eps_dual_inf;
        for j in 0..pr.n() {
            self.c[j] = self.x[j] - self.center[j];
        }
        let dx = &self.c;
        let norm = dx.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        if norm == 0.0 {
            return None;
        }
        let qdx: f64 = pr.q().iter().zip(dx).map(|(a, b)| a * b).sum();
        if qdx >= -eps * norm {
            return None;
        }
        pr.p_mul(dx, &mut self.px);
        if self.px.iter().any(|v| v.abs() > eps * norm) {
            return None;
        }
        pr.a_mul(dx, &mut self.ax);
        let outside = |v: f64, lo: f64, hi: f64| {
            (upper_bound(hi).is_finite() && v > eps * norm)
                || (lower_bound(lo).is_finite() && v < -eps * norm)
        };
        if (0..pr.m()).any(|i| outside(self.ax[i], pr.l()[i], pr.u()[i]))
            || (0..pr.n()).any(|j| outside(dx[j], pr.lb()[j], pr.ub()[j]))
        {
            return None;
        }
        Some(Certificate::DualInfeasible {
            dx: dx.iter().map(|v| v / norm).collect(),
        })
    }

    fn finish(
        &mut self,
        status: Status,
        iterations: usize,
        start: Instant,
        certificate: Option<Certificate>,
        message: Option<String>,
    ) -> Solution {
        let (n, m) = (self.problem.n(), self.problem.m());
        let with_point = !matches!(
            status,
            Status::PrimalInfeasible | Status::DualInfeasible | Status::NumericalError
        );
        let (x, y, y_box, prim_res, dual_res, objective) = if with_point {
            let x = self.x.clone();
            let mut y = vec![0.0; m];
            let mut y_box = vec![0.0; n];
            self.ldp
                .duals(&self.active.set, &self.lam, &mut y, &mut y_box);
            self.meas =
                self.problem
                    .measure((&x, &y, &y_box), &mut self.ax, &mut self.px, &mut self.aty);
            let k = &self.meas;
            (x, y, y_box, k.prim_res, k.dual_res, k.objective)
        } else {
            let obj = if status == Status::DualInfeasible {
                f64::NEG_INFINITY
            } else if status == Status::PrimalInfeasible {
                f64::INFINITY
            } else {
                f64::NAN
            };
            (
                vec![f64::NAN; n],
                vec![f64::NAN; m],
                vec![f64::NAN; n],
                f64::NAN,
                f64::NAN,
                obj,
            )
        };
        Solution {
            x,
            y,
            y_box,
            status,
            objective,
            iterations,
            prim_res,
            dual_res,
            setup_time: self.setup_time,
            solve_time: start.elapsed().as_secs_f64(),
            polish: PolishStatus::NotRun,
            rho: self.eps,
            certificate,
            message,
        }
    }

    /// Status of a finished point from its true residuals (OSQP's relative tolerances);
    /// returns the duality gap. `k` holds the point's measures ([`Problem::measure`]).
    fn grade(&self, sol: &mut Solution, k: &PointMeasures, limit: Option<Status>) -> f64 {
        let s = &self.settings;
        let pr = &self.problem;
        let (eps_p, eps_d) = (k.eps_prim(s), k.eps_dual(s));
        // Duality gap |xᵀPx + qᵀx + support of the bounds at the duals|, as qpsolvers and
        // qpbenchmark measure it.
        let sup = pr.bound_support(&sol.y, &sol.y_box);
        let (xpx, qx) = (k.xpx, k.qx);
        let gap = (xpx + qx + sup).abs();
        let eps_g = s.eps_abs + s.eps_rel * xpx.abs().max(qx.abs()).max(sup.abs());
        let ok = sol.prim_res <= eps_p && sol.dual_res <= eps_d && gap <= eps_g;
        let near = sol.prim_res <= 10.0 * eps_p && sol.dual_res <= 10.0 * eps_d;
        sol.status = match limit {
            None if ok => Status::Solved,
            None if near => {
                if gap > 10.0 * eps_g {
                    // The active set is optimal; a gap this far out is rounding in the
                    // objective's own terms (|xᵀPx|, |qᵀx| of 1e7 cannot cancel to 1e-9).
                    sol.message = Some(format!(
                        "duality gap {gap:.1e} is at the rounding level of the objective terms"
                    ));
                }
                Status::SolvedInaccurate
            }
            None => {
                sol.message = Some(format!(
                    "the active set is optimal but rounding leaves residuals {:.1e} / {:.1e}",
                    sol.prim_res, sol.dual_res
                ));
                Status::NumericalError
            }
            Some(_) if near => Status::SolvedInaccurate,
            Some(st) => st,
        };
        gap
    }

    /// Last resort for a point that misses the tolerances: ADMM's polish (the original
    /// equality-constrained QP on the active set, a regularized KKT factorization with
    /// iterative refinement, in the problem's own space). The LDP reaches `x` through
    /// `L⁻ᵀ`, so with a small ε its rounding is amplified by `1/√ε` — rows violated at that
    /// level that the active set could not resolve (degenerate vertices), active rows off
    /// their bounds by it, and duality gaps of `|λ|` times it; the KKT solve has none of
    /// that. The first round polishes on the NNLS active set alone (the rows `x` violates
    /// may hold at its exact solution: the refinement step can push them out by its own
    /// rounding); each later one drops the rows whose multipliers came out of the wrong sign
    /// or adds the rows the polished point violates, up to `POLISH_ROUNDS`. Kept if the
    /// result meets the tolerances or is no worse in residuals (one within its tolerance
    /// counts as no worse) and gap. Allocates, but only
    /// runs for a solve that would otherwise end inaccurate.
    fn polish(&mut self, sol: &mut Solution, gap: f64) -> PolishStatus {
        let pr = &self.problem;
        let (n, m) = (pr.n(), pr.m());
        let box_var = &self.ldp.box_var;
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
        }
        let mut active = vec![Active::Inactive; rows];
        for &k in &self.active.set {
            active[k / 2] = if k % 2 == 0 {
                Active::Upper
            } else {
                Active::Lower
            };
        }
        let cons = Constraints::new(pr.a().clone(), box_var.clone());
        let s = &self.settings;
        let tol = s.eps_abs;
        let mut x = sol.x.clone();
        let mut y = sol.y.clone();
        y.extend(box_var.iter().map(|&j| sol.y_box[j]));
        for (r, a) in active.iter_mut().enumerate() {
            if l[r] == u[r] {
                *a = Active::Lower;
            }
        }
        let mut gx = vec![0.0; rows];
        let mut settled = false;
        for _ in 0..POLISH_ROUNDS {
            let Some(pol) = polish::polish(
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
            ) else {
                return PolishStatus::Failed;
            };
            (x, y) = (pol.x, pol.y);
            // A multiplier of the wrong sign: the row leaves the active set (one at the
            // tolerance is rounding, and is zeroed so that the support term of the duality
            // gap does not pick the far bound). Then the rows the point violates join it.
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
                settled = true;
                break;
            }
        }
        if !settled {
            return PolishStatus::Failed;
        }
        let mut y_box = vec![0.0; n];
        for (b, &j) in box_var.iter().enumerate() {
            y_box[j] = y[m + b];
        }
        y.truncate(m);
        let (mut ax, mut px, mut aty) = (vec![0.0; m], vec![0.0; n], vec![0.0; n]);
        let meas = pr.measure((&x, &y, &y_box), &mut ax, &mut px, &mut aty);
        let (prim_res, dual_res, objective) = (meas.prim_res, meas.dual_res, meas.objective);
        let mut cand = Solution {
            x,
            y,
            y_box,
            prim_res,
            dual_res,
            objective,
            message: None,
            ..sol.clone()
        };
        let cand_gap = self.grade(&mut cand, &meas, None);
        // Short of the tolerances, a point no worse in any measure is still the better
        // answer; a residual within its tolerance counts as no worse than a smaller one
        // (QGROW15: primal 2.6e-10 → 3.5e-10 against 1e-9 while the gap falls 60-fold).
        let slack = 0.1 * s.eps_abs;
        let no_worse = cand.prim_res <= sol.prim_res.max(meas.eps_prim(s))
            && cand.dual_res <= sol.dual_res.max(meas.eps_dual(s))
            && cand_gap <= gap.max(slack);
        if cand.status != Status::Solved && !no_worse {
            return PolishStatus::Failed;
        }
        self.x.copy_from_slice(&cand.x);
        self.meas = meas;
        *sol = cand;
        PolishStatus::Succeeded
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
        self.problem.a_mul(&self.x, &mut self.ax);
        let mut last_worst = f64::INFINITY;
        for round in 0..=REFINE_STEPS {
            let mut worst = 0.0f64;
            for (pos, &k) in self.active.set.iter().enumerate() {
                let r = k / 2;
                let gx = if r < m {
                    self.ax[r]
                } else {
                    self.x[self.ldp.box_var[r - m]]
                };
                let rho = ldp::sign(k) * gx / self.ldp.nu[r] - self.ldp.sb[k];
                self.res[pos] = rho;
                worst = worst.max(rho.abs());
            }
            if worst >= last_worst {
                // Undo the last step: x −= δx, λ −= δλ (kept in px and lam_step).
                for (x, d) in self.x.iter_mut().zip(&self.px) {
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
            self.px.fill(0.0);
            for (pos, &k) in self.active.set.iter().enumerate() {
                let c = ldp::sign(k) * self.res[pos];
                for (p, v) in self.px.iter_mut().zip(self.ldp.col(k / 2)) {
                    *p -= c * v;
                }
                self.lam[pos] += self.res[pos];
            }
            self.lam_step.clear();
            self.lam_step.extend_from_slice(&self.res[..len]);
            self.ldp.chol.solve_lt(&mut self.px);
            for (x, d) in self.x.iter_mut().zip(&self.px) {
                *x += d;
            }
            self.problem.a_mul(&self.x, &mut self.ax);
        }
    }

    /// Largest violation of the rows by `x`, relative to `1 + |bound|`.
    fn violation(&mut self) -> f64 {
        let pr = &self.problem;
        pr.a_mul(&self.x, &mut self.ax);
        let rel = |v: f64, lo: f64, hi: f64| {
            let (lo, hi) = (lower_bound(lo), upper_bound(hi));
            ((lo - v) / (1.0 + lo.abs()))
                .max((v - hi) / (1.0 + hi.abs()))
                .max(0.0)
        };
        let rows = (0..pr.m()).map(|i| rel(self.ax[i], pr.l()[i], pr.u()[i]));
        let vars = (0..pr.n()).map(|j| rel(self.x[j], pr.lb()[j], pr.ub()[j]));
        rows.chain(vars).fold(0.0, f64::max)
    }

    /// Refactors `P + εI` with ε raised `EPS_RAISE`-fold (from `1e-8·max P_jj` when it was
    /// 0), for a subproblem whose active set stalled or broke down: a larger ε conditions
    /// the LDP better at the price of more proximal iterations. Allocates (a new setup).
    fn raise_eps(&mut self) -> bool {
        let p = self.problem.p();
        let eps = if self.eps > 0.0 {
            EPS_RAISE * self.eps
        } else {
            1e-8 * diag_max(p).max(f64::MIN_POSITIVE)
        };
        let mut chol = DenseCholesky::new(self.problem.n());
        load_p(&mut chol, p, eps);
        if chol.factor().is_err() {
            return false;
        }
        let box_var = std::mem::take(&mut self.ldp.box_var);
        self.ldp = Ldp::new(&self.problem, box_var, chol);
        self.eps = eps;
        // The Gram factor belongs to the old M.
        self.active.clear();
        true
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
        if s.nnls_max_changes > 0 {
            s.nnls_max_changes
        } else if s.max_iter != DEFAULT_MAX_ITER {
            s.max_iter
        } else {
            let rows = self.problem.n() + self.ldp.rows();
            (AUTO_CHANGES_PER_ROW * rows).max(DEFAULT_MAX_ITER)
        }
    }

    /// Dual-tolerance of the proximal stopping test on `ε‖x − z_k‖∞`.
    fn prox_tolerance(&mut self) -> f64 {
        let s = &self.settings;
        if s.eps_rel == 0.0 {
            return s.eps_abs;
        }
        self.problem.p_mul(&self.x, &mut self.px);
        let inf = |v: &[f64]| v.iter().fold(0.0f64, |a, x| a.max(x.abs()));
        s.eps_abs + s.eps_rel * inf(&self.px).max(inf(self.problem.q()))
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
        let refactor = settings.nnls_eps != self.settings.nnls_eps;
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

    /// New values for A: the least-distance data are redone (M is formed again when a row
    /// is next needed), the factor of `P + εI` is kept.
    fn update_a(&mut self, a: Matrix) -> Result<()> {
        self.problem.set_a(a)?;
        let start = Instant::now();
        self.ldp.set_matrix(&self.problem);
        // The Gram factor belongs to the old M; the warm-start set and centre stay.
        self.active.clear();
        self.setup_time = start.elapsed().as_secs_f64();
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

    fn solve(&mut self) -> Solution {
        let start = Instant::now();
        let s = self.settings.clone();
        let deadline = (s.time_limit > 0.0).then(|| start + Duration::from_secs_f64(s.time_limit));
        self.active.changes = 0;
        if let Some(cert) = self.zero_row_certificate() {
            return self.finish(Status::PrimalInfeasible, 0, start, Some(cert), None);
        }
        let warm = s.warm_start && self.primed;
        if !warm {
            self.center.fill(0.0);
            self.start.clear();
        }
        let n = self.problem.n();
        let max_changes = self.max_changes();
        let mut outer = 0usize;
        let mut momentum = 0usize;
        self.prev.copy_from_slice(&self.center);
        let mut raises = 0usize;
        let mut limit = None;
        let mut certificate = None;
        let mut status = None;
        loop {
            outer += 1;
            for j in 0..n {
                self.c[j] = self.problem.q()[j] - self.eps * self.center[j];
            }
            self.ldp.set_linear(&self.problem, &self.c, s.nnls_tol);
            if self.start.iter().any(|&k| self.ldp.allowed[k]) {
                // A warm start needs the columns of M even where −Q⁻¹c is feasible.
                self.ldp.form(&self.problem);
            }
            self.active.shift(&self.ldp, &self.start);
            let budget = max_changes.saturating_sub(outer);
            // With an automatic ε, a subproblem gets a stall budget before ε is raised.
            let can_raise = s.nnls_eps == 0.0 && raises < MAX_EPS_RAISES;
            let stall = self.active.changes + STALL_FACTOR * (n + self.ldp.rows());
            let sub_budget = if can_raise { budget.min(stall) } else { budget };
            let outcome = self.active.run(&self.ldp, sub_budget, deadline);
            let stalled = outcome == Outcome::IterationLimit && sub_budget < budget;
            self.start.clear();
            self.start.extend_from_slice(&self.active.set);
            if self.active.r_last <= INFEASIBLE_R_LAST {
                if let Some(cert) = self.infeasibility_certificate() {
                    certificate = Some(cert);
                    status = Some(Status::PrimalInfeasible);
                    break;
                }
            }
            self.ldp
                .primal(&self.active.r_top, self.active.r_last, &mut self.x);
            self.refine();
            // Without M the point is −Q⁻¹c, which set_linear has just checked against every
            // row at the (tighter) entering tolerance.
            let broken = self.x.iter().any(|v| !v.is_finite())
                || (outcome == Outcome::Optimal
                    && self.ldp.formed
                    && self.violation() > BROKEN_VIOLATION);
            if can_raise && (stalled || broken) && self.raise_eps() {
                // Restart the subproblem from the same centre and active set, better
                // conditioned; the time is a setup's.
                raises += 1;
                outer -= 1;
                continue;
            }
            if self.x.iter().any(|v| !v.is_finite()) {
                status = Some(Status::NumericalError);
                break;
            }
            match outcome {
                Outcome::IterationLimit => limit = Some(Status::MaxIterations),
                Outcome::TimeLimit => limit = Some(Status::TimeLimit),
                Outcome::Optimal => {}
            }
            if self.eps == 0.0 || limit.is_some() {
                break;
            }
            // The stationarity residual is ε(x − z_k); with complementarity exact on the
            // active set, the duality gap is xᵀ times it. Both must be within tolerance
            // (with large |x| the gap is the binding one).
            let (mut step, mut gap) = (0.0f64, 0.0f64);
            for (x, z) in self.x.iter().zip(&self.center) {
                step = step.max((x - z).abs());
                gap += x * (x - z);
            }
            let tol = self.prox_tolerance();
            if self.eps * step <= tol && self.eps * gap.abs() <= tol {
                break;
            }
            if outer > 2 {
                if let Some(cert) = self.unbounded_direction() {
                    certificate = Some(cert);
                    status = Some(Status::DualInfeasible);
                    break;
                }
            }
            if self.active.changes + outer >= max_changes {
                limit = Some(Status::MaxIterations);
                break;
            }
            if deadline.is_some_and(|t| Instant::now() > t) {
                limit = Some(Status::TimeLimit);
                break;
            }
            self.next_center(&mut momentum);
        }
        let changes = self.active.changes;
        let mut sol = match status {
            Some(st) => self.finish(st, changes, start, certificate, None),
            None => {
                let mut sol = self.finish(Status::Solved, changes, start, None, None);
                let meas = self.meas;
                let gap = self.grade(&mut sol, &meas, limit);
                // A limit ends the solve where it is: polishing costs a factorization.
                if sol.status != Status::Solved && s.polish && limit.is_none() {
                    sol.polish = self.polish(&mut sol, gap);
                    sol.solve_time = start.elapsed().as_secs_f64();
                }
                sol
            }
        };
        self.primed = sol.status.has_solution();
        if self.primed {
            self.center.copy_from_slice(&self.x);
        }
        if s.verbose {
            eprintln!(
                "ferroqp nnls: {} after {} active-set changes in {} proximal iterations (eps {:.1e}), objective {:.6e}, residuals {:.1e} / {:.1e}, {:.1} us",
                sol.status, changes, outer, self.eps, sol.objective, sol.prim_res, sol.dual_res,
                1e6 * (sol.setup_time + sol.solve_time)
            );
        }
        if sol.message.is_none() && sol.status == Status::MaxIterations {
            sol.message = Some(format!(
                "the cap of {max_changes} counts active-set changes plus proximal iterations"
            ));
        }
        sol
    }
}

#[cfg(test)]
mod tests;
