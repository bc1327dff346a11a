"""One-shot solves in qpsolvers form: :func:`solve_problem`, and the general path of the
compiled ``ferroqp.solve_qp`` (``rust/ferroqp-py/src/one_shot.rs``)."""

from __future__ import annotations

from dataclasses import replace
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
from ._core import (
    AUTO_NNLS_MAX_N,
    AUTO_NNLS_MAX_ROWS,
    METHODS,
    CoreSolver,
    InvalidSettingsError,
    default_settings,
    dense_float64,
)
from ._solution import Solution
from ._types import Result

#: Accepted values of the ``solver`` argument: ``"auto"`` and every core method (``None``
#: means ``"auto"``).
SOLVERS: tuple[str, ...] = ("auto", *METHODS)

# "auto", first tier: dense problems with n and the number of constraint rows (rows of G and
# A, plus the variables with a finite bound) at most AUTO_NNLS_MAX_N and AUTO_NNLS_MAX_ROWS
# go to "nnls", unbudgeted. The two come from the extension: its solve_qp takes this tier
# itself when rows + n is within the limit (so the bounded variables need no count).

#: "auto", second tier: larger dense problems up to these sizes go to "nnls" too; at loose
#: tolerances (``max(eps_abs, eps_rel) >= AUTO_HANDOVER_MIN_EPS``) with a budget of
#: ``AUTO_BUDGET_PER_VAR * n`` active-set changes, after which "admm" takes over. See
#: :func:`auto_plan` and BENCHMARKS.md ("Where auto switches").
AUTO_TRY_MAX_N = 1000
AUTO_TRY_MAX_ROWS = 4000
AUTO_BUDGET_PER_VAR = 0.5
AUTO_HANDOVER_MIN_EPS = 1e-3

_DEFAULTS = default_settings()

#: NNLS statuses after which the budgeted tier hands over to ADMM.
_HAND_OVER = frozenset({"max_iterations", "solved_inaccurate", "numerical_error"})
#: Status ranks for keeping the better of the NNLS and ADMM answers (lower is better).
_RANK = {"solved": 0, "primal_infeasible": 0, "dual_infeasible": 0, "solved_inaccurate": 1}


def auto_plan(n: int, m: int, sparse: bool, eps: float = 1e-3) -> tuple[str, int | None]:
    """What ``solver="auto"`` runs on a problem of ``n`` variables and ``m`` constraint rows
    (bounded variables included) at tolerance ``eps = max(eps_abs, eps_rel)``:
    ``(method, budget)``, where a budget is a cap on NNLS's active-set changes after which
    ADMM takes over.

    * Dense, ``n <= 150`` and ``m <= 600``: ``("nnls", None)``, NNLS to the end. Faster than
      ADMM there on every family measured, random dense QPs with ~n active constraints
      included, at default and at tight tolerances.
    * Dense, ``n <= 1000`` and ``m <= 4000``, tolerance tighter than 1e-3: ``("nnls",
      None)``. ADMM needs many more iterations there: on random dense QPs NNLS is 2x
      faster at 1e-4 (n = 200, 400), 1.6-2.2x at 1e-9 (n = 200, 300, 800) and within
      15 % at n = 400; on MPC QPs it is 5-36x faster.
    * Dense, ``n <= 1000`` and ``m <= 4000``, tolerance 1e-3 or looser (the defaults):
      ``("nnls", n // 2)``. If NNLS ends at the budget (``max_iterations``), ADMM solves the
      problem from a cold start; if NNLS ends short of the tolerances (``solved_inaccurate``,
      ``numerical_error``), ADMM continues from NNLS's point and duals. The better-graded
      answer of the two is returned.
      Condensed MPC QPs take at most 0.26·n changes cold and keep NNLS's speed (5-36x
      ADMM's); random dense QPs with ~n active constraints take 1.8-2.6·n changes, and at
      these tolerances ADMM is faster on them from n = 200, so they pay the budget (measured
      1.1-1.3x ADMM alone, against 1.1-2.1x for NNLS alone) before ADMM takes over.
    * Everything else (sparse input, larger problems): ``("admm", None)``.

    Measured with ``benches/nnls_auto_crossover.py`` (BENCHMARKS.md, "Where auto switches").
    """
    if not sparse and n <= AUTO_NNLS_MAX_N and m <= AUTO_NNLS_MAX_ROWS:
        return "nnls", None
    if not sparse and n <= AUTO_TRY_MAX_N and m <= AUTO_TRY_MAX_ROWS:
        if eps < AUTO_HANDOVER_MIN_EPS:
            return "nnls", None
        return "nnls", max(1, int(AUTO_BUDGET_PER_VAR * n))
    return "admm", None


def _eps(settings: dict[str, Any]) -> float:
    """The tolerance ``max(eps_abs, eps_rel)`` the settings ask for."""
    get = settings.get
    try:
        return max(
            float(get("eps_abs", _DEFAULTS["eps_abs"])), float(get("eps_rel", _DEFAULTS["eps_rel"]))
        )
    except (TypeError, ValueError):
        return AUTO_HANDOVER_MIN_EPS  # a bad value: the core's validation names it


def resolve_method(solver: str, n: int = 0, m: int = 0, sparse: bool = True) -> str:
    """The core method that ``solver`` selects first for a problem of ``n`` variables and
    ``m`` constraint rows (bounded variables included): ``"auto"`` follows
    :func:`auto_plan` (whose second tier may hand over from ``"nnls"`` to ``"admm"``), any
    other name must be one of ``ferroqp.METHODS``.
    """
    if solver == "auto":
        return auto_plan(n, m, sparse)[0]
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


def _dense_auto(
    n: int, G: Any, A: Any, lb: Any, ub: Any, settings: dict[str, Any]
) -> tuple[str, int | None]:
    """:func:`auto_plan` for dense numpy data with ``n`` variables."""
    rows = (0 if G is None else G.shape[0]) + (0 if A is None else A.shape[0])
    if rows + n > AUTO_NNLS_MAX_ROWS:
        rows += _bounded(lb, ub, n)
    return auto_plan(n, rows, False, _eps(settings))


def _solve(
    data: tuple[Any, ...],
    solver: str | None,
    initvals: Any,
    verbose: bool | None,
    settings: dict[str, Any],
) -> tuple[Result, str, int | None, int]:
    """Solve qpsolvers-form data ``(P, q, G, h, A, b, lb, ub)``: the result, the method or
    methods that ran (``"nnls+admm"`` after a hand-over), NNLS's active-set changes after a
    hand-over (else None) and the number of inequality rows."""
    P, q, G, h, A, b, lb, ub = data
    solver = "auto" if solver is None else solver
    settings = {**settings, "verbose": False if verbose is None else verbose}
    if (G is None) != (h is None):
        _check_pair(G, h, "G", "h")
    if (A is None) != (b is None):
        _check_pair(A, b, "A", "b")
    if solver != "auto":
        resolve_method(solver)  # validates the name
    budget = None
    # Float64 numpy data is validated and stacked in one pass in Rust.
    dense = dense_float64(P, q, G, h, A, b, lb, ub)
    if dense:
        n = q.shape[0]
        m_ineq = 0 if G is None else G.shape[0]
        if solver == "auto":
            solver, budget = _dense_auto(n, G, A, lb, ub, settings)

        def make(method: str, st: dict[str, Any]) -> CoreSolver:
            return CoreSolver.dense_qp(method, P, q, G, h, A, b, lb, ub, st)

    else:
        qp = from_qpsolvers_form(P, q, G, h, A, b, lb, ub)
        n, m_ineq = qp.q.shape[0], qp.m_ineq
        if solver == "auto":
            rows = qp.m_ineq + qp.m_eq + _bounded(qp.lb, qp.ub, n)
            sparse = is_sparse(qp.P) or (qp.A is not None and is_sparse(qp.A))
            solver, budget = auto_plan(n, rows, sparse, _eps(settings))
        P_spec = matrix_spec(qp.P)
        A_spec = None if qp.A is None else matrix_spec(qp.A)

        def make(method: str, st: dict[str, Any]) -> CoreSolver:
            return CoreSolver(method, P_spec, False, qp.q, A_spec, qp.l, qp.u, qp.lb, qp.ub, st)

    x0 = None
    if initvals is not None:
        x0 = as_vector(initvals, "initvals")
        if x0.shape[0] != n:
            raise problem_error("initvals", f"has length {x0.shape[0]}, expected n = {n}")
    if budget is not None:
        return (*_budgeted(make, settings, budget, x0), m_ineq)
    core = make(solver, settings)
    if x0 is not None:
        core.warm_start(x0, None)
    return core.solve(), solver, None, m_ineq


def _budgeted(
    make: Any, settings: dict[str, Any], budget: int, x0: Any
) -> tuple[Result, str, int | None]:
    """The second tier of ``"auto"`` (:func:`auto_plan`): NNLS within ``budget`` active-set
    changes, then ADMM if it did not finish within the tolerances: cold after the budget ran
    out, warm-started from NNLS's point and duals after an answer short of the tolerances.
    Returns the result, the methods that ran and, after a hand-over, NNLS's changes."""
    user_cap = _user_cap(settings)
    cap = budget if not user_cap else min(budget, user_cap)
    nnls = make("nnls", {**settings, "nnls_max_changes": cap})
    if x0 is not None:
        nnls.warm_start(x0, None)
    first = nnls.solve()
    if first.status.value not in _HAND_OVER or (user_cap and cap >= user_cap):
        return first, "nnls", None  # done, infeasible, or the user's own cap or time limit
    st = dict(settings)
    spent = first.setup_time + first.solve_time
    if st.get("time_limit"):
        st["time_limit"] = max(st["time_limit"] - spent, 1e-6)
    admm = make("admm", st)
    # An NNLS answer short of the tolerances is next to the solution: ADMM starts there. A
    # point cut off by the budget is not (a partial active set), and warm-starting from it
    # was measured to hurt: 4000 ADMM iterations, solved_inaccurate, against 425 cold on a
    # semidefinite random QP with n = 240 (neutral on strictly convex ones).
    if first.status != "max_iterations" and np.all(np.isfinite(first.x)):
        y = first.y if np.all(np.isfinite(first.y)) else None
        admm.warm_start(first.x, y)
    elif x0 is not None:
        admm.warm_start(x0, None)  # the user's initial point, as for a plain ADMM solve
    second = admm.solve()
    # Both stages ran: their times add up, whichever answer is kept.
    worse = _RANK.get(second.status.value, 2) > _RANK.get(first.status.value, 2)
    kept = first if worse else second
    kept = replace(
        kept,
        setup_time=first.setup_time + second.setup_time,
        solve_time=first.solve_time + second.solve_time,
    )
    return kept, "nnls+admm", first.iterations


def _user_cap(settings: dict[str, Any]) -> int | None:
    """The cap on NNLS's work the user set: ``nnls_max_changes``, else a ``max_iter``
    changed from its default (as the core reads them). A malformed value is left to the
    core's validation, which names the setting."""
    for key in ("nnls_max_changes", "max_iter"):
        value = settings.get(key)
        if value is None or (key == "max_iter" and value == _DEFAULTS["max_iter"]):
            continue
        try:
            cap = int(value)
        except (TypeError, ValueError):
            return None
        if cap > 0 and cap == value:
            return cap
        return None
    return None


def solve_problem(
    problem: Any,
    solver: str | None = "auto",
    initvals: Any = None,
    verbose: bool | None = False,
    **settings: Any,
) -> Solution:
    """Solve a qpsolvers-form problem and return its :class:`Solution`.

    Parameters
    ----------
    problem :
        A :class:`ferroqp.Problem` or ``qpsolvers.Problem`` (anything with attributes P, q,
        G, h, A, b, lb, ub).
    solver :
        ``"auto"`` (see :func:`auto_plan`; ``None`` means the same) or a method name from
        ``ferroqp.METHODS``. ``extras["method"]`` says what ran: a method name, or
        ``"nnls+admm"`` when "auto" handed over from NNLS to ADMM (then ``extras["nnls_iterations"]`` holds NNLS's
        active-set changes, the times are the sums of both stages, and the answer is the
        better-graded of the two).
    initvals :
        Primal guess used to warm-start the solver.
    verbose :
        Print solver progress (a bool; ``None`` means False).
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
    get = getattr
    data = (
        get(problem, "P", None),
        get(problem, "q", None),
        get(problem, "G", None),
        get(problem, "h", None),
        get(problem, "A", None),
        get(problem, "b", None),
        get(problem, "lb", None),
        get(problem, "ub", None),
    )
    res, method, nnls_iterations, m_ineq = _solve(data, solver, initvals, verbose, settings)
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
            "method": method,
            "nnls_iterations": nnls_iterations,
        },
    )
    if solution.found:
        solution.x = res.x
        solution.z = res.y[:m_ineq]
        solution.y = res.y[m_ineq:]
        solution.z_box = res.y_box
        solution.obj = res.obj
    return solution


def _solve_qp(
    P: Any,
    q: Any,
    G: Any,
    h: Any,
    A: Any,
    b: Any,
    lb: Any,
    ub: Any,
    solver: str | None,
    initvals: Any,
    verbose: bool | None,
    settings: dict[str, Any],
) -> FloatArray | None:
    """The general path of :func:`ferroqp.solve_qp` (compiled, ``rust/ferroqp-py``), for
    every call its single call into the core does not take: input other than float64 numpy
    arrays, ``initvals``, a solver that is not a method name or "auto", and "auto" unless
    ``n <= AUTO_NNLS_MAX_N`` and ``rows + n <= AUTO_NNLS_MAX_ROWS``."""
    res = _solve((P, q, G, h, A, b, lb, ub), solver, initvals, verbose, settings)[0]
    return res.x if res.status.has_solution else None
