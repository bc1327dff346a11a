"""Type stubs for the compiled extension ``ferroqp._core`` (rust/ferroqp-py)."""

from typing import Any, Literal

import numpy as np
import numpy.typing as npt
from typing_extensions import TypeAlias

from ._types import Result

FloatArray: TypeAlias = npt.NDArray[np.float64]
IndexArray: TypeAlias = npt.NDArray[np.int64]

METHODS: list[str]
__version__: str

class InvalidProblemError(ValueError):
    """A problem argument is malformed; the message names it."""

class InvalidSettingsError(ValueError):
    """A setting is unknown or out of range; the message names it."""

def default_settings(method: str | None = None) -> dict[str, Any]:
    """The default settings as a dict: those ``method`` reads, or every one for None."""

def auto_plan(n: int, rows: int, sparse: bool) -> tuple[str, int | None, str | None]:
    """What ``solver="auto"`` runs on a problem of ``n`` variables and ``rows`` constraint
    rows (bounded variables included), dense or sparse: ``(first method, budget of its
    iterations or None, the method after a spent budget or None)``."""

def solve_qp(
    P: Any,
    q: Any,
    G: Any = None,
    h: Any = None,
    A: Any = None,
    b: Any = None,
    lb: Any = None,
    ub: Any = None,
    solver: str | None = "auto",
    initvals: Any = None,
    verbose: bool | None = False,
    **settings: Any,
) -> FloatArray | None:
    r"""Solve a quadratic program, qpsolvers style: ``min ½xᵀPx + qᵀx`` s.t. ``Gx <= h``,
    ``Ax = b``, ``lb <= x <= ub``. Returns x when the status has a solution, else None
    (``ferroqp.solve_problem`` gives the status). Full documentation: ``help(ferroqp.solve_qp)``.

    Raises ``InvalidProblemError`` (naming the argument) on malformed data,
    ``InvalidSettingsError`` on an unknown solver, a non-bool ``verbose`` or a bad setting,
    ``MemoryError`` when the method's data do not fit, ``KeyboardInterrupt`` on Ctrl-C."""

def solve_qpsolvers(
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
) -> tuple[Result, str, int | None, int]:
    """The core of ``ferroqp.solve_problem``: the canonical ``Result`` (rows of G, then of
    A), the method(s) that ran, the first method's iterations after a hand-over, and the
    number of rows of G."""

def qpsolvers_residuals(
    P: Any,
    q: Any,
    G: Any,
    h: Any,
    A: Any,
    b: Any,
    lb: Any,
    ub: Any,
    x: Any,
    z: Any,
    y: Any,
    z_box: Any,
) -> tuple[float, float, float]:
    """The status rule's (primal residual, dual residual, duality gap) at a point of a
    qpsolvers-form problem."""

def solve_many(
    problems: Any,
    solver: str | None,
    initvals: Any,
    threads: int | None,
    x_only: bool,
    verbose: bool | None,
    settings: dict[str, Any],
) -> list[tuple[Result, str, int | None, int] | FloatArray | None | Exception]:
    """The core of ``ferroqp.solve_many``: per problem, what ``solve_qpsolvers`` returns for
    it (with ``x_only``, x or None as ``solve_qp`` returns it), or the exception it
    raised."""

def solve_params(
    solver: CoreSolver,
    q: Any,
    l: Any,
    u: Any,
    lb: Any,
    ub: Any,
    x0: Any,
    y0: Any,
    threads: int | None,
) -> list[Result | Exception]:
    """The core of ``ferroqp.Solver.solve_many``: per parameter set, the ``Result`` of its
    solve on a copy of ``solver``, or the exception its vectors raised."""

class CoreSolver:
    """The parametric core solver behind ``ferroqp.Solver``."""

    def __init__(
        self,
        p: Any,
        q: Any,
        a: Any,
        l: Any,
        u: Any,
        lb: Any,
        ub: Any,
        method: str,
        p_triangle: Literal["full", "upper"] | None = None,
        settings: dict[str, Any] | None = None,
    ) -> None: ...
    @staticmethod
    def from_qpsolvers(
        p: Any,
        q: Any,
        g: Any,
        h: Any,
        a: Any,
        b: Any,
        lb: Any,
        ub: Any,
        method: str,
        settings: dict[str, Any] | None = None,
    ) -> CoreSolver: ...
    @property
    def n(self) -> int: ...
    @property
    def m(self) -> int: ...
    @property
    def method(self) -> str: ...
    def solve(self) -> Result: ...
    def update(
        self,
        q: Any = None,
        l: Any = None,
        u: Any = None,
        lb: Any = None,
        ub: Any = None,
        p: Any = None,
        a: Any = None,
    ) -> None: ...
    def warm_start(self, x: Any = None, y: Any = None) -> None: ...
    def update_settings(self, **settings: Any) -> None: ...
    def iteration_bound(self, eps: float) -> int | None: ...
    def settings(self) -> dict[str, Any]: ...

class CondensedMpc:
    """The condensed QP of a linear MPC problem (see ``ferroqp.mpc.LinearMPC``):
    ``min ½zᵀHz + qᵀz s.t. l ≤ Gz ≤ u, lb ≤ z ≤ ub`` over the moves (u or Δu) and the slack.
    Model stacks are ``(stages, rows, cols)`` with 1 (LTI) or N (LTV) stages."""

    def __init__(
        self,
        a: FloatArray,
        b: FloatArray,
        c: FloatArray,
        d: FloatArray | None,
        e: FloatArray | None,
        nv: int,
        horizon: int,
        control_horizon: int,
        constraint_horizon: int,
        q: FloatArray,
        r: FloatArray | None,
        r_du: FloatArray | None,
        p: FloatArray | None,
        delta_u: bool,
        u_min: FloatArray | None,
        u_max: FloatArray | None,
        du_min: FloatArray | None,
        du_max: FloatArray | None,
        y_min: FloatArray | None,
        y_max: FloatArray | None,
        soft: FloatArray | None,
        soft_weight: float,
    ) -> None: ...
    @property
    def n(self) -> int:
        """Number of QP variables."""
    @property
    def m(self) -> int:
        """Number of constraint rows."""
    @property
    def has_slack(self) -> bool:
        """Whether the last variable is the soft-constraint slack."""
    def hessian(self) -> FloatArray:
        """H, n×n."""
    def constraint_matrix(self) -> FloatArray:
        """G, m×n."""
    def variable_bounds(self) -> tuple[FloatArray, FloatArray]:
        """(lb, ub) on the moves and the slack."""
    def update(
        self,
        x0: FloatArray,
        u_prev: FloatArray | None = None,
        r: FloatArray | None = None,
        v: FloatArray | None = None,
        x_ref: FloatArray | None = None,
        u_ref: FloatArray | None = None,
        y_min: FloatArray | None = None,
        y_max: FloatArray | None = None,
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """The parametric vectors (q, l, u) for this step; allocation-free in the core.
        ``y_min``, ``y_max`` (ny held, or N·ny per step) replace the output bounds of the
        rows the constructor's finite bounds created."""
    def set_model(
        self,
        a: FloatArray,
        b: FloatArray,
        c: FloatArray,
        d: FloatArray | None = None,
        e: FloatArray | None = None,
    ) -> None:
        """Replace the model (same shapes) and reassemble H and G in O(N²)."""
    def inputs(self, z: FloatArray, u_prev: FloatArray | None = None) -> FloatArray:
        """The inputs (N, nu) that the solution z applies."""
    def predict(self, u: FloatArray, x0: FloatArray, v: FloatArray | None = None) -> FloatArray:
        """The predicted states (N+1, nx) under inputs u (N, nu)."""

def dare(
    a: FloatArray, b: FloatArray, q: FloatArray, r: FloatArray, s: FloatArray | None = None
) -> FloatArray:
    """Stabilizing solution of the discrete algebraic Riccati equation (with cross term s)."""

class CoreIsMpc:
    """IS-MPC's per-tick core (see ``ferroqp.gait.ISMPC``): the QP's structure and solver,
    and one call per tick that writes the QP's data in place, solves it and writes the
    decided footsteps into ``poses``."""

    def __init__(
        self,
        poses: FloatArray,
        starts: FloatArray,
        ss_fraction: float,
        left: list[bool],
        eta: float,
        delta: float,
        horizon: int,
        preview: int,
        tail: str,
        auto_footsteps: bool,
        beta: float,
        foot: tuple[float, float, float],
        margin: tuple[float, float],
        limits: tuple[tuple[float, float], tuple[float, float]],
        zmp_weight: float,
        stability_slack: float | None,
        goal_weight: float,
        goal_samples: int,
        half_planes: int,
        method: str,
        settings: dict[str, Any] | None = None,
    ) -> None: ...
    @property
    def layout(self) -> tuple[int, int, int, int, int, int, int, int, int, int]:
        """``(C, M, K, H, n, rows, stab, kin, goal, obst)``."""
    @property
    def stab_row(self) -> FloatArray: ...
    @property
    def method(self) -> str: ...
    def goal_rows(self) -> tuple[FloatArray, FloatArray, FloatArray, npt.NDArray[np.uint64]]: ...
    def qp(
        self,
    ) -> tuple[
        tuple[npt.NDArray[np.uint64], npt.NDArray[np.uint64], FloatArray],
        tuple[npt.NDArray[np.uint64], npt.NDArray[np.uint64], FloatArray],
        FloatArray,
        FloatArray,
        FloatArray,
    ]: ...
    def landed(self, t: float, poses: FloatArray, starts: FloatArray) -> int: ...
    def stability_rhs(
        self, t: float, state: FloatArray, poses: FloatArray, starts: FloatArray
    ) -> tuple[float, float]: ...
    def tick(
        self,
        t: float,
        state: FloatArray,
        poses: FloatArray,
        starts: FloatArray,
        candidates: FloatArray,
        offset: FloatArray | None = None,
        goal: FloatArray | None = None,
        half_planes: FloatArray | None = None,
        disturbance: FloatArray | None = None,
    ) -> tuple[
        FloatArray, FloatArray, FloatArray, FloatArray, float, float, str, FloatArray, int
    ]: ...
    def reachable_fraction(
        self,
        t: float,
        base: FloatArray,
        target: FloatArray,
        shrink: float,
        poses: FloatArray,
        starts: FloatArray,
        disturbance: FloatArray | None = None,
    ) -> float: ...
    def com_prediction(
        self, t: float, state: FloatArray, zmp: FloatArray, poses: FloatArray, starts: FloatArray
    ) -> FloatArray: ...

def support_phase(
    poses: FloatArray, starts: FloatArray, ss_fraction: float, times: FloatArray
) -> tuple[
    npt.NDArray[np.int64], npt.NDArray[np.int64], FloatArray, FloatArray, npt.NDArray[np.bool_]
]: ...
def zmp_velocity_model(eta: float, delta: float) -> tuple[FloatArray, FloatArray]: ...

class ParametricQp:
    """``min ½zᵀHz + (f + Fθ)ᵀz s.t. Gz ≤ W + Sθ`` over ``theta_min ≤ θ ≤ theta_max``."""
    def __init__(
        self,
        h: FloatArray,
        f: FloatArray,
        f_theta: FloatArray,
        g: FloatArray,
        w: FloatArray,
        s: FloatArray,
        theta_min: FloatArray,
        theta_max: FloatArray,
    ) -> None: ...
    @property
    def n(self) -> int: ...
    @property
    def p(self) -> int: ...
    @property
    def m(self) -> int: ...
    @property
    def rows_kept(self) -> int:
        """Rows of G left after removing those redundant over the box."""
    @property
    def is_box(self) -> bool:
        """Whether every row of G bounds one variable (the Kunisch–Rendl form)."""
    def mpqp(self, max_regions: int = 100_000) -> MpqpPartition:
        """The critical regions over the box."""
    def certify(
        self, method: Literal["dual_active_set", "kr"], max_regions: int = 1_000_000
    ) -> CertificateResult:
        """Exact iteration and flop counts of the method over the box."""
    def solve_dual_active_set(self, theta: FloatArray) -> tuple[str, FloatArray, int, int]:
        """The dual active-set method at θ: (status, z, iterations, flops)."""
    def solve_kr(self, theta: FloatArray) -> tuple[str, FloatArray, int, int]:
        """The Kunisch–Rendl method at θ: (ending, z, iterations, flops)."""

class MpqpPartition:
    """The critical regions of a parametric QP."""
    @property
    def n_regions(self) -> int: ...
    def stats(self) -> dict[str, Any]:
        """Exploration statistics."""
    def region(self, i: int) -> tuple[FloatArray, FloatArray, list[int], FloatArray]:
        """Region i: (A, b) in θ, its active rows of G, and z's law (n × (1+p))."""
    def row_kinds(self, i: int) -> list[str]:
        """Per row of region i: "domain", "multiplier" or "constraint"."""
    def law(self, e: FloatArray, d: FloatArray, c: FloatArray) -> ExplicitLaw:
        """The law of ``y = E z + D θ + c`` over the regions."""

class ExplicitLaw:
    """A piecewise-affine law over polyhedral regions, with a search tree."""
    @property
    def n_regions(self) -> int: ...
    @property
    def p(self) -> int: ...
    @property
    def nout(self) -> int: ...
    @property
    def has_tree(self) -> bool: ...
    @property
    def tree_depth(self) -> int: ...
    def merge(self) -> int:
        """Joins regions with the same law whose union is convex; returns the count left."""
    def build_tree(self) -> None: ...
    def evaluate(self, theta: FloatArray, tree: bool = True) -> tuple[FloatArray | None, int]:
        """(y, region) at θ; (None, -1) outside every region."""
    def evaluate_many(self, thetas: FloatArray, tree: bool = True) -> tuple[FloatArray, IndexArray]:
        """Rows of y (NaN outside) and regions (-1 outside) for rows of θ."""
    def memory_bytes(self, tree: bool = True) -> int: ...
    def max_flops(self, tree: bool = True) -> int: ...
    def region(self, i: int) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Region i: (A, b) in θ and its law (nout × (1+p))."""
    def members(self, i: int) -> list[int]:
        """The critical regions region i joins."""
    def export(self) -> dict[str, Any]:
        """The data a code generator needs, in unit coordinates."""

class CertificateResult:
    """A partition of the box into regions of constant iteration count of a solver."""
    @property
    def n_regions(self) -> int: ...
    @property
    def max_iterations(self) -> int: ...
    @property
    def max_flops(self) -> int: ...
    @property
    def nodes(self) -> int: ...
    @property
    def ldp_solves(self) -> int: ...
    @property
    def truncated(self) -> bool: ...
    def summary(self) -> tuple[IndexArray, IndexArray, list[str]]:
        """Per region: iterations, flops, outcome."""
    def region(self, i: int) -> tuple[FloatArray, FloatArray, list[int]]:
        """Region i: (A, b) in θ and its final active set."""
    def locate(self, theta: FloatArray) -> int:
        """The region holding θ, or -1."""

def polyhedron_is_empty(a: FloatArray, b: FloatArray, lo: FloatArray, hi: FloatArray) -> bool:
    """Whether ``{A x ≤ b, lo ≤ x ≤ hi}`` is empty."""

def polyhedron_chebyshev(
    a: FloatArray, b: FloatArray, lo: FloatArray, hi: FloatArray
) -> tuple[FloatArray, float] | None:
    """The Chebyshev ball (centre, radius), or None without interior."""

def polyhedron_irredundant(
    a: FloatArray, b: FloatArray, lo: FloatArray, hi: FloatArray
) -> tuple[list[int], int]:
    """The irredundant rows of A and the number of NNLS problems solved."""

def polyhedron_maximize(
    a: FloatArray, b: FloatArray, lo: FloatArray, hi: FloatArray, c: FloatArray
) -> tuple[FloatArray, float] | None:
    """Maximizes c·x over the polyhedron: (x, value), or None when empty."""
