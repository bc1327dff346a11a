"""Shared generators, reference solves and independent KKT checks.

Everything here is pure numpy/scipy/qpsolvers: the checks never trust
numbers reported by ferroqp itself.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np
import pytest
import qpsolvers
import scipy.sparse as spa
from hypothesis import settings as _hypothesis_settings
from scipy.optimize import lsq_linear

# Reproducible property tests: the same examples on every run and machine (CI included).
_hypothesis_settings.register_profile("ferroqp", derandomize=True, deadline=None)
_hypothesis_settings.load_profile("ferroqp")

# Tight Clarabel tolerances used as the reference.
CLARABEL_TIGHT = {
    "tol_gap_abs": 1e-10,
    "tol_gap_rel": 1e-10,
    "tol_feas": 1e-10,
    "tol_ktratio": 1e-8,
    "max_iter": 400,
}

# Tight ferroqp settings used when we expect a near-exact answer.
FERRO_TIGHT = {"eps_abs": 1e-9, "eps_rel": 0.0, "max_iter": 100_000}


# ----------------------------------------------------------------------------
# Problem container and generators
# ----------------------------------------------------------------------------


@dataclass
class QP:
    """A QP in qpsolvers form. Any of G/h, A/b, lb/ub may be None."""

    P: np.ndarray
    q: np.ndarray
    G: np.ndarray | None = None
    h: np.ndarray | None = None
    A: np.ndarray | None = None
    b: np.ndarray | None = None
    lb: np.ndarray | None = None
    ub: np.ndarray | None = None
    strictly_convex: bool = True
    x0: np.ndarray | None = None  # a feasible point, when known

    @property
    def n(self) -> int:
        return self.q.shape[0]

    def args(self, sparse: bool = False):
        """(P, q, G, h, A, b, lb, ub), matrices as CSC if ``sparse``."""
        conv = to_csc if sparse else (lambda M: M)
        return (
            conv(self.P),
            self.q,
            None if self.G is None else conv(self.G),
            self.h,
            None if self.A is None else conv(self.A),
            self.b,
            self.lb,
            self.ub,
        )

    def kwargs(self, sparse: bool = False):
        P, q, G, h, A, b, lb, ub = self.args(sparse)
        return {"P": P, "q": q, "G": G, "h": h, "A": A, "b": b, "lb": lb, "ub": ub}

    def qpsolvers_problem(self, sparse: bool = False) -> qpsolvers.Problem:
        return qpsolvers.Problem(*self.args(sparse))

    def objective(self, x: np.ndarray) -> float:
        return float(0.5 * x @ (self.P @ x) + self.q @ x)


def to_csc(M):
    if M is None:
        return None
    return spa.csc_matrix(M)


def random_feasible_qp(
    rng: np.random.Generator,
    n: int,
    m_ineq: int,
    m_eq: int,
    box: bool,
    strictly_convex: bool = True,
    density: float = 1.0,
) -> QP:
    """A random QP that is feasible by construction.

    ``x0`` is feasible: ``h = G x0 + slack`` with slack >= 0 (about half of the
    rows tight at x0), ``b = A x0`` and ``lb <= x0 <= ub``. If not strictly
    convex, ``P`` is a rank-deficient PSD matrix and a box keeps the feasible
    set bounded (so ``box`` is forced on).
    Rank-deficient ``P`` has rank in [n/2, n-1].
    """
    x0 = rng.standard_normal(n)
    if strictly_convex:
        M = rng.standard_normal((n, n))
        P = M @ M.T / n + 0.1 * np.eye(n)
    else:
        box = True
        # rank between n/2 and n-1: singular, but not LP-like (ADMM solvers
        # such as OSQP can stall for 1e5 iterations on random degenerate LPs
        # at 1e-9, which would make the suite test OSQP's limits, not ours)
        r = int(rng.integers(n // 2, n)) if n > 1 else 0
        M = rng.standard_normal((n, r))
        P = M @ M.T / max(r, 1)
    P = 0.5 * (P + P.T)
    q = rng.standard_normal(n) * 2.0

    def sparse_mat(rows):
        Mx = rng.standard_normal((rows, n))
        if density < 1.0:
            mask = rng.random((rows, n)) < density
            # keep at least one entry per row
            mask[np.arange(rows), rng.integers(0, n, rows)] = True
            Mx = Mx * mask
        return Mx

    G = h = A = b = lb = ub = None
    if m_ineq > 0:
        G = sparse_mat(m_ineq)
        slack = rng.random(m_ineq) * 2.0
        slack[rng.random(m_ineq) < 0.5] = 0.0
        h = G @ x0 + slack
    if m_eq > 0:
        A = sparse_mat(m_eq)
        b = A @ x0
    if box:
        lb = x0 - rng.random(n) * 2.0
        ub = x0 + rng.random(n) * 2.0
        # some variables only one-sided / free
        free_lo = rng.random(n) < 0.15
        free_hi = rng.random(n) < 0.15
        if strictly_convex:
            lb[free_lo] = -np.inf
            ub[free_hi] = np.inf
    return QP(P, q, G, h, A, b, lb, ub, strictly_convex=strictly_convex, x0=x0)


# ----------------------------------------------------------------------------
# Reference solver and independent KKT checks
# ----------------------------------------------------------------------------


def clarabel_reference(qp: QP) -> qpsolvers.Solution:
    """Solve with Clarabel (through qpsolvers) at tight tolerances.

    Clarabel sometimes stops at "AlmostSolved" at 1e-10 on degenerate
    problems; such a point is accepted only if its KKT residuals, computed
    here, are below 1e-8 (qpsolvers itself marks it as not found).
    """
    problem = qp.qpsolvers_problem(sparse=True)
    if all(v is None for v in (problem.G, problem.A, problem.lb, problem.ub)):
        # Unconstrained: qpsolvers bypasses the solver and applies its own, scale-sensitive
        # unboundedness check; the reference is the linear solve itself.
        sol = qpsolvers.Solution(problem)
        sol.x = np.linalg.solve(_dense(problem.P), -problem.q)
        sol.found = True
        return sol
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        sol = qpsolvers.solve_problem(problem, solver="clarabel", **CLARABEL_TIGHT)
    if sol.found:
        return sol
    status = sol.extras.get("status")
    assert sol.x is not None, f"Clarabel reference failed: {status}"
    res = kkt_residuals(qp, sol.x, sol.y, sol.z, sol.z_box)
    obj = abs(qp.objective(np.asarray(sol.x)))
    assert res["primal"] <= 1e-8 and res["dual"] <= 1e-8 and res["gap"] <= 1e-8 * (1.0 + obj), (
        f"Clarabel reference failed: {status}, residuals {res}"
    )
    sol.found = True
    return sol


@dataclass
class ExactSolution:
    """The optimum of a strictly convex QP, certified by its KKT conditions; the duals (in
    qpsolvers' convention) are None when the active rows are dependent (then not unique)."""

    x: np.ndarray
    z: np.ndarray | None
    y: np.ndarray | None
    z_box: np.ndarray | None


def exact_on_active_set(qp: QP, x_ref) -> ExactSolution | None:
    """A strictly convex QP's optimum from the rows a reference point ``x_ref`` holds active.

    An interior-point reference stops about the square root of its gap away from the optimum
    along a row that is active with a zero multiplier (degenerate): at Clarabel's 1e-10 that
    put x 1e-7 to 4e-6 off on about 1 in 500 random strictly convex QPs. The
    equality-constrained QP on the rows with slack below a threshold (G, A, the bounds) is
    solved directly, for thresholds from 1e-8 to 1e-4; the first solution that is feasible
    with nonnegative multipliers on its inequality rows is returned, which by the KKT
    conditions is the optimum, exact to rounding. None if no threshold gives one.
    """
    x0 = np.asarray(x_ref, dtype=float)
    n = qp.n
    P, G, A = _dense(qp.P), _dense(qp.G), _dense(qp.A)
    eye = np.eye(n)
    m_g = 0 if G is None else G.shape[0]
    # Inequality rows as C x <= d, each with where its multiplier goes: (0, i) is z[i],
    # (1, j) is -z_box[j] (a lower bound), (2, j) is z_box[j]; then the equality rows.
    ineq_c, ineq_d, origin = [np.zeros((0, n))], [np.zeros(0)], []
    if G is not None:
        ineq_c.append(G)
        ineq_d.append(qp.h)
        origin += [(0, i) for i in range(m_g)]
    for kind, bound, sign in ((1, qp.lb, -1.0), (2, qp.ub, 1.0)):
        if bound is not None:
            finite = np.isfinite(bound)
            ineq_c.append(sign * eye[finite])
            ineq_d.append(sign * bound[finite])
            origin += [(kind, j) for j in np.flatnonzero(finite)]
    C_in, d_in = np.vstack(ineq_c), np.concatenate(ineq_d)
    C_eq = A if A is not None else np.zeros((0, n))
    d_eq = qp.b if A is not None else np.zeros(0)
    rel_slack = (d_in - C_in @ x0) / (1.0 + np.abs(d_in))
    for threshold in (1e-8, 1e-7, 1e-6, 1e-5, 1e-4):
        act = np.flatnonzero(rel_slack <= threshold)
        C = np.vstack([C_in[act], C_eq])
        d = np.concatenate([d_in[act], d_eq])
        k, n_in = C.shape[0], len(act)
        kkt = np.block([[P, C.T], [C, np.zeros((k, k))]])
        sol = np.linalg.lstsq(kkt, np.concatenate([-qp.q, d]), rcond=None)[0]
        x, lam = sol[:n], sol[n:]
        unique = np.linalg.matrix_rank(C) == k
        if k and lam[:n_in].min(initial=0.0) < 0.0 and not unique:
            # Dependent active rows: the least-norm multipliers may have the wrong sign
            # where others do not; look for sign-correct ones.
            lo = np.r_[np.zeros(n_in), np.full(k - n_in, -np.inf)]
            lam = lsq_linear(C.T, -(P @ x + qp.q), bounds=(lo, np.inf), method="bvls").x
        scale = 1.0 + np.abs(lam).max(initial=0.0)
        if not (
            np.abs(P @ x + qp.q + C.T @ lam).max() <= 1e-9 * scale
            and np.all(C_in @ x - d_in <= 1e-9 * (1.0 + np.abs(d_in)))
            and np.all(np.abs(C_eq @ x - d_eq) <= 1e-9 * (1.0 + np.abs(d_eq)))
            and np.all(lam[:n_in] >= -1e-9 * scale)
        ):
            continue
        if not unique:
            return ExactSolution(x, None, None, None)
        z, z_box = np.zeros(m_g), np.zeros(n)
        for row, value in zip(act, lam[:n_in]):
            kind, i = origin[row]
            if kind == 0:
                z[i] = value
            else:
                z_box[i] += value if kind == 2 else -value
        return ExactSolution(x, z, lam[n_in:], z_box)
    return None


def _dense(M):
    if M is None:
        return None
    return M.toarray() if spa.issparse(M) else np.asarray(M, dtype=float)


def kkt_residuals(qp: QP, x, y=None, z=None, z_box=None):
    """Independent KKT residuals in the qpsolvers sign convention.

    Returns dict with ``primal`` (max constraint violation), ``dual``
    (||Px + q + G'z + A'y + z_box||_inf), ``z_min`` (most negative z),
    ``compl`` (max |z_i * slack_i| incl. box duals) and ``gap`` (qpsolvers
    duality gap).
    """
    P, G, A = _dense(qp.P), _dense(qp.G), _dense(qp.A)
    n = qp.n
    x = np.asarray(x, dtype=float)
    assert x.shape == (n,)
    prim = 0.0
    r = P @ x + qp.q
    compl = 0.0
    z_min = 0.0
    gap = float(x @ P @ x + qp.q @ x)
    if G is not None:
        z = np.asarray(z, dtype=float)
        assert z.shape == (G.shape[0],)
        s = qp.h - G @ x
        prim = max(prim, float(np.max(-s, initial=0.0)))
        r = r + G.T @ z
        finite = np.isfinite(qp.h)
        compl = max(compl, float(np.max(np.abs(z[finite] * s[finite]), initial=0.0)))
        z_min = min(z_min, float(np.min(z, initial=0.0)))
        gap += float(qp.h[finite] @ z[finite])
    if A is not None:
        y = np.asarray(y, dtype=float)
        assert y.shape == (A.shape[0],)
        prim = max(prim, float(np.max(np.abs(A @ x - qp.b), initial=0.0)))
        r = r + A.T @ y
        gap += float(qp.b @ y)
    if qp.lb is not None or qp.ub is not None:
        z_box = np.asarray(z_box, dtype=float)
        assert z_box.shape == (n,)
        lb = qp.lb if qp.lb is not None else np.full(n, -np.inf)
        ub = qp.ub if qp.ub is not None else np.full(n, np.inf)
        prim = max(prim, float(np.max(lb - x, initial=0.0)), float(np.max(x - ub, initial=0.0)))
        r = r + z_box
        zl = np.minimum(z_box, 0.0)
        zu = np.maximum(z_box, 0.0)
        # a negative multiplier on an infinite lower bound (or positive on an
        # infinite upper bound) is a sign error: count it against z_min
        bad = np.concatenate([-zl[~np.isfinite(lb)], zu[~np.isfinite(ub)]])
        z_min = min(z_min, -float(np.max(bad, initial=0.0)))
        fl, fu = np.isfinite(lb), np.isfinite(ub)
        compl = max(
            compl,
            float(np.max(np.abs(zl[fl] * (x[fl] - lb[fl])), initial=0.0)),
            float(np.max(np.abs(zu[fu] * (ub[fu] - x[fu])), initial=0.0)),
        )
        gap += float(lb[fl] @ zl[fl] + ub[fu] @ zu[fu])
    dual = float(np.max(np.abs(r), initial=0.0))
    return {"primal": prim, "dual": dual, "z_min": z_min, "compl": compl, "gap": abs(gap)}


def assert_close_objective(f, f_ref, rtol=1e-6):
    assert abs(f - f_ref) <= rtol * (1.0 + abs(f_ref)), f"objective {f!r} vs reference {f_ref!r}"


def assert_close_x(x, x_ref, tol=1e-5):
    err = float(np.max(np.abs(np.asarray(x) - x_ref), initial=0.0))
    scale = 1.0 + float(np.max(np.abs(x_ref), initial=0.0))
    assert err <= tol * scale, f"||x - x_ref||_inf = {err:.3e} > {tol:.1e} * {scale:.3g}"


# ----------------------------------------------------------------------------
# Fixtures
# ----------------------------------------------------------------------------


@pytest.fixture
def rng():
    return np.random.default_rng(20240601)


@pytest.fixture(params=["dense", "sparse"])
def sparse(request) -> bool:
    return request.param == "sparse"


@pytest.fixture
def small_qp(rng) -> QP:
    """A small strictly convex QP with every constraint kind present."""
    return random_feasible_qp(rng, n=8, m_ineq=6, m_eq=2, box=True)
