//! `ferroqp.solve_qp`, compiled: its common call (float64 numpy data, no `initvals`, a method
//! named or "auto" on a problem surely in its first tier) runs setup and solve in one call
//! here, since a Python-level wrapper alone (its argument and keyword handling) cost a sixth
//! of a small solve. Every other call goes on to the Python implementation,
//! `ferroqp._solve._solve_qp`, looked up once per process.

use crate::{dense_float64, dense_problem, guarded, to_py};
use ferroqp::{Method, Solver};
use numpy::{IntoPyArray, PyArray1, PyArray2, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use pyo3::types::{PyBool, PyDict, PyString};

/// "auto", first tier: dense problems with at most this many variables, and at most
/// [`AUTO_NNLS_MAX_ROWS`] constraint rows (rows of G and A plus the variables with a finite
/// bound), go to NNLS (`ferroqp._solve.auto_plan` reads both from here).
pub(crate) const AUTO_NNLS_MAX_N: usize = 150;
pub(crate) const AUTO_NNLS_MAX_ROWS: usize = 600;

/// The rows of an optional 2-D float64 array (0 for None), or None for anything else.
fn rows_of(m: Option<&Bound<'_, PyAny>>) -> Option<usize> {
    match m {
        Some(m) if !m.is_none() => m.cast::<PyArray2<f64>>().ok().map(|a| a.shape()[0]),
        _ => Some(0),
    }
}

/// The method of the fast path: `solver` when it names one, NNLS for "auto" when the first
/// tier surely applies (n and rows + n within its limits, so no need to count the bounded
/// variables); None otherwise, for the general path.
fn fast_method(
    solver: &Bound<'_, PyAny>,
    q: &Bound<'_, PyAny>,
    g: Option<&Bound<'_, PyAny>>,
    a: Option<&Bound<'_, PyAny>>,
) -> Option<Method> {
    let name = solver.cast::<PyString>().ok()?.to_cow().ok()?;
    if name != "auto" {
        return name.parse().ok();
    }
    let n = q.cast::<PyArray1<f64>>().ok()?.len();
    let rows = rows_of(g)? + rows_of(a)?;
    (n <= AUTO_NNLS_MAX_N && rows + n <= AUTO_NNLS_MAX_ROWS).then_some(Method::Nnls)
}

/// Solve a quadratic program, qpsolvers style.
///
/// .. math::
///
///     \min_x \tfrac12 x^T P x + q^T x \quad\text{s.t.}\quad
///     G x \le h,\; A x = b,\; lb \le x \le ub
///
/// Matrices may be numpy arrays, nested lists or scipy.sparse matrices (if any of P, G, A
/// is sparse, the problem is solved as sparse); ``P = None`` means a zero cost matrix.
/// ``h`` may hold ``+inf`` (no constraint on that row), ``lb``/``ub`` may hold ``-inf``/
/// ``+inf``.
///
/// Parameters
/// ----------
/// solver :
///     ``"auto"`` (the default; ``None`` means the same, as for
///     :func:`ferroqp.solve_problem`) or a method name from
///     ``ferroqp.METHODS``. ``"auto"`` picks ``"nnls"`` for dense problems with n <= 150
///     and at most 600 constraint rows (bounded variables included), and for dense problems
///     up to n = 1000 and 4000 rows too, where at loose tolerances (1e-3, the defaults) NNLS
///     gets a budget of n/2 active-set changes and ADMM takes over if that runs out;
///     ``"admm"`` otherwise (see :func:`ferroqp._solve.auto_plan`).
/// initvals :
///     Primal guess used to warm-start the solver.
/// verbose :
///     Print solver progress (a bool; ``None`` means False).
/// **settings :
///     Solver settings with OSQP's names (see ``ferroqp.SETTINGS_DEFAULTS``).
///
/// Returns
/// -------
/// :
///     The solution x when the status is ``solved`` or ``solved_inaccurate``, else ``None``
///     (use :func:`ferroqp.solve_problem` to see the status).
///
/// Raises
/// ------
/// InvalidProblemError
///     If the problem data is malformed; the message names the argument.
/// InvalidSettingsError
///     If ``solver``, ``verbose`` or a setting is unknown or out of range.
#[pyfunction]
#[pyo3(
    signature = (P, q, G=None, h=None, A=None, b=None, lb=None, ub=None, solver=None,
                 initvals=None, verbose=None, **settings),
    text_signature = "(P, q, G=None, h=None, A=None, b=None, lb=None, ub=None, \
                      solver='auto', initvals=None, verbose=False, **settings)"
)]
#[allow(non_snake_case, clippy::too_many_arguments)]
pub(crate) fn solve_qp<'py>(
    py: Python<'py>,
    P: &Bound<'py, PyAny>,
    q: &Bound<'py, PyAny>,
    G: Option<&Bound<'py, PyAny>>,
    h: Option<&Bound<'py, PyAny>>,
    A: Option<&Bound<'py, PyAny>>,
    b: Option<&Bound<'py, PyAny>>,
    lb: Option<&Bound<'py, PyAny>>,
    ub: Option<&Bound<'py, PyAny>>,
    solver: Option<&Bound<'py, PyAny>>,
    initvals: Option<&Bound<'py, PyAny>>,
    verbose: Option<&Bound<'py, PyAny>>,
    settings: Option<&Bound<'py, PyDict>>,
) -> PyResult<Bound<'py, PyAny>> {
    let settings = match settings {
        Some(d) => d.clone(),
        None => PyDict::new(py),
    };
    let auto = pyo3::intern!(py, "auto").as_any();
    let solver = solver.filter(|s| !s.is_none()).unwrap_or(auto);
    // Any value but None goes on as given, for the settings' own check (a bool).
    let off = PyBool::new(py, false);
    let verbose = verbose.filter(|v| !v.is_none()).unwrap_or(off.as_any());
    let fast = initvals.is_none_or(|v| v.is_none()) && dense_float64(P, q, G, h, A, b, lb, ub);
    if let Some(method) = fast.then(|| fast_method(solver, q, G, A)).flatten() {
        settings.set_item(pyo3::intern!(py, "verbose"), verbose)?;
        let (s, make) = dense_problem(P, q, G, h, A, b, lb, ub, &settings)?;
        // Setup and solve in one release of the GIL.
        let sol = py
            .detach(|| {
                guarded(|| {
                    make()
                        .and_then(|pr| Solver::new(method, pr, s))
                        .map(|mut sv| sv.solve())
                })
            })?
            .map_err(to_py)?;
        return Ok(if sol.status.has_solution() {
            sol.x.into_pyarray(py).into_any()
        } else {
            py.None().into_bound(py)
        });
    }
    static GENERAL: PyOnceLock<Py<PyAny>> = PyOnceLock::new();
    let general = GENERAL.import(py, "ferroqp._solve", "_solve_qp")?;
    general.call1((
        P, q, G, h, A, b, lb, ub, solver, initvals, verbose, settings,
    ))
}
