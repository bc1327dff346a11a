//! Primal-dual interior-point method for convex QPs, dense or sparse, in the spirit of PIQP
//! (Schwan, Jiang, Kuhn, Jones, "PIQP: A Proximal Interior-Point Quadratic Programming
//! Solver", CDC 2023): an infeasible interior-point method whose Newton systems carry the
//! proximal-method-of-multipliers regularization ([`regularization`]), so that equalities,
//! free variables and semidefinite P need no special case.
//!
//! The data are Ruiz-equilibrated as ADMM's. Each row of `Ā = [A; bound rows]` is free, an
//! equality or an inequality with a slack on each finite side ([`rows`]). Each iteration
//! factors one quasi-definite KKT matrix ([`kkt`]: sparse LDLᵀ with the AMD ordering and
//! symbolic analysis of setup, or the dense normal form) and solves it twice, for Mehrotra's
//! predictor and corrector ([`step`]), each solve refined iteratively. Every iterate is graded
//! on the unscaled problem by the shared status rule, which is also the stopping test; an
//! infeasibility certificate is sought in the iterate and the last step (the multipliers
//! grow along a certificate of primal infeasibility, the variables along an unbounded
//! direction) and accepted only as the shared checks accept it. A run stopped by a limit
//! returns the best point it met.

mod kkt;
mod regularization;
mod rows;
mod step;

use crate::constraints::Constraints;
use crate::error::Result;
use crate::matrix::{CscMatrix, Matrix};
use crate::memory;
use crate::polish::{self, guess_active, Active};
use crate::problem::{lower_bound, upper_bound};
use crate::scaling::Scaling;
use crate::termination::{self, Grade, GradeWork, Stop};
use crate::watch::Watch;
use crate::{
    Certificate, MethodInfo, PolishStatus, Problem, QpMethod, Settings, Solution, Status, Triangle,
};
use kkt::{Kkt, KktFailure, Refinement};
use regularization::{Regularization, MAX_RAISES};
use rows::{Direction, Rows};
use std::time::Instant;

/// A KKT solve is refined until its residual is below this fraction of the iterate's
/// largest (scaled) residual or μ: a step needs no more accuracy than what it reduces.
const STEP_ACCURACY: f64 = 1e-3;
/// `max_iter` when it is not set.
const DEFAULT_MAX_ITER: usize = 200;
/// The work after the iterations stop (grading the point) is far below an iteration.
const CLOSING_ITERATIONS: u32 = 0;
/// Steps shorter than this, this many times in a row, end the run (the iterate is stuck at
/// the boundary).
const STALL_STEP: f64 = 1e-8;
const STALL_COUNT: usize = 5;
/// A run whose barrier has become negligible (μ below [`NEGLIGIBLE_MU`] times its start)
/// ends when none of the primal residual, dual residual and gap has fallen below
/// [`PROGRESS_FACTOR`] times its smallest value in [`PROGRESS_WINDOW`] iterations: the
/// iterate is then at the accuracy the arithmetic allows.
const NEGLIGIBLE_MU: f64 = 1e-8;
const PROGRESS_WINDOW: usize = 10;
const PROGRESS_FACTOR: f64 = 0.9;

/// The smallest residuals and gap met, and when one of them last fell markedly.
#[derive(Clone)]
struct Progress {
    best: [f64; 3],
    at: usize,
}

impl Progress {
    fn new() -> Self {
        Self {
            best: [f64::INFINITY; 3],
            at: 0,
        }
    }

    /// Records the grade of iteration `iter`; false when the run has stopped progressing.
    fn record(&mut self, g: &Grade, iter: usize) -> bool {
        for (best, v) in self.best.iter_mut().zip([g.prim_res, g.dual_res, g.gap]) {
            if v < PROGRESS_FACTOR * *best {
                self.at = iter;
            }
            *best = best.min(v);
        }
        iter - self.at < PROGRESS_WINDOW
    }
}

/// How the iterations ended.
enum Ended {
    /// At the best point met, for this reason.
    Point(Stop),
    Certificate(Status, Certificate),
}

/// Which Newton system a factorization is for.
#[derive(Clone, Copy)]
enum System {
    /// The least-squares start.
    Start,
    /// The predictor of an iteration (the corrector reuses its factorization).
    Newton,
}

/// Work vectors, sized at setup.
#[derive(Clone)]
struct Work {
    /// `Ā x` (all rows).
    v: Vec<f64>,
    /// The variables' right-hand side, `−(Px + q + Āᵀy)`.
    r: Vec<f64>,
    px: Vec<f64>,
    aty: Vec<f64>,
    /// Row weights and targets of the Newton system.
    d: Vec<f64>,
    b: Vec<f64>,
    dir: Direction,
    refinement: Refinement,
    /// The iterate's largest (scaled) primal or dual residual.
    infeasibility: f64,
    /// The iterate in the user's units, for grading.
    xu: Vec<f64>,
    yu: Vec<f64>,
    ybox: Vec<f64>,
    /// The best point met (scaled) and its distance to the tolerances.
    best_x: Vec<f64>,
    best_y: Vec<f64>,
    best: f64,
    active: Vec<Active>,
}

impl Work {
    fn new(n: usize, m: usize, rows: usize) -> Self {
        Self {
            v: vec![0.0; rows],
            r: vec![0.0; n],
            px: vec![0.0; n],
            aty: vec![0.0; n],
            d: vec![0.0; rows],
            b: vec![0.0; rows],
            dir: Direction::new(n, rows),
            refinement: Refinement::new(n, rows),
            infeasibility: 0.0,
            xu: vec![0.0; n],
            yu: vec![0.0; m],
            ybox: vec![0.0; n],
            best_x: vec![0.0; n],
            best_y: vec![0.0; rows],
            best: f64::INFINITY,
            active: vec![Active::Inactive; rows],
        }
    }
}

/// What one run did, for [`MethodInfo::Ipm`].
#[derive(Default)]
struct Counts {
    iterations: usize,
    refinements: usize,
}

/// A set-up interior-point solver. Every update keeps the symbolic analysis: the KKT
/// matrix is refactored at every iteration anyway, so new matrix values cost nothing more.
#[derive(Clone)]
pub struct Ipm {
    problem: Problem,
    settings: Settings,
    p: Matrix,
    q: Vec<f64>,
    cons: Constraints,
    scaling: Scaling,
    rows: Rows,
    x: Vec<f64>,
    kkt: Kkt,
    reg: Regularization,
    work: Work,
    grade_work: GradeWork,
    /// Whether `x` and `rows.y` hold a point to warm-start from.
    primed: bool,
    setup_time: f64,
}

/// The internal copy of a matrix: as given, or CSC (with a fixed pattern: explicit zeros
/// kept) when the problem is sparse and it is dense; P as its upper triangle.
fn internal(m: &Matrix, sparse: bool, upper: bool) -> Matrix {
    match (m, sparse) {
        (Matrix::Dense(d), true) => Matrix::Sparse(CscMatrix::from_dense_all(d, upper)),
        _ => m.clone(),
    }
}

impl Ipm {
    /// Validates the settings, checks convexity, scales the data and analyses the KKT
    /// pattern.
    pub fn new(problem: Problem, settings: Settings) -> Result<Self> {
        settings.validate()?;
        let start = Instant::now();
        problem.check_convex()?;
        let n = problem.n();
        let sparse = !(problem.p().is_dense() && problem.a().is_dense());
        let box_var: Vec<usize> = (0..n).filter(|&j| problem.has_finite_bound(j)).collect();
        let mut p = internal(problem.p(), sparse, true);
        let mut cons = Constraints::new(internal(problem.a(), sparse, false), box_var);
        let mut q = problem.q().to_vec();
        let scaling = Scaling::equilibrate(&mut p, &mut q, &mut cons, settings.scaling);
        if !sparse {
            let bytes = memory::dense_bytes(n, n).saturating_add(memory::dense_bytes(cons.m(), n));
            memory::ensure_available(bytes, "the dense interior-point KKT matrix")?;
        }
        let kkt = Kkt::new(&p, &cons)?;
        let rows = cons.rows();
        let mut ipm = Self {
            work: Work::new(n, problem.m(), rows),
            grade_work: GradeWork::new(n, problem.m()),
            rows: Rows::new(&vec![0.0; rows], &vec![0.0; rows]),
            x: vec![0.0; n],
            reg: Regularization::new(settings.ipm.reg_min),
            problem,
            settings,
            p,
            q,
            cons,
            scaling,
            kkt,
            primed: false,
            setup_time: 0.0,
        };
        ipm.scale_bounds();
        ipm.setup_time = start.elapsed().as_secs_f64();
        Ok(ipm)
    }

    /// The rows' bounds in the scaled space.
    fn scale_bounds(&mut self) {
        let (m, rows) = (self.cons.m(), self.cons.rows());
        let pr = &self.problem;
        let e = &self.scaling.e;
        let (mut l, mut u) = (vec![0.0; rows], vec![0.0; rows]);
        for i in 0..m {
            l[i] = lower_bound(pr.l()[i]) * e[i];
            u[i] = upper_bound(pr.u()[i]) * e[i];
        }
        for (k, &j) in self.cons.box_var.iter().enumerate() {
            l[m + k] = lower_bound(pr.lb()[j]) * e[m + k];
            u[m + k] = upper_bound(pr.ub()[j]) * e[m + k];
        }
        self.rows.set_bounds(&l, &u);
    }

    /// Factors the KKT matrix of `system` at the current iterate, raising the regularization
    /// after a breakdown; leaves the system's weights and targets in `work`. `Err` holds the
    /// reason to stop: an alarm, or a breakdown that more regularization did not cure.
    fn factor(&mut self, system: System, watch: &Watch) -> std::result::Result<(), Stop> {
        for _ in 0..=MAX_RAISES {
            let w = &mut self.work;
            match system {
                System::Start => self.rows.start_system(self.reg.delta, &mut w.d, &mut w.b),
                System::Newton => {
                    self.rows
                        .newton_system(&w.v, self.reg.delta, 0.0, false, &mut w.d, &mut w.b)
                }
            }
            match self
                .kkt
                .factor(&self.p, &self.cons, self.reg.rho, &self.work.d, watch)
            {
                Ok(()) => return Ok(()),
                Err(KktFailure::Alarm(a)) => return Err(a.into()),
                Err(KktFailure::Breakdown) => self.reg.raise(),
            }
        }
        Err(Stop::Converged)
    }

    /// Solves the factored system for the right-hand side `work.r` and the targets in
    /// `work.b` into `work.dir` (`dx`, `dy`, `dv = Ā dx`, and the sides).
    fn direction(&mut self, counts: &mut Counts) {
        self.solve_kkt(counts);
        self.rows.recover(self.reg.delta, &mut self.work.dir);
    }

    /// [`Ipm::direction`] without the sides: `dx`, `dy` and `dv`.
    fn solve_kkt(&mut self, counts: &mut Counts) {
        let w = &mut self.work;
        w.dir.dx.copy_from_slice(&w.r);
        counts.refinements += self.kkt.solve(
            &self.p,
            &self.cons,
            self.reg.rho,
            &w.d,
            &w.b,
            &mut w.dir.dx,
            &mut w.dir.dy,
            (
                self.settings.ipm.refine_iter,
                STEP_ACCURACY * w.infeasibility.max(self.rows.mu()),
            ),
            &mut w.refinement,
        );
        self.cons.mul(&w.dir.dx, &mut w.dir.dv);
    }

    /// The starting point: a warm start's point with its slacks and multipliers moved off
    /// the boundary, or the least-squares point of the constraints (Mehrotra 1992).
    fn start(&mut self, watch: &Watch, counts: &mut Counts) -> std::result::Result<(), Stop> {
        self.reg = Regularization::new(self.settings.ipm.reg_min);
        let warm = self.settings.warm_start && self.primed;
        if !warm {
            self.factor(System::Start, watch)?;
            for (r, q) in self.work.r.iter_mut().zip(&self.q) {
                *r = -q;
            }
            self.solve_kkt(counts);
            self.x.copy_from_slice(&self.work.dir.dx);
            self.rows.y.copy_from_slice(&self.work.dir.dy);
        }
        // No step has been taken: no certificate candidate in the direction.
        self.work.dir.clear();
        self.cons.mul(&self.x, &mut self.work.v);
        if warm {
            self.rows.start_warm(&self.work.v);
        } else {
            self.rows.start_cold(&self.work.v);
        }
        Ok(())
    }

    /// Row values, side residuals and the variables' right-hand side at the iterate.
    fn measure(&mut self) {
        let w = &mut self.work;
        self.cons.mul(&self.x, &mut w.v);
        self.rows.residuals(&w.v);
        self.p.sym_mul_vec(&self.x, &mut w.px);
        self.cons.mul_t(&self.rows.y, &mut w.aty);
        let mut dual = 0.0f64;
        for j in 0..self.x.len() {
            w.r[j] = -(w.px[j] + self.q[j] + w.aty[j]);
            dual = dual.max(w.r[j].abs());
        }
        w.infeasibility = dual.max(self.rows.infeasibility(&w.v));
    }

    /// Writes the scaled point `(x, y)` (y over all rows) in the user's units into `work`.
    fn unscale_into(&mut self, x: &[f64], y: &[f64]) {
        let (m, sc, w) = (self.cons.m(), &self.scaling, &mut self.work);
        for j in 0..x.len() {
            w.xu[j] = sc.d[j] * x[j];
        }
        for i in 0..m {
            w.yu[i] = sc.e[i] * y[i] / sc.c;
        }
        w.ybox.fill(0.0);
        for (k, &j) in self.cons.box_var.iter().enumerate() {
            w.ybox[j] = sc.e[m + k] * y[m + k] / sc.c;
        }
    }

    /// The shared rule's grade of the iterate, which becomes the best point when it is the
    /// closest to the tolerances so far.
    fn grade(&mut self) -> Option<Grade> {
        let (x, y) = (
            std::mem::take(&mut self.x),
            std::mem::take(&mut self.rows.y),
        );
        let grade = self.grade_point(&x, &y);
        (self.x, self.rows.y) = (x, y);
        grade
    }

    /// The shared rule's grade of the scaled point `(x, y)`, kept as the best point when it
    /// is the closest to the tolerances so far.
    fn grade_point(&mut self, x: &[f64], y: &[f64]) -> Option<Grade> {
        self.unscale_into(x, y);
        let w = &mut self.work;
        let grade = Grade::of(&self.problem, (&w.xu, &w.yu, &w.ybox), &mut self.grade_work);
        if let Some(g) = &grade {
            let distance = g.distance(&self.settings);
            if distance < w.best {
                w.best = distance;
                w.best_x.copy_from_slice(x);
                w.best_y.copy_from_slice(y);
            }
        }
        grade
    }

    /// Polishes the best point on its active set (a row is active where its multiplier
    /// outweighs its slack): the equality-constrained QP there, solved without the barrier's
    /// weights, whose spread limits the accuracy of the last iterations. The polished point
    /// replaces the best one when the shared rule grades it closer to the tolerances.
    fn try_polish(&mut self, watch: &Watch) -> PolishStatus {
        let (x, y) = (self.work.best_x.clone(), self.work.best_y.clone());
        self.cons.mul(&x, &mut self.work.v);
        guess_active(
            &self.work.v,
            &y,
            &self.rows.l,
            &self.rows.u,
            &mut self.work.active,
        );
        let s = &self.settings;
        let before = self.work.best;
        let polished = polish::polish(
            &self.p,
            &self.q,
            &self.cons,
            &self.rows.l,
            &self.rows.u,
            &self.work.active,
            (&x, &y),
            s.delta,
            s.polish_refine_iter,
            None,
            watch,
        );
        match polished {
            Some(pol) => {
                self.grade_point(&pol.x, &pol.y);
                if self.work.best < before {
                    PolishStatus::Succeeded
                } else {
                    PolishStatus::Failed
                }
            }
            None => PolishStatus::Failed,
        }
    }

    /// An infeasibility certificate from the iterate or the last step: the multipliers for
    /// primal infeasibility while the primal residual misses its tolerance, the variables for
    /// dual infeasibility while the dual residual does (both checked by the shared rule).
    fn certificate(&mut self, g: &Grade) -> Option<(Status, Certificate)> {
        let s = &self.settings;
        let x_scale: f64 = self.work.xu.iter().map(|v| v.abs()).sum();
        if g.prim_res > g.eps_prim(s) {
            for y in [self.rows.y.clone(), self.work.dir.dy.clone()] {
                let (m, sc) = (self.cons.m(), &self.scaling);
                let yu: Vec<f64> = (0..m).map(|i| sc.e[i] * y[i]).collect();
                let mut ybox = vec![0.0; self.x.len()];
                for (k, &j) in self.cons.box_var.iter().enumerate() {
                    ybox[j] = sc.e[m + k] * y[m + k];
                }
                if let Some(c) =
                    termination::primal_certificate(&self.problem, yu, ybox, s, x_scale)
                {
                    return Some((Status::PrimalInfeasible, c));
                }
            }
        }
        if g.dual_res > g.eps_dual(s) {
            let x_norm = self.work.xu.iter().fold(0.0f64, |a, v| a.max(v.abs()));
            for x in [&self.x, &self.work.dir.dx] {
                let dx = x.iter().zip(&self.scaling.d).map(|(v, d)| v * d).collect();
                if let Some(c) = termination::dual_certificate(&self.problem, dx, x_norm, s) {
                    return Some((Status::DualInfeasible, c));
                }
            }
        }
        None
    }

    /// One predictor–corrector iteration from the measured iterate; returns the step taken.
    fn newton_step(
        &mut self,
        watch: &Watch,
        counts: &mut Counts,
    ) -> std::result::Result<f64, Stop> {
        let mu = self.rows.mu();
        self.factor(System::Newton, watch)?;
        self.direction(counts);
        let affine = step::step_length(&self.rows, &self.work.dir, 1.0);
        let mu_affine = self.rows.mu_after(&self.work.dir, affine);
        let sigma = step::centering(mu, mu_affine);
        let w = &mut self.work;
        self.rows
            .newton_system(&w.v, self.reg.delta, sigma * mu, true, &mut w.d, &mut w.b);
        self.direction(counts);
        let alpha = step::step_length(&self.rows, &self.work.dir, self.settings.ipm.step_fraction);
        for (x, dx) in self.x.iter_mut().zip(&self.work.dir.dx) {
            *x += alpha * dx;
        }
        self.rows.advance(&self.work.dir, alpha);
        self.reg.follow(mu, self.rows.mu());
        Ok(alpha)
    }

    /// Iterations from the starting point until the shared rule grades the iterate solved, a
    /// certificate is accepted, or a limit or a stall stops them.
    fn iterate(&mut self, watch: &Watch, counts: &mut Counts) -> Ended {
        let s = self.settings.clone();
        let max_iter = s.max_iter_or(DEFAULT_MAX_ITER);
        let mut short_steps = 0;
        let mut progress = Progress::new();
        let mu_start = self.rows.mu();
        loop {
            // Before grading: at n = 3000 grading a point is 20 ms, longer than a short limit.
            if let Some(a) = watch.alarm_paced(counts.iterations, CLOSING_ITERATIONS) {
                return Ended::Point(a.into());
            }
            self.measure();
            let Some(g) = self.grade() else {
                return Ended::Point(Stop::Converged);
            };
            if s.verbose {
                eprintln!(
                    "ferroqp ipm {:4}  prim {:9.2e}  dual {:9.2e}  gap {:9.2e}  mu {:9.2e}  rho {:8.1e}  delta {:8.1e}",
                    counts.iterations, g.prim_res, g.dual_res, g.gap, self.rows.mu(), self.reg.rho, self.reg.delta
                );
            }
            if g.solved(&s) {
                return Ended::Point(Stop::Converged);
            }
            if let Some((status, cert)) = self.certificate(&g) {
                return Ended::Certificate(status, cert);
            }
            if counts.iterations >= max_iter {
                return Ended::Point(Stop::IterationLimit);
            }
            if !progress.record(&g, counts.iterations) && self.rows.mu() <= NEGLIGIBLE_MU * mu_start
            {
                return Ended::Point(Stop::Converged);
            }
            match self.newton_step(watch, counts) {
                Ok(alpha) => {
                    short_steps = if alpha < STALL_STEP {
                        short_steps + 1
                    } else {
                        0
                    };
                    if short_steps >= STALL_COUNT {
                        return Ended::Point(Stop::Converged);
                    }
                }
                Err(stop) => return Ended::Point(stop),
            }
            counts.iterations += 1;
        }
    }

    /// The solution of a finished run: the certificate, or the best point, polished first
    /// unless the run was stopped by the clock or an interrupt (a converged point too: at
    /// loose tolerances the iterations stop far from the solution, and the polished point
    /// on their active set is usually exact), and graded.
    fn conclude(&mut self, ended: Ended, watch: &Watch) -> Solution {
        let stop = match ended {
            Ended::Certificate(status, cert) => {
                return termination::without_point(&self.problem, status, Some(cert))
            }
            Ended::Point(stop) => stop,
        };
        let polish = if self.settings.polish
            && self.work.best.is_finite()
            && matches!(stop, Stop::Converged | Stop::IterationLimit)
        {
            self.try_polish(watch)
        } else {
            PolishStatus::NotRun
        };
        if !self.work.best.is_finite() {
            let status = match stop {
                Stop::Interrupted => Status::Interrupted,
                Stop::TimeLimit => Status::TimeLimit,
                Stop::IterationLimit => Status::MaxIterations,
                Stop::Converged => Status::NumericalError,
            };
            let mut sol = termination::without_point(&self.problem, status, None);
            if status == Status::NumericalError {
                sol.message = Some("the iterates were not finite (data of extreme scale?)".into());
            }
            return sol;
        }
        let (bx, by) = (
            std::mem::take(&mut self.work.best_x),
            std::mem::take(&mut self.work.best_y),
        );
        self.unscale_into(&bx, &by);
        (self.work.best_x, self.work.best_y) = (bx, by);
        let point = (
            self.work.xu.clone(),
            self.work.yu.clone(),
            self.work.ybox.clone(),
        );
        let mut sol = termination::graded(
            &self.problem,
            &self.settings,
            point,
            stop,
            &mut self.grade_work,
        )
        .0;
        sol.polish = polish;
        sol
    }
}

impl QpMethod for Ipm {
    fn problem(&self) -> &Problem {
        &self.problem
    }

    fn settings(&self) -> &Settings {
        &self.settings
    }

    /// Replaces the settings; the scaling is fixed at setup.
    fn update_settings(&mut self, settings: Settings) -> Result<()> {
        settings.validate()?;
        if settings.scaling != self.settings.scaling {
            return Err(crate::Error::setting(
                "scaling",
                "scaling is fixed at setup; create a new solver to change it",
            ));
        }
        self.settings = settings;
        Ok(())
    }

    fn update_q(&mut self, q: &[f64]) -> Result<()> {
        self.problem.set_q(q)?;
        let sc = &self.scaling;
        for (j, (qs, &qj)) in self.q.iter_mut().zip(q).enumerate() {
            *qs = sc.c * sc.d[j] * qj;
        }
        Ok(())
    }

    fn update_bounds(&mut self, l: Option<&[f64]>, u: Option<&[f64]>) -> Result<()> {
        self.problem.set_constraint_bounds(l, u)?;
        self.scale_bounds();
        Ok(())
    }

    /// New variable bounds. A variable that gains its first finite bound needs a bound row,
    /// which redoes the setup (keeping a warm start's point).
    fn update_variable_bounds(&mut self, lb: Option<&[f64]>, ub: Option<&[f64]>) -> Result<()> {
        self.problem.set_variable_bounds(lb, ub)?;
        let mut boxed = vec![false; self.problem.n()];
        self.cons.box_var.iter().for_each(|&j| boxed[j] = true);
        let pr = &self.problem;
        if (0..pr.n()).all(|j| boxed[j] || !pr.has_finite_bound(j)) {
            self.scale_bounds();
            return Ok(());
        }
        let (x, y) = (self.x.clone(), self.rows.y.clone());
        self.unscale_into(&x, &y);
        let (xu, yu, primed) = (self.work.xu.clone(), self.work.yu.clone(), self.primed);
        *self = Ipm::new(self.problem.clone(), self.settings.clone())?;
        if primed {
            self.warm_start(Some(&xu), Some(&yu))?;
        }
        Ok(())
    }

    /// New values for `P` (same pattern): scaled into place, no new symbolic analysis.
    fn update_p(&mut self, p: Matrix, triangle: Triangle) -> Result<()> {
        self.problem.set_p(p, triangle)?;
        let mut p = internal(self.problem.p(), !self.p.is_dense(), true);
        self.scaling.scale_p(&mut p);
        self.p = p;
        Ok(())
    }

    /// New values for `A` (same pattern): scaled into place, no new symbolic analysis.
    fn update_a(&mut self, a: Matrix) -> Result<()> {
        self.problem.set_a(a)?;
        let mut a = internal(self.problem.a(), !self.p.is_dense(), false);
        let m = self.cons.m();
        a.scale(&self.scaling.e[..m], &self.scaling.d);
        self.cons.a = a;
        Ok(())
    }

    /// A starting point (unscaled) for the next solve when `warm_start` is set: its slacks
    /// and multipliers are moved off the boundary by a small margin. `y` holds the duals of
    /// `l ≤ Ax ≤ u`; missing parts start at zero.
    fn warm_start(&mut self, x: Option<&[f64]>, y: Option<&[f64]>) -> Result<()> {
        self.problem.check_warm_start(x, y)?;
        if !self.primed {
            self.x.fill(0.0);
            self.rows.y.fill(0.0);
        }
        let sc = &self.scaling;
        if let Some(x) = x {
            for (j, v) in x.iter().enumerate() {
                self.x[j] = v * sc.d_inv[j];
            }
        }
        if let Some(y) = y {
            for (i, v) in y.iter().enumerate() {
                self.rows.y[i] = v * sc.e_inv[i] * sc.c;
            }
        }
        self.primed = true;
        Ok(())
    }

    /// Runs the method: start, iterate (factor, predict, correct, step, grade), conclude.
    fn solve(&mut self) -> Solution {
        let start = Instant::now();
        let watch = Watch::new(self.settings.time_limit);
        let mut counts = Counts::default();
        self.work.best = f64::INFINITY;
        let ended = match self.start(&watch, &mut counts) {
            Ok(()) => self.iterate(&watch, &mut counts),
            Err(stop) => Ended::Point(stop),
        };
        let mut sol = self.conclude(ended, &watch);
        sol.iterations = counts.iterations;
        sol.setup_time = self.setup_time;
        sol.solve_time = start.elapsed().as_secs_f64();
        sol.info = MethodInfo::Ipm {
            mu: self.rows.mu() / self.scaling.c,
            rho: self.reg.rho,
            delta: self.reg.delta,
            refinement_steps: counts.refinements,
            factor_nnz: self.kkt.factor_nnz(),
        };
        self.primed = sol.status.has_solution();
        if self.primed {
            // The next warm start begins at the point returned.
            self.x.copy_from_slice(&self.work.best_x);
            self.rows.y.copy_from_slice(&self.work.best_y);
        }
        if self.settings.verbose {
            eprintln!(
                "ferroqp ipm: {} after {} iterations, objective {:.6e}, residuals {:.1e} / {:.1e}, gap {:.1e}, {:.1} us",
                sol.status, sol.iterations, sol.objective, sol.prim_res, sol.dual_res, sol.gap,
                1e6 * (sol.setup_time + sol.solve_time)
            );
        }
        sol
    }
}

#[cfg(test)]
mod tests;
