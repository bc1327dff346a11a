//! `auto`: which method solves a problem, decided here and nowhere else.
//!
//! Dense problems go to NNLS, within a budget of active-set changes after which ADMM takes
//! over, so that no input keeps the active set busy for long (a sparse least-squares problem
//! with 800 variables needs 16,340 changes); sparse input goes to the interior-point method,
//! larger dense problems to ADMM.
//!
//! - dense, `n ≤ 150` and at most 600 constraint rows (bounded variables included): NNLS
//!   with a budget of `4·(n + rows)` changes (condensed MPC QPs take at most `0.26·n`);
//! - dense, `n ≤ 1000` and at most 4000 rows: NNLS with a budget of `n/2` changes, at every
//!   tolerance: the cost of a change grows with the active set, so on the least-squares
//!   problem above 3200 changes took 95 s where ADMM needs 2 s (at 1e-6), and `n/2` keeps
//!   `auto` within about 2× of ADMM there; random dense QPs with about n active constraints
//!   (1.8–2.6·n changes) spend the budget from n = 200 and then cost 1.2–1.5× the faster of
//!   NNLS and ADMM alone (3.3× at 1e-9 and n = 200);
//! - sparse input of any size: IPM. On the Maros–Meszaros problems with n ≤ 300 (45, sparse
//!   input, 1 s limit, qpbenchmark's rule) IPM solves 39 at 1e-9 where ADMM solves 33, and
//!   on the problems both solve it is faster (geometric mean ratio to the faster 1.19 against
//!   ADMM's 2.81 at 1e-9, 1.22 against 1.94 at the default tolerances, where qpbenchmark's
//!   absolute rule counts 29 for IPM and 35 for ADMM: IPM stops as soon as the relative
//!   1e-3 is met, ADMM overshoots it);
//! - everything else (dense, beyond the second tier): ADMM, whose one factorization is
//!   reused by every iteration where IPM refactors an n×n matrix each time.
//!
//! After a spent budget ADMM starts cold; after an NNLS answer short of the tolerances it
//! starts from NNLS's point and duals; the better of the two answers is returned (status,
//! then distance to the tolerances). A user's own `max_iter` caps NNLS, and when that cap is
//! what stopped it, ADMM does not run. Measured crossovers: BENCHMARKS.md, "Where `auto`
//! switches from NNLS to ADMM" (`benches/nnls_auto_crossover.py`) and "Maros–Meszaros, all
//! problems" (`ferroqp bench --solvers ferroqp_admm,ferroqp_ipm --max-n 300 --time-limit 1`).

use crate::error::Result;
use crate::termination::{Grade, GradeWork};
use crate::{Method, Problem, Settings, Solution, Solver, Status};

/// The first tier: dense problems up to these sizes.
pub const NNLS_MAX_N: usize = 150;
pub const NNLS_MAX_ROWS: usize = 600;
/// The first tier's budget of active-set changes per variable and constraint row.
const SMALL_BUDGET_PER_ROW: usize = 4;
/// The second tier: dense problems up to these sizes.
pub const TRY_MAX_N: usize = 1000;
pub const TRY_MAX_ROWS: usize = 4000;
/// The second tier's budget of active-set changes per variable.
const BUDGET_PER_VAR: f64 = 0.5;

/// What `auto` runs: `first`, within `budget` (a cap on its work, `None`: its own), then, if
/// it ends short of the tolerances, `then`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Plan {
    pub first: Method,
    pub budget: Option<usize>,
    pub then: Option<Method>,
}

/// The plan for a problem of `n` variables and `rows` constraint rows (bounded variables
/// included), dense or `sparse`.
pub fn plan(n: usize, rows: usize, sparse: bool) -> Plan {
    let nnls = |budget: usize| Plan {
        first: Method::Nnls,
        budget: Some(budget.max(1)),
        then: Some(Method::Admm),
    };
    if !sparse && n <= NNLS_MAX_N && rows <= NNLS_MAX_ROWS {
        return nnls(SMALL_BUDGET_PER_ROW * (n + rows));
    }
    if !sparse && n <= TRY_MAX_N && rows <= TRY_MAX_ROWS {
        return nnls((BUDGET_PER_VAR * n as f64) as usize);
    }
    Plan {
        first: if sparse { Method::Ipm } else { Method::Admm },
        budget: None,
        then: None,
    }
}

/// The plan for `problem`.
pub fn plan_for(problem: &Problem) -> Plan {
    let bounded = (0..problem.n())
        .filter(|&j| problem.has_finite_bound(j))
        .count();
    let sparse = !(problem.p().is_dense() && problem.a().is_dense());
    plan(problem.n(), problem.m() + bounded, sparse)
}

/// What `auto` ran and what it returns.
#[derive(Debug, Clone)]
pub struct AutoSolution {
    pub solution: Solution,
    /// The method that ran, or `"nnls+admm"` after a hand-over.
    pub method: &'static str,
    /// After a hand-over, the first method's iterations.
    pub first_iterations: Option<usize>,
}

/// Rank of a status for keeping the better of two answers (lower is better).
fn rank(status: Status) -> u8 {
    match status {
        Status::Solved | Status::PrimalInfeasible | Status::DualInfeasible => 0,
        Status::SolvedInaccurate => 1,
        _ => 2,
    }
}

/// Whether `a` is a better answer than `b`: a better status, or the same with its point
/// closer to the tolerances (an ungraded point, left so at a time limit, is the farthest).
fn better(a: &Solution, b: &Solution, problem: &Problem, s: &Settings) -> bool {
    let (ra, rb) = (rank(a.status), rank(b.status));
    if ra != rb {
        return ra < rb;
    }
    let mut w = GradeWork::new(problem.n(), problem.m());
    let mut distance = |sol: &Solution| {
        if sol.prim_res.is_nan() {
            return f64::INFINITY;
        }
        Grade::of(problem, (&sol.x, &sol.y, &sol.y_box), &mut w)
            .map_or(f64::INFINITY, |g| g.distance(s))
    };
    distance(a) < distance(b)
}

/// Solves `problem` by its [`plan`], from the primal guess `x0` if given.
pub fn solve(problem: Problem, settings: Settings, x0: Option<&[f64]>) -> Result<AutoSolution> {
    let plan = plan_for(&problem);
    let Some(budget) = plan.budget else {
        let mut solver = Solver::new(plan.first, problem, settings)?;
        if x0.is_some() {
            solver.warm_start(x0, None)?;
        }
        let solution = solver.solve();
        return Ok(AutoSolution {
            solution,
            method: plan.first.as_str(),
            first_iterations: None,
        });
    };
    let user_cap = settings.max_iter;
    let cap = user_cap.map_or(budget, |c| c.min(budget));
    let capped = Settings {
        max_iter: Some(cap),
        ..settings.clone()
    };
    let then = plan.then.expect("a budget comes with a next method");
    // The first solver keeps the problem as given: it is copied only for a hand-over (a copy
    // per solve was as large as the problem's data, 52 KB per condensed AFTI-16 QP).
    let mut first = Solver::new(plan.first, problem, capped)?;
    if x0.is_some() {
        first.warm_start(x0, None)?;
    }
    let sol = first.solve();
    let hand_over = sol.status != Status::Interrupted
        && matches!(
            sol.status,
            Status::MaxIterations | Status::SolvedInaccurate | Status::NumericalError
        )
        && user_cap.is_none_or(|c| cap < c);
    if !hand_over {
        return Ok(AutoSolution {
            solution: sol,
            method: plan.first.as_str(),
            first_iterations: None,
        });
    }
    let spent = sol.setup_time + sol.solve_time;
    let mut st = settings.clone();
    if st.time_limit > 0.0 {
        st.time_limit = (st.time_limit - spent).max(f64::MIN_POSITIVE);
    }
    let problem = first.problem();
    let mut second = Solver::new(then, problem.clone(), st)?;
    // An answer short of the tolerances is next to the solution: the next method starts
    // there. A point cut off by the budget is not (a partial active set), and starting ADMM
    // from it was measured to hurt: 4000 iterations and an inaccurate end, against 425
    // iterations cold, on a semidefinite random QP with n = 240.
    if sol.status != Status::MaxIterations && sol.x.iter().all(|v| v.is_finite()) {
        let y = sol.y.iter().all(|v| v.is_finite()).then_some(&sol.y[..]);
        second.warm_start(Some(&sol.x), y)?;
    } else if x0.is_some() {
        second.warm_start(x0, None)?;
    }
    let next = second.solve();
    let (setup, solve) = (
        sol.setup_time + next.setup_time,
        sol.solve_time + next.solve_time,
    );
    let first_iterations = Some(sol.iterations);
    let mut kept = if better(&sol, &next, problem, &settings) {
        sol
    } else {
        next
    };
    kept.setup_time = setup;
    kept.solve_time = solve;
    Ok(AutoSolution {
        solution: kept,
        method: "nnls+admm",
        first_iterations,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn plans_by_size() {
        let p = plan(10, 20, false);
        assert_eq!((p.first, p.budget), (Method::Nnls, Some(120)));
        assert_eq!(plan(151, 20, false).budget, Some(75));
        assert_eq!(plan(10, 20, true).first, Method::Ipm);
        assert_eq!(plan(100_000, 200_000, true).first, Method::Ipm);
        assert_eq!(plan(1001, 20, false).first, Method::Admm);
        assert_eq!(plan(1000, 4001, false).first, Method::Admm);
    }
}
