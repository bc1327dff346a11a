"""One-shot solves in qpsolvers form: :func:`solve_qp` and :func:`solve_problem`."""

from __future__ import annotations

from typing import Any

import numpy as np

from ._convert import (
    FloatArray,
    _check_pair,
    as_vector,
    from_qpsolvers_form,
    is_sparse,
    matrix_spec,
    problem_error,
)
from ._core import METHODS, CoreSolver, InvalidSettingsError
from ._solution import Solution
from ._types import Result, Status

#: Accepted values of the ``solver`` argument: ``"auto"`` and every core method.
SOLVERS: tuple[str, ...] = ("auto", *METHODS)


#: "auto" sends dense problems to "nnls" while n and the number of constraint rows (rows of
#: G and A, plus the variables with a finite bound) are both at most these; see
#: :func:`resolve_method` and BENCHMARKS.md ("NNLS") for the measured crossover against ADMM.
AUTO_NNLS_MAX_N = 150
AUTO_NNLS_MAX_ROWS = 600


def resolve_method(solver: str, n: int = 0, m: int = 0, sparse: bool = True) -> str:
    """The core method that ``solver`` selects for a problem of ``n`` variables and ``m``
    constraint rows (bounded variables included).

    ``"auto"`` picks ``"nnls"`` for dense problems with ``n <= AUTO_NNLS_MAX_N`` (150) and
    ``m <= AUTO_NNLS_MAX_ROWS`` (600). Measured (``benches/nnls_auto_crossover.py``,
    BENCHMARKS.md "NNLS"): NNLS is faster than ADMM, at default and at 1e-9 tolerances, on
    random dense QPs up to n = 100 and on condensed MPC QPs up to n = 400; on random dense QPs
    with ~n active constraints it falls behind ADMM at default tolerances from n = 200 (the
    active set grows with the number of active constraints, ADMM does not). Everything else
    (sparse input, larger problems) goes to ``"admm"``, which handles any convex QP at any
    size. Planned: strictly convex dense MPC problems to ``"gpad"``.
    """
    if solver == "auto":
        small = n <= AUTO_NNLS_MAX_N and m <= AUTO_NNLS_MAX_ROWS
        return "nnls" if (not sparse and small) else "admm"
    if solver not in METHODS:
        raise InvalidSettingsError(
            f"invalid setting `solver`: must be one of {', '.join(SOLVERS)}, got {solver!r}"
        )
    return solver


def _bounded(lb: Any, ub: Any, n: int) -> int:
    """Number of variables with a finite bound (each is a constraint row for NNLS). A bound
    vector of the wrong length is left to the core's validation, which names it."""
    finite = np.zeros(n, dtype=bool)
    for v in (lb, ub):
        if v is not None and v.shape == (n,):
            finite |= np.isfinite(v)
    return int(finite.sum())


#: Status values whose x is a solution (``Status.has_solution``).
_HAS_SOLUTION = frozenset(s.value for s in Status if s.has_solution)


def _is_f64(value: Any, ndim: int) -> bool:
    return type(value) is np.ndarray and value.dtype == np.float64 and value.ndim == ndim


def _fast_dense(P: Any, q: Any, G: Any, h: Any, A: Any, b: Any, lb: Any, ub: Any) -> bool:
    """True for the common dense case: float64 numpy arrays of the right dimensions (any
    strides), which ``CoreSolver.dense_qp`` validates and stacks in one pass in Rust."""
    return (
        _is_f64(P, 2)
        and _is_f64(q, 1)
        and (G is None or (_is_f64(G, 2) and _is_f64(h, 1)))
        and (A is None or (_is_f64(A, 2) and _is_f64(b, 1)))
        and (lb is None or _is_f64(lb, 1))
        and (ub is None or _is_f64(ub, 1))
    )


def _solve(
    data: tuple[Any, ...], solver: str, initvals: Any, verbose: bool, settings: dict[str, Any]
) -> tuple[dict[str, Any], int]:
    """Solve qpsolvers-form data ``(P, q, G, h, A, b, lb, ub)``: the core's result dict and
    the number of inequality rows."""
    P, q, G, h, A, b, lb, ub = data
    settings = {**settings, "verbose": verbose}
    if (G is None) != (h is None):
        _check_pair(G, h, "G", "h")
    if (A is None) != (b is None):
        _check_pair(A, b, "A", "b")
    if _fast_dense(P, q, G, h, A, b, lb, ub):
        n = q.shape[0]
        m_ineq = 0 if G is None else G.shape[0]
        if solver == "auto":
            rows = m_ineq + (0 if A is None else A.shape[0])
            if rows + n > AUTO_NNLS_MAX_ROWS:
                rows += _bounded(lb, ub, n)
            method = resolve_method(solver, n, rows, False)
        else:
            method = resolve_method(solver)
        core = CoreSolver.dense_qp(method, P, q, G, h, A, b, lb, ub, settings)
    else:
        qp = from_qpsolvers_form(P, q, G, h, A, b, lb, ub)
        n, m_ineq = qp.q.shape[0], qp.m_ineq
        if solver == "auto":
            rows = qp.m_ineq + qp.m_eq + _bounded(qp.lb, qp.ub, n)
            sparse = is_sparse(qp.P) or (qp.A is not None and is_sparse(qp.A))
            method = resolve_method(solver, n, rows, sparse)
        else:
            method = resolve_method(solver)
        core = CoreSolver(
            method,
            matrix_spec(qp.P),
            False,
            qp.q,
            None if qp.A is None else matrix_spec(qp.A),
            qp.l,
            qp.u,
            qp.lb,
            qp.ub,
            settings,
        )
    if initvals is not None:
        x0 = as_vector(initvals, "initvals")
        if x0.shape[0] != n:
            raise problem_error("initvals", f"has length {x0.shape[0]}, expected n = {n}")
        core.warm_start(x0, None)
    return core.solve(), m_ineq


def solve_problem(
    problem: Any,
    solver: str = "auto",
    initvals: Any = None,
    verbose: bool = False,
    **settings: Any,
) -> Solution:
    """Solve a qpsolvers-form problem and return its :class:`Solution`.

    Parameters
    ----------
    problem :
        A :class:`ferroqp.Problem` or ``qpsolvers.Problem`` (anything with attributes P, q,
        G, h, A, b, lb, ub).
    solver :
        ``"auto"`` (see :func:`resolve_method`) or a method name from ``ferroqp.METHODS``.
    initvals :
        Primal guess used to warm-start the solver.
    verbose :
        Print solver progress.
    **settings :
        Solver settings (OSQP names: eps_abs, eps_rel, max_iter, rho, polish, time_limit,
        ...; see ``ferroqp.SETTINGS_DEFAULTS``).

    Raises
    ------
    InvalidProblemError
        If the problem data is malformed; the message names the argument.
    InvalidSettingsError
        If ``solver`` or a setting is unknown or out of range.
    """
    data = tuple(getattr(problem, k, None) for k in ("P", "q", "G", "h", "A", "b", "lb", "ub"))
    raw, m_ineq = _solve(data, solver, initvals, verbose, settings)
    res = Result.from_core(raw)
    certificate = res.certificate
    if certificate is not None and certificate[0] == "primal":
        _, y, y_box = certificate
        certificate = ("primal", y[:m_ineq], y[m_ineq:], y_box)
    solution = Solution(
        problem=problem,
        found=res.status.has_solution,
        extras={
            "status": res.status.value,
            "iterations": res.iterations,
            "primal_residual": res.prim_res,
            "dual_residual": res.dual_res,
            "setup_time": res.setup_time,
            "solve_time": res.solve_time,
            "polished": res.polished,
            "rho": res.rho,
            "certificate": certificate,
            "message": res.message,
        },
    )
    if solution.found:
        solution.x = res.x
        solution.z = res.y[:m_ineq]
        solution.y = res.y[m_ineq:]
        solution.z_box = res.y_box
        solution.obj = res.obj
    return solution


def solve_qp(
    P: Any,
    q: Any,
    G: Any = None,
    h: Any = None,
    A: Any = None,
    b: Any = None,
    lb: Any = None,
    ub: Any = None,
    solver: str = "auto",
    initvals: Any = None,
    verbose: bool = False,
    **settings: Any,
) -> FloatArray | None:
    r"""Solve a quadratic program, qpsolvers style.

    .. math::

        \min_x \tfrac12 x^T P x + q^T x \quad\text{s.t.}\quad
        G x \le h,\; A x = b,\; lb \le x \le ub

    Matrices may be numpy arrays, nested lists or scipy.sparse matrices (if any of P, G, A
    is sparse, the problem is solved as sparse); ``P = None`` means a zero cost matrix.
    ``h`` may hold ``+inf`` (no constraint on that row), ``lb``/``ub`` may hold ``-inf``/
    ``+inf``.

    Parameters
    ----------
    solver :
        ``"auto"`` or a method name from ``ferroqp.METHODS``. ``"auto"`` picks ``"nnls"``
        for dense problems with n <= 150 and at most 600 constraint rows (bounded variables
        included), ``"admm"`` otherwise (see :func:`resolve_method`).
    initvals :
        Primal guess used to warm-start the solver.
    verbose :
        Print solver progress.
    **settings :
        Solver settings with OSQP's names (see ``ferroqp.SETTINGS_DEFAULTS``).

    Returns
    -------
    :
        The solution x when the status is ``solved`` or ``solved_inaccurate``, else ``None``
        (use :func:`solve_problem` to see the status).

    Raises
    ------
    InvalidProblemError
        If the problem data is malformed; the message names the argument.
    InvalidSettingsError
        If ``solver`` or a setting is unknown or out of range.
    """
    raw, _ = _solve((P, q, G, h, A, b, lb, ub), solver, initvals, verbose, settings)
    return raw["x"] if raw["status"] in _HAS_SOLUTION else None
