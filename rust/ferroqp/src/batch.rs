//! Batches: many independent solves on a rayon thread pool, results in input order, each
//! problem's answer or error its own.
//!
//! A solve in a batch runs exactly as it would alone on one thread: faer's own threads are
//! off inside a batch (the parallelism is across problems), and no solve sees another's
//! state. So a batch gives bitwise the same answers on any number of threads, the serial
//! run (`threads = 1`) included.
//!
//! Interrupts: a batch has a [`Stop`] flag. A batch on a pool ([`Stop::new`]) has its
//! solves poll the flag in place of the interrupt hook (the front end's hook may need the
//! thread that registered it, as Python's signal handlers do; that thread polls it and sets
//! the flag). A batch on the calling thread ([`Stop::on_hook`]) has them poll the hook, and
//! an interrupted solve sets the flag. Once the flag is set, running solves end with
//! `Status::Interrupted` and those not yet started give `Error::Interrupted`.

use std::cell::RefCell;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};

use rayon::prelude::*;
use rayon::{ThreadPool, ThreadPoolBuilder};

use crate::error::{Error, Result};
use crate::{AutoSolution, Method, QpsolversForm, Settings, Solution, Solver, Status};

/// A batch's stop flag, shared with the thread that watches for interrupts.
#[derive(Debug, Clone, Default)]
pub struct Stop {
    flag: Arc<AtomicBool>,
    /// Whether the batch's solves poll the interrupt hook rather than the flag.
    polls_hook: bool,
}

impl Stop {
    /// A flag that the batch's solves poll, set by the thread that watches for interrupts.
    pub fn new() -> Self {
        Self::default()
    }

    /// For a batch run on the thread that registered the interrupt hook: its solves poll
    /// the hook, and the first one interrupted sets the flag.
    pub fn on_hook() -> Self {
        Self {
            flag: Arc::default(),
            polls_hook: true,
        }
    }

    /// Asks the batch to stop.
    pub fn set(&self) {
        self.flag.store(true, Ordering::Relaxed);
    }

    pub fn is_set(&self) -> bool {
        self.flag.load(Ordering::Relaxed)
    }

    /// Sets the flag if `status` says that a solve was interrupted.
    fn note(&self, status: Status) {
        if status == Status::Interrupted {
            self.set();
        }
    }
}

thread_local! {
    /// The stop flag of the batch this thread is solving for, if any.
    static CURRENT: RefCell<Option<Stop>> = const { RefCell::new(None) };
}

/// Inside a batch whose solves poll its flag: whether the flag is set; `None` elsewhere (the
/// interrupt hook decides).
pub(crate) fn stop_requested() -> Option<bool> {
    CURRENT.with(|c| {
        c.borrow()
            .as_ref()
            .filter(|s| !s.polls_hook)
            .map(Stop::is_set)
    })
}

/// Whether this thread is solving for a batch (dense kernels then stay sequential).
pub(crate) fn in_batch() -> bool {
    CURRENT.with(|c| c.borrow().is_some())
}

/// Runs `f` as part of the batch of `stop`.
fn within<T>(stop: &Stop, f: impl FnOnce() -> T) -> T {
    struct Leave;
    impl Drop for Leave {
        fn drop(&mut self) {
            CURRENT.with(|c| c.borrow_mut().take());
        }
    }
    CURRENT.with(|c| *c.borrow_mut() = Some(stop.clone()));
    let _leave = Leave;
    f()
}

/// Pools by thread count, kept for the next batch: building one starts its threads, and a
/// fresh thread starts with a cold allocator heap and cache.
static POOLS: Mutex<Vec<(usize, Arc<ThreadPool>)>> = Mutex::new(Vec::new());

/// The pool of `threads` threads (see [`map`]), started once per count; a front end that
/// watches for interrupts while a batch runs runs the batch's [`map`] on one of its threads.
pub fn pool(threads: Option<usize>) -> Result<Arc<ThreadPool>> {
    let threads = thread_count(threads)?;
    let mut pools = POOLS.lock().unwrap_or_else(|p| p.into_inner());
    if let Some((_, p)) = pools.iter().find(|(k, _)| *k == threads) {
        return Ok(p.clone());
    }
    let p = ThreadPoolBuilder::new()
        .num_threads(threads)
        .thread_name(|i| format!("ferroqp-batch-{i}"))
        .build()
        .map_err(|e| Error::setting("threads", format!("cannot start {threads} threads: {e}")))?;
    let p = Arc::new(p);
    pools.push((threads, p.clone()));
    Ok(p)
}

/// The number of threads a batch runs on for `threads` (see [`map`]).
pub fn thread_count(threads: Option<usize>) -> Result<usize> {
    match threads {
        Some(0) => Err(Error::setting("threads", "must be at least 1")),
        Some(k) => Ok(k),
        None => Ok(rayon::current_num_threads()),
    }
}

/// Applies `f` to every job on `threads` threads (`None`: rayon's default, one per logical
/// CPU unless `RAYON_NUM_THREADS` says otherwise; 1: on the calling thread) and returns the
/// results in input order. The outer error is a bad `threads`. Called on a thread of
/// [`pool`]`(threads)`, it runs there.
pub fn map<J, T, F>(
    jobs: Vec<J>,
    threads: Option<usize>,
    stop: &Stop,
    f: F,
) -> Result<Vec<Result<T>>>
where
    J: Send,
    T: Send,
    F: Fn(J) -> Result<T> + Sync,
{
    let run = |job: J| {
        if stop.is_set() {
            return Err(Error::Interrupted);
        }
        let out = within(stop, || f(job));
        if matches!(out, Err(Error::Interrupted)) {
            stop.set(); // an interrupted setup
        }
        out
    };
    Ok(match thread_count(threads)? {
        1 => jobs.into_iter().map(run).collect(),
        _ => pool(threads)?.install(|| jobs.into_par_iter().map(run).collect()),
    })
}

/// One problem of a batch in qpsolvers form, with its primal guess (`initvals`).
#[derive(Debug, Clone, Default)]
pub struct Job {
    pub form: QpsolversForm,
    pub x0: Option<Vec<f64>>,
}

/// Solves every job by `method` (`None`: auto) with `settings`, as
/// [`QpsolversForm::solve`] solves one.
pub fn solve_many(
    jobs: Vec<Job>,
    method: Option<Method>,
    settings: &Settings,
    threads: Option<usize>,
    stop: &Stop,
) -> Result<Vec<Result<(AutoSolution, usize)>>> {
    solve_prepared(jobs, Ok, method, settings, threads, stop)
}

/// [`solve_many`] for items that `prepare` makes into [`Job`]s on the thread that solves
/// them, so that a front end can leave the copy of each problem's data to that thread (its
/// error is the problem's).
pub fn solve_prepared<J: Send>(
    items: Vec<J>,
    prepare: impl Fn(J) -> Result<Job> + Sync,
    method: Option<Method>,
    settings: &Settings,
    threads: Option<usize>,
    stop: &Stop,
) -> Result<Vec<Result<(AutoSolution, usize)>>> {
    settings.validate()?;
    map(items, threads, stop, |item| {
        let job = prepare(item)?;
        let solved = job.form.solve(method, settings.clone(), job.x0.as_deref());
        if let Ok((a, _)) = &solved {
            stop.note(a.solution.status);
        }
        solved
    })
}

/// One parameter set of a parametric batch: the vectors that replace the solver's (`None`:
/// kept) and the warm start (`None`: the solver's own).
#[derive(Debug, Clone, Default)]
pub struct Params {
    pub q: Option<Vec<f64>>,
    pub l: Option<Vec<f64>>,
    pub u: Option<Vec<f64>>,
    pub lb: Option<Vec<f64>>,
    pub ub: Option<Vec<f64>>,
    pub x0: Option<Vec<f64>>,
    pub y0: Option<Vec<f64>>,
}

/// Solves each parameter set on a copy of `solver` (its factorizations and warm-start state
/// included): the updates of the set, then its warm start, then the solve. `solver` itself
/// is left as it was.
pub fn solve_params(
    solver: &Solver,
    params: Vec<Params>,
    threads: Option<usize>,
    stop: &Stop,
) -> Result<Vec<Result<Solution>>> {
    map(params, threads, stop, |p| {
        let mut s = solver.clone();
        if let Some(q) = &p.q {
            s.update_q(q)?;
        }
        if p.l.is_some() || p.u.is_some() {
            s.update_bounds(p.l.as_deref(), p.u.as_deref())?;
        }
        if p.lb.is_some() || p.ub.is_some() {
            s.update_variable_bounds(p.lb.as_deref(), p.ub.as_deref())?;
        }
        if p.x0.is_some() || p.y0.is_some() {
            s.warm_start(p.x0.as_deref(), p.y0.as_deref())?;
        }
        let solution = s.solve();
        stop.note(solution.status);
        Ok(solution)
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{DenseMatrix, Matrix, Status};

    /// min ½‖x‖² + qᵀx s.t. x₀ + x₁ ≤ 1, 0 ≤ x, with q = −(k, 1).
    fn job(k: f64) -> Job {
        let dense = |r, c, v: &[f64]| {
            Some(Matrix::Dense(
                DenseMatrix::new("M", r, c, v.to_vec()).unwrap(),
            ))
        };
        Job {
            form: QpsolversForm {
                p: dense(2, 2, &[1.0, 0.0, 0.0, 1.0]),
                q: vec![-k, -1.0],
                g: dense(1, 2, &[1.0, 1.0]),
                h: Some(vec![1.0]),
                lb: Some(vec![0.0, 0.0]),
                ..Default::default()
            },
            x0: None,
        }
    }

    fn xs(out: &[Result<(AutoSolution, usize)>]) -> Vec<Vec<f64>> {
        out.iter()
            .map(|r| r.as_ref().map_or(vec![], |(s, _)| s.solution.x.clone()))
            .collect()
    }

    #[test]
    fn order_errors_and_threads() {
        let mut jobs: Vec<Job> = (0..40).map(|k| job(k as f64 / 10.0)).collect();
        jobs[7].form.h = Some(vec![1.0, 2.0]);
        let s = Settings::default();
        let serial = solve_many(jobs.clone(), None, &s, Some(1), &Stop::new()).unwrap();
        let parallel = solve_many(jobs.clone(), None, &s, Some(3), &Stop::new()).unwrap();
        assert!(matches!(
            serial[7],
            Err(Error::InvalidProblem { arg: "h", .. })
        ));
        assert_eq!(xs(&serial), xs(&parallel));
        for (k, r) in serial.iter().enumerate().filter(|(k, _)| *k != 7) {
            let (sol, m_ineq) = r.as_ref().unwrap();
            assert_eq!((sol.solution.status, *m_ineq), (Status::Solved, 1));
            // At k ≥ 0 the optimum sits on x₀ + x₁ = 1 with x₀ − x₁ = min(k − 1, 1) clipped.
            let d = (k as f64 / 10.0 - 1.0).clamp(-1.0, 1.0);
            let x0 = (1.0 + d) / 2.0;
            assert!(
                (sol.solution.x[0] - x0).abs() < 1e-6,
                "{k}: {:?}",
                sol.solution.x
            );
        }
    }

    #[test]
    fn a_preparation_error_is_its_jobs() {
        let s = Settings::default();
        let prepare = |k: usize| match k {
            1 => Err(Error::problem("P", "bad")),
            k => Ok(job(k as f64)),
        };
        let mut out =
            solve_prepared(vec![0, 1, 2], prepare, None, &s, Some(2), &Stop::new()).unwrap();
        let alone = solve_many(vec![job(0.0), job(2.0)], None, &s, Some(1), &Stop::new()).unwrap();
        assert!(matches!(
            out[1],
            Err(Error::InvalidProblem { arg: "P", .. })
        ));
        assert_eq!(xs(&[out.remove(0), out.remove(1)]), xs(&alone));
    }

    #[test]
    fn a_set_stop_skips_the_rest() {
        let stop = Stop::new();
        stop.set();
        let out = solve_many(vec![job(1.0)], None, &Settings::default(), None, &stop).unwrap();
        assert!(matches!(out[0], Err(Error::Interrupted)));
        let e = solve_many(vec![], None, &Settings::default(), Some(0), &Stop::new());
        assert!(matches!(
            e,
            Err(Error::InvalidSettings {
                name: "threads",
                ..
            })
        ));
    }

    #[test]
    fn parameter_sets_start_from_the_same_solver() {
        let (problem, _) = job(0.0).form.into_problem().unwrap();
        for method in Method::ALL {
            let solver = Solver::new(method, problem.clone(), Settings::default()).unwrap();
            let params: Vec<Params> = (0..12)
                .map(|k| Params {
                    q: Some(vec![-(k as f64) / 4.0, -1.0]),
                    ..Default::default()
                })
                .collect();
            let one = solve_params(&solver, params.clone(), Some(1), &Stop::new()).unwrap();
            let two = solve_params(&solver, params.clone(), Some(2), &Stop::new()).unwrap();
            for (k, (a, b)) in one.iter().zip(&two).enumerate() {
                let (a, b) = (a.as_ref().unwrap(), b.as_ref().unwrap());
                assert_eq!(a.x, b.x, "{method:?} {k}");
                let mut alone = solver.clone();
                alone.update_q(params[k].q.as_ref().unwrap()).unwrap();
                assert_eq!(alone.solve().x, a.x, "{method:?} {k}");
            }
            let bad = vec![Params {
                q: Some(vec![1.0]),
                ..Default::default()
            }];
            let out = solve_params(&solver, bad, None, &Stop::new()).unwrap();
            assert!(matches!(
                out[0],
                Err(Error::InvalidProblem { arg: "q", .. })
            ));
        }
    }
}
