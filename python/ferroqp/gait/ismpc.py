"""Intrinsically Stable MPC (Scianca et al., T-RO 2020) with optional footstep placement.

Per axis the prediction model is the LIP with state ``[c, ċ, z]`` and the ZMP velocity ``ż``
as input, piecewise constant over ``δ``. The QP's variables are the predicted ZMP positions
``z_1 … z_C`` of both axes (``ż_i = (z_{i+1} − z_i)/δ`` is linear in them, so the cost
``Σ ż²`` is a banded quadratic and the ZMP constraints touch two variables per row: a sparse
QP instead of the dense condensed one), followed, with automatic footstep placement, by the
positions of the next ``M`` footsteps. Constraints:

* balance: the ZMP inside the support region (foot rectangle, or the box moving between
  feet), rotated with the feet;
* stability: ``Σ_{i<C} e^{−iηδ} ż_i·(1 − e^{−ηδ})/η = x_u − z_0 − tail``;
* kinematic (footstep placement only): each footstep within the limits relative to the
  previous one;
* obstacle (footstep placement, optional): each footstep in the half-planes that keep it
  off the obstacles (:func:`ferroqp.gait.obstacles.half_plane`; De Simone et al., IROS 2017).

For walk-to locomotion (Aboudonia, Scianca, De Simone, Lanari, Oriolo, "Humanoid gait
generation for walk-to locomotion using single-stage MPC", Humanoids 2017) the cost also
penalizes the predicted CoM's distance from a goal, ``Σ‖c_i − goal‖²``, evaluated at
``goal_samples`` samples of the control horizon: each is a variable equal to the CoM the LIP
predicts there (one equality row, written in the stable form that the stability constraint
allows), which keeps the QP sparse where the CoM's dependence on every earlier ZMP sample
would fill the cost matrix.

The QP is assembled and solved in the compiled core (``rust/ferroqp/src/gait``): its
structure and solver are set up at construction; each tick writes the vectors and the
constraint values in place (the solver refactors only when a value moved: the support
rotates, or the footsteps are variables), warm-starts from the previous solution shifted by
one sample and solves, in one call. This class keeps the plan and the options.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from .._core import CoreIsMpc
from .._types import Problem
from .footsteps import LEFT, FootstepPlan
from .lip import zmp_velocity_model
from .zmp import FootGeometry

FloatArray = npt.NDArray[np.float64]

TAILS = ("truncated", "periodic", "anticipative")


def min_preview_horizon(t_c: float, eta: float, vz_max: float, d_z: float) -> float:
    """Preview horizon ``T_p`` that keeps the anticipative tail recursively feasible.

    ``T_p ≥ T_c + ln(2 v_z,max / (η d_z)) / η`` (Scianca et al. 2020): the part of the ZMP
    reference beyond ``T_p`` can shift ``x_u`` by less than the margin ``d_z`` allows.
    """
    if not (t_c > 0 and eta > 0 and vz_max > 0 and d_z > 0):
        raise ValueError("t_c, eta, vz_max and d_z must be positive")
    return t_c + max(math.log(2 * vz_max / (eta * d_z)), 0.0) / eta


@dataclass
class MPCStep:
    """One IS-MPC solution: the first input, the next state and diagnostics."""

    zmp_velocity: FloatArray
    """``[ẋ_z, ẏ_z]`` applied over the next ``δ``."""
    next_state: FloatArray
    """Predicted ``[[c, ċ, z]_x, [c, ċ, z]_y]`` after ``δ``, shape (2, 3)."""
    com_acc: FloatArray
    """Predicted CoM acceleration now, ``η²(c − z)`` per axis."""
    zmp_plan: FloatArray
    """Predicted ZMP over the control horizon, shape (C, 2)."""
    solve_time_us: float
    """Wall time of the QP solve."""
    update_time_us: float
    """Wall time of the solver's updates before it: the vectors, and the constraint matrix
    (a numeric refactorization) when its values changed."""
    status: str
    stability_violation: FloatArray
    """The stability constraint's slack per axis (m; zeros when the constraint is hard)."""
    iterations: int
    """Iterations of the QP solve."""


class ISMPC:
    """IS-MPC gait generator over a footstep plan (the plan is updated in place when the
    footsteps are decision variables).

    Parameters
    ----------
    plan :
        Footstep plan; with ``auto_footsteps`` its poses are the candidates and the chosen
        footsteps are written back into ``plan.poses`` as they are decided.
    eta :
        LIP frequency (1/s).
    delta, t_c, t_p :
        Sampling time, control horizon and (anticipative tail) preview horizon in seconds;
        ``t_p=None`` takes :func:`min_preview_horizon` (at least ``2·t_c``).
    tail :
        ``"truncated"``, ``"periodic"`` or ``"anticipative"``.
    auto_footsteps, beta :
        Footstep positions inside the control horizon as decision variables, with cost
        ``β‖p − p̂‖²`` towards the candidates.
    margin :
        ``(x, y)`` shrinkage of the foot rectangle for the constraint, metres.
    zmp_weight :
        Weight of ``Σ‖z − z_centre‖²``, the ZMP's distance from the support region centres
        (0, the paper's cost, by default). The ZMP-velocity cost alone keeps the planned ZMP
        on the trailing edge of the moving support region, with no room left for a measured
        state that differs from the plan by millimetres; a small weight centres it.
    stability_slack :
        If given, the stability constraint becomes soft: a slack per axis with this weight on
        its square. Off (``None``) by default, as in the paper; on, a measured state from
        which the constraint cannot be met (after a push, or the model mismatch of a real
        robot) still gets the plan that violates it least instead of an infeasible QP.
    goal_weight, goal_samples :
        Weight of the walk-to cost ``Σ‖c_i − goal‖²`` over ``goal_samples`` evenly spaced
        samples of the control horizon (0: no goal cost; :meth:`solve` then takes no goal).
    half_planes :
        How many obstacle half-planes :meth:`solve` may impose on each free footstep (with
        ``auto_footsteps``).
    method, settings :
        ferroqp method name and settings. ADMM by default: its cost stays bounded from any
        state, while NNLS, 2–3× faster on the ticks of a walk (BENCHMARKS "IS-MPC solve time
        per control tick"), can spend thousands of active-set changes (minutes) before giving
        up on a state from which the stability constraint cannot be met;
        :class:`~ferroqp.gait.ISMPCGenerator`, which keeps its state feasible
        (:meth:`reachable_fraction`), picks NNLS.
    """

    def __init__(
        self,
        plan: FootstepPlan,
        eta: float,
        *,
        delta: float = 0.01,
        t_c: float = 1.6,
        t_p: float | None = None,
        tail: str = "periodic",
        auto_footsteps: bool = False,
        beta: float = 1e4,
        foot: FootGeometry | None = None,
        margin: tuple[float, float] = (0.01, 0.008),
        zmp_weight: float = 0.0,
        stability_slack: float | None = None,
        goal_weight: float = 0.0,
        goal_samples: int = 8,
        half_planes: int = 0,
        method: str = "admm",
        **settings: Any,
    ) -> None:
        if tail not in TAILS:
            raise ValueError(f"tail must be one of {TAILS}, got {tail!r}")
        if not (delta > 0 and t_c >= delta):
            raise ValueError(f"delta and t_c must satisfy 0 < delta <= t_c, got {delta}, {t_c}")
        if not eta > 0:
            raise ValueError(f"eta must be positive, got {eta}")
        if not beta > 0:
            raise ValueError(f"beta must be positive, got {beta}")
        if stability_slack is not None and not stability_slack > 0:
            raise ValueError(f"stability_slack must be positive, got {stability_slack}")
        if not zmp_weight >= 0:
            raise ValueError(f"zmp_weight must be nonnegative, got {zmp_weight}")
        if not goal_weight >= 0:
            raise ValueError(f"goal_weight must be nonnegative, got {goal_weight}")
        if not (isinstance(goal_samples, int) and goal_samples >= 1):
            raise ValueError(f"goal_samples must be a positive integer, got {goal_samples!r}")
        if not (isinstance(half_planes, int) and half_planes >= 0):
            raise ValueError(f"half_planes must be a nonnegative integer, got {half_planes!r}")
        if half_planes and not auto_footsteps:
            raise ValueError("half_planes constrain footstep variables: they need auto_footsteps")
        self.plan, self.eta, self.delta, self.tail = plan, eta, delta, tail
        self.foot = foot or FootGeometry()
        self.C = round(t_c / delta)
        if t_p is None:
            shortest_half = min(self.foot.length / 2 - margin[0], self.foot.width / 2 - margin[1])
            t_p = max(2 * t_c, min_preview_horizon(t_c, eta, 0.5, max(shortest_half, 1e-9)))
        if t_p < t_c:
            raise ValueError(f"t_p must be at least t_c, got {t_p}")
        self.P = round(t_p / delta)
        self.candidates = plan.poses.copy()
        """The footsteps the β-cost pulls towards (re-anchored as footsteps land)."""
        self.A_lip, self.B_lip = zmp_velocity_model(eta, delta)
        lim = plan.limits
        self._core = CoreIsMpc(
            plan.poses,
            plan.starts,
            plan.ss_fraction,
            [side == LEFT for side in plan.sides],
            eta,
            delta,
            self.C,
            self.P,
            tail,
            auto_footsteps,
            beta,
            (self.foot.length, self.foot.width, self.foot.offset),
            tuple(margin),
            (tuple(lim.length), tuple(lim.width)),
            zmp_weight,
            stability_slack,
            goal_weight,
            goal_samples,
            half_planes,
            method,
            {
                "eps_abs": 1e-5,
                "eps_rel": 1e-5,
                "max_iter": 20000,
                # Warm starts converge in a few iterations, so check often; polish only as
                # the early exit (the tolerance suffices; a polish costs two ADMM solves).
                **({"check_termination": 5, "polish_converged": False} if method == "admm" else {}),
                **settings,
            },
        )
        _, self.M, self.K, self.H, *_ = self._core.layout
        self._ticked = False

    @property
    def goal_times(self) -> FloatArray:
        """Times (s after a solve's ``t``) of the walk-to cost's CoM samples."""
        return self._core.goal_rows()[3] * self.delta

    def goal_rows(self) -> tuple[FloatArray, FloatArray, FloatArray]:
        """The walk-to rows: the CoM at :attr:`goal_times` is ``T x_0 − λ b(x_0) + coef · z``
        (the stable form, exact wherever the stability constraint ``s · z = b`` holds), as
        ``(coef (K, C), T (K, 3), λ (K,))``."""
        coef, state, lam, _ = self._core.goal_rows()
        return coef, state, lam

    @property
    def stability_row(self) -> FloatArray:
        """The coefficients ``s`` of the stability constraint ``s · z = b`` (length C)."""
        return self._core.stab_row

    def stability_rhs(self, t: float, state: npt.ArrayLike) -> FloatArray:
        """The stability constraint's right-hand side ``b`` per axis at ``t`` from ``state``
        ``[[c, ċ, z]_x, [c, ċ, z]_y]``."""
        rhs = self._core.stability_rhs(t, np.asarray(state, dtype=float), *self._plan())
        return np.array(rhs)

    def _plan(self) -> tuple[FloatArray, FloatArray]:
        return self.plan.poses, self.plan.starts

    def landed(self, t: float) -> int:
        """Highest index of the footsteps that are on the ground (fixed) at time ``t``."""
        return int(self._core.landed(t, *self._plan()))

    def com_prediction(self, t: float, state: npt.ArrayLike, zmp: npt.ArrayLike) -> FloatArray:
        """The bounded CoM ``(C, 2)`` at the samples ``t + δ, …, t + Cδ`` for the state
        ``[[c, ċ, z]_x, [c, ċ, z]_y]`` and the ZMP samples ``zmp`` ``(C, 2)``: the CoM of the
        stable form of :meth:`goal_rows`, exact where the stability constraint holds."""
        x0, z = np.asarray(state, dtype=float), np.ascontiguousarray(zmp, dtype=float)
        return self._core.com_prediction(t, x0, z, *self._plan())

    def reachable_fraction(
        self,
        t: float,
        base: npt.ArrayLike,
        target: npt.ArrayLike,
        shrink: float = 0.0,
        zmp_disturbance: npt.ArrayLike | None = None,
    ) -> float:
        """The largest ``λ ∈ [0, 1]`` for which the stability constraint at time ``t`` can be
        met from the state ``base + λ (target − base)`` (shape (2, 3) each, as in
        :meth:`solve`) with every ZMP sample in its support region (0 if ``base`` itself
        cannot), i.e. for which the QP of :meth:`solve` is feasible.

        The constraint reads ``Σ_i s_i z_i = b(state)`` with ``s_i > 0`` and ``z_i`` in a
        rectangle ``R_i``; with automatic footsteps the rectangles move with the footsteps,
        whose steps lie in their kinematic boxes. So it can be met iff ``b`` lies in a
        zonogon (a Minkowski sum of rectangles), which is tested along its edge normals:
        linear in λ, closed form, a few µs. ``shrink`` (0…1) scales the zonogon down about
        its centre, keeping λ off the boundary where the QP is degenerate.
        ``zmp_disturbance`` is that of :meth:`solve` (it shifts the rectangles).

        A closed-loop walk uses it to take as much of a measured state as IS-MPC can hold,
        after a push say, instead of solving an infeasible QP.
        """
        return self._core.reachable_fraction(
            t,
            np.asarray(base, dtype=float),
            np.asarray(target, dtype=float),
            shrink,
            *self._plan(),
            _floats(zmp_disturbance),
        )

    def solve(
        self,
        t: float,
        state: npt.ArrayLike,
        footstep_offset: npt.ArrayLike | None = None,
        *,
        goal: npt.ArrayLike | None = None,
        half_planes: Sequence[tuple[FloatArray, float]] = (),
        zmp_disturbance: npt.ArrayLike | None = None,
    ) -> MPCStep:
        """Solve at time ``t`` from ``state = [[c, ċ, z]_x, [c, ċ, z]_y]`` (shape (2, 3)).

        ``footstep_offset`` (x, y; with ``auto_footsteps``) shifts the candidate footsteps the
        β-cost pulls towards, for this solve only: e.g. by a measured capture-point error, so
        the chosen footsteps follow a push while the plan itself stays on the LIP.
        ``goal`` (x, y; required with ``goal_weight``) is the CoM goal of the walk-to cost.
        ``half_planes`` (at most ``half_planes`` of the constructor) are the obstacle
        constraints ``n · p ≥ b`` on every free footstep position ``p``, as ``(n, b)`` pairs.
        ``zmp_disturbance`` ``(C, 2)`` is a known addition to the ZMP at the samples
        ``z_1 … z_C`` (the swing leg's, :mod:`ferroqp.gait.multimass`): the ZMP constraint
        then holds for ``z_i + d_i``, the LIP still moves with ``z_i``.

        One call into the compiled core: the QP's data are written in place, the chosen
        footsteps into ``plan.poses``.
        """
        planes = None
        if len(half_planes):
            planes = np.array([[n[0], n[1], b] for n, b in half_planes], dtype=float)
        out = self._core.tick(
            t,
            np.asarray(state, dtype=float),
            self.plan.poses,
            self.plan.starts,
            self.candidates,
            _floats(footstep_offset),
            _floats(goal),
            planes,
            _floats(zmp_disturbance),
        )
        self._ticked = True
        return MPCStep(*out)

    def last_qp(self) -> Problem:
        """The QP of the latest :meth:`solve`, in qpsolvers form with sparse matrices.

        The stability rows become ``A x = b``; each two-sided ZMP or kinematic row becomes up
        to two rows of ``G x <= h`` (bounds of magnitude ``1e20``, which mark kinematic rows of
        footsteps past the end of the plan, are dropped). There are no variable bounds. Meant
        for benchmarks (:mod:`ferroqp.bench.generate`): the sequence of QPs a walk solves.

        Raises
        ------
        RuntimeError
            If :meth:`solve` has not been called yet.
        """
        import scipy.sparse as sp

        if not self._ticked:
            raise RuntimeError("no QP solved yet: call solve() first")
        (pp, pi, pd), (ap, ai, ad), q, lo, hi = self._core.qp()
        n = len(q)
        upper = sp.triu(sp.csc_matrix((pd, pi, pp), shape=(n, n)))  # the core keeps one triangle
        P = (upper + sp.triu(upper, 1).T).tocsc()
        A = sp.csc_matrix((ad, ai, ap), shape=(len(lo), n)).tocsr()
        eq = lo == hi
        below = ~eq & (hi < 1e20)
        above = ~eq & (lo > -1e20)
        G = sp.vstack([A[below], -A[above]], format="csc")
        h = np.concatenate([hi[below], -lo[above]])
        return Problem(P, q, G, h, A[eq].tocsc(), lo[eq].copy())


def _floats(value: npt.ArrayLike | None) -> FloatArray | None:
    return None if value is None else np.ascontiguousarray(value, dtype=float)
