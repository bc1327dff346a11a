"""The IS-MPC generator as it was in pure Python and numpy (the dense scratch matrix read off
at the fixed pattern), kept as the test oracle of the compiled tick: the two must agree on
the QP's data and on its solutions over whole walks (tests/test_gait_tick.py)."""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt
import scipy.sparse as sp
from ferroqp import Problem, Solver
from ferroqp.gait import FootGeometry, FootstepPlan
from ferroqp.gait.footsteps import LEFT
from ferroqp.gait.zmp import SupportPhase

INITIAL_HOLD = 0.4


def zmp_velocity_model(eta: float, dt: float) -> tuple[np.ndarray, np.ndarray]:
    ch, sh = math.cosh(eta * dt), math.sinh(eta * dt)
    A = np.array([[ch, sh / eta, 1.0 - ch], [eta * sh, ch, -eta * sh], [0.0, 0.0, 1.0]])
    return A, np.array([dt - sh / eta, 1.0 - ch, dt])


def support_phase(plan: FootstepPlan, times: npt.ArrayLike) -> SupportPhase:
    """The support regions of ``plan`` at ``times`` (see the module docstring for the timeline)."""
    t = np.atleast_1d(np.asarray(times, dtype=float))
    n = len(plan)
    j = np.clip(np.searchsorted(plan.starts, t, side="right") - 1, 0, n - 1)
    # plan.duration for every step (the last lasts as long as the one before it).
    durations = np.ones(n)
    durations[1:-1] = np.diff(plan.starts[1:])
    if n > 2:
        durations[-1] = durations[-2]
    tau = (t - plan.starts[j]) / durations[j]
    elapsed = np.minimum(tau, 1.0)
    # Steps in between: single support on f_j, then the region moves from f_j to f_{j+1}.
    a, b = j.copy(), j + 1
    single = (tau < plan.ss_fraction) & (j > 0) & (j < n - 1)
    s = np.where(single, 0.0, (tau - plan.ss_fraction) / (1.0 - plan.ss_fraction))
    # Initial double support: hold between the feet, then move onto f_1. Starting at rest
    # (x_u between the feet) the stability constraint only admits a ZMP that leaves the
    # middle late enough: its e^{−ηt}-weighted mean must stay near x_u.
    first = j == 0
    ramp = np.clip((t / plan.starts[1] - INITIAL_HOLD) / (1 - INITIAL_HOLD), 0.0, 1.0)
    a[first], b[first], s[first] = 0, 1, 0.5 + 0.5 * ramp[first]
    # After the last footstep: settle between the last two feet.
    last = (j == n - 1) & ~first
    a[last], b[last], s[last] = n - 2, n - 1, 1.0 - 0.5 * elapsed[last]
    th_a, th_b = plan.poses[a, 2], plan.poses[b, 2]
    dth = (th_b - th_a + np.pi) % (2 * np.pi) - np.pi
    return SupportPhase(a, b, s, th_a + s * dth, single)


def region_centres(plan: FootstepPlan, phase: SupportPhase, foot: FootGeometry) -> FloatArray:
    """World centres of the support regions, shape ``(len(times), 2)``."""
    centres = np.array([foot.centre(p) for p in plan.poses])
    return (1 - phase.s)[:, None] * centres[phase.a] + phase.s[:, None] * centres[phase.b]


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
    """Wall time of ``Solver.solve()``."""
    update_time_us: float
    """Wall time of the ``Solver.update`` calls before it: the vectors, and the constraint
    matrix (a numeric refactorization) when its values changed."""
    status: str
    stability_violation: FloatArray
    """The stability constraint's slack per axis (m; zeros when the constraint is hard)."""
    iterations: int
    """Iterations of ``Solver.solve()``."""


class ReferenceISMPC:
    """The former ``ferroqp.gait.ISMPC`` (same parameters, same per-tick methods)."""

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
        self.slack = stability_slack
        self.zmp_weight = zmp_weight
        self.goal_weight = goal_weight
        self.K = goal_samples if goal_weight > 0 else 0
        self.H = half_planes
        self.plan, self.eta, self.delta, self.tail = plan, eta, delta, tail
        self.auto = auto_footsteps
        self.beta = beta
        self.foot = foot or FootGeometry()
        self.half = np.array([self.foot.length / 2 - margin[0], self.foot.width / 2 - margin[1]])
        if np.any(self.half <= 0):
            raise ValueError(f"margin leaves no support area, got {margin}")
        self.C = round(t_c / delta)
        if t_p is None:
            t_p = max(2 * t_c, min_preview_horizon(t_c, eta, 0.5, float(self.half.min())))
        if t_p < t_c:
            raise ValueError(f"t_p must be at least t_c, got {t_p}")
        self.P = round(t_p / delta)
        self.candidates = plan.poses.copy()
        self.A_lip, self.B_lip = zmp_velocity_model(eta, delta)
        ed = math.exp(-eta * delta)
        self.w = ed ** np.arange(self.P) * (1 - ed) / eta
        self.M = self._max_free_steps() if self.auto else 0
        self._build(method, settings)
        self._prev_x: FloatArray | None = None
        self._prev_y: FloatArray | None = None
        self._prev_first_free = -1
        self._prev_t = 0.0
        self._region_cache: tuple[tuple[float, int], Any] | None = None
        self._com_cache: tuple[FloatArray, ...] | None = None

    # --- structure -------------------------------------------------------------------

    def _max_free_steps(self) -> int:
        shortest = float(np.min(np.diff(self.plan.starts[1:]))) if len(self.plan) > 2 else 1.0
        return math.ceil(self.C * self.delta / shortest) + 2

    def _footstep_pattern(self) -> npt.NDArray[np.bool_]:
        """``mask[i, m]``: ZMP sample ``i`` may involve free footstep ``m`` at some control
        tick (multiples of δ) of the plan, widened by one footstep each way for ticks off the
        grid."""
        C, M, d = self.C, self.M, self.delta
        ticks = math.ceil(self.plan.end() / d) + 1
        grid = d * np.arange(ticks + C + 1)
        ph = support_phase(self.plan, grid)
        first = np.array([self.landed(k * d) + 1 for k in range(ticks)])
        mask = np.zeros((C, M), dtype=bool)
        for i in range(C):
            for idx in (ph.a, ph.b):
                m = idx[i + 1 : i + 1 + ticks] - first
                for shift in (-1, 0, 1):
                    ok = (m + shift >= 0) & (m + shift < M)
                    mask[i, m[ok] + shift] = True
        return mask

    def _build(self, method: str, settings: dict[str, Any]) -> None:
        C, M, K, H = self.C, self.M, self.K, self.H
        ns = 2 if self.slack else 0
        n = 2 * C + 2 * M + 2 * K + ns
        D = sp.diags([np.ones(C), -np.ones(C - 1)], [0, -1], shape=(C, C))
        Pz = 2.0 / self.delta**2 * (D.T @ D)
        Pz = Pz + 2.0 * self.zmp_weight * sp.eye(C)
        blocks = [Pz, Pz] + ([2 * self.beta * sp.eye(2 * M)] if M else [])
        blocks += [2 * self.goal_weight * sp.eye(2 * K)] if K else []
        blocks += [2 * self.slack * sp.eye(2)] if ns else []
        P = sp.block_diag(blocks).tocsc()
        # Fixed sparsity pattern: each ZMP row holds the footstep variables it can involve at
        # any tick of the plan (values may be zero), so the pattern survives the footsteps
        # shifting through the horizon while the KKT factor stays banded.
        self._foot_mask = self._footstep_pattern() if M else np.zeros((C, 0), dtype=bool)
        rows, cols = [], []
        for i in range(C):
            ms = np.flatnonzero(self._foot_mask[i])
            for r in (2 * i, 2 * i + 1):
                rows += [r] * (2 + 2 * len(ms))
                cols += [i, C + i] + list(2 * C + ms) + list(2 * C + M + ms)
        ncon = 2 * C
        stab = ncon
        ncon += 2
        for ax in range(2):
            rows += [stab + ax] * (C + (1 if ns else 0))
            cols += list(range(ax * C, ax * C + C)) + ([n - ns + ax] if ns else [])
        kin = ncon
        for m in range(M):
            for r in (kin + 2 * m, kin + 2 * m + 1):
                cols_m = [2 * C + m, 2 * C + M + m]
                if m > 0:
                    cols_m += [2 * C + m - 1, 2 * C + M + m - 1]
                rows += [r] * len(cols_m)
                cols += cols_m
        ncon += 2 * M
        goal = ncon  # g_k − (CoM at sample k, stable form) = state terms, per axis
        for ax in range(2):
            for k in range(K):
                rows += [goal + ax * K + k] * (1 + C + (1 if ns else 0))
                cols += [2 * C + 2 * M + ax * K + k] + list(range(ax * C, ax * C + C))
                cols += [n - ns + ax] if ns else []
        ncon += 2 * K
        obst = ncon  # n_h · p_m ≥ b_h, H half-planes per free footstep
        for m in range(M if H else 0):
            for h in range(H):
                rows += [obst + m * H + h] * 2
                cols += [2 * C + m, 2 * C + M + m]
        ncon += H * M
        self._rows, self._cols = np.array(rows), np.array(cols)
        order = np.lexsort((self._rows, self._cols))  # CSC order: by column, then row
        self._rows, self._cols = self._rows[order], self._cols[order]
        self._ncon, self._n = ncon, n
        self._stab, self._kin, self._goal, self._obst = stab, kin, goal, obst
        self._stab_row = self._stability_row()
        if K:
            self._goal_rows()
        A = self._csc(np.ones(len(self._rows)))
        self._cost = P  # kept for last_qp (self.P is the preview length)
        self._solver = Solver(
            P,
            np.zeros(n),
            A,
            -np.ones(ncon),
            np.ones(ncon),
            method=method,
            **{
                "eps_abs": 1e-5,
                "eps_rel": 1e-5,
                "max_iter": 20000,
                # Warm starts converge in a few iterations, so check often; polish only as
                # the early exit (the tolerance suffices; a polish costs two ADMM solves).
                **({"check_termination": 5, "polish_converged": False} if method == "admm" else {}),
                **settings,
            },
        )
        self._A_vals: FloatArray | None = None
        self._bounds: tuple[FloatArray, FloatArray, FloatArray] | None = None  # q, l, u

    def _csc(self, vals: FloatArray) -> sp.csc_matrix:
        counts = np.bincount(self._cols, minlength=self._n)
        indptr = np.concatenate([[0], np.cumsum(counts)])
        return sp.csc_matrix((vals, self._rows, indptr), shape=(self._ncon, self._n))

    def _goal_rows(self) -> None:
        samples = np.ceil(np.arange(1, self.K + 1) * self.C / self.K).astype(int)
        self._goal_coef, self._goal_state, self._goal_lambda = self._com_rows(samples)
        self.goal_times = samples * self.delta  # s after the solve's t

    def _com_rows(self, samples: npt.NDArray[np.int64]) -> tuple[FloatArray, ...]:
        """The CoM at the given samples (1…C) as ``c = T x_0 + coef · z`` (LIP forward in
        time from the state ``x_0 = [c, ċ, z]``), then in the stable form
        ``c = T x_0 − λ b(x_0) + (coef + λ s) · z``, which equals it wherever the stability
        constraint ``s · z = b(x_0)`` holds: ``λ`` cancels the unstable mode, whose forward
        coefficients grow as ``e^{η t}`` (to 10³ over a 1.6 s horizon). Returns the stable
        ``coef + λ s``, ``T`` and ``λ``, one row per sample."""
        C, delta, eta = self.C, self.delta, self.eta
        A, B = self.A_lip, self.B_lip
        powers = [np.eye(3)]
        for _ in range(C):
            powers.append(A @ powers[-1])
        g = np.array([powers[m][0] @ B for m in range(C)])  # c after m more samples of ż
        # ∂x_0/∂x_u with x_s and z fixed (c = (x_u + x_s)/2, ċ = η(x_u − x_s)/2), and
        # ∂b/∂x_u: the periodic tail scales the constraint, the others do not.
        d_xu = np.array([0.5, eta / 2, 0.0])
        f = 1 - math.exp(-C * eta * delta) if self.tail == "periodic" else 1.0
        n = len(samples)
        coef, state, lam = np.zeros((n, C)), np.zeros((n, 3)), np.zeros(n)
        for k, i in enumerate(samples):
            j = np.arange(1, i + 1)
            later = np.where(j <= i - 1, g[np.maximum(i - 1 - j, 0)], 0.0)
            coef[k, :i] = (g[i - j] - later) / delta
            state[k] = powers[i][0]
            state[k, 2] -= g[i - 1] / delta  # the known z_0 of ż_0 = (z_1 − z_0)/δ
            lam[k] = state[k] @ d_xu / f
        return coef + lam[:, None] * self._stab_row, state, lam

    def com_prediction(self, t: float, state: npt.ArrayLike, zmp: npt.ArrayLike) -> FloatArray:
        """The bounded CoM ``(C, 2)`` at the samples ``t + δ, …, t + Cδ`` for the state
        ``[[c, ċ, z]_x, [c, ċ, z]_y]`` and the ZMP samples ``zmp`` ``(C, 2)``: the CoM of the
        stable form above, exact where the stability constraint holds."""
        if self._com_cache is None:
            self._com_cache = self._com_rows(np.arange(1, self.C + 1))
        coef, T, lam = self._com_cache
        x0, z = np.asarray(state, dtype=float), np.asarray(zmp, dtype=float)
        b = self._stability_rhs(x0, self._times(t))
        return np.column_stack([T @ x0[ax] - lam * b[ax] + coef @ z[:, ax] for ax in range(2)])

    def _stability_row(self) -> FloatArray:
        # Σ_{i<C} w_i (z_{i+1} − z_i)/δ: coefficient of z_i (i = 1..C) is (w_{i−1} − w_i)/δ.
        w = np.append(self.w[: self.C], 0.0)
        return (w[:-1] - w[1:]) / self.delta

    # --- per tick --------------------------------------------------------------------

    def landed(self, t: float) -> int:
        """Highest index of the footsteps that are on the ground (fixed) at time ``t``."""
        j = self.plan.step_index(t)
        if j == 0:
            return 1
        tau = (t - self.plan.starts[j]) / self.plan.duration(j)
        return j + 1 if tau >= self.plan.ss_fraction or j == len(self.plan) - 1 else j

    def _regions(
        self, times: FloatArray, first_free: int
    ) -> tuple[SupportPhase, FloatArray, FloatArray, FloatArray, FloatArray]:
        """The support regions of the ZMP samples at ``times[:C]``: phase, heading and side
        unit vectors, and the centres as ``const + wfoot @ (free footstep positions)``.
        Kept until the footsteps move, for :meth:`solve` after :meth:`reachable_fraction`."""
        key = (float(times[0]), first_free)
        if self._region_cache is not None and self._region_cache[0] == key:
            return self._region_cache[1]
        C, M, plan, foot = self.C, self.M, self.plan, self.foot
        ph = support_phase(plan, times[:C])
        # Region centre = Σ weights · footstep positions + offsets (R(θ)·[offset, 0]).
        off = foot.offset * np.column_stack([np.cos(plan.poses[:, 2]), np.sin(plan.poses[:, 2])])
        u = np.column_stack([np.cos(ph.theta), np.sin(ph.theta)])
        v = np.column_stack([-np.sin(ph.theta), np.cos(ph.theta)])
        const = (1 - ph.s)[:, None] * off[ph.a] + ph.s[:, None] * off[ph.b]
        wfoot = np.zeros((C, M))  # weight of free footstep m in each region centre
        for idx, wt in ((ph.a, 1 - ph.s), (ph.b, ph.s)):
            m = idx - first_free
            free = (m >= 0) & (m < M)
            if M:
                wfoot[np.flatnonzero(free), m[free]] += wt[free]
            fixed = ~free
            const[fixed] += wt[fixed, None] * plan.poses[idx[fixed], :2]
        if M and np.any(wfoot[~self._foot_mask]):
            raise RuntimeError(
                "the footstep plan's timing changed after ISMPC was built: build a new ISMPC"
            )
        self._region_cache = (key, (ph, u, v, const, wfoot))
        return ph, u, v, const, wfoot

    def _step_frame(self, j: int) -> tuple[FloatArray, FloatArray]:
        """Unit vectors of footstep ``j``'s kinematic box: along the previous foot's heading,
        and sideways towards footstep ``j``'s side."""
        th = self.plan.poses[j - 1, 2]
        sign = 1.0 if self.plan.sides[j] == LEFT else -1.0
        return np.array([math.cos(th), math.sin(th)]), sign * np.array(
            [-math.sin(th), math.cos(th)]
        )

    def _times(self, t: float) -> FloatArray:
        return t + self.delta * np.arange(1, max(self.P, self.C) + 1)

    def _stability_rhs(self, x0: FloatArray, times: FloatArray) -> FloatArray:
        """Right-hand side b (per axis) of the stability constraint Σ_i s_i z_i = b over the
        ZMP samples z_1..z_C, from the state ``x0`` (shape (2, 3))."""
        b = self._stability_linear(x0)
        if self.tail == "anticipative":
            C = self.C
            zref = region_centres(
                self.plan, support_phase(self.plan, times[C - 1 : self.P]), self.foot
            )
            b = b - self.w[C : self.P] @ (np.diff(zref, axis=0) / self.delta)
        return b

    def _stability_linear(self, x0: FloatArray) -> FloatArray:
        """The part of :meth:`_stability_rhs` linear in the state (all but the anticipative
        tail's footstep term)."""
        z0 = x0[:, 2]
        rhs = x0[:, 0] + x0[:, 1] / self.eta - z0
        if self.tail == "periodic":
            rhs = rhs * (1 - math.exp(-self.C * self.eta * self.delta))
        # The z_0 term of the sum is constant: −w_0 z_0/δ moves to the right-hand side.
        return rhs + self.w[0] * z0 / self.delta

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
        if not 0.0 <= shrink < 1.0:
            raise ValueError(f"shrink must lie in [0, 1), got {shrink}")
        base, target = (np.asarray(a, dtype=float) for a in (base, target))
        for name, a in (("base", base), ("target", target)):
            if a.shape != (2, 3) or not np.all(np.isfinite(a)):
                raise ValueError(f"{name} must be a finite array of shape (2, 3), got {a.shape}")
        times = self._times(t)
        first_free = self.landed(t) + 1 if self.auto else len(self.plan)
        ph, u, v, const, wfoot = self._regions(times, first_free)
        s = self._stab_row
        if zmp_disturbance is not None:
            const = const - self._disturbance(zmp_disturbance)
        # Σ s_i z_i ranges over centre + Σ_i s_i R_i (+ with free footsteps, Σ_k V_k K_k: the
        # step displacements f_k − f_{k−1} in their kinematic boxes K_k, weighted by the
        # stability weight V_k of every region centre that footstep k and later ones move).
        # Every generator lies along some heading's axes, so those axes are the edge normals.
        headings = [ph.theta]
        centre = s @ const
        steps = []  # (weight, unit vector, half-width) of each step generator
        free = min(self.M, len(self.plan) - first_free)
        if free > 0:
            lim = self.plan.limits
            weight = np.cumsum((s @ wfoot[:, :free])[::-1])[::-1]  # V_k = Σ_{m≥k} W_m
            centre = centre + weight[0] * self.plan.poses[first_free - 1, :2]
            headings.append(self.plan.poses[first_free - 1 : first_free - 1 + free, 2])
            for k in range(free):
                along, across = self._step_frame(first_free + k)
                for d, (lo, hi) in ((along, lim.length), (across, lim.width)):
                    centre = centre + weight[k] * (lo + hi) / 2 * d
                    steps.append(weight[k] * (hi - lo) / 2 * d)
        angles = np.unique(np.round(np.concatenate(headings) % (np.pi / 2), 9))
        angles = np.concatenate([angles, angles + np.pi / 2])
        normals = np.column_stack([np.cos(angles), np.sin(angles)])
        reach = (np.abs(normals @ u.T) * self.half[0] + np.abs(normals @ v.T) * self.half[1]) @ s
        if steps:
            reach = reach + np.abs(normals @ np.array(steps).T).sum(axis=1)
        reach = reach * (1.0 - shrink)
        a = normals @ (self._stability_rhs(base, times) - centre)
        e = normals @ self._stability_linear(target - base)
        if np.any(np.abs(a) > reach):
            return 0.0
        moving = np.abs(e) > 0
        bounds = (reach[moving] - np.sign(e[moving]) * a[moving]) / np.abs(e[moving])
        return float(np.clip(np.min(bounds, initial=1.0), 0.0, 1.0))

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
        """
        x0 = np.asarray(state, dtype=float)
        if x0.shape != (2, 3):
            raise ValueError(f"state must have shape (2, 3), got {x0.shape}")
        offset = np.zeros(2) if footstep_offset is None else np.asarray(footstep_offset, float)
        if offset.shape != (2,) or not np.all(np.isfinite(offset)):
            raise ValueError(f"footstep_offset must be 2 finite numbers, got {footstep_offset}")
        if self.K:
            if goal is None:
                raise ValueError("goal is required: this ISMPC has a goal_weight")
            goal = np.asarray(goal, dtype=float)
            if goal.shape != (2,) or not np.all(np.isfinite(goal)):
                raise ValueError(f"goal must be 2 finite numbers, got {goal}")
        if len(half_planes) > self.H:
            raise ValueError(
                f"half_planes: {len(half_planes)} given, this ISMPC was built for {self.H}"
            )
        C, M, plan, foot = self.C, self.M, self.plan, self.foot
        first_free = self.landed(t) + 1 if self.auto else len(plan)
        if self.auto and 0 <= self._prev_first_free < min(first_free, len(plan)):
            self._reanchor(range(self._prev_first_free, min(first_free, len(plan))))
        times = self._times(t)
        ph, u, v, const, wfoot = self._regions(times, first_free)
        # Values are filled into a dense scratch matrix and read off at the fixed pattern.
        Ad = np.zeros((self._ncon, self._n))
        ii = np.arange(C)
        lo = np.empty(self._ncon)
        hi = np.empty(self._ncon)
        for k, dirv in enumerate((u, v)):
            r = 2 * ii + k
            Ad[r, ii], Ad[r, C + ii] = dirv[:, 0], dirv[:, 1]
            if M:
                Ad[r, 2 * C : 2 * C + M] = -wfoot * dirv[:, :1]
                Ad[r, 2 * C + M : 2 * C + 2 * M] = -wfoot * dirv[:, 1:]
            c0 = np.einsum("ij,ij->i", dirv, const)
            if zmp_disturbance is not None:
                c0 = c0 - np.einsum("ij,ij->i", dirv, self._disturbance(zmp_disturbance))
            lo[r], hi[r] = c0 - self.half[k], c0 + self.half[k]
        # Stability constraint, one equality per axis.
        eta = self.eta
        z0 = x0[:, 2]
        rhs = self._stability_rhs(x0, times)
        for ax in range(2):
            Ad[self._stab + ax, ax * C : ax * C + C] = self._stab_row
            if self.slack:
                Ad[self._stab + ax, self._n - 2 + ax] = -1.0
            lo[self._stab + ax] = hi[self._stab + ax] = rhs[ax]
        q = np.zeros(self._n)
        q[0], q[C] = -2.0 * z0[0] / self.delta**2, -2.0 * z0[1] / self.delta**2
        if self.zmp_weight:
            centres = region_centres(plan, ph, foot)
            q[:C] -= 2.0 * self.zmp_weight * centres[:, 0]
            q[C : 2 * C] -= 2.0 * self.zmp_weight * centres[:, 1]
        if M:
            self._kinematic_rows(first_free, Ad, lo, hi, q, offset)
        if self.K:
            self._goal_values(x0, rhs, goal, Ad, lo, hi, q)
        if self.H:
            self._half_plane_values(first_free, half_planes, Ad, lo, hi)
        a_vals = Ad[self._rows, self._cols]
        t0 = time.perf_counter()
        if self._A_vals is None or not np.array_equal(a_vals, self._A_vals):
            self._solver.update(q=q, l=lo, u=hi, A=self._csc(a_vals))
            self._A_vals = a_vals
        else:
            self._solver.update(q=q, l=lo, u=hi)
        update_us = (time.perf_counter() - t0) * 1e6
        self._bounds = (q, lo, hi)
        guess = self._warm_start(t, first_free, z0)
        t0 = time.perf_counter()
        res = self._solver.solve()
        solve_us = (time.perf_counter() - t0) * 1e6
        solved = str(res.status) == "solved" and bool(np.all(np.isfinite(res.x)))
        # Infeasible (the state left the region from which the stability constraint can be
        # met) or unsolved: keep the last plan, shifted to now.
        x = res.x if solved else guess
        if solved:  # a failed tick leaves the last solution to shift from (a re-solve, say)
            self._prev_x, self._prev_y = x.copy(), res.y.copy()
            self._prev_first_free, self._prev_t = first_free, t
        for m in range(min(M, len(plan) - first_free)):
            plan.poses[first_free + m, :2] = x[2 * C + m], x[2 * C + M + m]
        if M:
            self._region_cache = None
        zdot0 = np.array([(x[0] - z0[0]) / self.delta, (x[C] - z0[1]) / self.delta])
        nxt = np.array([self.A_lip @ x0[ax] + self.B_lip * zdot0[ax] for ax in range(2)])
        return MPCStep(
            zmp_velocity=zdot0,
            next_state=nxt,
            com_acc=eta**2 * (x0[:, 0] - z0),
            zmp_plan=np.column_stack([x[:C], x[C : 2 * C]]),
            solve_time_us=solve_us,
            update_time_us=update_us,
            status=str(res.status),
            stability_violation=x[self._n - 2 :].copy() if self.slack else np.zeros(2),
            iterations=int(res.iterations),
        )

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
        if self._bounds is None or self._A_vals is None:
            raise RuntimeError("no QP solved yet: call solve() first")
        q, lo, hi = self._bounds
        A = self._csc(self._A_vals).tocsr()
        eq = lo == hi
        upper = ~eq & (hi < 1e20)
        lower = ~eq & (lo > -1e20)
        G = sp.vstack([A[upper], -A[lower]], format="csc")
        h = np.concatenate([hi[upper], -lo[lower]])
        return Problem(self._cost, q.copy(), G, h, A[eq].tocsc(), lo[eq].copy())

    def _kinematic_rows(
        self,
        first_free: int,
        Ad: FloatArray,
        lo: FloatArray,
        hi: FloatArray,
        q: FloatArray,
        offset: FloatArray,
    ) -> None:
        C, M, plan, lim = self.C, self.M, self.plan, self.plan.limits
        for m in range(M):
            j = first_free + m
            rows = (self._kin + 2 * m, self._kin + 2 * m + 1)
            if j >= len(plan):
                for r in rows:
                    lo[r], hi[r] = -1e20, 1e20
                continue
            q[2 * C + m] = -2 * self.beta * (self.candidates[j, 0] + offset[0])
            q[2 * C + M + m] = -2 * self.beta * (self.candidates[j, 1] + offset[1])
            dirs = self._step_frame(j)
            for r, d, (bl, bh) in zip(rows, dirs, (lim.length, lim.width)):
                Ad[r, 2 * C + m], Ad[r, 2 * C + M + m] = d[0], d[1]
                shift = 0.0
                if m > 0:
                    Ad[r, 2 * C + m - 1], Ad[r, 2 * C + M + m - 1] = -d[0], -d[1]
                else:
                    shift = d @ plan.poses[j - 1, :2]
                lo[r], hi[r] = bl + shift, bh + shift

    def _disturbance(self, d: npt.ArrayLike) -> FloatArray:
        d = np.asarray(d, dtype=float)
        if d.shape != (self.C, 2) or not np.all(np.isfinite(d)):
            raise ValueError(
                f"zmp_disturbance must be finite of shape ({self.C}, 2), got {d.shape}"
            )
        return d

    def _goal_values(
        self,
        x0: FloatArray,
        rhs: FloatArray,
        goal: FloatArray,
        Ad: FloatArray,
        lo: FloatArray,
        hi: FloatArray,
        q: FloatArray,
    ) -> None:
        C, M, K = self.C, self.M, self.K
        for ax in range(2):
            r = self._goal + ax * K + np.arange(K)
            var = 2 * C + 2 * M + ax * K + np.arange(K)
            Ad[r, var] = 1.0
            Ad[r, ax * C : ax * C + C] = -self._goal_coef
            if self.slack:
                Ad[r, self._n - 2 + ax] = self._goal_lambda
            lo[r] = hi[r] = self._goal_state @ x0[ax] - self._goal_lambda * rhs[ax]
            q[var] = -2.0 * self.goal_weight * goal[ax]

    def _half_plane_values(
        self,
        first_free: int,
        half_planes: Sequence[tuple[FloatArray, float]],
        Ad: FloatArray,
        lo: FloatArray,
        hi: FloatArray,
    ) -> None:
        C, M, H = self.C, self.M, self.H
        lo[self._obst : self._obst + H * M] = -1e20
        hi[self._obst : self._obst + H * M] = 1e20
        for m in range(min(M, len(self.plan) - first_free)):
            for h, (normal, bound) in enumerate(half_planes):
                r = self._obst + m * H + h
                Ad[r, 2 * C + m], Ad[r, 2 * C + M + m] = normal[0], normal[1]
                lo[r] = bound

    def _warm_start(self, t: float, first_free: int, z0: FloatArray) -> FloatArray:
        """Start from the last solution shifted by the samples elapsed since (one per tick),
        primal and dual: the duals carry the active set over, which halves the ADMM
        iterations against a primal-only warm start."""
        C, px, py = self.C, self._prev_x, self._prev_y
        slack = np.zeros(2 if self.slack else 0)
        steps = self._footstep_guess(first_free)
        k = int(np.clip(round((t - self._prev_t) / self.delta), 0, C - 1))
        g0 = 2 * C + 2 * self.M
        if px is None:
            goal = np.repeat(z0, self.K)
            x = np.concatenate([np.full(C, z0[0]), np.full(C, z0[1]), steps, goal, slack])
        else:
            zx, zy = px[k:C], px[C + k : 2 * C]
            goal = px[g0 : g0 + 2 * self.K]
            x = np.concatenate(
                [zx, np.full(k, px[C - 1]), zy, np.full(k, px[2 * C - 1]), steps, goal, slack]
            )
        if py is None:
            self._solver.warm_start(x=x)
            return x
        y = np.zeros(self._ncon)
        y[: 2 * (C - k)] = py[2 * k : 2 * C]  # ZMP rows, two per sample; new ones start at 0
        y[self._stab : self._stab + 2] = py[self._stab : self._stab + 2]
        if self.M:
            # Kinematic rows, two per free footstep, move up as footsteps land.
            d = 2 * (first_free - self._prev_first_free)
            kin = py[self._kin : self._kin + 2 * self.M]
            if 0 <= d < len(kin):
                y[self._kin : self._kin + len(kin) - d] = kin[d:]
            # Obstacle rows, H per free footstep, likewise.
            d, H = d // 2 * self.H, self.H * self.M
            obst = py[self._obst : self._obst + H]
            if 0 <= d < H:
                y[self._obst : self._obst + H - d] = obst[d:]
        y[self._goal : self._goal + 2 * self.K] = py[self._goal : self._goal + 2 * self.K]
        self._solver.warm_start(x=x, y=y)
        return x

    def _footstep_guess(self, first_free: int) -> FloatArray:
        M = self.M
        if not M:
            return np.zeros(0)
        idx = np.clip(first_free + np.arange(M), 0, len(self.plan) - 1)
        return np.concatenate([self.plan.poses[idx, 0], self.plan.poses[idx, 1]])

    def _reanchor(self, landed: range) -> None:
        """Footsteps in ``landed`` are now on the ground: shift the later candidates by the
        deviation of the last one, so the walk continues from where the feet actually are
        (after a push, say) instead of pulling the feet back to the original path."""
        j = landed[-1]
        shift = self.plan.poses[j, :2] - self.candidates[j, :2]
        self.candidates[j:, :2] += shift
