//! GPAD: accelerated dual gradient projection (Patrinos & Bemporad, "An accelerated dual
//! gradient-projection algorithm for embedded linear model predictive control", IEEE TAC
//! 2014) for dense, strictly convex QPs.
//!
//! P ≻ 0 is factored once, `P = L Lᵀ`; sparse input is converted to dense. The equality rows
//! of A (l = u), `Ex = e`, are eliminated exactly (see [`equality`]): the Lagrangian is
//! minimized over the affine set `Ex = e`, which keeps them out of the dual. Every other row
//! of `l ≤ Ax ≤ u` with a finite side and every finite variable bound is dualized with one
//! signed multiplier, so the dual is `min F(y) = ½‖v(y)‖² + λ(y)ᵀe + σ(y)`, v = Lᵀx(y), σ the
//! support function of the bounds, and the projected gradient step is a clamp. The primal
//! point reported is x(y), the Lagrangian minimizer on `Ex = e`, and λ(y) the equality
//! multipliers from stationarity, so the dual residual is zero up to rounding; a solve stops
//! when the primal violation and the duality gap at (x(y), y) are within tolerance. A
//! numerically rank-deficient E (redundant or inconsistent equalities) cannot be eliminated:
//! its rows are then dualized with free multipliers, which finds redundant rows' solution and
//! reports inconsistent ones as primal infeasible, but gives no iteration bound.
//!
//! Per iteration the method needs only `r(y) = G x(y)` at the new iterate: r is affine in y,
//! so r at the extrapolated point, the dual objective (for the adaptive restart) and the
//! descent check (which keeps the iteration bound honest) come from vector combinations.
//! An indefinite P is rejected like every method does (`InvalidProblem` naming P); a
//! semidefinite one gives the status `NonConvex` with a message pointing to the methods that
//! handle it.

mod bound;
mod equality;
mod operator;

use crate::error::{Error, Result};
use crate::linalg::{DenseCholesky, FactorError};
use crate::matrix::Matrix;
use crate::memory;
use crate::problem::{lower_bound, upper_bound};
use crate::termination::{self, Grade, GradeWork, Stop};
use crate::watch::Watch;
use crate::{Certificate, MethodInfo, Problem, QpMethod, Settings, Solution, Status, Triangle};
use bound::BoundData;
use equality::Equalities;
use operator::{DualOp, Rows};
use std::time::Instant;

/// Iterates and workspace, sized at setup.
#[derive(Clone)]
struct Work {
    y: Vec<f64>,
    yp: Vec<f64>,
    ry: Vec<f64>,
    rp: Vec<f64>,
    w: Vec<f64>,
    rw: Vec<f64>,
    yn: Vec<f64>,
    rn: Vec<f64>,
    ax: Vec<f64>,
    x: Vec<f64>,
    /// y at the previous infeasibility check.
    yc: Vec<f64>,
}

impl Work {
    fn new(n: usize, m: usize, mg: usize) -> Self {
        let v = || vec![0.0; mg];
        Self {
            y: v(),
            yp: v(),
            ry: v(),
            rp: v(),
            w: v(),
            rw: v(),
            yn: v(),
            rn: v(),
            ax: vec![0.0; m],
            x: vec![0.0; n],
            yc: v(),
        }
    }
}

/// How GPAD's iterations ended.
enum Ended {
    /// At the current dual iterate, for this reason.
    Point(Stop),
    Certificate(Certificate),
    /// The iterates became non-finite.
    Breakdown,
}

/// Termination quantities at one dual iterate, in the user's units.
#[derive(Debug, Clone, Copy)]
struct Check {
    prim: f64,
    eps_prim: f64,
    gap: f64,
    eps_gap: f64,
    /// Dual objective F (to minimize).
    dual_obj: f64,
}

impl Check {
    fn converged(&self) -> bool {
        self.prim <= self.eps_prim && self.gap <= self.eps_gap
    }
}

/// A set-up GPAD solver. Vector updates (q, bounds) cost one solve with P; matrix updates
/// redo the setup.
#[derive(Clone)]
pub struct Gpad {
    problem: Problem,
    settings: Settings,
    chol: DenseCholesky,
    /// Why the method cannot run on this P (status and message), if it cannot.
    failure: Option<(Status, String)>,
    /// How the rows of the problem were classified (a change means a new setup).
    sets: RowSets,
    eq: Equalities,
    rows: Rows,
    op: DualOp,
    /// Scaled bounds of the dual rows.
    lo: Vec<f64>,
    hi: Vec<f64>,
    /// With x_eq the minimizer of ½xᵀPx + qᵀx on Ex = e (−P⁻¹q without equalities) and x₀ the
    /// P-norm-smallest x on Ex = e (0 without equalities): d̂ = −Ĝx_eq, g₀ = Ĝx₀,
    /// p₀ = x_eqᵀPx_eq, q₀ = qᵀx_eq. Then r(y) = −(Ĥy + d̂),
    /// x(y)ᵀPx(y) = −yᵀr + (d̂ + 2g₀)ᵀy + p₀ and qᵀx(y) = q₀ − (d̂ + g₀)ᵀy.
    dhat: Vec<f64>,
    g0: Vec<f64>,
    p0: f64,
    q0: f64,
    /// The objective at x₀; x₀ and x_eq are the Slater-point candidates of the bound.
    v0: f64,
    lipschitz: f64,
    /// Ŷ from a phase-1 Slater point for the current data (see [`Gpad::find_slater`]):
    /// `None` until `iteration_bound` searches, infinite when the search found none.
    slater_norm: Option<f64>,
    work: Work,
    grade_work: GradeWork,
    primed: bool,
    setup_time: f64,
}

/// Equality rows of A (finite l = u), other rows of A with a finite side, and variables with
/// a finite bound.
#[derive(Clone, Default, PartialEq)]
struct RowSets {
    eq: Vec<usize>,
    ineq: Vec<usize>,
    boxed: Vec<usize>,
}

fn dual_rows(problem: &Problem) -> RowSets {
    let finite = |lo: f64, hi: f64| lower_bound(lo).is_finite() || upper_bound(hi).is_finite();
    let (l, u) = (problem.l(), problem.u());
    let (eq, ineq) = (0..problem.m())
        .filter(|&i| finite(l[i], u[i]))
        .partition(|&i| l[i] == u[i]);
    let boxed = (0..problem.n())
        .filter(|&j| finite(problem.lb()[j], problem.ub()[j]))
        .collect();
    RowSets { eq, ineq, boxed }
}

/// `max_iter` when it is not set.
const DEFAULT_MAX_ITER: usize = 4000;
/// The work after the iterations stop (the primal point and its grading, five products),
/// in iterations of two products each.
const CLOSING_ITERATIONS: u32 = 3;

/// Bytes the dense data of GPAD need for `n` variables and `rows` dualized rows: the factor
/// of P, `G L⁻ᵀ` and, when it is the smaller form, the dual Hessian.
fn dense_bytes(n: usize, rows: usize) -> usize {
    let hessian = if rows <= 2 * n {
        memory::dense_bytes(rows, rows)
    } else {
        0
    };
    memory::dense_bytes(n, n)
        .saturating_add(memory::dense_bytes(n, rows))
        .saturating_add(hessian)
}

/// The phase-1 search for a Slater point stops a shrunk solve after this many iterations
/// without a 1 % gain in its bound value.
const STALL: usize = 200;

/// A Cholesky pivot below this times max diag(P) means P is numerically singular.
const PIVOT_TOL: f64 = 1e-12;

/// Why P could not be used.
enum Unusable {
    /// Indefinite: invalid input, as for every method.
    NotConvex(Error),
    /// Semidefinite: a status, since another method handles it.
    Semidefinite(String),
}

/// Factors P (as dense).
fn factor_p(problem: &Problem, chol: &mut DenseCholesky) -> std::result::Result<(), Unusable> {
    let n = problem.n();
    {
        let mut m = chol.matrix_mut();
        match problem.p() {
            Matrix::Dense(d) => {
                for i in 0..n {
                    for j in 0..=i {
                        m[(i, j)] = d.get(i, j);
                    }
                }
            }
            Matrix::Sparse(s) => {
                for i in 0..n {
                    for j in 0..=i {
                        m[(i, j)] = 0.0;
                    }
                }
                // Upper triangle stored: (i, j) with i ≤ j goes to (j, i).
                for j in 0..n {
                    for (i, v) in s.col(j) {
                        m[(j, i)] = v;
                    }
                }
            }
        }
    }
    let max_diag = (0..n)
        .map(|i| chol.matrix_mut()[(i, i)])
        .fold(0.0f64, f64::max);
    let semidefinite =
        "P is not positive definite; GPAD needs P ≻ 0: use method \"admm\" or \"nnls\"";
    match chol.factor(&Watch::untimed()) {
        Ok(()) => {}
        Err(FactorError::Alarm(_)) => return Err(Unusable::NotConvex(Error::Interrupted)),
        Err(FactorError::NotPositiveDefinite) => {
            return Err(match problem.check_convex() {
                Ok(()) => Unusable::Semidefinite(semidefinite.to_string()),
                Err(e) => Unusable::NotConvex(e),
            })
        }
    }
    let l = chol.l();
    let min_pivot = (0..n)
        .map(|i| l[(i, i)] * l[(i, i)])
        .fold(f64::INFINITY, f64::min);
    if n > 0 && min_pivot < PIVOT_TOL * max_diag.max(f64::MIN_POSITIVE) {
        return Err(Unusable::Semidefinite(semidefinite.to_string()));
    }
    Ok(())
}

impl Gpad {
    /// Validates the settings, factors P and builds the dual operator. An indefinite P is
    /// invalid input (as for every method); a semidefinite one is not an error: `solve()`
    /// then returns `NonConvex` with a message pointing to the methods that handle it.
    pub fn new(problem: Problem, settings: Settings) -> Result<Self> {
        settings.validate()?;
        let start = Instant::now();
        let (n, m) = (problem.n(), problem.m());
        let rows = m + (0..n).filter(|&j| problem.has_finite_bound(j)).count();
        memory::ensure_available(dense_bytes(n, rows), "the dense GPAD data").map_err(
            |e| match e {
                Error::OutOfMemory { what, bytes, .. } => Error::OutOfMemory {
                    what,
                    bytes,
                    hint: "; GPAD is dense: use admm for large sparse problems",
                },
                e => e,
            },
        )?;
        let mut chol = DenseCholesky::new(n);
        let failure = match factor_p(&problem, &mut chol) {
            Ok(()) => None,
            Err(Unusable::NotConvex(e)) => return Err(e),
            Err(Unusable::Semidefinite(msg)) => Some((Status::NonConvex, msg)),
        };
        let sets = if failure.is_none() {
            dual_rows(&problem)
        } else {
            RowSets::default()
        };
        let (eq, a_rows) = match Equalities::new(&chol, problem.a(), sets.eq.clone()) {
            Some(eq) => (eq, sets.ineq.clone()),
            None => {
                let mut all = [sets.eq.clone(), sets.ineq.clone()].concat();
                all.sort_unstable();
                (Equalities::none(n), all)
            }
        };
        let (rows, op) = DualOp::new(
            &chol,
            problem.a(),
            a_rows,
            sets.boxed.clone(),
            &eq,
            &settings.gpad,
            &Watch::untimed(),
        )
        .map_err(|_| Error::Interrupted)?;
        let mg = rows.len();
        let mut solver = Self {
            work: Work::new(n, m, mg),
            grade_work: GradeWork::new(n, m),
            lo: vec![0.0; mg],
            hi: vec![0.0; mg],
            dhat: vec![0.0; mg],
            g0: vec![0.0; mg],
            p0: 0.0,
            q0: 0.0,
            v0: 0.0,
            lipschitz: 1.0,
            slater_norm: None,
            problem,
            settings,
            chol,
            failure,
            sets,
            eq,
            rows,
            op,
            primed: false,
            setup_time: 0.0,
        };
        if solver.failure.is_none() {
            solver.scale_bounds();
            solver.set_linear_term();
            solver.set_lipschitz();
        }
        solver.setup_time = start.elapsed().as_secs_f64();
        Ok(solver)
    }

    fn scale_bounds(&mut self) {
        self.slater_norm = None;
        let pr = &self.problem;
        let m = self.rows.a_rows.len();
        for (k, &i) in self.rows.a_rows.iter().enumerate() {
            let e = self.rows.e[k];
            self.lo[k] = e * lower_bound(pr.l()[i]);
            self.hi[k] = e * upper_bound(pr.u()[i]);
        }
        for (k, &j) in self.rows.box_vars.iter().enumerate() {
            let e = self.rows.e[m + k];
            self.lo[m + k] = e * lower_bound(pr.lb()[j]);
            self.hi[m + k] = e * upper_bound(pr.ub()[j]);
        }
    }

    /// `out = Ĝ x`, with `ax` (length m) as scratch.
    fn g_mul(&self, x: &[f64], ax: &mut [f64], out: &mut [f64]) {
        self.problem.a().mul_vec(x, ax);
        let m = self.rows.a_rows.len();
        for (k, &i) in self.rows.a_rows.iter().enumerate() {
            out[k] = self.rows.e[k] * ax[i];
        }
        for (k, &j) in self.rows.box_vars.iter().enumerate() {
            out[m + k] = self.rows.e[m + k] * x[j];
        }
    }

    /// d̂, g₀, p₀, q₀ and V(x₀) after a change of q or of the equalities' right-hand side.
    fn set_linear_term(&mut self) {
        let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| x * y).sum::<f64>();
        self.slater_norm = None;
        self.eq.set_rhs(self.problem.l());
        let (mut d, mut ax) = (
            std::mem::take(&mut self.dhat),
            std::mem::take(&mut self.work.ax),
        );
        let mut x = self.problem.q().to_vec();
        self.chol.solve_l(&mut x);
        self.eq.minimizer(&mut x);
        self.p0 = dot(&x, &x);
        self.chol.solve_lt(&mut x);
        self.q0 = dot(&x, self.problem.q());
        self.g_mul(&x, &mut ax, &mut d);
        d.iter_mut().for_each(|v| *v = -*v);
        self.dhat = d;
        if self.eq.len() > 0 {
            let mut g0 = std::mem::take(&mut self.g0);
            x.fill(0.0);
            self.eq.minimizer(&mut x);
            let xpx = dot(&x, &x);
            self.chol.solve_lt(&mut x);
            self.v0 = 0.5 * xpx + dot(&x, self.problem.q());
            self.g_mul(&x, &mut ax, &mut g0);
            self.g0 = g0;
        }
        self.work.ax = ax;
    }

    fn set_lipschitz(&mut self) {
        let trace: f64 = self
            .rows
            .norm
            .iter()
            .zip(&self.rows.e)
            .map(|(r, e)| (r * e) * (r * e))
            .sum();
        let (op, chol) = (&mut self.op, &mut self.chol);
        self.lipschitz = bound::lipschitz(self.rows.len(), trace, |v, w| op.mul(chol, v, w));
    }

    /// `r = Ĝ x(y) = −(Ĥy + d̂)`.
    fn residual_map(&mut self, y: &[f64], r: &mut [f64]) {
        self.op.mul(&mut self.chol, y, r);
        for (ri, d) in r.iter_mut().zip(&self.dhat) {
            *ri = -*ri - d;
        }
    }

    /// Primal violation, gap and dual objective at (x(y), y), from y and r = r(y).
    fn check(&self, y: &[f64], r: &[f64]) -> Check {
        let (mut prim, mut r_n) = (0.0f64, 0.0f64);
        let (mut support, mut yr, mut dy, mut gy) = (0.0, 0.0, 0.0, 0.0);
        for k in 0..y.len() {
            let e_inv = 1.0 / self.rows.e[k];
            let (lo, hi, ri, yk) = (self.lo[k], self.hi[k], r[k], y[k]);
            prim = prim.max((lo - ri).max(ri - hi).max(0.0) * e_inv);
            r_n = r_n.max(ri.abs() * e_inv);
            if yk > 0.0 {
                support += hi * yk;
            } else if yk < 0.0 {
                support += lo * yk;
            }
            yr += yk * ri;
            dy += self.dhat[k] * yk;
            gy += self.g0[k] * yk;
        }
        let xpx = -yr + dy + 2.0 * gy + self.p0;
        let qx = self.q0 - dy - gy;
        let s = &self.settings;
        Check {
            prim,
            eps_prim: s.eps_abs + s.eps_rel * r_n,
            gap: (support - yr).abs(),
            eps_gap: s.eps_abs + s.eps_rel * xpx.abs().max(qx.abs()).max(support.abs()),
            // F up to a constant: ½yᵀĤy + d̂ᵀy + σ(y).
            dual_obj: 0.5 * (-yr + dy + self.p0) + support,
        }
    }

    /// Primal infeasibility from the dual progress δ = y − y_c since the last check (a span
    /// of iterations averages out the oscillation of the accelerated steps). An infeasible
    /// primal makes the dual unbounded, and the iterates then run off along a direction d with
    /// Gᵀd = Eᵀμ and support σ(d) − eᵀμ < 0 (Farkas; μ = 0 without equalities). Costs one
    /// application of the dual Hessian H per check. Returns the certificate in the user's
    /// units (−μ on the equality rows) when δᵀHδ = ‖M̃ᵀδ‖² ≤ ε²L‖δ‖² and
    /// σ(δ) − eᵀμ < −ε‖δ‖∞, where eᵀμ = g₀ᵀδ.
    fn primal_infeasibility(&mut self, eps: f64) -> Option<Certificate> {
        // δ projected onto the polar of the bounds' recession cone (as OSQP does): a row with
        // no upper side cannot push δ up, one with no lower side cannot push it down. The
        // scratch pair (w, rw) is free between steps.
        let (mut d, mut hd) = (
            std::mem::take(&mut self.work.w),
            std::mem::take(&mut self.work.rw),
        );
        let (mut sq, mut support, mut norm) = (0.0, 0.0, 0.0f64);
        for k in 0..d.len() {
            let mut dk = self.work.y[k] - self.work.yc[k];
            if self.hi[k] == f64::INFINITY {
                dk = dk.min(0.0);
            }
            if self.lo[k] == f64::NEG_INFINITY {
                dk = dk.max(0.0);
            }
            d[k] = dk;
            sq += dk * dk;
            // In the user's units σ and the ∞-norm scale with the row factor e.
            norm = norm.max((self.rows.e[k] * dk).abs());
            if dk > 0.0 {
                support += self.hi[k] * dk;
            } else if dk < 0.0 {
                support += self.lo[k] * dk;
            }
            support -= self.g0[k] * dk;
        }
        self.op.mul(&mut self.chol, &d, &mut hd);
        let curv: f64 = d.iter().zip(&hd).map(|(a, b)| a * b).sum();
        // ‖M̃ᵀδ‖ ≤ ε‖M̃ᵀ‖‖δ‖ (‖M̃ᵀ‖² ≤ L): Gᵀδ ≈ 0 relative to the data, as OSQP asks of
        // ‖Aᵀδ‖. With ε in place of ε² a direction of 0.3 % relative curvature passed, and
        // feasible problems whose duals converge slowly were reported infeasible.
        let flat = curv <= eps * eps * self.lipschitz * sq;
        let cert = if norm == 0.0 || !flat || support >= -eps * norm {
            None
        } else {
            let (n, m) = (self.problem.n(), self.problem.m());
            let (mut y, mut y_box) = (vec![0.0; m], vec![0.0; n]);
            let ma = self.rows.a_rows.len();
            for (k, &i) in self.rows.a_rows.iter().enumerate() {
                y[i] = self.rows.e[k] * d[k] / norm;
            }
            for (k, &j) in self.rows.box_vars.iter().enumerate() {
                y_box[j] = self.rows.e[ma + k] * d[ma + k] / norm;
            }
            if self.eq.len() > 0 {
                let mut s = vec![0.0; n];
                self.problem.a().mul_t_vec(&y, &mut s);
                s.iter_mut().zip(&y_box).for_each(|(a, b)| *a += b);
                self.chol.solve_l(&mut s);
                let mut mu = vec![0.0; self.eq.len()];
                self.eq.coefficients(&s, &mut mu);
                for (&i, mu) in self.eq.rows.iter().zip(&mu) {
                    y[i] = -mu;
                }
            }
            termination::primal_certificate(&self.problem, y, y_box, &self.settings, 0.0)
        };
        self.work.w = d;
        self.work.rw = hd;
        cert
    }

    /// Projects y onto the dual domain: no multiplier on an infinite side.
    fn project_dual(&mut self) {
        let w = &mut self.work;
        for k in 0..w.y.len() {
            if self.hi[k] == f64::INFINITY {
                w.y[k] = w.y[k].min(0.0);
            }
            if self.lo[k] == f64::NEG_INFINITY {
                w.y[k] = w.y[k].max(0.0);
            }
        }
    }

    /// Data of the iteration bound for the start the next solve uses; `None` without a
    /// Slater point: neither x₀ nor x_eq (on Ex = e) strictly inside every dualized row nor
    /// a point from the phase-1 search (if `iteration_bound` ran it for the current data),
    /// which is always the case with equality rows that could not be eliminated.
    fn bound_data(&self) -> Option<BoundData> {
        if self.failure.is_some() {
            return None;
        }
        let mg = self.rows.len();
        if mg == 0 {
            return Some(BoundData {
                lipschitz: self.lipschitz,
                radius: 0.0,
                dual_norm: 0.0,
                row_norm: 0.0,
            });
        }
        // V(x_eq) ≤ V*, since x_eq minimizes without the inequalities.
        let v_lower = 0.5 * self.p0 + self.q0;
        let mut best = f64::INFINITY;
        let cands = [(&self.g0, self.v0, 1.0), (&self.dhat, v_lower, -1.0)];
        for (r, v, sign) in cands {
            let margin = (0..mg)
                .map(|k| (self.hi[k] - sign * r[k]).min(sign * r[k] - self.lo[k]))
                .fold(f64::INFINITY, f64::min);
            if margin > 0.0 {
                best = best.min((v - v_lower).max(0.0) / margin);
            }
        }
        if let Some(norm) = self.slater_norm {
            best = best.min(norm);
        }
        if !best.is_finite() {
            return None;
        }
        let start = if self.settings.warm_start && self.primed {
            self.work.y.iter().map(|v| v * v).sum::<f64>().sqrt()
        } else {
            0.0
        };
        Some(BoundData {
            lipschitz: self.lipschitz,
            radius: start + best,
            dual_norm: best,
            row_norm: self.rows.norm.iter().fold(0.0, |a: f64, &b| a.max(b)),
        })
    }

    /// Phase 1 of the bound: searches a Slater point z̄ (on Ex = e, strictly inside every
    /// dualized row) with a small `(V(z̄) − V_eq)/γ̂`, γ̂ its smallest margin in scaled units,
    /// and returns that value, a bound on ‖ŷ*‖₁ (see [`bound`], point 4), or `None`.
    ///
    /// GPAD itself runs on the problem with every row shrunk by γ in scaled units, for a few
    /// γ (fractions of the narrowest two-sided row's half-width): its iterates x(y) lie on
    /// Ex = e by construction, so each one whose residual is strictly inside the original
    /// rows is a Slater point, and the best one seen is kept. The shrunk solves need not
    /// converge (nor be feasible): the point kept is recomputed from its dual, and its
    /// margins and objective evaluated from the data, so the value returned does not depend
    /// on the accuracy of the search. Runs on scratch state: the start of the next solve is
    /// kept.
    fn find_slater(&mut self) -> Option<f64> {
        let mg = self.rows.len();
        if self.failure.is_some() || mg == 0 || self.eq.len() < self.sets.eq.len() {
            return None;
        }
        let (lo, hi) = (self.lo.clone(), self.hi.clone());
        let mut width = f64::INFINITY;
        let mut spread = 0.0f64;
        for k in 0..mg {
            if lo[k].is_finite() && hi[k].is_finite() {
                width = width.min(0.5 * (hi[k] - lo[k]));
            }
            for b in [lo[k], hi[k]] {
                if b.is_finite() {
                    spread = spread.max((b + self.dhat[k]).abs());
                }
            }
        }
        // Without two-sided rows, the distance of the bounds from x_eq gives the scale.
        let gamma_ref = if width.is_finite() { width } else { spread };
        if !(gamma_ref > 0.0 && gamma_ref.is_finite()) {
            return None;
        }
        let (n, m) = (self.problem.n(), self.problem.m());
        let saved = std::mem::replace(&mut self.work, Work::new(n, m, mg));
        let v_eq = 0.5 * self.p0 + self.q0;
        let mut best = f64::INFINITY;
        let mut best_y = vec![0.0; mg];
        let cap = 20 * mg + 2000;
        for theta in [0.5, 0.2, 0.05] {
            let gamma = theta * gamma_ref;
            for k in 0..mg {
                self.lo[k] = lo[k] + gamma;
                self.hi[k] = hi[k] - gamma;
            }
            self.work.y.fill(0.0);
            self.start_from_y();
            let mut seg = 0usize;
            let mut chk = self.check(&self.work.y, &self.work.ry);
            let mut improved = 0usize;
            for iter in 0..cap {
                let beta = ((seg as f64 - 1.0) / (seg as f64 + 2.0)).max(0.0);
                while !self.step(beta) && self.lipschitz.is_finite() {
                    self.lipschitz *= 2.0;
                }
                self.accept();
                seg += 1;
                let prev_obj = chk.dual_obj;
                chk = self.check(&self.work.y, &self.work.ry);
                if !chk.dual_obj.is_finite() {
                    break;
                }
                let w = &self.work;
                let (mut margin, mut viol) = (f64::INFINITY, 0.0f64);
                let (mut yr, mut dy, mut gy) = (0.0, 0.0, 0.0);
                for k in 0..mg {
                    let r = w.ry[k];
                    margin = margin.min((hi[k] - r).min(r - lo[k]));
                    viol = viol.max((self.lo[k] - r).max(r - self.hi[k]));
                    yr += w.y[k] * r;
                    dy += self.dhat[k] * w.y[k];
                    gy += self.g0[k] * w.y[k];
                }
                if margin > 0.0 {
                    let v = 0.5 * (-yr + dy + 2.0 * gy + self.p0) + self.q0 - dy - gy;
                    let value = (v - v_eq).max(0.0) / margin;
                    if value < best {
                        if value < 0.99 * best {
                            improved = iter;
                        }
                        best = value;
                        best_y.copy_from_slice(&self.work.y);
                    }
                }
                // Near the shrunk optimum, or no 1 % gain over the last STALL iterations.
                let stalled = best.is_finite() && iter - improved >= STALL;
                if stalled || (viol <= 0.05 * gamma && chk.gap <= 1e-3 * (1.0 + v_eq.abs())) {
                    break;
                }
                if chk.dual_obj > prev_obj {
                    seg = 0;
                    self.reset_momentum();
                }
            }
        }
        self.lo = lo;
        self.hi = hi;
        let found = best.is_finite().then(|| {
            self.work.y.copy_from_slice(&best_y);
            let (x, _, _) = self.primal_dual();
            self.slater_value(&x)
        });
        self.work = saved;
        found.flatten()
    }

    /// `(V(x) − V_eq)/γ̂` for x on Ex = e, from the data, if x is strictly inside every
    /// dualized row (γ̂ its smallest margin in scaled units).
    fn slater_value(&mut self, x: &[f64]) -> Option<f64> {
        let n = self.problem.n();
        let mut r = vec![0.0; self.rows.len()];
        let mut ax = std::mem::take(&mut self.work.ax);
        self.g_mul(x, &mut ax, &mut r);
        self.work.ax = ax;
        let margin = (0..r.len())
            .map(|k| (self.hi[k] - r[k]).min(r[k] - self.lo[k]))
            .fold(f64::INFINITY, f64::min);
        let mut px = vec![0.0; n];
        self.problem.p().sym_mul_vec(x, &mut px);
        let v: f64 = (0..n)
            .map(|j| x[j] * (0.5 * px[j] + self.problem.q()[j]))
            .sum();
        let v_eq = 0.5 * self.p0 + self.q0;
        (margin > 0.0).then(|| (v - v_eq).max(0.0) / margin)
    }

    /// Iterations during which restarts are allowed (see [`bound`], point 5).
    fn restart_window(&self) -> usize {
        if !self.settings.gpad.restart {
            return 0;
        }
        let eps = self.settings.eps_abs;
        self.bound_data()
            .and_then(|d| bound::iterations(&d, eps))
            .unwrap_or(usize::MAX)
    }

    /// After new bounds: redo the setup if a row or variable gains its first finite side or a
    /// row becomes or stops being an equality, else rescale the bounds and project the duals
    /// (and with equalities, move x_eq and x₀ to the new right-hand side).
    fn bounds_changed(&mut self) -> Result<()> {
        if !self.same_rows() {
            return self.rebuild();
        }
        if self.failure.is_none() {
            self.scale_bounds();
            self.project_dual();
            if self.eq.len() > 0 {
                self.set_linear_term();
            }
        }
        Ok(())
    }

    /// x(y) = L⁻ᵀv(y), the duals in the user's units and λ(y) on the equality rows.
    fn primal_dual(&mut self) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
        let (n, m) = (self.problem.n(), self.problem.m());
        let mut y = vec![0.0; m];
        let mut y_box = vec![0.0; n];
        let ma = self.rows.a_rows.len();
        for (k, &i) in self.rows.a_rows.iter().enumerate() {
            y[i] = self.rows.e[k] * self.work.y[k];
        }
        for (k, &j) in self.rows.box_vars.iter().enumerate() {
            y_box[j] = self.rows.e[ma + k] * self.work.y[ma + k];
        }
        let x = &mut self.work.x;
        self.problem.a().mul_t_vec(&y, x);
        for j in 0..n {
            x[j] += y_box[j] + self.problem.q()[j];
        }
        self.chol.solve_l(x);
        self.eq.minimizer(x);
        self.chol.solve_lt(x);
        let mut lambda = vec![0.0; self.eq.len()];
        self.eq.multipliers(&mut lambda);
        for (&i, l) in self.eq.rows.iter().zip(lambda) {
            y[i] = l;
        }
        (x.clone(), y, y_box)
    }

    /// GPAD iterations (Patrinos & Bemporad 2014) with adaptive restart, until the dual
    /// rows meet the tolerances at a point the shared rule confirms, two consecutive checks
    /// agree on a certificate, the iterates break down, or a limit stops them. Returns how
    /// they ended, the iterations, and a note when the Lipschitz estimate had to be raised.
    fn iterate(&mut self, watch: &Watch) -> (Ended, usize, Option<String>) {
        let window = self.restart_window();
        let s = self.settings.clone();
        self.start_from_y();
        self.work.yc.copy_from_slice(&self.work.y);
        let mut chk = self.check(&self.work.y, &self.work.ry);
        if chk.converged() && self.confirmed() {
            return (Ended::Point(Stop::Converged), 0, None);
        }
        let mut seg = 0usize;
        let mut message = None;
        let mut certificate = None;
        let max_iter = s.max_iter_or(DEFAULT_MAX_ITER);
        for iter in 1..=max_iter {
            // Polled before the step, so that the first one is paced on the start's checks.
            if let Some(a) = watch.alarm_paced(iter - 1, CLOSING_ITERATIONS) {
                return (Ended::Point(a.into()), iter - 1, message);
            }
            let beta = (seg as f64 - 1.0) / (seg as f64 + 2.0);
            while !self.step(beta.max(0.0)) && self.lipschitz.is_finite() {
                // The power-iteration estimate was too low along this step: raise L. The
                // a-priori bound assumed the old L, so the solve says so.
                self.lipschitz *= 2.0;
                message = Some(
                    "Lipschitz estimate raised during the solve; the iteration bound computed before it does not apply"
                        .to_string(),
                );
            }
            self.accept();
            seg += 1;
            let prev_obj = chk.dual_obj;
            chk = self.check(&self.work.y, &self.work.ry);
            if s.verbose {
                eprintln!(
                    "ferroqp gpad {iter:6}  prim {:9.2e}  gap {:9.2e}  dual obj {:.6e}",
                    chk.prim, chk.gap, chk.dual_obj
                );
            }
            if !chk.prim.is_finite() || !chk.gap.is_finite() {
                return (Ended::Breakdown, iter, message);
            }
            if chk.converged() && self.confirmed() {
                return (Ended::Point(Stop::Converged), iter, message);
            }
            // Adaptive restart (O'Donoghue–Candès, function test) inside the window.
            if chk.dual_obj > prev_obj && iter <= window {
                seg = 0;
                self.reset_momentum();
            }
            // Infeasibility is only declared when two consecutive checks agree.
            if iter % s.check_termination == 0 {
                match (
                    self.primal_infeasibility(s.eps_prim_inf),
                    certificate.is_some(),
                ) {
                    (Some(cert), true) => return (Ended::Certificate(cert), iter, message),
                    (cert, _) => certificate = cert,
                }
                let w = &mut self.work;
                w.yc.copy_from_slice(&w.y);
            }
        }
        (Ended::Point(Stop::IterationLimit), max_iter, message)
    }

    /// The primal-dual point of the current dual iterate, graded by the shared rule.
    fn graded(&mut self, stop: Stop) -> Solution {
        let point = self.primal_dual();
        termination::graded(
            &self.problem,
            &self.settings,
            point,
            stop,
            &mut self.grade_work,
        )
        .0
    }

    /// Whether the shared rule grades the current iterate solved (the method's own test is
    /// on the scaled dual rows; this one is on the problem).
    fn confirmed(&mut self) -> bool {
        let (x, y, y_box) = self.primal_dual();
        Grade::of(&self.problem, (&x, &y, &y_box), &mut self.grade_work)
            .is_some_and(|g| g.solved(&self.settings))
    }

    /// One GPAD step from (y, yp) with momentum β into (yn, rn); returns false if the
    /// descent inequality with the current L fails (the step is then not taken).
    fn step(&mut self, beta: f64) -> bool {
        let lip = self.lipschitz;
        let w = &mut self.work;
        for k in 0..w.y.len() {
            w.w[k] = w.y[k] + beta * (w.y[k] - w.yp[k]);
            w.rw[k] = w.ry[k] + beta * (w.ry[k] - w.rp[k]);
            // y⁺ = (t − Π(t))/L with t = L w + r(w): the clamp written so that a row with an
            // infinite side gets an exact zero rather than w − w.
            let t = lip * w.w[k] + w.rw[k];
            w.yn[k] = if t > self.hi[k] {
                (t - self.hi[k]) / lip
            } else if t < self.lo[k] {
                (t - self.lo[k]) / lip
            } else {
                0.0
            };
        }
        self.map_work(|w| (&mut w.yn, &mut w.rn));
        // Descent inequality: ΔᵀĤΔ ≤ L‖Δ‖², Δ = y⁺ − w, ĤΔ = r(w) − r(y⁺).
        let w = &self.work;
        let (mut curv, mut sq) = (0.0, 0.0);
        for k in 0..w.y.len() {
            let d = w.yn[k] - w.w[k];
            curv += d * (w.rw[k] - w.rn[k]);
            sq += d * d;
        }
        curv <= lip * sq * (1.0 + 1e-9) + f64::MIN_POSITIVE
    }

    /// Accepts the step: (yp, rp) ← (y, ry), (y, ry) ← (yn, rn).
    fn accept(&mut self) {
        let w = &mut self.work;
        std::mem::swap(&mut w.yp, &mut w.y);
        std::mem::swap(&mut w.rp, &mut w.ry);
        std::mem::swap(&mut w.y, &mut w.yn);
        std::mem::swap(&mut w.ry, &mut w.rn);
    }

    /// Starts an iteration at the current dual point: its residual, no momentum.
    fn start_from_y(&mut self) {
        self.map_work(|w| (&mut w.y, &mut w.ry));
        self.reset_momentum();
    }

    /// `r ← r(y)` for the pair of work vectors `pick` selects (taken out of the workspace
    /// for the call, which borrows the solver).
    fn map_work(&mut self, pick: fn(&mut Work) -> (&mut Vec<f64>, &mut Vec<f64>)) {
        let (y, r) = pick(&mut self.work);
        let (y, mut r) = (std::mem::take(y), std::mem::take(r));
        self.residual_map(&y, &mut r);
        let (y_slot, r_slot) = pick(&mut self.work);
        (*y_slot, *r_slot) = (y, r);
    }

    /// Drops the momentum: the next step is a plain projected gradient step.
    fn reset_momentum(&mut self) {
        let w = &mut self.work;
        w.yp.copy_from_slice(&w.y);
        w.rp.copy_from_slice(&w.ry);
    }

    /// After a change of the dualized row set the setup is redone, keeping the start.
    fn rebuild(&mut self) -> Result<()> {
        let (x, y, _) = if self.primed && self.failure.is_none() {
            let (x, y, yb) = self.primal_dual();
            (Some(x), Some(y), yb)
        } else {
            (None, None, vec![])
        };
        let primed = self.primed;
        *self = Gpad::new(self.problem.clone(), self.settings.clone())?;
        if primed {
            self.warm_start(x.as_deref(), y.as_deref())?;
        }
        Ok(())
    }

    fn same_rows(&self) -> bool {
        self.failure.is_some() || dual_rows(&self.problem) == self.sets
    }
}

impl QpMethod for Gpad {
    fn problem(&self) -> &Problem {
        &self.problem
    }

    fn settings(&self) -> &Settings {
        &self.settings
    }

    /// Tolerances, limits, restart and warm start can change between solves; the form and
    /// the preconditioning are fixed at setup.
    fn update_settings(&mut self, settings: Settings) -> Result<()> {
        settings.validate()?;
        if settings.gpad.form != self.settings.gpad.form
            || settings.gpad.precondition != self.settings.gpad.precondition
        {
            return Err(Error::setting(
                "gpad_form",
                "gpad_form and gpad_precondition are fixed at setup; create a new solver",
            ));
        }
        self.settings = settings;
        Ok(())
    }

    /// New linear cost: one solve with P and one product with G (two with equalities).
    fn update_q(&mut self, q: &[f64]) -> Result<()> {
        self.problem.set_q(q)?;
        if self.failure.is_none() {
            self.set_linear_term();
        }
        Ok(())
    }

    /// New constraint bounds; the setup is redone only if a row gains its first finite side
    /// or changes between equality and inequality.
    fn update_bounds(&mut self, l: Option<&[f64]>, u: Option<&[f64]>) -> Result<()> {
        self.problem.set_constraint_bounds(l, u)?;
        self.bounds_changed()
    }

    /// New variable bounds; the setup is redone only if a variable gains its first bound.
    fn update_variable_bounds(&mut self, lb: Option<&[f64]>, ub: Option<&[f64]>) -> Result<()> {
        self.problem.set_variable_bounds(lb, ub)?;
        self.bounds_changed()
    }

    /// New P: refactor and redo the setup (the dual operator and L depend on P).
    fn update_p(&mut self, p: Matrix, triangle: Triangle) -> Result<()> {
        self.problem.set_p(p, triangle)?;
        self.rebuild()
    }

    /// New A: redo the setup (the dual operator and L depend on A).
    fn update_a(&mut self, a: Matrix) -> Result<()> {
        self.problem.set_a(a)?;
        self.rebuild()
    }

    /// Warm start in the user's units. `y` gives the duals of the rows of A (those of
    /// eliminated equality rows follow from the others and are not read); the duals of
    /// the variable bounds come from stationarity at `x` (y_box = −(Px + q + Aᵀy), kept where
    /// x is at the bound its sign points to) when `x` is given, and are kept from the previous solve otherwise.
    fn warm_start(&mut self, x: Option<&[f64]>, y: Option<&[f64]>) -> Result<()> {
        self.problem.check_warm_start(x, y)?;
        let (n, m) = (self.problem.n(), self.problem.m());
        if self.failure.is_some() {
            return Ok(());
        }
        if !self.primed {
            self.work.y.fill(0.0);
        }
        let ma = self.rows.a_rows.len();
        if let Some(y) = y {
            for (k, &i) in self.rows.a_rows.iter().enumerate() {
                self.work.y[k] = y[i] / self.rows.e[k];
            }
        }
        if let Some(x) = x {
            let zeros = vec![0.0; m];
            let y = y.unwrap_or(&zeros);
            let mut g = vec![0.0; n];
            let mut aty = vec![0.0; n];
            self.problem.p().sym_mul_vec(x, &mut g);
            self.problem.a().mul_t_vec(y, &mut aty);
            // Only bounds that x touches get a multiplier: elsewhere stationarity says nothing
            // about the bound and a nonzero guess would break complementarity.
            let s = &self.settings;
            for (k, &j) in self.rows.box_vars.iter().enumerate() {
                let yb = -(g[j] + self.problem.q()[j] + aty[j]);
                let (lo, hi) = (
                    lower_bound(self.problem.lb()[j]),
                    upper_bound(self.problem.ub()[j]),
                );
                let near = |b: f64| (x[j] - b).abs() <= 10.0 * s.eps_abs + s.eps_rel * b.abs();
                let active = (yb > 0.0 && near(hi)) || (yb < 0.0 && near(lo));
                self.work.y[ma + k] = if active {
                    yb / self.rows.e[ma + k]
                } else {
                    0.0
                };
            }
        }
        self.project_dual();
        self.primed = true;
        Ok(())
    }

    /// Accelerated projected gradient on the dual from the current (warm or cold) start:
    /// iterate, grade, report.
    fn solve(&mut self) -> Solution {
        let start = Instant::now();
        let watch = Watch::new(self.settings.time_limit);
        let (mut sol, iterations) = match self.failure.clone() {
            Some((status, msg)) => {
                let mut sol = termination::without_point(&self.problem, status, None);
                sol.message = Some(msg);
                (sol, 0)
            }
            None => {
                if !(self.settings.warm_start && self.primed) {
                    self.work.y.fill(0.0);
                }
                let (ended, iterations, message) = self.iterate(&watch);
                let mut sol = match ended {
                    Ended::Point(stop) => self.graded(stop),
                    Ended::Certificate(cert) => termination::without_point(
                        &self.problem,
                        Status::PrimalInfeasible,
                        Some(cert),
                    ),
                    Ended::Breakdown => {
                        termination::without_point(&self.problem, Status::NumericalError, None)
                    }
                };
                sol.message = sol.message.or(message);
                (sol, iterations)
            }
        };
        sol.iterations = iterations;
        sol.setup_time = self.setup_time;
        sol.solve_time = start.elapsed().as_secs_f64();
        sol.info = MethodInfo::Gpad {
            lipschitz: self.lipschitz,
        };
        self.primed = sol.status.has_solution();
        if self.settings.verbose {
            eprintln!(
                "ferroqp gpad: {} after {} iterations, objective {:.6e}, residuals {:.1e} / {:.1e}, gap {:.1e}, L {:.3e}, {:?}",
                sol.status, sol.iterations, sol.objective, sol.prim_res, sol.dual_res, sol.gap,
                self.lipschitz, self.op.form
            );
        }
        sol
    }

    /// Iterations the next `solve()` needs at most when `eps_abs ≥ eps` (see [`bound`]).
    /// The first call after a change of the data runs the phase-1 search for a Slater point
    /// ([`Gpad::find_slater`]; a few shrunk GPAD solves), kept until the next update; `None`
    /// when no Slater point (of the inequalities on Ex = e) is found, with rank-deficient
    /// equality rows, or when P is not positive definite.
    fn iteration_bound(&mut self, eps: f64) -> Option<usize> {
        if self.slater_norm.is_none() {
            self.slater_norm = Some(self.find_slater().unwrap_or(f64::INFINITY));
        }
        let d = self.bound_data()?;
        let k = bound::iterations(&d, eps)?;
        let window = if self.settings.gpad.restart {
            bound::iterations(&d, self.settings.eps_abs)?
        } else {
            0
        };
        Some(k.saturating_add(window))
    }
}

#[cfg(test)]
mod tests;
