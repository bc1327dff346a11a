//! The one status rule. `Solved` and `SolvedInaccurate` are claims about the unscaled
//! problem, and every method's answer is graded here, on the problem as the caller gave it:
//!
//! - primal residual `‖max(l − Ax, Ax − u, lb − x, x − ub, 0)‖∞`;
//! - dual residual `‖Px + q + Aᵀy + y_box‖∞`, or the largest multiplier on the side of an
//!   infinite bound if that is larger (such a multiplier has no place in the support below);
//! - duality gap `|xᵀPx + qᵀx + Σ y⁺u + y⁻l (rows and bounds)|`;
//!
//! against OSQP's relative tolerances, `eps_abs + eps_rel · (size of the terms)`. `Solved`
//! means all three within the tolerances, `SolvedInaccurate` all three within ten times them,
//! whatever made the method stop; anything else ends with the method's own reason (a limit,
//! or a numerical error for a method that thought it had converged).
//!
//! Infeasibility certificates are checked here too, with the feasibility tolerance of the
//! residuals: a certificate proves that every point violates some row by at least
//! `−support / ‖y‖₁`, so it is accepted only when that exceeds the primal tolerance. A problem
//! some point satisfies within the tolerances is never reported infeasible.

use crate::problem::{lower_bound, upper_bound};
use crate::watch::Alarm;
use crate::{Certificate, Problem, Settings, Solution, Status};

/// `SolvedInaccurate`: residuals and gap within this many times the tolerances.
pub(crate) const INACCURATE_FACTOR: f64 = 10.0;

/// The most multiply-adds of grading (products with P, A and Aᵀ, about 1 ms) done after the
/// time limit has passed: grading a dense n = 3000 point takes 20 ms, four times the 5 ms a
/// solve may overrun its limit by.
const GRADE_FLOPS_WHEN_LATE: usize = 2_000_000;

/// Why a method stopped iterating; the status then follows from the point ([`status`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Stop {
    /// The method's own test says the point is optimal.
    Converged,
    IterationLimit,
    TimeLimit,
    Interrupted,
}

impl From<Alarm> for Stop {
    fn from(alarm: Alarm) -> Self {
        match alarm {
            Alarm::TimeLimit => Stop::TimeLimit,
            Alarm::Interrupted => Stop::Interrupted,
        }
    }
}

/// Work vectors for grading a point: `ax` (m), `px` and `aty` (n). Sized once by a method, so
/// that grading allocates nothing.
#[derive(Debug, Clone)]
pub(crate) struct GradeWork {
    pub ax: Vec<f64>,
    pub px: Vec<f64>,
    pub aty: Vec<f64>,
}

impl GradeWork {
    pub fn new(n: usize, m: usize) -> Self {
        Self {
            ax: vec![0.0; m],
            px: vec![0.0; n],
            aty: vec![0.0; n],
        }
    }
}

/// A primal-dual point measured on the unscaled problem: residuals, gap, objective and the
/// sizes of their terms, from which the tolerances follow.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub(crate) struct Grade {
    pub prim_res: f64,
    pub dual_res: f64,
    pub gap: f64,
    pub objective: f64,
    /// max(‖Ax‖∞, ‖x‖∞): the scale of the primal tolerance.
    pub prim_scale: f64,
    /// max(‖Px‖∞, ‖Aᵀy‖∞, ‖q‖∞, ‖y_box‖∞): the scale of the dual tolerance.
    pub dual_scale: f64,
    /// max(|xᵀPx|, |qᵀx|, |support|): the scale of the gap tolerance.
    pub gap_scale: f64,
    /// The sum of the magnitudes of the gap's terms: its rounding error is of the order of
    /// this times the unit roundoff.
    pub gap_terms: f64,
}

/// `y`'s contribution to the support function and the part of it on an infinite bound's
/// side (which belongs to the dual residual instead).
fn support_term(y: f64, lo: f64, hi: f64) -> (f64, f64) {
    let (lo, hi) = (lower_bound(lo), upper_bound(hi));
    if y > 0.0 {
        if hi.is_finite() {
            (y * hi, 0.0)
        } else {
            (0.0, y)
        }
    } else if y < 0.0 {
        if lo.is_finite() {
            (y * lo, 0.0)
        } else {
            (0.0, -y)
        }
    } else {
        (0.0, 0.0)
    }
}

pub(crate) fn inf_norm(v: &[f64]) -> f64 {
    v.iter().fold(0.0f64, |a, x| a.max(x.abs()))
}

impl Grade {
    /// Measures `(x, y, y_box)` on `problem` (one product each with A, P and Aᵀ); `None` when
    /// any entry is not finite.
    pub fn of(
        problem: &Problem,
        (x, y, y_box): (&[f64], &[f64], &[f64]),
        w: &mut GradeWork,
    ) -> Option<Grade> {
        if !x.iter().chain(y).chain(y_box).all(|v| v.is_finite()) {
            return None;
        }
        let (n, m) = (problem.n(), problem.m());
        problem.a_mul(x, &mut w.ax);
        problem.p_mul(x, &mut w.px);
        problem.a_t_mul(y, &mut w.aty);
        let viol = |v: f64, lo: f64, hi: f64| (lo - v).max(v - hi).max(0.0);
        let (l, u, lb, ub, q) = (
            problem.l(),
            problem.u(),
            problem.lb(),
            problem.ub(),
            problem.q(),
        );
        let mut g = Grade::default();
        let (mut support, mut wrong_side, mut terms) = (0.0, 0.0f64, 0.0);
        let (mut ax_inf, mut x_inf) = (0.0f64, 0.0f64);
        for i in 0..m {
            g.prim_res = g.prim_res.max(viol(w.ax[i], l[i], u[i]));
            ax_inf = ax_inf.max(w.ax[i].abs());
            let (s, off) = support_term(y[i], l[i], u[i]);
            support += s;
            terms += s.abs();
            wrong_side = wrong_side.max(off);
        }
        let (mut xpx, mut qx, mut dual) = (0.0, 0.0, 0.0f64);
        for j in 0..n {
            g.prim_res = g.prim_res.max(viol(x[j], lb[j], ub[j]));
            x_inf = x_inf.max(x[j].abs());
            dual = dual.max((w.px[j] + q[j] + w.aty[j] + y_box[j]).abs());
            xpx += x[j] * w.px[j];
            qx += x[j] * q[j];
            let (s, off) = support_term(y_box[j], lb[j], ub[j]);
            support += s;
            terms += (x[j] * w.px[j]).abs() + (x[j] * q[j]).abs() + s.abs();
            wrong_side = wrong_side.max(off);
        }
        g.dual_res = dual.max(wrong_side);
        g.gap = (xpx + qx + support).abs();
        g.objective = 0.5 * xpx + qx;
        g.prim_scale = ax_inf.max(x_inf);
        g.dual_scale = inf_norm(&w.px)
            .max(inf_norm(&w.aty))
            .max(inf_norm(q))
            .max(inf_norm(y_box));
        g.gap_scale = xpx.abs().max(qx.abs()).max(support.abs());
        g.gap_terms = terms;
        (g.prim_res.is_finite() && g.dual_res.is_finite() && g.gap.is_finite()).then_some(g)
    }

    pub fn eps_prim(&self, s: &Settings) -> f64 {
        s.eps_abs + s.eps_rel * self.prim_scale
    }

    pub fn eps_dual(&self, s: &Settings) -> f64 {
        s.eps_abs + s.eps_rel * self.dual_scale
    }

    pub fn eps_gap(&self, s: &Settings) -> f64 {
        s.eps_abs + s.eps_rel * self.gap_scale
    }

    /// Residuals and gap all within `factor` times their tolerances.
    pub fn within(&self, s: &Settings, factor: f64) -> bool {
        self.prim_res <= factor * self.eps_prim(s)
            && self.dual_res <= factor * self.eps_dual(s)
            && self.gap <= factor * self.eps_gap(s)
    }

    pub fn solved(&self, s: &Settings) -> bool {
        self.within(s, 1.0)
    }

    /// Whether the residuals are within the tolerances and the gap is at the rounding level
    /// of its own terms: no further iteration can reduce it (a gap tolerance of 1e-9 on
    /// objective terms of 1e8 asks for more than double precision resolves).
    pub fn only_rounding_left(&self, s: &Settings) -> bool {
        self.prim_res <= self.eps_prim(s)
            && self.dual_res <= self.eps_dual(s)
            && self.gap <= f64::EPSILON * self.gap_terms
    }

    /// The largest of the three measures relative to its tolerance (≤ 1 when solved): how
    /// far a point is from the tolerances, for comparing candidate points.
    pub fn distance(&self, s: &Settings) -> f64 {
        (self.prim_res / self.eps_prim(s))
            .max(self.dual_res / self.eps_dual(s))
            .max(self.gap / self.eps_gap(s))
    }
}

/// The status of a point with grade `grade` (`None`: not finite) at which a method stopped
/// for `stop`.
pub(crate) fn status(grade: Option<&Grade>, s: &Settings, stop: Stop) -> Status {
    if stop == Stop::Interrupted {
        return Status::Interrupted;
    }
    match grade {
        Some(g) if g.solved(s) => Status::Solved,
        Some(g) if g.within(s, INACCURATE_FACTOR) => Status::SolvedInaccurate,
        _ => match stop {
            Stop::Converged | Stop::Interrupted => Status::NumericalError,
            Stop::IterationLimit => Status::MaxIterations,
            Stop::TimeLimit => Status::TimeLimit,
        },
    }
}

/// A [`Solution`] for the point `(x, y, y_box)` at which a method stopped for `stop`, graded
/// by [`status`]; the method fills in its own counts, times and diagnostics. A point reached
/// at the time limit or on an interrupt is graded only if that is cheap
/// ([`GRADE_FLOPS_WHEN_LATE`]); otherwise it is returned ungraded, with its status from the
/// stop and NaN residuals.
pub(crate) fn graded(
    problem: &Problem,
    s: &Settings,
    (x, y, y_box): (Vec<f64>, Vec<f64>, Vec<f64>),
    stop: Stop,
    w: &mut GradeWork,
) -> (Solution, Option<Grade>) {
    let late = matches!(stop, Stop::TimeLimit | Stop::Interrupted);
    let grade_flops = problem.p().values().len() + 2 * problem.a().values().len();
    let grade = if late && grade_flops > GRADE_FLOPS_WHEN_LATE {
        None
    } else {
        Grade::of(problem, (&x, &y, &y_box), w)
    };
    let status = status(grade.as_ref(), s, stop);
    let (prim_res, dual_res, gap, objective) = grade
        .map_or((f64::NAN, f64::NAN, f64::NAN, f64::NAN), |g| {
            (g.prim_res, g.dual_res, g.gap, g.objective)
        });
    let sol = Solution {
        x,
        y,
        y_box,
        status,
        objective,
        prim_res,
        dual_res,
        gap,
        ..Solution::empty(problem.n(), problem.m(), status)
    };
    (sol, grade)
}

/// A [`Solution`] without a point: an infeasibility certificate, or a failure.
pub(crate) fn without_point(
    problem: &Problem,
    status: Status,
    certificate: Option<Certificate>,
) -> Solution {
    Solution {
        certificate,
        ..Solution::empty(problem.n(), problem.m(), status)
    }
}

/// Checks and normalizes a candidate primal-infeasibility certificate `(y, y_box)`: with
/// `‖(y, y_box)‖∞ = 1`, it needs `‖Aᵀy + y_box‖∞ ≤ eps_prim_inf·‖|A|ᵀ|y| + |y_box|‖∞` (the
/// cancellation relative to the terms' size: rows of norm 1e-4 make any y pass an absolute
/// 1e-4), multipliers only on finite
/// bounds, and a support `Σ y⁺u + y⁻l` so negative that every point within the variable
/// bounds violates some row by more than the primal tolerance: `−support − reach >
/// tol·‖(y, y_box)‖₁`, where `reach` bounds `−rᵀx` (`r = Aᵀy + y_box`) from above over the
/// variable bounds ([`reach`]), and
/// `tol = max(eps_prim_inf, eps_abs + eps_rel·(largest bound in the support))`.
pub(crate) fn primal_certificate(
    problem: &Problem,
    mut y: Vec<f64>,
    mut y_box: Vec<f64>,
    s: &Settings,
    x_scale: f64,
) -> Option<Certificate> {
    let norm = inf_norm(&y).max(inf_norm(&y_box));
    if !(norm > 0.0 && norm.is_finite()) {
        return None;
    }
    y.iter_mut()
        .chain(y_box.iter_mut())
        .for_each(|v| *v /= norm);
    let mut r = vec![0.0; problem.n()];
    problem.a_t_mul(&y, &mut r);
    let mut size = vec![0.0; problem.n()];
    problem.a_abs_t_mul(&y, &mut size);
    size.iter_mut().zip(&y_box).for_each(|(s, v)| *s += v.abs());
    r.iter_mut().zip(&y_box).for_each(|(r, v)| *r += v);
    if inf_norm(&r) > s.eps_prim_inf * inf_norm(&size) {
        return None;
    }
    let (mut support, mut l1, mut bound) = (0.0, 0.0, 0.0f64);
    let rows = y.iter().zip(problem.l().iter().zip(problem.u()));
    let vars = y_box.iter().zip(problem.lb().iter().zip(problem.ub()));
    for (&v, (&lo, &hi)) in rows.chain(vars) {
        let (term, off) = support_term(v, lo, hi);
        if off > 0.0 {
            return None;
        }
        support += term;
        l1 += v.abs();
        if v != 0.0 {
            bound = bound.max(if v > 0.0 { hi.abs() } else { lo.abs() });
        }
    }
    let tol = s.eps_prim_inf.max(s.eps_abs + s.eps_rel * bound);
    let reach = reach(problem, &r, &size, s.eps_prim_inf, x_scale)?;
    (-support - reach > tol * l1).then_some(Certificate::PrimalInfeasible { y, y_box })
}

/// An upper bound on `−rᵀx` over the variable bounds, for the residual `r = Aᵀy + y_box` of a
/// certificate whose terms have the size `size = |A|ᵀ|y| + |y_box|` per column; `None` when
/// there is none. Column j contributes `−r_j` times the bound x_j moves to in the direction
/// that lowers `rᵀx`: the sign matters, since on mixed-scale data a variable bounded below
/// at −2.3e4 with r_j = 2e-7 lowers rᵀx by 4.6e-3 and refutes a support of −2.8e-3, whatever
/// its upper side. Where that direction is unbounded nothing bounds x_j, so r_j must be
/// rounding relative to the column's own terms (`eps_prim_inf·size_j`: a column scaled by
/// 1e-4 carries feasible points at 1e4, and a residual small against the largest column can
/// be a third of its own), and these columns contribute `max |r_j|·x_scale`, with `x_scale`
/// the ‖x‖₁ of the method's iterate (0 when none).
fn reach(problem: &Problem, r: &[f64], size: &[f64], eps: f64, x_scale: f64) -> Option<f64> {
    let (mut bounded, mut open) = (0.0, 0.0f64);
    let bounds = problem.lb().iter().zip(problem.ub());
    for ((&r, &size), (&lo, &hi)) in r.iter().zip(size).zip(bounds) {
        if r == 0.0 {
            continue;
        }
        let towards = if r > 0.0 {
            lower_bound(lo)
        } else {
            upper_bound(hi)
        };
        if towards.is_finite() {
            bounded += (-r * towards).max(0.0);
        } else if r.abs() <= eps * size {
            open = open.max(r.abs());
        } else {
            return None;
        }
    }
    Some(bounded + open * x_scale)
}

/// Checks and normalizes a candidate dual-infeasibility certificate (an unbounded descent
/// direction `dx`, OSQP's test): with `‖dx‖∞ = 1`, `‖P dx‖∞ ≤ eps_dual_inf`,
/// `qᵀdx < −eps_dual_inf`, and `A dx`, `dx` inside the recession cone of the bounds within
/// `eps_dual_inf`; and the objective must not turn up along `dx` within `1/eps_dual_inf`
/// times the scale `x_scale` (‖x‖∞ of the method's iterate, at least 1) of the point it was
/// found at and times the [`column_spread`] of the data.
pub(crate) fn dual_certificate(
    problem: &Problem,
    mut dx: Vec<f64>,
    x_scale: f64,
    s: &Settings,
) -> Option<Certificate> {
    let norm = inf_norm(&dx);
    if !(norm > 0.0 && norm.is_finite()) {
        return None;
    }
    dx.iter_mut().for_each(|v| *v /= norm);
    let eps = s.eps_dual_inf;
    let qdx: f64 = problem.q().iter().zip(&dx).map(|(a, b)| a * b).sum();
    if qdx >= -eps {
        return None;
    }
    let mut px = vec![0.0; problem.n()];
    problem.p_mul(&dx, &mut px);
    let reach = x_scale.max(1.0) * column_spread(problem) / eps;
    if inf_norm(&px) > eps || turns_up(&dx, &px, qdx, reach) {
        return None;
    }
    let mut adx = vec![0.0; problem.m()];
    problem.a_mul(&dx, &mut adx);
    let outside = |v: f64, lo: f64, hi: f64| {
        (upper_bound(hi).is_finite() && v > eps) || (lower_bound(lo).is_finite() && v < -eps)
    };
    let rows = adx.iter().zip(problem.l().iter().zip(problem.u()));
    let vars = dx.iter().zip(problem.lb().iter().zip(problem.ub()));
    if rows.chain(vars).any(|(&v, (&lo, &hi))| outside(v, lo, hi)) {
        return None;
    }
    Some(Certificate::DualInfeasible { dx })
}

/// How much the columns of `[P; A]` differ in size: the largest ∞-norm over the smallest
/// non-zero one (1 when all are zero). A variable whose column is F times smaller than
/// another's can have feasible points F times larger (columns scaled by 1e-4 put optima at
/// 1e4, which a reach of 1e4 from a point at 1 would call unbounded).
fn column_spread(problem: &Problem) -> f64 {
    let n = problem.n();
    let (mut p, mut a) = (vec![0.0; n], vec![0.0; n]);
    problem.p().col_inf_norms(!problem.p().is_dense(), &mut p);
    problem.a().col_inf_norms(false, &mut a);
    let (lo, hi) = p
        .iter()
        .zip(&a)
        .map(|(p, a)| p.max(*a))
        .filter(|&v| v > 0.0)
        .fold((f64::INFINITY, 0.0f64), |(lo, hi), v| {
            (lo.min(v), hi.max(v))
        });
    if hi > 0.0 {
        hi / lo
    } else {
        1.0
    }
}

/// Whether the objective `t·qᵀdx + ½t²·dxᵀP dx` along `dx` (with `px = P dx`) has its
/// minimum within the distance `reach`: then the problem is bounded along `dx`, however
/// small `‖P dx‖` is (that norm shrinks with the scale of the variables dx moves: a column
/// scaled by 1e-4 makes a curvature of 0.4 look like 4e-9).
fn turns_up(dx: &[f64], px: &[f64], qdx: f64, reach: f64) -> bool {
    let curvature: f64 = dx.iter().zip(px).map(|(d, p)| d * p).sum();
    curvature * reach > -qdx
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{DenseMatrix, Matrix, Triangle};

    fn problem(p: &[f64], q: &[f64], a: &[f64], l: &[f64], u: &[f64]) -> Problem {
        let n = q.len();
        let m = l.len();
        let pm = Matrix::Dense(DenseMatrix::new("P", n, n, p.to_vec()).unwrap());
        let am = Matrix::Dense(DenseMatrix::new("A", m, n, a.to_vec()).unwrap());
        Problem::new(pm, Triangle::Full, q.to_vec())
            .unwrap()
            .with_constraints(am, Some(l.to_vec()), Some(u.to_vec()))
            .unwrap()
    }

    #[test]
    fn grade_of_the_optimum_and_of_a_wrong_point() {
        // min ½x² − x s.t. x ≤ 0.5: x* = 0.5, y* = 0.5.
        let pr = problem(&[1.0], &[-1.0], &[1.0], &[f64::NEG_INFINITY], &[0.5]);
        let s = Settings::default();
        let mut w = GradeWork::new(1, 1);
        let g = Grade::of(&pr, (&[0.5], &[0.5], &[0.0]), &mut w).unwrap();
        assert!(g.prim_res == 0.0 && g.dual_res == 0.0 && g.gap == 0.0);
        assert_eq!(status(Some(&g), &s, Stop::IterationLimit), Status::Solved);
        // The unconstrained minimizer with y = 0: stationary, but infeasible by 0.5.
        let g = Grade::of(&pr, (&[1.0], &[0.0], &[0.0]), &mut w).unwrap();
        assert_eq!(g.prim_res, 0.5);
        assert_eq!(
            status(Some(&g), &s, Stop::Converged),
            Status::NumericalError
        );
        assert_eq!(status(Some(&g), &s, Stop::TimeLimit), Status::TimeLimit);
        assert!(!g.only_rounding_left(&s));
        // Feasible and stationary with a multiplier on the infinite lower side.
        let g = Grade::of(&pr, (&[0.5], &[-0.5], &[0.0]), &mut w).unwrap();
        assert!(g.dual_res >= 0.5);
        assert_eq!(status(None, &s, Stop::Converged), Status::NumericalError);
        assert_eq!(status(Some(&g), &s, Stop::Interrupted), Status::Interrupted);
    }

    #[test]
    fn the_gap_is_part_of_the_rule() {
        // min x s.t. 0 ≤ x ≤ 1 (rows): at x = 0 with y = 0 the point is feasible but not
        // stationary; with y = −1 it is optimal. A gap-only miss: x = 0.1, y = −1 is
        // stationary and feasible, gap |0.1 + (−1)(0)| = 0.1.
        let pr = problem(&[0.0], &[1.0], &[1.0], &[0.0], &[1.0]);
        let s = Settings::default();
        let mut w = GradeWork::new(1, 1);
        let g = Grade::of(&pr, (&[0.0], &[-1.0], &[0.0]), &mut w).unwrap();
        assert!(g.solved(&s));
        let g = Grade::of(&pr, (&[0.1], &[-1.0], &[0.0]), &mut w).unwrap();
        assert!(g.prim_res == 0.0 && g.dual_res == 0.0);
        assert!((g.gap - 0.1).abs() < 1e-15);
        assert_eq!(
            status(Some(&g), &s, Stop::Converged),
            Status::NumericalError
        );
    }

    #[test]
    fn a_large_point_stopped_by_the_clock_is_returned_ungraded() {
        let s = Settings::default();
        let n = 1500; // P alone has 2.25e6 values: grading would take about 1 ms
        let mut p = vec![0.0; n * n];
        (0..n).for_each(|i| p[i * n + i] = 1.0);
        let big = problem(&p, &vec![-1.0; n], &[], &[], &[]);
        let point = || (vec![1.0; n], vec![], vec![0.0; n]);
        let mut w = GradeWork::new(n, 0);
        let (sol, grade) = graded(&big, &s, point(), Stop::TimeLimit, &mut w);
        assert!(grade.is_none() && sol.prim_res.is_nan());
        assert_eq!(sol.status, Status::TimeLimit);
        assert_eq!(sol.x, vec![1.0; n]);
        // The same point at the iteration limit is graded (and optimal).
        let (sol, _) = graded(&big, &s, point(), Stop::IterationLimit, &mut w);
        assert_eq!(sol.status, Status::Solved);
        // A small point is graded at the time limit too.
        let small = problem(&[1.0], &[-1.0], &[], &[], &[]);
        let mut w = GradeWork::new(1, 0);
        let (sol, _) = graded(
            &small,
            &s,
            (vec![1.0], vec![], vec![0.0]),
            Stop::TimeLimit,
            &mut w,
        );
        assert_eq!(sol.status, Status::Solved);
    }

    #[test]
    fn certificates_need_an_inconsistency_beyond_the_tolerance() {
        let s = Settings::default();
        // 0·x ≤ −2.8e-17: violated by every x by 2.8e-17 only, which is feasible.
        let pr = problem(&[1.0], &[0.0], &[0.0], &[f64::NEG_INFINITY], &[-2.8e-17]);
        assert!(primal_certificate(&pr, vec![1.0], vec![0.0], &s, 0.0).is_none());
        // 0·x ≤ −1 is infeasible by 1.
        let pr = problem(&[1.0], &[0.0], &[0.0], &[f64::NEG_INFINITY], &[-1.0]);
        assert!(primal_certificate(&pr, vec![2.0], vec![0.0], &s, 0.0).is_some());
        // x ≤ 0 and x ≥ 1e-15 (two rows): inconsistent by 1e-15.
        let inf = f64::NEG_INFINITY;
        let pr = problem(&[1.0], &[0.0], &[1.0, -1.0], &[inf, inf], &[0.0, -1e-15]);
        assert!(primal_certificate(&pr, vec![1.0, 1.0], vec![0.0], &s, 0.0).is_none());
        let pr = problem(&[1.0], &[0.0], &[1.0, -1.0], &[inf, inf], &[0.0, -1.0]);
        assert!(primal_certificate(&pr, vec![1.0, 1.0], vec![0.0], &s, 0.0).is_some());
        // Aᵀy must vanish, and multipliers must sit on finite bounds.
        assert!(primal_certificate(&pr, vec![1.0, 0.5], vec![0.0], &s, 0.0).is_none());
        assert!(primal_certificate(&pr, vec![-1.0, -1.0], vec![0.0], &s, 0.0).is_none());
    }

    #[test]
    fn certificate_reach_follows_the_sign_of_the_residual() {
        let s = Settings {
            eps_abs: 1e-9,
            eps_rel: 0.0,
            ..Settings::default()
        };
        // (1 + 2e-7)·x ≤ −1.5e4·(1 + 2e-7) and −x ≤ 1.5e4: feasible at x = −1.5e4 (mixed-scale
        // data), yet y = (1, 1) leaves r = 2e-7 against a support of −3e-3.
        let inf = f64::INFINITY;
        let a = [1.0 + 2e-7, -1.0];
        let u = [-1.5e4 * (1.0 + 2e-7), 1.5e4];
        let with_bounds = |lb: f64, ub: f64| {
            problem(&[1.0], &[0.0], &a, &[-inf, -inf], &u)
                .with_bounds(Some(vec![lb]), Some(vec![ub]))
                .unwrap()
        };
        let y = || vec![1.0, 1.0];
        // x ≥ −2.3e4 lets rᵀx fall to −4.6e-3, below the support: no proof, whatever ub is.
        assert!(primal_certificate(&with_bounds(-2.3e4, inf), y(), vec![0.0], &s, 0.0).is_none());
        // Bounded only above, the lowering side is open: the iterate's ‖x‖₁ is the reach.
        let open = with_bounds(-inf, 0.0);
        assert!(primal_certificate(&open, y(), vec![0.0], &s, 1.5e4).is_none());
        // x ≥ −1e4 makes the rows inconsistent, and the same y proves it.
        assert!(primal_certificate(&with_bounds(-1e4, inf), y(), vec![0.0], &s, 0.0).is_some());
    }

    #[test]
    fn an_unbounded_column_needs_a_residual_at_rounding_level_of_its_own_terms() {
        let s = Settings::default();
        // 1e-4·x0 + x1 ≤ 0 and −1.3e-4·x0 − x1 ≤ −0.4 with x1 in [−2, 2]: feasible at
        // x0 = 1.5e4. y = (1, 1) leaves r = (−3e-5, 0), small against the x1 column's terms
        // but a seventh of x0's, and x0 may grow without bound where rᵀx falls.
        let inf = f64::INFINITY;
        let a = [1e-4, 1.0, -1.3e-4, -1.0];
        let with_ub = |ub0: f64| {
            problem(
                &[1.0, 0.0, 0.0, 1.0],
                &[0.0; 2],
                &a,
                &[-inf, -inf],
                &[0.0, -0.4],
            )
            .with_bounds(Some(vec![-inf, -2.0]), Some(vec![ub0, 2.0]))
            .unwrap()
        };
        let certificate =
            |pr: &Problem| primal_certificate(pr, vec![1.0, 1.0], vec![0.0; 2], &s, 0.0);
        assert!(certificate(&with_ub(inf)).is_none());
        // x0 ≤ 1e4 closes that side (rᵀx ≥ −0.3 > −0.4): infeasible, and y proves it.
        assert!(certificate(&with_ub(1e4)).is_some());
    }

    #[test]
    fn dual_certificate_is_an_unbounded_descent_direction() {
        let s = Settings::default();
        // min −x s.t. x ≥ 0 (row): unbounded along +x.
        let pr = problem(&[0.0], &[-1.0], &[1.0], &[0.0], &[f64::INFINITY]);
        assert!(dual_certificate(&pr, vec![3.0], 1.0, &s).is_some());
        assert!(dual_certificate(&pr, vec![-1.0], 1.0, &s).is_none());
        // With curvature it is bounded.
        let pr = problem(&[1.0], &[-1.0], &[1.0], &[0.0], &[f64::INFINITY]);
        assert!(dual_certificate(&pr, vec![1.0], 1.0, &s).is_none());
        // A curvature of 4e-9 passes ‖P dx‖ ≤ 1e-4, but the minimum along dx is at
        // 1.18e-4 / 4e-9 ≈ 3e4, where a point found near x ≥ 3641 lives: bounded.
        let pr = problem(&[4e-9], &[-1.18e-4], &[1.0], &[3641.0], &[f64::INFINITY]);
        assert!(dual_certificate(&pr, vec![1.0], 3641.0, &s).is_none());
        // Without curvature the same direction is a certificate at any scale.
        let pr = problem(&[0.0], &[-1.18e-4], &[1.0], &[3641.0], &[f64::INFINITY]);
        assert!(dual_certificate(&pr, vec![1.0], 3641.0, &s).is_some());
        // Mixed scales: x1's column is 1e16 times smaller than x0's, and its curvature of
        // 1.13e-8 puts the minimum at 3.6e4 (found from a point at 1): bounded.
        let inf = f64::INFINITY;
        let (l, u) = ([-inf, -inf], [inf, inf]);
        let eye = [1.0, 0.0, 0.0, 1.0];
        let pr = problem(&[1e8, 0.0, 0.0, 1.13e-8], &[0.0, -4.07e-4], &eye, &l, &u);
        assert!(dual_certificate(&pr, vec![0.0, 1.0], 1.0, &s).is_none());
        // With no curvature the spread does not matter, nor an error of 1e-13 in dx.
        let pr = problem(&[1e8, 0.0, 0.0, 0.0], &[0.0, -1.0], &eye, &l, &u);
        assert!(dual_certificate(&pr, vec![1e-13, 1.0], 1.0, &s).is_some());
    }
}
