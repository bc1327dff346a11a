"""ZMP support regions along a footstep plan.

In single support the ZMP must lie in the support foot's rectangle (rotated with the foot,
its centre ``offset`` ahead of the ankle). In double support it must lie in a rectangle of
the same size whose centre and heading move linearly from one foot to the next — a convex
subset of the two feet's hull that keeps the constraint linear. Each region centre is an
affine combination ``(1 − s)·a + s·b`` of two footsteps, which is what lets the footstep
positions become decision variables in IS-MPC.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from .._core import support_phase as support_phase_core
from .footsteps import FootstepPlan

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]


@dataclass(frozen=True)
class FootGeometry:
    """Support rectangle of one foot in its ankle frame (G1: 0.17 × 0.055 m, 3.5 cm ahead)."""

    length: float = 0.17
    width: float = 0.055
    offset: float = 0.035

    def __post_init__(self) -> None:
        if not (self.length > 0 and self.width > 0):
            raise ValueError(f"length and width must be positive, got {self.length}, {self.width}")

    def corners(self, pose: FloatArray) -> FloatArray:
        """The rectangle's 4 corners in the world, for a foot at ``pose = [x, y, θ]``."""
        hx, hy = self.length / 2, self.width / 2
        local = np.array([[hx, hy], [-hx, hy], [-hx, -hy], [hx, -hy]]) + [self.offset, 0.0]
        c, s = math.cos(pose[2]), math.sin(pose[2])
        return local @ np.array([[c, s], [-s, c]]) + pose[:2]

    def centre(self, pose: FloatArray) -> FloatArray:
        """Centre of the rectangle in the world."""
        return pose[:2] + self.offset * np.array([math.cos(pose[2]), math.sin(pose[2])])


@dataclass
class SupportPhase:
    """Support regions at a set of times: footstep indices ``a, b``, weight ``s`` and heading.

    The region centre is ``(1 − s)·centre(f_a) + s·centre(f_b)``, its heading ``theta``.
    ``single`` marks single support (``s == 0``, ``f_a`` alone on the ground).
    """

    a: IntArray
    b: IntArray
    s: FloatArray
    theta: FloatArray
    single: npt.NDArray[np.bool_]


def support_phase(plan: FootstepPlan, times: npt.ArrayLike) -> SupportPhase:
    """The support regions of ``plan`` at ``times`` (see the module docstring for the
    timeline; computed by the compiled core, which IS-MPC's ticks share)."""
    t = np.ascontiguousarray(np.atleast_1d(times), dtype=float)
    return SupportPhase(*support_phase_core(plan.poses, plan.starts, plan.ss_fraction, t))


def region_centres(plan: FootstepPlan, phase: SupportPhase, foot: FootGeometry) -> FloatArray:
    """World centres of the support regions, shape ``(len(times), 2)``."""
    heading = plan.poses[:, 2]
    centres = plan.poses[:, :2] + foot.offset * np.column_stack([np.cos(heading), np.sin(heading)])
    return (1 - phase.s)[:, None] * centres[phase.a] + phase.s[:, None] * centres[phase.b]


def zmp_inside(plan: FootstepPlan, foot: FootGeometry, t: float, zmp: FloatArray) -> bool:
    """Whether ``zmp`` lies in the support polygon of the planned footsteps at time ``t``.

    In single support that is the support foot's rectangle; in double support the convex
    hull of both planned foot rectangles.
    """
    ph = support_phase(plan, [t])
    feet = [ph.a[0]] if ph.single[0] else [ph.a[0], ph.b[0]]
    pts = [tuple(c) for i in feet for c in foot.corners(plan.poses[i]).tolist()]
    return _inside_hull(pts, (float(zmp[0]), float(zmp[1])))


def _cross(o: tuple[float, float], a: tuple[float, float], b: tuple[float, float]) -> float:
    return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])


def _inside_hull(pts: list[tuple[float, float]], p: tuple[float, float]) -> bool:
    """Whether ``p`` lies in the convex hull of ``pts`` (within 1e-9 m of each edge), by
    Andrew's monotone chain: a few µs for the 8 corners of two feet, where qhull took 1.5 ms
    of every tick of a walk."""
    pts = sorted(set(pts))
    hull: list[tuple[float, float]] = []
    for chain in (pts, pts[::-1]):  # lower hull, then upper, counter-clockwise
        start = len(hull)
        for q in chain:
            while len(hull) >= start + 2 and _cross(hull[-2], hull[-1], q) <= 0.0:
                hull.pop()
            hull.append(q)
        hull.pop()
    for a, b in zip(hull, hull[1:] + hull[:1]):
        if _cross(a, b, p) < -1e-9 * math.hypot(b[0] - a[0], b[1] - a[1]):
            return False
    return True


def swing_phase(plan: FootstepPlan, t: float) -> tuple[int, int, float] | None:
    """``(from_index, to_index, τ ∈ [0, 1])`` of the swinging foot at ``t``, or None."""
    j = plan.step_index(t)
    if j < 1 or j >= len(plan) - 1:
        return None
    tau = (t - plan.starts[j]) / (plan.ss_fraction * plan.duration(j))
    if tau >= 1.0:
        return None
    return j - 1, j + 1, float(max(tau, 0.0))


def swing_phases(
    plan: FootstepPlan, times: npt.ArrayLike
) -> tuple[IntArray, IntArray, FloatArray, npt.NDArray[np.bool_], FloatArray]:
    """:func:`swing_phase` at many times: ``(from_index, to_index, τ, swinging, duration)``,
    the swing's duration (s) in the last; entries where ``swinging`` is False are 0."""
    t = np.atleast_1d(np.asarray(times, dtype=float))
    n = len(plan)
    j = np.searchsorted(plan.starts, t, side="right") - 1
    durations = np.ones(n)  # plan.duration(j) for every step
    durations[1:-1] = np.diff(plan.starts[1:])
    if n > 2:
        durations[-1] = durations[-2]
    between = (j >= 1) & (j < n - 1)
    jj = np.clip(j, 0, n - 1)
    swing = plan.ss_fraction * durations[jj]
    tau = np.where(between, (t - plan.starts[jj]) / swing, 1.0)
    swinging = between & (tau < 1.0)
    zero = np.zeros_like(j)
    return (
        np.where(swinging, jj - 1, zero),
        np.where(swinging, jj + 1, zero),
        np.where(swinging, np.maximum(tau, 0.0), 0.0),
        swinging,
        np.where(swinging, swing, 0.0),
    )
