//! OSQP-style ADMM (Stellato et al. 2020) for convex QPs, dense or sparse.
//!
//! The quasi-definite KKT system is factored once (see [`kkt`]); each iteration is one
//! solve, a projection onto [l, u] and a dual update, with over-relaxation α. Data are Ruiz-
//! equilibrated, ρ adapts (refactoring only when it moves by `adaptive_rho_tolerance`),
//! infeasibility is detected from iterate differences, and the active set guessed from the
//! iterates is polished. Polishing is also tried early, once the active set stops changing,
//! and ends the solve when the polished point already meets the tolerances — which is how
//! tight tolerances (1e-9) are reached in a few hundred iterations rather than thousands.

mod kkt;

use crate::constraints::Constraints;
use crate::error::Result;
use crate::matrix::{CscMatrix, Matrix};
use crate::memory;
use crate::polish::{self, guess_active, Active};
use crate::problem::{lower_bound, upper_bound};
use crate::scaling::Scaling;
use crate::termination::{self, Grade, GradeWork, Stop};
use crate::watch::{Alarm, Watch};
use crate::{
    Certificate, MethodInfo, PolishStatus, Problem, QpMethod, Settings, Solution, Status, Triangle,
};
use kkt::{Kkt, KktFailure};
use std::time::Instant;

/// `max_iter` when it is not set (OSQP's).
const DEFAULT_MAX_ITER: usize = 4000;
const RHO_MIN: f64 = 1e-6;
const RHO_MAX: f64 = 1e6;
/// Equality rows get a stiffer penalty.
const RHO_EQ_FACTOR: f64 = 1e3;
const DIVISION_TOL: f64 = 1e-30;
/// The work after the iterations stop (a residual check, the grading), in iterations: three
/// products each against an iteration's solve and two products.
const CLOSING_ITERATIONS: u32 = 2;
/// Flops of iterations between two polls of the watch (see `Admm::poll_every`).
const POLL_WORK: usize = 200_000;
/// How far (∞-norm, unit-normalized) a certificate may move between two checks and still
/// count as the same one.
const CERTIFICATE_REPEAT: f64 = 0.05;

/// How ADMM's iterations ended.
enum Ended {
    /// At the iterate, for this reason; `true` when polishing ended them.
    Point(Stop, bool),
    Certificate(Status, Certificate),
    /// A factorization failed or the iterates became non-finite: no point.
    Failed(Status),
}

/// When a polished point replaces the iterate.
#[derive(Clone, Copy)]
enum Keep {
    /// When the shared rule grades it solved.
    Solved,
    /// When it is closer to the tolerances than the iterate.
    Better,
}

/// Scaled residuals at one termination check.
#[derive(Debug, Clone, Copy, Default)]
struct Residuals {
    prim: f64,
    dual: f64,
    eps_prim: f64,
    eps_dual: f64,
    /// Duality gap |xᵀPx + qᵀx + support of [l, u] at y|, checked as in OSQP 1.0 so that a
    /// solved point is also near-complementary.
    gap: f64,
    eps_gap: f64,
    /// Normalized residuals for the ρ update.
    prim_ratio: f64,
    dual_ratio: f64,
}

impl Residuals {
    fn converged(&self) -> bool {
        self.prim <= self.eps_prim && self.dual <= self.eps_dual && self.gap <= self.eps_gap
    }
}

/// Iterates and workspace, all in the scaled space and sized at setup.
#[derive(Clone)]
struct Work {
    x: Vec<f64>,
    z: Vec<f64>,
    y: Vec<f64>,
    xt: Vec<f64>,
    zt: Vec<f64>,
    x_prev: Vec<f64>,
    y_prev: Vec<f64>,
    ax: Vec<f64>,
    px: Vec<f64>,
    aty: Vec<f64>,
    active: Vec<Active>,
    active_prev: Vec<Active>,
    /// The candidate certificates of the previous check (normalized), which a new one must
    /// repeat before infeasibility is reported.
    pending_dy: Pending,
    pending_dx: Pending,
}

/// A certificate direction seen at one termination check, awaiting confirmation at the next.
#[derive(Clone)]
struct Pending {
    dir: Vec<f64>,
    seen: bool,
}

impl Pending {
    fn new(len: usize) -> Self {
        Self {
            dir: vec![0.0; len],
            seen: false,
        }
    }

    /// Whether `dir` (normalized to unit ∞-norm) repeats the pending direction; otherwise it
    /// becomes the pending one. An infeasible problem's iterate differences converge to a
    /// fixed certificate, while a feasible problem can meet the certificate tests once, in a
    /// transient (HUES-MOD at iteration 50, PRIMALC5 at 350, both with OSQP's tests).
    fn confirm(&mut self, dir: impl Iterator<Item = f64>) -> bool {
        let mut same = self.seen;
        for (p, v) in self.dir.iter_mut().zip(dir) {
            same &= (*p - v).abs() <= CERTIFICATE_REPEAT;
            *p = v;
        }
        self.seen = !same;
        same
    }
}

impl Work {
    fn new(n: usize, rows: usize) -> Self {
        Self {
            x: vec![0.0; n],
            z: vec![0.0; rows],
            y: vec![0.0; rows],
            xt: vec![0.0; n],
            zt: vec![0.0; rows],
            x_prev: vec![0.0; n],
            y_prev: vec![0.0; rows],
            ax: vec![0.0; rows],
            px: vec![0.0; n],
            aty: vec![0.0; n],
            active: vec![Active::Inactive; rows],
            active_prev: vec![Active::Inactive; rows],
            pending_dy: Pending::new(rows),
            pending_dx: Pending::new(n),
        }
    }
}

/// A set-up ADMM solver. Vector updates (`q`, bounds) need no refactorization; matrix value
/// updates redo only the numeric factorization.
#[derive(Clone)]
pub struct Admm {
    problem: Problem,
    settings: Settings,
    p: Matrix,
    q: Vec<f64>,
    cons: Constraints,
    l: Vec<f64>,
    u: Vec<f64>,
    scaling: Scaling,
    kkt: Kkt,
    rho: f64,
    rho_vec: Vec<f64>,
    rho_inv: Vec<f64>,
    /// Iterations between ρ updates, from the cost of a factorization relative to an iteration.
    rho_interval: usize,
    factor_status: Option<Status>,
    /// An interrupted factorization left the KKT factor stale: the next solve redoes it.
    stale: bool,
    work: Work,
    grade_work: GradeWork,
    /// Whether `work` holds a point worth warm-starting from.
    primed: bool,
    setup_time: f64,
}

/// The internal copy of `P`: full dense, or upper CSC with a fixed pattern.
fn internal_p(p: &Matrix, sparse: bool) -> Matrix {
    match (p, sparse) {
        (Matrix::Dense(d), true) => Matrix::Sparse(CscMatrix::from_dense_all(d, true)),
        _ => p.clone(),
    }
}

fn internal_a(a: &Matrix, sparse: bool) -> Matrix {
    match (a, sparse) {
        (Matrix::Dense(d), true) => Matrix::Sparse(CscMatrix::from_dense_all(d, false)),
        _ => a.clone(),
    }
}

impl Admm {
    /// Validates the settings, scales the data and factors the KKT system.
    pub fn new(problem: Problem, settings: Settings) -> Result<Self> {
        settings.validate()?;
        let start = Instant::now();
        problem.check_convex()?;
        let n = problem.n();
        let sparse = !(problem.p().is_dense() && problem.a().is_dense());
        let box_var: Vec<usize> = (0..n)
            .filter(|&j| {
                lower_bound(problem.lb()[j]).is_finite() || upper_bound(problem.ub()[j]).is_finite()
            })
            .collect();
        let mut p = internal_p(problem.p(), sparse);
        let mut cons = Constraints::new(internal_a(problem.a(), sparse), box_var);
        let mut q = problem.q().to_vec();
        let scaling = Scaling::equilibrate(&mut p, &mut q, &mut cons, settings.scaling);
        let rows = cons.rows();
        if !sparse {
            // The dense KKT system: P + σI + ĀᵀRĀ and diag(√ρ)A.
            let bytes = memory::dense_bytes(n, n).saturating_add(memory::dense_bytes(cons.m(), n));
            memory::ensure_available(bytes, "the dense ADMM KKT matrix")?;
        }
        let kkt = Kkt::new(&p, &cons);
        let rho_interval = match settings.admm.adaptive_rho_interval {
            0 => rho_interval(&kkt, &p, &cons, settings.check_termination),
            k => k,
        };
        let mut solver = Self {
            work: Work::new(n, rows),
            grade_work: GradeWork::new(n, problem.m()),
            rho: settings.admm.rho,
            rho_vec: vec![settings.admm.rho; rows],
            rho_inv: vec![1.0 / settings.admm.rho; rows],
            l: vec![0.0; rows],
            u: vec![0.0; rows],
            problem,
            settings,
            p,
            q,
            cons,
            scaling,
            kkt,
            rho_interval,
            factor_status: None,
            stale: false,
            primed: false,
            setup_time: 0.0,
        };
        solver.scale_bounds();
        solver.set_rho_vec();
        solver.refactor_now()?;
        solver.setup_time = start.elapsed().as_secs_f64();
        Ok(solver)
    }

    fn scale_bounds(&mut self) {
        let m = self.cons.m();
        let pr = &self.problem;
        for i in 0..m {
            self.l[i] = lower_bound(pr.l()[i]) * self.scaling.e[i];
            self.u[i] = upper_bound(pr.u()[i]) * self.scaling.e[i];
        }
        for (k, &j) in self.cons.box_var.iter().enumerate() {
            let e = self.scaling.e[m + k];
            self.l[m + k] = lower_bound(pr.lb()[j]) * e;
            self.u[m + k] = upper_bound(pr.ub()[j]) * e;
        }
    }

    /// Per-row penalties; returns whether any changed.
    fn set_rho_vec(&mut self) -> bool {
        let mut changed = false;
        for i in 0..self.l.len() {
            let r = if self.l[i] == f64::NEG_INFINITY && self.u[i] == f64::INFINITY {
                RHO_MIN
            } else if self.u[i] - self.l[i] < 1e-4 * self.scaling.e[i] {
                (RHO_EQ_FACTOR * self.rho).min(RHO_MAX)
            } else {
                self.rho
            };
            if r != self.rho_vec[i] {
                changed = true;
                self.rho_vec[i] = r;
                self.rho_inv[i] = 1.0 / r;
            }
        }
        changed
    }

    /// Factors the KKT system for the current ρ, polling `watch`; an alarm leaves the factor
    /// stale, for the next solve to redo.
    fn refactor(&mut self, watch: &Watch) -> std::result::Result<(), Alarm> {
        let s = &self.settings;
        self.stale = false;
        // P passed the convexity check at setup, so a failed factorization of the
        // quasi-definite KKT matrix is a numerical breakdown (data of extreme scale), not
        // non-convexity.
        self.factor_status =
            match self
                .kkt
                .factor(&self.p, &self.cons, s.admm.sigma, &self.rho_vec, watch)
            {
                Ok(()) => None,
                Err(KktFailure::Breakdown) => Some(Status::NumericalError),
                Err(KktFailure::Alarm(a)) => {
                    self.stale = true;
                    return Err(a);
                }
            };
        Ok(())
    }

    /// [`Admm::refactor`] outside a solve (setup and updates): interruptible, not timed.
    fn refactor_now(&mut self) -> Result<()> {
        self.refactor(&Watch::untimed())
            .map_err(|_| crate::Error::Interrupted)
    }

    fn bounds_changed(&mut self) -> Result<()> {
        self.scale_bounds();
        if self.set_rho_vec() {
            self.refactor_now()?;
        }
        Ok(())
    }

    /// One ADMM iteration.
    fn step(&mut self, sigma: f64, alpha: f64) {
        let w = &mut self.work;
        for j in 0..w.x.len() {
            w.xt[j] = sigma * w.x[j] - self.q[j];
        }
        self.kkt.solve(
            &self.cons,
            &self.rho_vec,
            &self.rho_inv,
            &w.z,
            &w.y,
            &mut w.xt,
            &mut w.zt,
        );
        for j in 0..w.x.len() {
            w.x[j] = alpha * w.xt[j] + (1.0 - alpha) * w.x[j];
        }
        for i in 0..w.z.len() {
            let zr = alpha * w.zt[i] + (1.0 - alpha) * w.z[i];
            let z_new = (zr + self.rho_inv[i] * w.y[i]).clamp(self.l[i], self.u[i]);
            w.y[i] += self.rho_vec[i] * (zr - z_new);
            w.z[i] = z_new;
        }
    }

    /// Unscaled residuals of the current iterate, with OSQP's relative tolerances.
    fn residuals(&mut self) -> Residuals {
        let w = &mut self.work;
        let sc = &self.scaling;
        self.cons.mul(&w.x, &mut w.ax);
        self.p.sym_mul_vec(&w.x, &mut w.px);
        self.cons.mul_t(&w.y, &mut w.aty);
        let (mut prim, mut ax_n, mut z_n) = (0.0f64, 0.0f64, 0.0f64);
        for i in 0..w.z.len() {
            let e = sc.e_inv[i];
            prim = prim.max((e * (w.ax[i] - w.z[i])).abs());
            ax_n = ax_n.max((e * w.ax[i]).abs());
            z_n = z_n.max((e * w.z[i]).abs());
        }
        let c_inv = 1.0 / sc.c;
        let (mut dual, mut px_n, mut aty_n, mut q_n) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
        for j in 0..w.x.len() {
            let d = sc.d_inv[j] * c_inv;
            dual = dual.max((d * (w.px[j] + self.q[j] + w.aty[j])).abs());
            px_n = px_n.max((d * w.px[j]).abs());
            aty_n = aty_n.max((d * w.aty[j]).abs());
            q_n = q_n.max((d * self.q[j]).abs());
        }
        let (mut xpx, mut qx, mut support) = (0.0, 0.0, 0.0);
        for j in 0..w.x.len() {
            xpx += w.x[j] * w.px[j];
            qx += self.q[j] * w.x[j];
        }
        for i in 0..w.y.len() {
            let yi = w.y[i];
            // ADMM's projection keeps y⁺ on finite upper bounds and y⁻ on finite lower ones.
            if yi > 0.0 && self.u[i].is_finite() {
                support += self.u[i] * yi;
            } else if yi < 0.0 && self.l[i].is_finite() {
                support += self.l[i] * yi;
            }
        }
        let s = &self.settings;
        let prim_scale = ax_n.max(z_n);
        let dual_scale = px_n.max(aty_n).max(q_n);
        Residuals {
            prim,
            dual,
            eps_prim: s.eps_abs + s.eps_rel * prim_scale,
            eps_dual: s.eps_abs + s.eps_rel * dual_scale,
            gap: c_inv * (xpx + qx + support).abs(),
            eps_gap: s.eps_abs + s.eps_rel * c_inv * xpx.abs().max(qx.abs()).max(support.abs()),
            prim_ratio: prim / (prim_scale + DIVISION_TOL),
            dual_ratio: dual / (dual_scale + DIVISION_TOL),
        }
    }

    /// OSQP's ρ estimate; refactors when it moves by more than the tolerance factor.
    fn adapt_rho(&mut self, res: &Residuals, watch: &Watch) -> std::result::Result<bool, Alarm> {
        let ratio = (res.prim_ratio / (res.dual_ratio + DIVISION_TOL)).sqrt();
        let new_rho = (self.rho * ratio).clamp(RHO_MIN, RHO_MAX);
        let tol = self.settings.admm.adaptive_rho_tolerance;
        if !(new_rho > tol * self.rho || new_rho < self.rho / tol) {
            return Ok(false);
        }
        self.rho = new_rho;
        self.set_rho_vec();
        self.refactor(watch)?;
        Ok(true)
    }

    /// A primal infeasibility certificate from δy: OSQP's test, with Aᵀδy also small against
    /// the iterate's size, repeated at two consecutive checks.
    fn primal_infeasibility(&mut self, eps: f64) -> Option<Certificate> {
        let w = &mut self.work;
        let sc = &self.scaling;
        // δy projected onto the polar of the recession cone of [l, u], kept in y_prev.
        let mut norm = 0.0f64;
        let mut support = 0.0;
        for i in 0..w.y.len() {
            let mut dy = w.y[i] - w.y_prev[i];
            if self.u[i] == f64::INFINITY {
                dy = dy.min(0.0);
            }
            if self.l[i] == f64::NEG_INFINITY {
                dy = dy.max(0.0);
            }
            w.y_prev[i] = dy;
            norm = norm.max((sc.e[i] * dy).abs());
            if dy > 0.0 {
                support += self.u[i] * dy;
            } else if dy < 0.0 {
                support += self.l[i] * dy;
            }
        }
        if norm <= DIVISION_TOL || support >= -eps * norm {
            w.pending_dy.seen = false;
            return None;
        }
        self.cons.mul_t(&w.y_prev, &mut w.aty);
        let at_norm = w
            .aty
            .iter()
            .zip(&sc.d_inv)
            .fold(0.0f64, |a, (v, d)| a.max((v * d).abs()));
        // Aᵀδy is only nearly zero: the certificate excludes points x with |(Aᵀδy)ᵀx| below
        // the support gap, which must cover points of the iterate's size. HUES-MOD (rows of
        // norm 1e-4, solution of norm 1e7) passes the relative test above without it.
        let x1: f64 = w.x.iter().zip(&sc.d).map(|(v, d)| (v * d).abs()).sum();
        if at_norm > eps * norm || at_norm * x1 >= -support {
            w.pending_dy.seen = false;
            return None;
        }
        let dir = w.y_prev.iter().zip(&sc.e).map(|(v, e)| e * v / norm);
        if !w.pending_dy.confirm(dir) {
            return None;
        }
        let m = self.cons.m();
        let n = self.problem.n();
        let mut y = vec![0.0; m];
        let mut y_box = vec![0.0; n];
        for i in 0..m {
            y[i] = sc.e[i] * w.y_prev[i] / norm;
        }
        for (k, &j) in self.cons.box_var.iter().enumerate() {
            y_box[j] = sc.e[m + k] * w.y_prev[m + k] / norm;
        }
        termination::primal_certificate(&self.problem, y, y_box, &self.settings, x1)
    }

    /// A dual infeasibility certificate (unbounded direction) from δx: OSQP's test, repeated
    /// at two consecutive checks.
    fn dual_infeasibility(&mut self, eps: f64) -> Option<Certificate> {
        let w = &mut self.work;
        let sc = &self.scaling;
        let mut norm = 0.0f64;
        for j in 0..w.x.len() {
            w.x_prev[j] = w.x[j] - w.x_prev[j];
            norm = norm.max((sc.d[j] * w.x_prev[j]).abs());
        }
        if norm <= DIVISION_TOL {
            w.pending_dx.seen = false;
            return None;
        }
        let qdx: f64 = self.q.iter().zip(&w.x_prev).map(|(a, b)| a * b).sum();
        if qdx >= -sc.c * eps * norm {
            w.pending_dx.seen = false;
            return None;
        }
        self.p.sym_mul_vec(&w.x_prev, &mut w.px);
        let pn =
            w.px.iter()
                .zip(&sc.d_inv)
                .fold(0.0f64, |a, (v, d)| a.max((v * d).abs()));
        if pn > sc.c * eps * norm {
            w.pending_dx.seen = false;
            return None;
        }
        self.cons.mul(&w.x_prev, &mut w.ax);
        for i in 0..w.ax.len() {
            let v = sc.e_inv[i] * w.ax[i];
            if (self.u[i] < f64::INFINITY && v > eps * norm)
                || (self.l[i] > f64::NEG_INFINITY && v < -eps * norm)
            {
                w.pending_dx.seen = false;
                return None;
            }
        }
        let dir = w.x_prev.iter().zip(&sc.d).map(|(v, d)| v * d / norm);
        if !w.pending_dx.confirm(dir) {
            return None;
        }
        let dx = w
            .x_prev
            .iter()
            .zip(&sc.d)
            .map(|(v, d)| v * d / norm)
            .collect();
        let x_scale =
            w.x.iter()
                .zip(&sc.d)
                .fold(0.0f64, |a, (v, d)| a.max((v * d).abs()));
        termination::dual_certificate(&self.problem, dx, x_scale, &self.settings)
    }

    /// The point `(x, y)` (scaled, `y` over all rows) in the user's units: x, y (rows of A)
    /// and y_box.
    fn unscale(&self, x: &[f64], y: &[f64]) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
        let (n, m) = (self.problem.n(), self.problem.m());
        let sc = &self.scaling;
        let xu = (0..n).map(|j| sc.d[j] * x[j]).collect();
        let yu = (0..m).map(|i| sc.e[i] * y[i] / sc.c).collect();
        let mut y_box = vec![0.0; n];
        for (k, &j) in self.cons.box_var.iter().enumerate() {
            y_box[j] = sc.e[m + k] * y[m + k] / sc.c;
        }
        (xu, yu, y_box)
    }

    /// The current iterate in the user's units.
    fn unscaled_iterate(&self) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
        self.unscale(&self.work.x, &self.work.y)
    }

    /// The shared status rule's grade of a scaled point.
    fn grade(&mut self, x: &[f64], y: &[f64]) -> Option<Grade> {
        let (xu, yu, y_box) = self.unscale(x, y);
        Grade::of(&self.problem, (&xu, &yu, &y_box), &mut self.grade_work)
    }

    /// OSQP's active-set guess from the current iterate, into `work.active`.
    fn guess_active(&mut self) {
        let w = &mut self.work;
        guess_active(&w.z, &w.y, &self.l, &self.u, &mut w.active);
    }

    /// Polishes on `work.active` and keeps the polished point if the shared status rule
    /// grades it solved (`Keep::Solved`, the early exit) or closer to the tolerances than
    /// the iterate (`Keep::Better`). Returns whether it was kept.
    fn try_polish(&mut self, keep: Keep, watch: &Watch) -> bool {
        let s = &self.settings;
        let Some(pol) = polish::polish(
            &self.p,
            &self.q,
            &self.cons,
            &self.l,
            &self.u,
            &self.work.active,
            (&self.work.x, &self.work.y),
            s.delta,
            s.polish_refine_iter,
            match &self.kkt {
                Kkt::Sparse(k) => Some(k.order()),
                Kkt::Dense(_) => None,
            },
            watch,
        ) else {
            return false;
        };
        let Some(after) = self.grade(&pol.x, &pol.y) else {
            return false;
        };
        let s = self.settings.clone();
        let accept = match keep {
            Keep::Solved => after.solved(&s),
            Keep::Better => {
                let (x, y) = (self.work.x.clone(), self.work.y.clone());
                self.grade(&x, &y)
                    .is_none_or(|before| after.distance(&s) < before.distance(&s))
            }
        };
        if accept {
            self.work.x.copy_from_slice(&pol.x);
            self.work.y.copy_from_slice(&pol.y);
            self.cons.mul(&self.work.x, &mut self.work.z);
            for i in 0..self.work.z.len() {
                self.work.z[i] = self.work.z[i].clamp(self.l[i], self.u[i]);
            }
        }
        accept
    }

    /// Iterations between watch polls: about every 2·10⁵ flops of iterations, so that a poll
    /// (a clock read) costs nothing next to them and a large problem still polls every
    /// iteration.
    fn poll_every(&self) -> usize {
        let work = self.problem.n()
            + self.cons.rows()
            + self.p.values().len()
            + self.cons.a.values().len();
        (POLL_WORK / work.max(1)).clamp(1, self.settings.check_termination)
    }

    /// ADMM iterations from the current iterate, until the scaled residuals meet the
    /// tolerances at a point the shared rule confirms, a certificate is confirmed, polishing
    /// ends the solve early, or a limit stops it. Returns how it ended and the iterations.
    fn iterate(&mut self, watch: &Watch) -> (Ended, usize) {
        self.work.pending_dy.seen = false;
        self.work.pending_dx.seen = false;
        let s = self.settings.clone();
        let check = s.check_termination;
        let poll = self.poll_every();
        let max_iter = s.max_iter_or(DEFAULT_MAX_ITER);
        let mut since_rho = 0usize;
        // Early polishing: tried when the active set has been stable over a check, spaced
        // out geometrically after failures so it costs at most a few factorizations.
        let mut polish_wait = 0usize;
        let mut polish_gap = 1usize;
        for iter in 1..=max_iter {
            let is_check = iter % check == 0 || iter == max_iter;
            if is_check {
                self.work.x_prev.copy_from_slice(&self.work.x);
                self.work.y_prev.copy_from_slice(&self.work.y);
            }
            self.step(s.admm.sigma, s.admm.alpha);
            since_rho += 1;
            let alarm = if iter % poll == 0 {
                watch.alarm_paced(iter, CLOSING_ITERATIONS)
            } else {
                None
            };
            // At an alarm the iterate is returned as it is: its residuals are three products
            // with A and P (20 ms at n = 3000), past a short limit.
            if let Some(a) = alarm {
                return (Ended::Point(a.into(), false), iter);
            }
            if !is_check {
                continue;
            }
            let res = self.residuals();
            if s.verbose {
                eprintln!(
                    "ferroqp admm {iter:6}  prim {:9.2e}  dual {:9.2e}  gap {:9.2e}  rho {:8.2e}",
                    res.prim, res.dual, res.gap, self.rho
                );
            }
            if !res.prim.is_finite() || !res.dual.is_finite() {
                return (Ended::Failed(Status::NumericalError), iter);
            }
            if res.converged() {
                // Confirmed by the shared rule, or as close as rounding lets the gap get.
                let (x, y) = (self.work.x.clone(), self.work.y.clone());
                if self
                    .grade(&x, &y)
                    .is_some_and(|g| g.solved(&s) || g.only_rounding_left(&s))
                {
                    return (Ended::Point(Stop::Converged, false), iter);
                }
            }
            // The certificates read the iterate differences since the last check, which only
            // a check iteration has saved (an alarm can ring between checks).
            if is_check {
                if let Some(cert) = self.primal_infeasibility(s.eps_prim_inf) {
                    return (Ended::Certificate(Status::PrimalInfeasible, cert), iter);
                }
                if let Some(cert) = self.dual_infeasibility(s.eps_dual_inf) {
                    return (Ended::Certificate(Status::DualInfeasible, cert), iter);
                }
            }
            if s.polish {
                self.guess_active();
                let stable = self.work.active == self.work.active_prev;
                std::mem::swap(&mut self.work.active, &mut self.work.active_prev);
                if stable && polish_wait == 0 {
                    if self.try_polish(Keep::Solved, watch) {
                        return (Ended::Point(Stop::Converged, true), iter);
                    }
                    polish_gap *= 2;
                    polish_wait = polish_gap;
                } else {
                    polish_wait = polish_wait.saturating_sub(1);
                }
            }
            if s.admm.adaptive_rho && since_rho >= self.rho_interval {
                match self.adapt_rho(&res, watch) {
                    Ok(false) => {}
                    Ok(true) => {
                        since_rho = 0;
                        if let Some(st) = self.factor_status {
                            return (Ended::Failed(st), iter);
                        }
                    }
                    // The factor is stale: the iterate is graded as it is.
                    Err(a) => return (Ended::Point(a.into(), false), iter),
                }
            }
        }
        (Ended::Point(Stop::IterationLimit, false), max_iter)
    }

    /// The solution of a finished run: the graded iterate (polished for accuracy first,
    /// unless polishing already ended the run, `polish_converged` is off for a converged run,
    /// or the run was stopped by the clock or an interrupt), or the certificate.
    fn conclude(&mut self, ended: Ended, watch: &Watch) -> Solution {
        let (stop, polished) = match ended {
            Ended::Certificate(status, cert) => {
                return termination::without_point(&self.problem, status, Some(cert))
            }
            Ended::Failed(status) => {
                let mut sol = termination::without_point(&self.problem, status, None);
                sol.message = Some(
                    "the KKT factorization or the iterates broke down (data of extreme scale?)"
                        .into(),
                );
                return sol;
            }
            Ended::Point(stop, polished) => (stop, polished),
        };
        let s = &self.settings;
        let wanted = s.polish
            && !polished
            && matches!(stop, Stop::Converged | Stop::IterationLimit)
            && (s.admm.polish_converged || stop != Stop::Converged);
        let polish = if polished {
            PolishStatus::Succeeded
        } else if wanted {
            self.guess_active();
            if self.try_polish(Keep::Better, watch) {
                PolishStatus::Succeeded
            } else {
                PolishStatus::Failed
            }
        } else {
            PolishStatus::NotRun
        };
        let point = self.unscaled_iterate();
        let (mut sol, _) = termination::graded(
            &self.problem,
            &self.settings,
            point,
            stop,
            &mut self.grade_work,
        );
        sol.polish = polish;
        sol
    }
}

impl QpMethod for Admm {
    fn problem(&self) -> &Problem {
        &self.problem
    }

    fn settings(&self) -> &Settings {
        &self.settings
    }

    /// Replaces the settings that can change between solves (tolerances, limits, α, polish,
    /// warm start, verbosity). ρ, σ and scaling are fixed at setup.
    fn update_settings(&mut self, settings: Settings) -> Result<()> {
        settings.validate()?;
        if settings.admm.sigma != self.settings.admm.sigma
            || settings.scaling != self.settings.scaling
        {
            return Err(crate::Error::setting(
                "sigma",
                "sigma and scaling are fixed at setup; create a new solver to change them",
            ));
        }
        self.settings = settings;
        Ok(())
    }

    /// New linear cost; no refactorization.
    fn update_q(&mut self, q: &[f64]) -> Result<()> {
        self.problem.set_q(q)?;
        let c = self.scaling.c;
        for (j, (qs, &qj)) in self.q.iter_mut().zip(q).enumerate() {
            *qs = c * self.scaling.d[j] * qj;
        }
        Ok(())
    }

    /// New constraint bounds; refactors only if the set of equality rows changed.
    fn update_bounds(&mut self, l: Option<&[f64]>, u: Option<&[f64]>) -> Result<()> {
        self.problem.set_constraint_bounds(l, u)?;
        self.bounds_changed()
    }

    /// New variable bounds. A variable that gains its first finite bound needs a constraint
    /// row, which redoes the setup (scaling, ordering, factorization) but keeps the iterate;
    /// any other change costs at most a numeric refactorization.
    fn update_variable_bounds(&mut self, lb: Option<&[f64]>, ub: Option<&[f64]>) -> Result<()> {
        self.problem.set_variable_bounds(lb, ub)?;
        let mut boxed = vec![false; self.problem.n()];
        self.cons.box_var.iter().for_each(|&j| boxed[j] = true);
        let pr = &self.problem;
        let new_rows = (0..pr.n()).any(|j| {
            !boxed[j]
                && (lower_bound(pr.lb()[j]).is_finite() || upper_bound(pr.ub()[j]).is_finite())
        });
        if !new_rows {
            return self.bounds_changed();
        }
        let (x, y, _) = self.unscaled_iterate();
        let primed = self.primed;
        *self = Admm::new(self.problem.clone(), self.settings.clone())?;
        if primed {
            self.warm_start(Some(&x), Some(&y))?;
        }
        Ok(())
    }

    /// New values for `P` (same shape and pattern); numeric refactorization only.
    fn update_p(&mut self, p: Matrix, triangle: Triangle) -> Result<()> {
        self.problem.set_p(p, triangle)?;
        let sparse = !self.p.is_dense();
        let mut p = internal_p(self.problem.p(), sparse);
        self.scaling.scale_p(&mut p);
        self.p = p;
        self.refactor_now()
    }

    /// New values for `A` (same shape and pattern); numeric refactorization only.
    fn update_a(&mut self, a: Matrix) -> Result<()> {
        self.problem.set_a(a)?;
        let sparse = !self.p.is_dense();
        let mut a = internal_a(self.problem.a(), sparse);
        let m = self.cons.m();
        a.scale(&self.scaling.e[..m], &self.scaling.d);
        self.cons.a = a;
        self.refactor_now()
    }

    /// Sets the starting point (unscaled). `y` holds the duals of `l ≤ Ax ≤ u`; missing parts
    /// start at zero.
    fn warm_start(&mut self, x: Option<&[f64]>, y: Option<&[f64]>) -> Result<()> {
        self.problem.check_warm_start(x, y)?;
        let (n, m) = (self.problem.n(), self.problem.m());
        if !self.primed {
            self.work.x.fill(0.0);
            self.work.y.fill(0.0);
        }
        if let Some(x) = x {
            for j in 0..n {
                self.work.x[j] = x[j] * self.scaling.d_inv[j];
            }
        }
        if let Some(y) = y {
            let c = self.scaling.c;
            for i in 0..m {
                self.work.y[i] = y[i] * self.scaling.e_inv[i] * c;
            }
        }
        self.cons.mul(&self.work.x, &mut self.work.z);
        for i in 0..self.work.z.len() {
            self.work.z[i] = self.work.z[i].clamp(self.l[i], self.u[i]);
        }
        self.primed = true;
        Ok(())
    }

    /// Runs ADMM from the current (warm or cold) start: iterate, conclude (polish and grade),
    /// report.
    fn solve(&mut self) -> Solution {
        let start = Instant::now();
        let watch = Watch::new(self.settings.time_limit);
        if !(self.settings.warm_start && self.primed) {
            self.work.x.fill(0.0);
            self.work.z.fill(0.0);
            self.work.y.fill(0.0);
        }
        let refactored = if self.stale {
            self.refactor(&watch)
        } else {
            Ok(())
        };
        let (ended, iterations) = match (refactored, self.factor_status) {
            (Err(a), _) => (Ended::Point(a.into(), false), 0),
            (Ok(()), Some(status)) => (Ended::Failed(status), 0),
            (Ok(()), None) => self.iterate(&watch),
        };
        let mut sol = self.conclude(ended, &watch);
        sol.iterations = iterations;
        sol.setup_time = self.setup_time;
        sol.solve_time = start.elapsed().as_secs_f64();
        sol.info = MethodInfo::Admm { rho: self.rho };
        self.primed = sol.status.has_solution();
        if self.settings.verbose {
            eprintln!(
                "ferroqp admm: {} after {} iterations, objective {:.6e}, residuals {:.1e} / {:.1e}, gap {:.1e}, polish {:?}, {:.1} us",
                sol.status, sol.iterations, sol.objective, sol.prim_res, sol.dual_res, sol.gap,
                sol.polish, 1e6 * (sol.setup_time + sol.solve_time)
            );
        }
        sol
    }
}

/// Iterations between ρ updates: a factorization should cost a fraction of the iterations
/// run between two of them. Deterministic (flop estimates, not timings) so that repeated
/// runs give identical results.
fn rho_interval(kkt: &Kkt, p: &Matrix, cons: &Constraints, check: usize) -> usize {
    let n = p.nrows() as f64;
    let m = cons.rows() as f64;
    let (factor, iter) = match kkt {
        Kkt::Dense(_) => (n * n * n / 3.0 + m * n * n, 2.0 * n * n + 4.0 * m * n + 1.0),
        Kkt::Sparse(k) => {
            let l = k.factor_nnz() as f64;
            let nnz = (p.values().len() + cons.a.values().len()) as f64;
            (
                l * l / (n + m).max(1.0) * 2.0 + l,
                4.0 * l + 2.0 * nnz + n + m,
            )
        }
    };
    let raw = (5.0 * factor / iter).clamp(25.0, 1000.0) as usize;
    raw.div_ceil(check) * check
}

#[cfg(test)]
mod tests;
