"""Closed-loop gait generation: the CoM/ZMP generator a walking robot re-solves every tick.

A generator keeps its own prediction of the CoM state and, each control tick, moves it
towards the state the robot measured before planning from it (by ``state_feedback``): the
loop is closed at the gait level, not only by the tracker. :class:`ISMPCGenerator` re-solves
IS-MPC (:class:`ferroqp.gait.ISMPC`); :class:`PreviewGenerator` runs Kajita's preview
control. Both return a :class:`GaitTick`, what a whole-body tracker follows over the tick.
Nothing here needs a simulator: a robot, real or simulated, supplies the measurements.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np
import numpy.typing as npt

from .footsteps import FootstepPlan
from .ismpc import ISMPC
from .lip import eta_of
from .multimass import SwingLeg
from .preview import PreviewController
from .zmp import FootGeometry, region_centres, support_phase

FloatArray = npt.NDArray[np.float64]

STEP_DEAD_BAND = 0.01
"""Capture-point errors below this (m) are the tracker's business, not the footsteps'."""

STEP_RESOLUTION = 0.003
"""The footstep offset in use changes only when the new one differs by more than this (m):
the measured capture point jitters by millimetres from tick to tick, and each change of the
footstep candidates costs the warm-started gait QP extra iterations (half its median time)."""

REACH_SHRINK = 0.1
"""How far (fraction) inside IS-MPC's feasible set the measured state is kept
(:meth:`ISMPC.reachable_fraction`): on the set's boundary the QP is degenerate (the plan pins
the ZMP to the support edges), and ADMM needs milliseconds instead of 0.2 ms."""

CENTRING_WEIGHT = 1000.0
"""IS-MPC's ``zmp_weight`` when it is re-solved from the measured state: the paper's cost
alone keeps the planned ZMP on the trailing edge of the support region, so the plan from a
measured state that differs by millimetres has no room to correct it (measured: without it
the measured-state loop falls at 2 s on the defaults, with it the defaults walk)."""


@dataclass
class GaitTick:
    """What the generator plans for one control tick."""

    com: FloatArray
    """CoM state to track now, rows ``[[c, ċ, c̈]_x, [c, ċ, c̈]_y]``, shape (2, 3)."""
    com_next: FloatArray
    """Horizontal CoM position at the end of the tick, shape (2,)."""
    zmp: FloatArray
    """ZMP planned for this tick, shape (2,)."""
    measured_weight: float
    """Weight of the measured CoM state in the state the generator planned from (0…1)."""
    solve_us: float
    """Wall time of the tick's QP solves (or of preview control's step), µs."""


class Generator(Protocol):
    """A closed-loop CoM/ZMP generator over a footstep plan."""

    plan: FootstepPlan
    eta: float
    """LIP frequency η = √(g/h) of its CoM height (1/s)."""

    def step(self, t: float, measured: FloatArray) -> GaitTick:
        """Plan tick ``t`` (s, plan time) from the measured horizontal CoM state
        ``[[c, ċ]_x, [c, ċ]_y]`` (shape (2, 2)) and advance one tick."""
        ...


def check_state_feedback(value: float) -> float:
    """The weight of the measured state (0…1); raises ValueError naming ``state_feedback``."""
    if not 0.0 <= value <= 1.0:
        raise ValueError(f"state_feedback must lie in [0, 1], got {value}")
    return float(value)


class ISMPCGenerator:
    """IS-MPC re-solved every tick from its own prediction moved towards the measured CoM
    state (position and velocity; the ZMP, IS-MPC's input integrator, is its own).

    Of the measured state it takes as much as the stability constraint can hold
    (:meth:`ISMPC.reachable_fraction`): all of it while walking, part of it after a push.
    What it cannot hold stays a CoM error for the tracker's feedback and, with automatic
    footsteps, offsets the candidate footsteps (beyond :data:`STEP_DEAD_BAND`). If a solve
    fails all the same, the tick is re-solved from the prediction.

    Parameters
    ----------
    plan, com0, com_height :
        Footstep plan, initial CoM position (x, y, …) and CoM height (m).
    delta, tail, auto_footsteps, margin :
        As for :class:`ISMPC`.
    state_feedback :
        Weight (0…1) of the measured state against the prediction; 0 plans from the
        generator's own LIP state alone.
    step_feedback :
        With ``auto_footsteps``: gain from the capture-point error IS-MPC could not take to
        the offset of the candidate footsteps (0: the footsteps ignore the measured state).
    qp_method :
        ferroqp method for the QP; None: NNLS with the centring weight (``state_feedback >
        0``), which keeps the planned ZMP off the support edges and NNLS's active set to a few
        rows, also when the constraint values change every tick (turning, footstep
        variables); ADMM without it, where the paper's cost puts tens of ZMP rows in the
        active set and NNLS pays for each of them every tick.
    swing_leg :
        The multi-mass option (:class:`~ferroqp.gait.multimass.SwingLeg`): the swing leg's
        planned motion enters IS-MPC as a known ZMP disturbance, evaluated on the previous
        plan, and the ZMP a tick plans is the total one; None: the LIP alone.
    **mpc_options :
        Further :class:`ISMPC` options (``beta``, ``goal_weight``, ``half_planes``, ...); the
        goal and the half-planes of a tick are arguments of :meth:`step`.
    """

    def __init__(
        self,
        plan: FootstepPlan,
        com0: FloatArray,
        com_height: float,
        *,
        delta: float = 0.01,
        tail: str = "periodic",
        auto_footsteps: bool = False,
        margin: tuple[float, float] = (0.01, 0.008),
        state_feedback: float = 1.0,
        step_feedback: float = 1.0,
        qp_method: str | None = None,
        swing_leg: SwingLeg | None = None,
        **mpc_options: Any,
    ) -> None:
        self.plan = plan
        self.eta = eta_of(com_height)
        self.state_feedback = check_state_feedback(state_feedback)
        self.step_feedback = step_feedback
        self.auto_footsteps = auto_footsteps
        self._options = dict(delta=delta, tail=tail, margin=margin, **mpc_options)
        self._qp_method = qp_method
        self.swing_leg = swing_leg
        self._zmp_plan: FloatArray | None = None  # the last solution's ZMP samples
        self.mpc = self._ismpc(auto_footsteps)
        c0 = np.asarray(com0, dtype=float)[:2]
        self.own = np.column_stack([c0, np.zeros(2)])  # [[c, ċ]_x, [c, ċ]_y]
        self.zmp = c0.copy()  # IS-MPC's ZMP: an input integrator, the generator's own
        self.offset = np.zeros(2)  # footstep offset in use (see STEP_RESOLUTION)

    def _ismpc(self, auto_footsteps: bool) -> ISMPC:
        method = self._qp_method or ("nnls" if self.state_feedback > 0 else "admm")
        options = dict(self._options)
        if not auto_footsteps:
            options.pop("half_planes", None)
        return ISMPC(
            self.plan,
            self.eta,
            auto_footsteps=auto_footsteps,
            zmp_weight=CENTRING_WEIGHT if self.state_feedback > 0 else 0.0,
            method=method,
            **options,
        )

    def fix_footsteps(self) -> None:
        """From now on the plan's footsteps are final (its timeline may have changed, e.g.
        shortened to end the walk): IS-MPC is built again on it without footstep variables,
        the generator's state kept."""
        self.auto_footsteps = False
        self.mpc = self._ismpc(False)

    def step(
        self,
        t: float,
        measured: FloatArray,
        *,
        goal: FloatArray | None = None,
        half_planes: Sequence[tuple[FloatArray, float]] = (),
    ) -> GaitTick:
        """As :meth:`Generator.step`; ``goal`` and ``half_planes`` are passed to
        :meth:`ISMPC.solve` (the walk-to goal and the obstacle constraints of this tick)."""
        fb = self.state_feedback
        task: dict[str, Any] = {"goal": goal}
        task["half_planes"] = half_planes if self.auto_footsteps else ()
        disturbance = None
        if self.swing_leg is not None:
            disturbance = self._swing_disturbance(t)
            task["zmp_disturbance"] = disturbance[1:]
        held = 0.0
        if fb > 0:
            own = np.column_stack([self.own, self.zmp])
            target = np.column_stack([self.own + fb * (measured - self.own), self.zmp])
            held = fb * self.mpc.reachable_fraction(
                t, own, target, REACH_SHRINK, task.get("zmp_disturbance")
            )
        state = self.own + held * (measured - self.own)
        offset = None
        if self.auto_footsteps and self.step_feedback > 0:
            err = (measured[:, 0] - state[:, 0]) + (measured[:, 1] - state[:, 1]) / self.eta
            err = np.sign(err) * np.maximum(np.abs(err) - STEP_DEAD_BAND, 0.0)
            new = self.step_feedback * err
            if np.max(np.abs(new - self.offset)) > STEP_RESOLUTION:
                self.offset = new
            offset = self.offset
        res = self.mpc.solve(t, np.column_stack([state, self.zmp]), offset, **task)
        solve_us = res.solve_time_us
        if res.status != "solved" and fb > 0:
            # Failed all the same (at the edge of the feasible set, numerically): walk on
            # from the prediction.
            state, held = self.own, 0.0
            res = self.mpc.solve(t, np.column_stack([state, self.zmp]), offset, **task)
            solve_us += res.solve_time_us
        zmp = self.zmp.copy() if disturbance is None else self.zmp + disturbance[0]
        acc = self.eta**2 * (state[:, 0] - self.zmp)
        self.zmp = res.next_state[:, 2]
        self.own = res.next_state[:, :2].copy()
        self._zmp_plan = res.zmp_plan
        return GaitTick(np.column_stack([state, acc]), self.own[:, 0], zmp, held, solve_us)

    def _swing_disturbance(self, t: float) -> FloatArray:
        """The swing leg's ZMP disturbance at ``t`` and the C samples after it, on the
        previous plan (shifted by the tick) from the generator's own state."""
        C, delta = self.mpc.C, self.mpc.delta
        prev = self._zmp_plan
        z = np.tile(self.zmp, (C, 1)) if prev is None else np.vstack([prev[1:], prev[-1:]])
        x0 = np.column_stack([self.own, self.zmp])
        com = np.vstack([self.own[:, 0], self.mpc.com_prediction(t, x0, z)])
        zmp = np.vstack([self.zmp, z])
        times = t + delta * np.arange(C + 1)
        return self.swing_leg.disturbance(self.plan, times, com, self.eta**2 * (com - zmp))


class PreviewGenerator:
    """Kajita's preview control (:class:`PreviewController`) on its cart-table state, moved
    towards the measured CoM state by ``state_feedback`` each tick (0 by default: from the
    measured state it falls within 0.2 s)."""

    def __init__(
        self,
        plan: FootstepPlan,
        com0: FloatArray,
        com_height: float,
        *,
        delta: float = 0.01,
        state_feedback: float = 0.0,
        foot: FootGeometry | None = None,
    ) -> None:
        self.plan, self.delta = plan, delta
        self.eta = eta_of(com_height)
        self.state_feedback = check_state_feedback(state_feedback)
        self.foot = foot or FootGeometry()
        self.preview = PreviewController(com_height, delta)
        self.preview.reset(np.asarray(com0, dtype=float)[:2])

    def step(self, t: float, measured: FloatArray) -> GaitTick:
        pv, fb = self.preview, self.state_feedback
        times = t + self.delta * np.arange(pv.N)
        ref = region_centres(self.plan, support_phase(self.plan, times), self.foot)
        pv.state[:, :2] += fb * (measured - pv.state[:, :2])
        now = pv.state[:, :3].copy()
        zmp = pv.zmp()
        t0 = time.perf_counter()
        nxt = pv.step(ref)
        solve_us = (time.perf_counter() - t0) * 1e6
        return GaitTick(now, nxt[:, 0], zmp, fb, solve_us)
