//! Batches: the cores of `ferroqp.solve_many` and `Solver.solve_many` (conversion only; the
//! core's `batch` module runs them), with the GIL released and Python's signal handlers
//! polled ([`watched`]), so that Ctrl-C stops the whole batch with one KeyboardInterrupt.

use std::collections::VecDeque;
use std::sync::mpsc::{self, RecvTimeoutError};

use ferroqp::batch::{self, Job, Params, Stop};
use ferroqp::watch::INTERRUPT_POLL;
use ferroqp::{DenseMatrix, Matrix, QpsolversForm};
use numpy::ndarray::IxDyn;
use numpy::{IntoPyArray, PyArray, PyArrayMethods, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyList, PyTuple};

use crate::convert::{self, problem_err, setting_err};
use crate::core_solver::CoreSolver;
use crate::result::result_object;
use crate::solve::settings;
use crate::{guarded, interrupted, signals_pending, to_py};

/// The qpsolvers fields (`P, q, G, h, A, b, lb, ub`, the order of `solve_qp`'s positional
/// arguments).
const FIELDS: usize = 8;

/// Matrix and vector entries per thread converted and solved at a time (256 KB): a whole
/// batch converted first is out of cache by the time it is solved (1000 AFTI-16 QPs, 50 MB,
/// solved 1.3–1.6× slower than in chunks of 10 problems), and each chunk costs a thread
/// start, which tiny problems must share.
const CHUNK_VALUES_PER_THREAD: usize = 32_768;

/// Runs `work`, a batch on `threads` threads, with the GIL released; a Ctrl-C stops it and
/// is raised here. On one thread it runs on this one, whose solves poll the signal handlers
/// as a single solve does. Otherwise it runs on a thread of the batch's pool while this
/// thread waits for it ([`wait`]).
fn watched<T: Send>(
    py: Python<'_>,
    threads: Option<usize>,
    work: impl FnOnce(&Stop) -> T + Send,
) -> PyResult<T> {
    if batch::thread_count(threads).map_err(to_py)? == 1 {
        let stop = Stop::on_hook();
        let out = py.detach(|| guarded(|| work(&stop)))?;
        return if stop.is_set() {
            Err(interrupted())
        } else {
            Ok(out)
        };
    }
    let pool = batch::pool(threads).map_err(to_py)?;
    let stop = Stop::new();
    let out = pool.in_place_scope(|scope| {
        let (tx, rx) = mpsc::channel();
        let stop = &stop;
        scope.spawn(move |_| {
            // A closed receiver cannot happen: this thread waits for the answer.
            let _ = tx.send(guarded(|| work(stop)));
        });
        py.detach(|| wait(rx, stop))
    });
    if stop.is_set() {
        return Err(interrupted());
    }
    out
}

/// Waits, without the GIL, for the answer of work sent to a batch's pool; polls Python's
/// signal handlers every [`INTERRUPT_POLL`] meanwhile, and on a signal sets `stop` (the
/// pool's solves poll it), so the work ends soon after.
fn wait<T>(rx: mpsc::Receiver<PyResult<T>>, stop: &Stop) -> PyResult<T> {
    loop {
        match rx.recv_timeout(INTERRUPT_POLL) {
            Ok(out) => return out,
            Err(RecvTimeoutError::Timeout) => {
                if !stop.is_set() && signals_pending() {
                    stop.set();
                }
            }
            Err(RecvTimeoutError::Disconnected) => {
                return Err(pyo3::exceptions::PyRuntimeError::new_err(
                    "ferroqp internal error (please report): the batch thread ended without an \
                     answer",
                ))
            }
        }
    }
}

/// `threads`: None (one per logical CPU) or a positive int.
fn threads(obj: Option<&Bound<'_, PyAny>>) -> PyResult<Option<usize>> {
    let Some(obj) = obj.filter(|o| !o.is_none()) else {
        return Ok(None);
    };
    let bad = || setting_err("threads", format!("must be None or an int ≥ 1, got {obj}"));
    if obj.is_instance_of::<PyBool>() {
        return Err(bad());
    }
    match obj.extract::<i64>() {
        Ok(k) if k >= 1 => Ok(Some(k as usize)),
        _ => Err(bad()),
    }
}

/// A C-contiguous, aligned float64 matrix of a problem, copied by the thread that solves the
/// problem rather than by the converting thread: the copies (52 KB per AFTI-16 QP, most of a
/// conversion) then run in parallel, and the data is in the solving core's cache, where a copy
/// made by the converting thread had to travel between the cores.
struct InPlace {
    arg: &'static str,
    data: *const f64,
    rows: usize,
    cols: usize,
}

// SAFETY: the array is held by the batch ([`Chunks::held`]) until its solves have ended, and
// is only read, as numpy's own routines read arrays without the GIL.
unsafe impl Send for InPlace {}

impl InPlace {
    /// `obj` as an in-place matrix if it is such an array (others are converted at once).
    fn of(arg: &'static str, obj: &Bound<'_, PyAny>, allow_row: bool) -> Option<Self> {
        let arr = obj.cast::<PyArray<f64, IxDyn>>().ok()?;
        if !(arr.is_c_contiguous() && arr.is_aligned()) {
            return None;
        }
        let (rows, cols) = match *arr.shape() {
            [r, c] => (r, c),
            [c] if allow_row => (1, c),
            _ => return None,
        };
        (rows * cols > 0).then(|| Self {
            arg,
            data: arr.data(),
            rows,
            cols,
        })
    }

    /// The core's matrix (as `convert::matrix` makes it).
    fn matrix(&self) -> ferroqp::Result<Matrix> {
        // SAFETY: the array holds `rows × cols` entries from `data`, alive (see above).
        let values = unsafe { std::slice::from_raw_parts(self.data, self.rows * self.cols) };
        DenseMatrix::new(self.arg, self.rows, self.cols, values.to_vec()).map(Matrix::Dense)
    }
}

/// A converted problem of `solve_many` whose in-place matrices P, G, A (in that order) are
/// yet to be copied, on the thread that solves it ([`Pending::into_job`]).
struct Pending {
    job: Job,
    in_place: [Option<InPlace>; 3],
}

impl Pending {
    fn into_job(self) -> ferroqp::Result<Job> {
        let Pending { mut job, in_place } = self;
        let [p, g, a] = in_place;
        let form = &mut job.form;
        for (slot, m) in [(&mut form.p, p), (&mut form.g, g), (&mut form.a, a)] {
            if let Some(m) = m {
                *slot = Some(m.matrix()?);
            }
        }
        Ok(job)
    }
}

/// One problem of `solve_many`: an object with the qpsolvers fields (a `qpsolvers.Problem`,
/// a `ferroqp.Problem`) or a tuple of `solve_qp`'s positional arguments. Its in-place
/// matrices are pushed to `held`; its errors are those `solve_qp` raises, in the same order.
fn job<'py>(
    item: &Bound<'py, PyAny>,
    x0: Option<&Bound<'py, PyAny>>,
    held: &mut Vec<Bound<'py, PyAny>>,
) -> PyResult<Pending> {
    let py = item.py();
    let mut args: [Option<Bound<'_, PyAny>>; FIELDS] = Default::default();
    if let Ok(t) = item.cast::<PyTuple>() {
        if !(2..=FIELDS).contains(&t.len()) {
            return Err(problem_err(
                "problems",
                format!(
                    "an argument tuple holds (P, q[, G, h, A, b, lb, ub]), got {} items",
                    t.len()
                ),
            ));
        }
        for (slot, value) in args.iter_mut().zip(t.iter()) {
            *slot = Some(value);
        }
    } else {
        let names = [
            pyo3::intern!(py, "P"),
            pyo3::intern!(py, "q"),
            pyo3::intern!(py, "G"),
            pyo3::intern!(py, "h"),
            pyo3::intern!(py, "A"),
            pyo3::intern!(py, "b"),
            pyo3::intern!(py, "lb"),
            pyo3::intern!(py, "ub"),
        ];
        for (slot, name) in args.iter_mut().zip(names) {
            *slot = item.getattr(name).ok();
        }
    }
    let present = |i: usize| args[i].as_ref().filter(|v| !v.is_none());
    let q = present(1).ok_or_else(|| problem_err("q", "is required (the linear cost vector)"))?;
    let mut in_place: [Option<InPlace>; 3] = Default::default();
    let mut matrix = |k: usize, arg: &'static str, i: usize, allow_row: bool| {
        let Some(obj) = present(i) else {
            return Ok(None);
        };
        if let Some(m) = InPlace::of(arg, obj, allow_row) {
            held.push(obj.clone());
            in_place[k] = Some(m);
            return Ok(None);
        }
        convert::matrix(arg, obj, allow_row).map(Some)
    };
    let form = (|| {
        Ok(QpsolversForm {
            p: matrix(0, "P", 0, false)?,
            q: convert::vector("q", q)?,
            g: matrix(1, "G", 2, true)?,
            h: convert::opt_vector("h", present(3))?,
            a: matrix(2, "A", 4, true)?,
            b: convert::opt_vector("b", present(5))?,
            lb: convert::opt_vector("lb", present(6))?,
            ub: convert::opt_vector("ub", present(7))?,
        })
    })();
    let form = match form {
        Ok(f) => f,
        Err(e) => {
            // The matrices before the bad argument come first, as in `solve_qp`'s conversion.
            for m in in_place.iter().flatten() {
                m.matrix().map_err(to_py)?;
            }
            return Err(e);
        }
    };
    Ok(Pending {
        job: Job {
            form,
            x0: convert::opt_vector("initvals", x0)?,
        },
        in_place,
    })
}

/// The core of ``ferroqp.solve_many``: per problem, ``(Result, method, first_iterations,
/// m_ineq)`` as ``solve_qpsolvers`` returns them (with ``x_only``, x or None as ``solve_qp``
/// returns it), or the exception that problem raised. The problems are converted and solved
/// chunk by chunk ([`CHUNK_VALUES_PER_THREAD`]); on a pool, the next chunks are converted
/// while the previous ones are solved ([`CHUNKS_IN_FLIGHT`]).
#[pyfunction]
#[pyo3(signature = (problems, solver, initvals, threads, x_only, verbose, settings))]
#[allow(clippy::too_many_arguments)]
pub(crate) fn solve_many<'py>(
    py: Python<'py>,
    problems: &Bound<'py, PyAny>,
    solver: Option<&Bound<'py, PyAny>>,
    initvals: Option<&Bound<'py, PyAny>>,
    threads: Option<&Bound<'py, PyAny>>,
    x_only: bool,
    verbose: Option<&Bound<'py, PyAny>>,
    settings: Option<&Bound<'py, PyDict>>,
) -> PyResult<Bound<'py, PyList>> {
    let method = convert::solver(solver)?;
    let s = self::settings(method, verbose, settings)?;
    let threads = self::threads(threads)?;
    let budget = CHUNK_VALUES_PER_THREAD * batch::thread_count(threads).map_err(to_py)?;
    let items: Vec<Bound<'py, PyAny>> = problems
        .try_iter()
        .map_err(|_| problem_err("problems", "must be an iterable of problems"))?
        .collect::<PyResult<_>>()?;
    let guesses: Option<Vec<Bound<'py, PyAny>>> = match initvals.filter(|v| !v.is_none()) {
        None => None,
        Some(v) => {
            let v: Vec<_> = v.try_iter()?.collect::<PyResult<_>>()?;
            if v.len() != items.len() {
                return Err(problem_err(
                    "initvals",
                    format!(
                        "has {} entries, expected one per problem ({})",
                        v.len(),
                        items.len()
                    ),
                ));
            }
            Some(v)
        }
    };
    let mut chunks = Chunks {
        items: &items,
        guesses: guesses.as_deref(),
        at: 0,
        budget,
        held: Vec::new(),
    };
    let out = PyList::empty(py);
    if batch::thread_count(threads).map_err(to_py)? == 1 {
        for chunk in chunks.by_ref() {
            let (converted, jobs) = split(chunk);
            let solved = watched(py, threads, |stop| {
                batch::solve_prepared(jobs, Pending::into_job, method, &s, threads, stop)
            })?;
            append(py, converted, solved, x_only, &out)?;
        }
        return Ok(out);
    }
    // On a pool, this thread converts the next chunks (which needs the GIL) while the pool
    // solves the previous ones, so that its threads neither wait for the conversion nor fall
    // asleep between chunks.
    let pool = batch::pool(threads).map_err(to_py)?;
    let stop = Stop::new();
    pool.in_place_scope(|scope| {
        let mut in_flight = VecDeque::with_capacity(CHUNKS_IN_FLIGHT);
        loop {
            while in_flight.len() < CHUNKS_IN_FLIGHT && !stop.is_set() {
                let Some(chunk) = chunks.next() else { break };
                let (converted, jobs) = split(chunk);
                let (tx, rx) = mpsc::channel();
                let (stop, s) = (&stop, &s);
                scope.spawn(move |_| {
                    // A closed receiver means that this thread gave up the batch.
                    let _ = tx.send(guarded(|| {
                        batch::solve_prepared(jobs, Pending::into_job, method, s, threads, stop)
                    }));
                });
                in_flight.push_back((converted, rx));
            }
            let Some((converted, rx)) = in_flight.pop_front() else {
                break;
            };
            let solved = py.detach(|| wait(rx, &stop))?;
            if !stop.is_set() {
                append(py, converted, solved, x_only, &out)?;
            }
        }
        if stop.is_set() {
            Err(interrupted())
        } else {
            Ok(out)
        }
    })
}

/// Chunks solved on a pool at a time: one being solved, one queued behind it.
const CHUNKS_IN_FLIGHT: usize = 2;

/// `solve_many`'s problems, converted chunk by chunk ([`CHUNK_VALUES_PER_THREAD`]).
struct Chunks<'a, 'py> {
    items: &'a [Bound<'py, PyAny>],
    guesses: Option<&'a [Bound<'py, PyAny>]>,
    /// The first problem not yet converted.
    at: usize,
    /// Matrix and vector entries per chunk.
    budget: usize,
    /// The arrays read in place ([`InPlace`]), held until the batch's solves have ended.
    held: Vec<Bound<'py, PyAny>>,
}

impl Iterator for Chunks<'_, '_> {
    type Item = Vec<PyResult<Pending>>;

    fn next(&mut self) -> Option<Self::Item> {
        let mut chunk = Vec::new();
        let mut values = 0;
        while self.at < self.items.len() && values < self.budget {
            let i = self.at;
            let j = job(&self.items[i], self.guesses.map(|g| &g[i]), &mut self.held);
            values += j.as_ref().map_or(0, stored_values);
            chunk.push(j);
            self.at += 1;
        }
        (!chunk.is_empty()).then_some(chunk)
    }
}

/// Matrix and vector entries a problem holds.
fn stored_values(j: &Pending) -> usize {
    let f = &j.job.form;
    let matrices: usize = [&f.p, &f.g, &f.a]
        .into_iter()
        .flatten()
        .map(|m| m.values().len())
        .sum();
    let in_place: usize = j.in_place.iter().flatten().map(|m| m.rows * m.cols).sum();
    matrices + in_place + f.q.len()
}

/// A chunk's conversion errors, kept with their problem (`Err`), and the converted problems
/// for the core in order (`Ok(k)`: the `k`-th of them).
type Converted = Vec<Result<usize, PyErr>>;

fn split(chunk: Vec<PyResult<Pending>>) -> (Converted, Vec<Pending>) {
    let mut converted = Vec::with_capacity(chunk.len());
    let mut jobs = Vec::with_capacity(chunk.len());
    for j in chunk {
        converted.push(j.map(|j| {
            jobs.push(j);
            jobs.len() - 1
        }));
    }
    (converted, jobs)
}

/// Appends a chunk's answers to `out`, in the order of its problems.
fn append<'py>(
    py: Python<'py>,
    converted: Converted,
    solved: ferroqp::Result<Vec<ferroqp::Result<(ferroqp::AutoSolution, usize)>>>,
    x_only: bool,
    out: &Bound<'py, PyList>,
) -> PyResult<()> {
    let mut solved: Vec<Option<_>> = solved.map_err(to_py)?.into_iter().map(Some).collect();
    for c in converted {
        let entry = match c {
            Err(e) => e.into_value(py).into_bound(py).into_any(),
            Ok(k) => match solved[k].take().expect("each answer is taken once") {
                Err(e) => to_py(e).into_value(py).into_bound(py).into_any(),
                Ok((a, _)) if x_only => {
                    if a.solution.status.has_solution() {
                        a.solution.x.into_pyarray(py).into_any()
                    } else {
                        py.None().into_bound(py)
                    }
                }
                Ok((a, m_ineq)) => (
                    result_object(py, a.solution)?,
                    a.method,
                    a.first_iterations,
                    m_ineq,
                )
                    .into_pyobject(py)?
                    .into_any(),
            },
        };
        out.append(entry)?;
    }
    Ok(())
}

/// One argument of `Solver.solve_many`: a vector for every set, or one row per set.
enum Column {
    Shared(Vec<f64>),
    Each(Vec<Vec<f64>>),
}

fn column(arg: &'static str, obj: Option<&Bound<'_, PyAny>>) -> PyResult<Option<Column>> {
    let Some(obj) = obj.filter(|o| !o.is_none()) else {
        return Ok(None);
    };
    let arr = convert::float_array(arg, obj)?;
    let shape = arr.shape().to_vec();
    let flat = convert::entries(&arr)?;
    Ok(Some(match shape[..] {
        [_] => Column::Shared(flat),
        [_, 0] => Column::Each(vec![vec![]; shape[0]]),
        [_, c] => Column::Each(flat.chunks(c).map(<[f64]>::to_vec).collect()),
        _ => {
            return Err(problem_err(
                arg,
                format!("must be a vector or one row per parameter set, got shape {shape:?}"),
            ))
        }
    }))
}

/// The core of ``Solver.solve_many``: per parameter set, the ``Result`` of its solve on a
/// copy of ``solver``, or the exception its data raised.
#[pyfunction]
#[pyo3(signature = (solver, q, l, u, lb, ub, x0, y0, threads))]
#[allow(clippy::too_many_arguments)]
pub(crate) fn solve_params<'py>(
    py: Python<'py>,
    solver: PyRef<'py, CoreSolver>,
    q: Option<&Bound<'py, PyAny>>,
    l: Option<&Bound<'py, PyAny>>,
    u: Option<&Bound<'py, PyAny>>,
    lb: Option<&Bound<'py, PyAny>>,
    ub: Option<&Bound<'py, PyAny>>,
    x0: Option<&Bound<'py, PyAny>>,
    y0: Option<&Bound<'py, PyAny>>,
    threads: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyList>> {
    let threads = self::threads(threads)?;
    let named = [
        ("q", q),
        ("l", l),
        ("u", u),
        ("lb", lb),
        ("ub", ub),
        ("x0", x0),
        ("y0", y0),
    ];
    let mut columns = Vec::with_capacity(named.len());
    let mut sets: Option<(&str, usize)> = None;
    for (arg, obj) in named {
        let c = column(arg, obj)?;
        if let Some(Column::Each(rows)) = &c {
            match sets {
                Some((first, k)) if k != rows.len() => {
                    return Err(problem_err(
                        arg,
                        format!(
                            "has {} rows, but `{first}` has {k}: each 2-D argument holds one \
                             row per parameter set",
                            rows.len()
                        ),
                    ))
                }
                Some(_) => {}
                None => sets = Some((arg, rows.len())),
            }
        }
        columns.push(c);
    }
    let Some((_, k)) = sets else {
        return Err(problem_err(
            "q",
            "no argument holds one row per parameter set: give at least one of q, l, u, lb, \
             ub, x0, y0 as a 2-D array",
        ));
    };
    let pick = |c: &Option<Column>, i: usize| match c {
        None => None,
        Some(Column::Shared(v)) => Some(v.clone()),
        Some(Column::Each(rows)) => Some(rows[i].clone()),
    };
    let params: Vec<Params> = (0..k)
        .map(|i| Params {
            q: pick(&columns[0], i),
            l: pick(&columns[1], i),
            u: pick(&columns[2], i),
            lb: pick(&columns[3], i),
            ub: pick(&columns[4], i),
            x0: pick(&columns[5], i),
            y0: pick(&columns[6], i),
        })
        .collect();
    let template = solver.inner();
    let solved = watched(py, threads, |stop| {
        batch::solve_params(template, params, threads, stop)
    })?
    .map_err(to_py)?;
    let out = PyList::empty(py);
    for r in solved {
        match r {
            Ok(sol) => out.append(result_object(py, sol)?)?,
            Err(e) => out.append(to_py(e).into_value(py))?,
        }
    }
    Ok(out)
}
