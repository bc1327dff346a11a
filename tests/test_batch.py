"""Batches: ``ferroqp.solve_many`` and ``Solver.solve_many``.

Each answer of a batch must be bitwise the one its problem gets alone, in input order and for
any number of threads; a bad problem gives its own exception (the one a single solve
raises) while the others are solved; the answers satisfy the KKT conditions checked
independently. Ctrl-C during a batch is in ``test_crash_guards.py``.
"""

from __future__ import annotations

import ferroqp
import numpy as np
import pytest
from conftest import kkt_residuals, random_feasible_qp
from ferroqp.mpc import LinearMPC, models

TIGHT = {"eps_abs": 1e-9, "eps_rel": 0.0}


def afti16_problems(count: int, seed: int = 0) -> list[ferroqp.Problem]:
    """Condensed AFTI-16 MPC QPs (Δu moves, |u| ≤ 25°, pitch within ±0.5°) from random
    states and references: 20 variables, 80 inequality rows."""
    a, b, c = models.afti16()
    mpc = LinearMPC(
        a, b, c, horizon=10, Q=np.eye(2), R_du=0.1, u_min=-25.0, u_max=25.0,
        y_min=[-0.5, -np.inf], y_max=[0.5, np.inf], P="output",
    )  # fmt: skip
    rng = np.random.default_rng(seed)
    return [
        mpc.problem(0.2 * rng.standard_normal(4), r=[0.0, 10.0 * rng.random()], u_prev=np.zeros(2))
        for _ in range(count)
    ]


def same_solution(a: ferroqp.Solution, b: ferroqp.Solution) -> None:
    assert a.extras["status"] == b.extras["status"]
    assert a.extras["method"] == b.extras["method"]
    assert a.extras["iterations"] == b.extras["iterations"]
    for field in ("x", "y", "z", "z_box"):
        va, vb = getattr(a, field), getattr(b, field)
        assert (va is None) == (vb is None), field
        if va is not None:
            assert np.array_equal(va, vb, equal_nan=True), field


@pytest.mark.parametrize("solver", ["auto", *ferroqp.METHODS])
def test_answers_are_the_single_solves_in_order_for_any_threads(solver):
    problems = afti16_problems(40, seed=1)
    alone = [ferroqp.solve_problem(p, solver) for p in problems]
    assert sum(s.found for s in alone) >= 30, "the family should be mostly feasible"
    for threads in (None, 1, 2, 3):
        batch = ferroqp.solve_many(problems, solver, threads=threads)
        assert len(batch) == len(problems)
        for k, (a, b) in enumerate(zip(alone, batch)):
            assert b.problem is problems[k]
            same_solution(a, b)


def test_answers_satisfy_the_kkt_conditions():
    rng = np.random.default_rng(7)
    qps = [random_feasible_qp(rng, n, 2 * n, n // 3, box=True) for n in (3, 8, 20, 40) * 5]
    batch = ferroqp.solve_many([qp.args() for qp in qps], threads=2, **TIGHT)
    for qp, sol in zip(qps, batch):
        assert sol.extras["status"] == "solved"
        kkt = kkt_residuals(qp, sol.x, sol.y, sol.z, sol.z_box)
        assert kkt["primal"] < 1e-7 and kkt["dual"] < 1e-7 and kkt["z_min"] > -1e-9, kkt


def test_tuples_and_problem_objects_give_the_same_answers():
    problems = afti16_problems(5)
    fields = ("P", "q", "G", "h", "A", "b", "lb", "ub")
    tuples = [tuple(getattr(p, f) for f in fields) for p in problems]
    short = [(p.P, p.q, p.G, p.h) for p in problems]  # leading arguments only
    for a, b, c in zip(
        ferroqp.solve_many(problems), ferroqp.solve_many(tuples), ferroqp.solve_many(short)
    ):
        same_solution(a, b)
        assert isinstance(b.problem, ferroqp.Problem)
        assert np.array_equal(b.problem.G, a.problem.G)
        assert c.found


def _error_of(call):
    with pytest.raises(Exception) as info:
        call()
    return info.value


def test_a_bad_problem_gives_its_error_and_the_others_their_answers():
    good = afti16_problems(4)
    P, q = np.eye(2), np.ones(2)
    bad = {
        1: ferroqp.Problem(P, q, np.ones((1, 2)), np.ones(3)),  # h of the wrong length
        3: ferroqp.Problem(np.array([["a", "b"], ["c", "d"]]), q),  # not numbers
        4: ferroqp.Problem(P, q, G=np.ones((1, 2))),  # G without h
        6: ferroqp.Problem(np.ones((2, 3)), q),  # P not square
    }
    infeasible = ferroqp.Problem(P, q, A=np.eye(2)[[0, 0]], b=np.array([0.0, 1.0]))
    problems = [good[0], bad[1], good[1], bad[3], bad[4], infeasible, bad[6], good[2], good[3]]
    out = ferroqp.solve_many(problems, threads=2)
    for k, (p, entry) in enumerate(zip(problems, out)):
        if any(p is b for b in bad.values()):
            alone = _error_of(lambda p=p: ferroqp.solve_problem(p))
            assert type(entry) is type(alone) and str(entry) == str(alone), k
            assert isinstance(entry, ferroqp.InvalidProblemError)
        else:
            assert isinstance(entry, ferroqp.Solution), (k, entry)
            same_solution(entry, ferroqp.solve_problem(p))
    assert out[5].extras["status"] == "primal_infeasible" and not out[5].found
    assert "`h`" in str(out[1]) and "`P`" in str(out[3])


def test_matrices_read_in_place_give_the_errors_of_a_single_solve():
    """Contiguous float64 matrices are copied by the solving thread: their errors (a NaN in P
    or G) are still each problem's own, and come before those of later arguments."""
    P, q, G, h = np.eye(2), np.ones(2), np.ones((1, 2)), np.ones(1)
    nan_p, nan_g = P.copy(), G.copy()
    nan_p[0, 1] = np.nan
    nan_g[0, 0] = np.inf
    problems = [
        ferroqp.Problem(nan_p, q),
        ferroqp.Problem(P, q, nan_g, h),
        ferroqp.Problem(nan_p, np.array(["a", "b"])),  # both bad: P's error first
        ferroqp.Problem(P, q, nan_g, np.array(["a"])),  # G's error before h's
        ferroqp.Problem(P, q, np.asfortranarray(np.ones((2, 2))), np.ones(2)),  # a copy
        ferroqp.Problem(P, q, G, h),
    ]
    for threads in (1, 2):
        out = ferroqp.solve_many(problems, threads=threads)
        for k, (p, entry) in enumerate(zip(problems[:4], out)):
            alone = _error_of(lambda p=p: ferroqp.solve_problem(p))
            assert type(entry) is type(alone) and str(entry) == str(alone), (threads, k)
        assert "`P`" in str(out[2]) and "`G`" in str(out[3])
        for p, entry in zip(problems[4:], out[4:]):
            same_solution(entry, ferroqp.solve_problem(p))


def test_initvals_are_per_problem():
    problems = afti16_problems(6)
    guesses = [None if k % 2 else np.full(problems[k].q.shape, 0.1) for k in range(6)]
    out = ferroqp.solve_many(problems, "admm", initvals=guesses)
    for p, x0, sol in zip(problems, guesses, out):
        same_solution(sol, ferroqp.solve_problem(p, "admm", initvals=x0))
    wrong = ferroqp.solve_many(problems[:1], "admm", initvals=[np.ones(3)])
    assert isinstance(wrong[0], ferroqp.InvalidProblemError) and "initvals" in str(wrong[0])


@pytest.mark.parametrize("threads", [0, -2, True, "2", 1.5])
def test_bad_thread_counts_are_named(threads):
    with pytest.raises(ferroqp.InvalidSettingsError, match="threads"):
        ferroqp.solve_many(afti16_problems(1), threads=threads)
    solver = ferroqp.Solver(np.eye(2), np.ones(2), method="admm")
    with pytest.raises(ferroqp.InvalidSettingsError, match="threads"):
        solver.solve_many(q=np.ones((2, 2)), threads=threads)


def test_batch_arguments_are_checked():
    problems = afti16_problems(2)
    with pytest.raises(ferroqp.InvalidProblemError, match="initvals"):
        ferroqp.solve_many(problems, initvals=[None])
    with pytest.raises(ferroqp.InvalidProblemError, match="problems"):
        ferroqp.solve_many(3)
    with pytest.raises(ferroqp.InvalidSettingsError, match="solver"):
        ferroqp.solve_many(problems, "simplex")
    with pytest.raises(ferroqp.InvalidSettingsError, match="eps_abs"):
        ferroqp.solve_many(problems, eps_abs=-1.0)
    out = ferroqp.solve_many([(np.eye(2),)])
    assert isinstance(out[0], ferroqp.InvalidProblemError) and "tuple" in str(out[0])
    assert ferroqp.solve_many([]) == []


# ----------------------------------------------------------------------------
# Parameter sets of one parametric problem
# ----------------------------------------------------------------------------


def _mpc_solver(method: str) -> tuple[ferroqp.Solver, np.ndarray, np.ndarray, np.ndarray]:
    """A canonical-form solver of an AFTI-16 QP, and per-set q, l, u of other states."""
    problems = afti16_problems(12, seed=3)
    p0 = problems[0]
    A = p0.G
    m = A.shape[0]
    qs = np.array([p.q for p in problems])
    us = np.array([p.h for p in problems])
    ls = np.full((len(problems), m), -np.inf)
    solver = ferroqp.Solver(p0.P, p0.q, A, None, p0.h, p0.lb, p0.ub, method=method, **TIGHT)
    return solver, qs, ls, us


def _fresh_copy_result(method, qs_k, us_k, x0=None):
    solver, _, _, _ = _mpc_solver(method)
    solver.update(q=qs_k, u=us_k)
    if x0 is not None:
        solver.warm_start(x=x0)
    return solver.solve()


def _same_result(a: ferroqp.Result, b: ferroqp.Result) -> None:
    assert a.status == b.status and a.iterations == b.iterations
    for field in ("x", "y", "y_box"):
        assert np.array_equal(getattr(a, field), getattr(b, field), equal_nan=True), field


@pytest.mark.parametrize("method", ferroqp.METHODS)
def test_parameter_sets_are_solved_as_copies_of_the_solver(method):
    solver, qs, _, us = _mpc_solver(method)
    before = solver.solve()
    for threads in (1, 2):
        out = solver.solve_many(q=qs, u=us, threads=threads)
        assert len(out) == len(qs)
        for k, res in enumerate(out):
            assert isinstance(res, ferroqp.Result), (k, res)
            # the solver as it is now (solved once) is what each copy starts from
            ref = _mpc_solver(method)[0]
            ref.solve()
            ref.update(q=qs[k], u=us[k])
            _same_result(res, ref.solve())
    # the solver itself is untouched: its next solve is the one after `before`
    again = _mpc_solver(method)[0]
    again.solve()
    _same_result(solver.solve(), again.solve())
    assert before.status == "solved"
    assert sum(r.status == "solved" for r in out) >= len(out) // 2


def test_parameter_sets_match_single_solves_and_satisfy_kkt():
    solver, qs, ls, us = _mpc_solver("nnls")
    out = solver.solve_many(q=qs, l=ls, u=us)
    problems = afti16_problems(12, seed=3)
    for res, p in zip(out, problems):
        x = ferroqp.solve_qp(p.P, p.q, p.G, p.h, lb=p.lb, ub=p.ub, solver="nnls", **TIGHT)
        if x is None:
            assert not res.status.has_solution
            continue
        assert res.status.has_solution
        assert np.allclose(res.x, x, atol=1e-7)
        assert res.prim_res < 1e-8 and res.dual_res < 1e-7


def test_shared_vectors_and_warm_starts():
    solver, qs, _, us = _mpc_solver("admm")
    x0 = np.full(qs.shape[1], 0.05)
    out = solver.solve_many(q=qs[:4], u=us[0], x0=x0)  # u and x0 shared by every set
    for k, res in enumerate(out):
        _same_result(res, _fresh_copy_result("admm", qs[k], us[0], x0))


def test_a_bad_parameter_set_gives_its_error():
    solver, qs, ls, us = _mpc_solver("nnls")
    ls, us = ls[:5].copy(), us[:5].copy()
    ls[2, 0], us[2, 0] = 1.0, -1.0  # l > u in set 2 only
    out = solver.solve_many(q=qs[:5], l=ls, u=us)
    for k, res in enumerate(out):
        if k == 2:
            assert isinstance(res, ferroqp.InvalidProblemError), res
            with pytest.raises(ferroqp.InvalidProblemError) as alone:
                solver.update(l=ls[2], u=us[2])
            assert str(res) == str(alone.value)
        else:
            _same_result(res, _fresh_copy_result("nnls", qs[k], us[k]))
    short = solver.solve_many(q=np.ones((2, 3)))
    assert all(isinstance(e, ferroqp.InvalidProblemError) and "`q`" in str(e) for e in short)


def test_parameter_set_arguments_are_checked():
    solver, qs, _, us = _mpc_solver("admm")
    with pytest.raises(ferroqp.InvalidProblemError, match="`u`.*`q` has 3"):
        solver.solve_many(q=qs[:3], u=us[:4])
    with pytest.raises(ferroqp.InvalidProblemError, match="2-D"):
        solver.solve_many(q=qs[0])
    with pytest.raises(ferroqp.InvalidProblemError, match="`x0`"):
        solver.solve_many(x0=np.zeros((2, 2, 2)))
    assert solver.solve_many(q=np.zeros((0, qs.shape[1]))) == []


def test_x_only_gives_what_solve_qp_gives():
    problems = afti16_problems(30, seed=2)
    problems[4] = ferroqp.Problem(np.eye(2), np.ones(2), np.ones((1, 2)), np.ones(3))
    problems[7] = ferroqp.Problem(np.eye(2), np.ones(2), A=np.eye(2)[[0, 0]], b=np.array([0, 1.0]))
    out = ferroqp.solve_many(problems, x_only=True, threads=2)
    for k, (p, x) in enumerate(zip(problems, out)):
        if k == 4:
            assert isinstance(x, ferroqp.InvalidProblemError)
            continue
        alone = ferroqp.solve_qp(p.P, p.q, p.G, p.h, p.A, p.b, p.lb, p.ub)
        assert (x is None) == (alone is None), k
        if x is not None:
            assert np.array_equal(x, alone)
    assert out[7] is None and sum(x is not None for x in out) >= 20
