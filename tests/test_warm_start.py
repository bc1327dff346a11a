"""Solver object: warm starts, vector updates and matrix value updates."""

import re

import ferroqp
import numpy as np
import pytest
import scipy.sparse as spa
from conftest import QP, assert_close_x, clarabel_reference, random_feasible_qp

EPS = {"eps_abs": 1e-7, "eps_rel": 0.0, "max_iter": 100_000}


def canonical(qp: QP, sparse=True):
    """qpsolvers form -> (P, q, A, l, u, lb, ub) canonical form."""
    blocks, lo, up = [], [], []
    if qp.G is not None:
        blocks.append(qp.G)
        lo.append(np.full(qp.G.shape[0], -np.inf))
        up.append(qp.h)
    if qp.A is not None:
        blocks.append(qp.A)
        lo.append(qp.b)
        up.append(qp.b)
    A = np.vstack(blocks)
    P = qp.P
    if sparse:
        P, A = spa.csc_matrix(P), spa.csc_matrix(A)
    return {
        "P": P,
        "q": qp.q.copy(),
        "A": A,
        "l": np.concatenate(lo),
        "u": np.concatenate(up),
        "lb": qp.lb,
        "ub": qp.ub,
    }


def from_canonical(P, q, A, l, u, lb, ub) -> QP:
    """Canonical form -> qpsolvers form (for the Clarabel reference)."""
    A = A.toarray() if spa.issparse(A) else np.asarray(A)
    P = P.toarray() if spa.issparse(P) else np.asarray(P)
    eq = l == u
    up = ~eq & np.isfinite(u)
    lo = ~eq & np.isfinite(l)
    G = np.vstack([A[up], -A[lo]])
    h = np.concatenate([u[up], -l[lo]])
    return QP(
        P,
        q,
        G if G.size else None,
        h if h.size else None,
        A[eq] if eq.any() else None,
        u[eq] if eq.any() else None,
        lb,
        ub,
    )


@pytest.fixture
def hard_qp():
    """Big enough that a cold ADMM solve at 1e-7 needs a few hundred iterations."""
    rng = np.random.default_rng(99)
    return random_feasible_qp(rng, n=60, m_ineq=90, m_eq=10, box=True)


def _check_result_kkt(data, res, tol):
    P = data["P"].toarray() if spa.issparse(data["P"]) else data["P"]
    A = data["A"].toarray() if spa.issparse(data["A"]) else data["A"]
    x, y, y_box = np.asarray(res.x), np.asarray(res.y), np.asarray(res.y_box)
    n, m = P.shape[0], A.shape[0]
    assert x.shape == (n,) and y.shape == (m,) and y_box.shape == (n,)
    Ax = A @ x
    assert np.all(Ax <= data["u"] + tol) and np.all(Ax >= data["l"] - tol)
    assert np.all(x <= data["ub"] + tol) and np.all(x >= data["lb"] - tol)
    # stationarity in the documented convention: P x + q + A'y + y_box = 0
    assert np.max(np.abs(P @ x + data["q"] + A.T @ y + y_box)) <= tol
    # y_i > 0 only at an active upper bound, < 0 only at an active lower one
    act_tol = 1e-4
    assert np.all((y <= tol) | (Ax >= data["u"] - act_tol))
    assert np.all((y >= -tol) | (Ax <= data["l"] + act_tol))
    assert np.all((y_box <= tol) | (x >= data["ub"] - act_tol))
    assert np.all((y_box >= -tol) | (x <= data["lb"] + act_tol))


def test_result_fields_and_kkt(hard_qp):
    data = canonical(hard_qp)
    res = ferroqp.Solver(**data, **EPS).solve()
    assert res.status == ferroqp.Status("solved")
    assert isinstance(res.iterations, int) and res.iterations > 0
    assert isinstance(res.polished, bool)
    assert res.setup_time >= 0 and res.solve_time >= 0
    assert res.prim_res <= 1e-7 and res.dual_res <= 1e-7
    assert abs(res.obj - hard_qp.objective(np.asarray(res.x))) <= 1e-8 * (1 + abs(res.obj))
    _check_result_kkt(data, res, tol=1e-7 * 1.0001)
    assert_close_x(res.x, clarabel_reference(hard_qp).x, tol=1e-5)


def test_resolve_is_nearly_free(hard_qp):
    s = ferroqp.Solver(**canonical(hard_qp), **EPS)
    cold = s.solve()
    assert cold.status == "solved"
    assert cold.iterations >= 50, "test problem too easy to say anything about warm starts"
    x_cold = np.asarray(cold.x).copy()
    warm = s.solve()
    assert warm.status == "solved"
    assert warm.iterations <= max(25, 0.05 * cold.iterations), (cold.iterations, warm.iterations)
    np.testing.assert_allclose(warm.x, x_cold, atol=1e-6)


def test_explicit_warm_start_on_fresh_solver():
    # warm_start takes x and the row duals y only (no box duals), so use a
    # problem whose constraints are all rows of A: then (x, y) is the full
    # primal-dual solution and a fresh solver started there must stop quickly.
    rng = np.random.default_rng(98)
    qp = random_feasible_qp(rng, n=60, m_ineq=90, m_eq=10, box=False)
    data = canonical(qp)
    first = ferroqp.Solver(**data, **EPS).solve()
    assert first.status == "solved"
    assert first.iterations >= 50, "test problem too easy to say anything about warm starts"
    s = ferroqp.Solver(**data, **EPS)
    s.warm_start(x=np.asarray(first.x), y=np.asarray(first.y))
    again = s.solve()
    assert again.status == "solved"
    assert again.iterations <= max(25, 0.05 * first.iterations), (
        first.iterations,
        again.iterations,
    )
    np.testing.assert_allclose(again.x, first.x, atol=1e-6)


def test_update_q_small_perturbation_is_faster_than_cold(hard_qp):
    rng = np.random.default_rng(5)
    data = canonical(hard_qp)
    s = ferroqp.Solver(**data, **EPS)
    assert s.solve().status == "solved"
    q_new = data["q"] + 1e-3 * rng.standard_normal(hard_qp.n)
    s.update(q=q_new)
    warm = s.solve()
    cold = ferroqp.Solver(**{**data, "q": q_new}, **EPS).solve()
    assert warm.status == "solved" and cold.status == "solved"
    assert warm.iterations < cold.iterations, (warm.iterations, cold.iterations)
    ref = clarabel_reference(
        QP(hard_qp.P, q_new, hard_qp.G, hard_qp.h, hard_qp.A, hard_qp.b, hard_qp.lb, hard_qp.ub)
    )
    assert_close_x(warm.x, ref.x, tol=1e-5)
    assert_close_x(cold.x, ref.x, tol=1e-5)


def test_update_bounds(hard_qp):
    rng = np.random.default_rng(6)
    data = canonical(hard_qp)
    s = ferroqp.Solver(**data, **EPS)
    assert s.solve().status == "solved"
    # tighten the inequality rows, shift the equalities and the box; x0 moved
    # consistently keeps the new problem feasible
    shift = 0.05 * rng.standard_normal(hard_qp.n)
    x1 = hard_qp.x0 + shift
    A = data["A"].toarray()
    Ax1 = A @ x1
    eq = data["l"] == data["u"]
    l_new = np.where(eq, Ax1, -np.inf)
    u_new = np.where(eq, Ax1, np.maximum(Ax1, data["u"] - 0.1))
    lb_new = np.minimum(data["lb"] + 0.1, x1)
    ub_new = np.maximum(data["ub"] - 0.1, x1)
    s.update(l=l_new, u=u_new, lb=lb_new, ub=ub_new)
    res = s.solve()
    assert res.status == "solved"
    new = {**data, "l": l_new, "u": u_new, "lb": lb_new, "ub": ub_new}
    _check_result_kkt(new, res, tol=1e-7 * 1.0001)
    ref = clarabel_reference(from_canonical(**new))
    assert_close_x(res.x, ref.x, tol=1e-5)
    fresh = ferroqp.Solver(**new, **EPS).solve()
    assert_close_x(res.x, np.asarray(fresh.x), tol=1e-5)


def test_update_lower_and_upper_separately():
    # minimize 1/2 ||x||^2 - 10 sum(x) s.t. l <= x1 + x2 <= u
    P, q = spa.identity(2, format="csc"), np.array([-10.0, -10.0])
    A = spa.csc_matrix(np.array([[1.0, 1.0]]))
    s = ferroqp.Solver(
        P,
        q,
        A=A,
        l=np.array([-np.inf]),
        u=np.array([4.0]),
        lb=np.full(2, -np.inf),
        ub=np.full(2, np.inf),
        **EPS,
    )
    np.testing.assert_allclose(s.solve().x, [2.0, 2.0], atol=1e-6)
    s.update(u=np.array([1.0]))
    res = s.solve()
    np.testing.assert_allclose(res.x, [0.5, 0.5], atol=1e-6)
    assert res.y[0] > 0  # upper bound active
    s.update(l=np.array([30.0]), u=np.array([np.inf]))
    res = s.solve()
    np.testing.assert_allclose(res.x, [15.0, 15.0], atol=1e-6)
    assert res.y[0] < 0  # lower bound active
    s.update(lb=np.array([-np.inf, 20.0]))
    res = s.solve()
    np.testing.assert_allclose(res.x, [10.0, 20.0], atol=1e-6)
    assert res.y_box[1] < 0 and abs(res.y_box[0]) <= 1e-6


@pytest.mark.parametrize("method", ["nnls", "admm"])
def test_vector_updates_take_any_input_type(method):
    # Float64 vectors go to the core in one call (Solver.update's fast path); lists, column
    # vectors and float32 arrays are converted first. The same data must give the same solve.
    rng = np.random.default_rng(3)
    qp = random_feasible_qp(rng, n=12, m_ineq=10, m_eq=2, box=True)
    data = canonical(qp, sparse=False)
    new = {
        "q": data["q"] + rng.normal(size=12),
        "u": data["u"] + 0.1,
        "lb": data["lb"] - 0.05,
    }
    results = []
    for convert in (
        lambda v: v,
        lambda v: v.tolist(),
        lambda v: v[:, None],
        lambda v: v[::-1].copy()[::-1],  # a negative-stride float64 view
    ):
        s = ferroqp.Solver(**data, method=method, **EPS)
        s.solve()
        s.update(**{k: convert(v) for k, v in new.items()})
        results.append(s.solve())
    for res in results[1:]:
        assert res.status == results[0].status == "solved"
        np.testing.assert_array_equal(res.x, results[0].x)
    # A float64 q with a list u: the general path, still all applied.
    s = ferroqp.Solver(**data, method=method, **EPS)
    s.solve()
    s.update(q=new["q"], u=new["u"].tolist(), lb=new["lb"])
    np.testing.assert_array_equal(s.solve().x, results[0].x)
    # float32 is converted, to the same values as its float64 copy.
    q32 = new["q"].astype(np.float32)
    xs = []
    for q in (q32, q32.astype(np.float64)):
        s = ferroqp.Solver(**data, method=method, **EPS)
        s.update(q=q)
        xs.append(s.solve().x)
    np.testing.assert_array_equal(xs[0], xs[1])


def _same_pattern(M, rng, scale):
    M = spa.csc_matrix(M)
    M.sort_indices()
    new = M.copy()
    new.data = M.data * (1.0 + scale * rng.random(M.nnz))
    return new


@pytest.mark.parametrize("which", ["P", "A", "both"])
def test_update_matrices_same_pattern(which):
    rng = np.random.default_rng(8)
    qp = random_feasible_qp(rng, n=25, m_ineq=30, m_eq=4, box=True, density=0.3)
    data = canonical(qp)
    s = ferroqp.Solver(**data, **EPS)
    assert s.solve().status == "solved"
    new = dict(data)
    upd = {}
    if which in ("P", "both"):
        P = data["P"]
        # P_new = P/2 + diag(positive) keeps symmetry, PSD and the pattern
        P_new = spa.csc_matrix(0.5 * P + spa.diags(0.5 + rng.random(qp.n)))
        P_new.sort_indices()
        assert (P_new != 0).nnz == P.nnz and ((P_new != 0) != (P != 0)).nnz == 0
        new["P"] = upd["P"] = P_new
    if which in ("A", "both"):
        # perturbing A keeps feasibility only if l/u follow; recompute them
        A_new = _same_pattern(data["A"], rng, 0.5)
        Ax0 = A_new @ qp.x0
        eq = data["l"] == data["u"]
        new["A"] = upd["A"] = A_new
        new["l"] = upd["l"] = np.where(eq, Ax0, -np.inf)
        new["u"] = upd["u"] = np.where(eq, Ax0, Ax0 + rng.random(Ax0.size))
    s.update(**upd)
    res = s.solve()
    assert res.status == "solved"
    fresh = ferroqp.Solver(**new, **EPS).solve()
    assert fresh.status == "solved"
    ref = clarabel_reference(from_canonical(**new))
    assert_close_x(res.x, ref.x, tol=1e-5)
    assert_close_x(res.x, np.asarray(fresh.x), tol=1e-5)
    _check_result_kkt(new, res, tol=1e-7 * 1.0001)


def test_update_matrix_with_wrong_shape_is_rejected():
    rng = np.random.default_rng(9)
    qp = random_feasible_qp(rng, n=10, m_ineq=8, m_eq=0, box=True, density=0.3)
    data = canonical(qp)
    s = ferroqp.Solver(**data, **EPS)
    with pytest.raises(ferroqp.InvalidProblemError, match=r"\bP\b"):
        s.update(P=spa.identity(qp.n + 1, format="csc"))
    with pytest.raises(ferroqp.InvalidProblemError, match=r"\bA\b"):
        s.update(A=spa.csc_matrix(np.ones((data["A"].shape[0] + 1, qp.n))))
    assert s.solve().status == "solved"


def test_update_matrix_with_different_pattern_is_rejected_or_correct():
    # The documented contract is "same pattern". A different pattern must
    # either be refused (naming A) or be honoured: never silently wrong.
    rng = np.random.default_rng(10)
    qp = random_feasible_qp(rng, n=10, m_ineq=8, m_eq=0, box=True, density=0.3)
    data = canonical(qp)
    s = ferroqp.Solver(**data, **EPS)
    assert s.solve().status == "solved"
    A_dense = rng.standard_normal(data["A"].shape)
    u_new = A_dense @ qp.x0 + rng.random(A_dense.shape[0])
    try:
        s.update(A=spa.csc_matrix(A_dense), u=u_new)
    except ferroqp.InvalidProblemError as exn:
        assert re.search(r"\bA\b", str(exn)), str(exn)
        return
    res = s.solve()
    new = {**data, "A": spa.csc_matrix(A_dense), "u": u_new}
    ref = clarabel_reference(from_canonical(**new))
    assert res.status == "solved"
    assert_close_x(res.x, ref.x, tol=1e-5)
