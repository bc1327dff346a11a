"""Walking where a task says, among obstacles: IS-MPC with automatic footsteps whose
orientations and candidate positions are planned again every control tick.

Each tick the :class:`Navigator`

1. asks its task (:class:`VelocityTask`, :class:`GoalTask`, :class:`EvasionTask`,
   :class:`ChaseTask`) for the motion of the next footsteps — a reference angular velocity
   per footstep, and either a unicycle speed or the unicycle's points (from the robot's
   measured CoM and the orientation of its last landed footstep);
2. solves the orientation QP (:class:`~ferroqp.gait.orientation.FootstepOrientations`),
   which turns the footsteps away from nearby obstacles, and writes the orientations into
   the plan;
3. places the candidate footsteps on the unicycle (displaced to each foot's side, within
   the kinematic limits), which IS-MPC's β-cost pulls the footsteps towards;
4. re-solves IS-MPC from the measured state (:class:`~ferroqp.gait.closed_loop.ISMPCGenerator`)
   with the obstacle half-planes on the footsteps and, for walk-to, the CoM-goal cost.

A walk-to ends standing at its goal: once the robot can reach the goal stance in two
steps, those two footsteps become the last of the plan and IS-MPC is built again on the
final, fixed footsteps (De Simone et al., IROS 2017; Aboudonia et al., Humanoids 2017).
The plan's timing is fixed (one step every ``step_time`` s), as IS-MPC's sparsity pattern
requires. Nothing here needs a simulator.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np
import numpy.typing as npt

from .closed_loop import GaitTick, ISMPCGenerator
from .footsteps import (
    LEFT,
    FootstepPlan,
    KinematicLimits,
    Timing,
    clip_to_limits,
    plan_from_velocity,
    within_limits,
)
from .obstacles import Obstacle, half_plane
from .orientation import K_OBS, FootstepOrientations, avoidance, wrap
from .strategies import Command, EvasionTrajectory, Strategy, evasion_heading, heading_to_goal
from .zmp import FootGeometry

FloatArray = npt.NDArray[np.float64]

SAFETY_RADIUS = 2.0
"""A moving obstacle is evaded once its centre comes this close (m) to the CoM."""

EVASION_SPEED = 0.2
"""Backward speed (m/s) of the evasive motion (the walk's nominal speed)."""

EVASION_RATE = 0.6
"""Turning rate (rad/s) of the evasive motion: the kinematic limit of 0.3 rad per 0.5 s
step."""


@dataclass(frozen=True)
class NavigationSettings:
    """How the navigator walks."""

    step_time: float = 0.5
    """Duration of every step (s): the plan's timing is fixed."""
    limits: KinematicLimits = field(default_factory=KinematicLimits)
    beta: float = 1e4
    """IS-MPC's weight on the footsteps' distance from their candidates."""
    goal_weight: float = 10.0
    """IS-MPC's weight on the CoM's distance from the goal (walk-to), per goal sample."""
    goal_reach: float = 0.3
    """Walk-to: the goal in IS-MPC's cost lies at most this far (m) from the measured CoM,
    towards the goal: far from it the quadratic cost would pull the plan onto the edge of
    what the support allows (measured: with the goal itself at 3.6 m, the gait QP pinned
    296 of its 664 inequality rows and ADMM did not converge within 20 000 iterations)."""
    obstacle_margin: float = 0.2
    """Distance (m) the footstep half-planes keep from an obstacle's disc: more than the
    pelvis disc's radius and the sole's reach from the ankle (0.12 m)."""
    obstacle_range: float = 2.0
    """Obstacles farther than this (m, centre to CoM) impose no half-plane."""
    k_obs: float = K_OBS
    """Gain of the obstacles' avoidance terms in the orientation QP."""
    heading_gain: float = 1.0
    """Walk-to: rate (1/s) at which the orientation approaches the heading to the goal."""
    goal_near: float = 0.6
    """Walk-to: within this distance (m) the heading blends into the goal's."""
    goal_speed: float = 0.2
    """Walk-to: speed (m/s) of the unicycle the candidate footsteps follow."""
    arrival_distance: float = 0.1
    """Walk-to: the plan ends once the unicycle at the last landed footstep is this close
    (m) to its goal point and the goal stance is two reachable steps away."""

    def __post_init__(self) -> None:
        positive = ("step_time", "beta", "goal_weight", "obstacle_range", "heading_gain", "k_obs")
        positive += ("goal_near", "goal_speed", "arrival_distance", "goal_reach")
        for name in positive:
            if not getattr(self, name) > 0:
                raise ValueError(f"{name} must be positive, got {getattr(self, name)}")
        if not self.obstacle_margin >= 0:
            raise ValueError(f"obstacle_margin must be nonnegative, got {self.obstacle_margin}")


@dataclass
class StepReference:
    """What a task asks of the next footsteps (one entry per footstep)."""

    omega: FloatArray | None = None
    """Reference angular velocity (rad/s) of the orientation QP, from one footstep to the
    next ..."""
    theta: FloatArray | None = None
    """... or the orientations themselves (the QP then tracks their rates)."""
    speed: FloatArray | None = None
    """Unicycle speed (m/s, negative backwards) from one footstep to the next."""
    path: FloatArray | None = None
    """Or the unicycle's points ``(x, y)`` at the footsteps."""
    goal: FloatArray | None = None
    """The CoM goal of the walk-to cost (None: none)."""


class Task(Protocol):
    """Where a navigating robot wants to go."""

    def reference(
        self, t: float, pose: FloatArray, anchor: FloatArray, times: FloatArray
    ) -> StepReference:
        """The motion of the footsteps landing at ``times``; ``pose`` is the robot's CoM
        position with the orientation of ``anchor``, the unicycle pose ``[x, y, θ]`` at the
        last landed footstep."""
        ...


@dataclass
class VelocityTask:
    """Walk at a constant unicycle command."""

    command: Command

    def reference(
        self, t: float, pose: FloatArray, anchor: FloatArray, times: FloatArray
    ) -> StepReference:
        n = len(times)
        return StepReference(omega=np.full(n, self.command.omega), speed=np.full(n, self.command.v))


@dataclass
class GoalTask:
    """Walk to ``goal = (x, y, θ)`` (the CoM's position and the final orientation) and stop
    there (Aboudonia et al., Humanoids 2017)."""

    goal: tuple[float, float, float]
    settings: NavigationSettings
    foot: FootGeometry = field(default_factory=FootGeometry)

    @property
    def target(self) -> FloatArray:
        """The unicycle's end point: the ankles' midpoint whose support centre is the goal."""
        x, y, th = self.goal
        return np.array([x, y]) - self.foot.offset * np.array([math.cos(th), math.sin(th)])

    def reference(
        self, t: float, pose: FloatArray, anchor: FloatArray, times: FloatArray
    ) -> StepReference:
        """Far from the goal the unicycle walks along its orientation, which turns towards
        the goal; within ``goal_near`` it steps straight at its end point (sideways too, as
        the kinematic limits allow) while the orientation turns to the goal's."""
        cfg, Ts = self.settings, self.settings.step_time
        p, th = anchor[:2].copy(), float(anchor[2])
        omega, path = np.zeros(len(times)), np.zeros((len(times), 2))
        decay = math.exp(-cfg.heading_gain * Ts)
        reach = cfg.goal_speed * Ts
        for m in range(len(times)):
            gap = self.target - p
            dist = float(np.hypot(*gap))
            aim = heading_to_goal(p, self.target, self.goal[2], cfg.goal_near)
            aim = th + wrap(aim - th)
            nxt = aim + (th - aim) * decay
            if dist > cfg.goal_near:
                mid = (th + nxt) / 2
                p = p + reach * np.array([math.cos(mid), math.sin(mid)])
            else:
                p = p + gap * min(reach / max(dist, 1e-9), 1.0)
            omega[m], path[m] = (nxt - th) / Ts, p
            th = nxt
        gap = np.array(self.goal[:2]) - pose[:2]
        dist = float(np.hypot(*gap))
        goal = pose[:2] + gap * min(1.0, cfg.goal_reach / max(dist, 1e-9))
        return StepReference(omega=omega, path=path, goal=goal)

    def arrived(self, anchor: FloatArray) -> bool:
        """Whether the unicycle at the last landed footstep is at the goal."""
        return bool(np.hypot(*(anchor[:2] - self.target)) <= self.settings.arrival_distance)

    def stance(self, side: str, width: float) -> FloatArray:
        """Pose ``[x, y, θ]`` of foot ``side`` standing at the goal."""
        th = self.goal[2]
        sign = 1.0 if side == LEFT else -1.0
        c = self.target
        return np.array(
            [c[0] - sign * width / 2 * math.sin(th), c[1] + sign * width / 2 * math.cos(th), th]
        )


@dataclass
class EvasionTask:
    """Follow ``base`` until ``obstacle`` comes within ``safety_radius`` of the CoM, then
    the evasive unicycle motion of ``strategy`` (Cognetti et al., ICRA 2016): backwards at
    ``speed``, turning at ``rate`` towards the evasion heading."""

    base: Task
    obstacle: Obstacle
    strategy: str
    safety_radius: float = SAFETY_RADIUS
    speed: float = EVASION_SPEED
    rate: float = EVASION_RATE
    trajectory: EvasionTrajectory | None = None
    detected_at: float | None = None
    """Plan time (s) at which the obstacle entered the safety area (None: not yet)."""

    def reference(
        self, t: float, pose: FloatArray, anchor: FloatArray, times: FloatArray
    ) -> StepReference:
        centre = self.obstacle.position(t)
        if self.trajectory is None and np.hypot(*(centre - pose[:2])) < self.safety_radius:
            heading = evasion_heading(
                self.strategy, pose[:2], float(anchor[2]), centre, self.obstacle.velocity
            )
            start = (float(anchor[0]), float(anchor[1]), float(anchor[2]))
            self.trajectory = EvasionTrajectory(start, t, -self.speed, self.rate, heading)
            self.detected_at = t
        if self.trajectory is None:
            return self.base.reference(t, pose, anchor, times)
        poses = np.array([self.trajectory.pose(s) for s in times]).reshape(-1, 3)
        return StepReference(theta=poses[:, 2], path=poses[:, :2])


@dataclass
class ChaseTask:
    """Pursue or evade another robot (:class:`~ferroqp.gait.strategies.Pursuer`,
    :class:`~ferroqp.gait.strategies.Evader`), whose position and velocity are observed
    every tick (:meth:`observe`)."""

    strategy: Strategy
    other: FloatArray = field(default_factory=lambda: np.zeros(2))
    other_velocity: FloatArray = field(default_factory=lambda: np.zeros(2))

    def observe(self, position: FloatArray, velocity: FloatArray) -> None:
        self.other = np.asarray(position, dtype=float)[:2].copy()
        self.other_velocity = np.asarray(velocity, dtype=float)[:2].copy()

    def reference(
        self, t: float, pose: FloatArray, anchor: FloatArray, times: FloatArray
    ) -> StepReference:
        cmd = self.strategy.command(pose, self.other, self.other_velocity)
        n = len(times)
        return StepReference(omega=np.full(n, cmd.omega), speed=np.full(n, cmd.v))


class Navigator:
    """A closed-loop generator (:class:`~ferroqp.gait.closed_loop.Generator`) walking a
    task among fixed obstacles.

    Parameters
    ----------
    start :
        The initial stance: its centre and orientation ``(x, y, θ)``.
    stance_width :
        Distance between the feet (m).
    com0, com_height :
        Initial CoM position and CoM height (m).
    task :
        What to walk.
    duration :
        How long (s) the plan must last (it is planned further, for IS-MPC's preview).
    obstacles :
        Fixed obstacles: they turn the footsteps (orientation QP) and bound them
        (half-planes).
    settings :
        :class:`NavigationSettings`.
    state_feedback, qp_method, margin, delta, tail :
        As for :class:`~ferroqp.gait.closed_loop.ISMPCGenerator`.
    """

    def __init__(
        self,
        start: tuple[float, float, float],
        stance_width: float,
        com0: FloatArray,
        com_height: float,
        task: Task,
        *,
        duration: float,
        obstacles: tuple[Obstacle, ...] = (),
        settings: NavigationSettings | None = None,
        state_feedback: float = 1.0,
        qp_method: str | None = None,
        margin: tuple[float, float] = (0.01, 0.008),
        delta: float = 0.01,
        tail: str = "periodic",
    ) -> None:
        self.settings = cfg = settings or NavigationSettings()
        if any(o.moving for o in obstacles):
            raise ValueError("obstacles must be fixed: a moving one is an EvasionTask's")
        self.task, self.obstacles = task, tuple(obstacles)
        self.half_width = stance_width / 2
        timing = Timing(nominal_step=cfg.step_time, nominal_speed=0.0)
        plan = plan_from_velocity(
            0.0, 0.0, 0.0, duration, stance_width=stance_width, start=start,
            timing=timing, limits=cfg.limits,
        )  # fmt: skip
        self.gen = ISMPCGenerator(
            plan, com0, com_height, delta=delta, tail=tail, auto_footsteps=True,
            margin=margin, state_feedback=state_feedback, qp_method=qp_method,
            beta=cfg.beta, half_planes=len(self.obstacles),
            goal_weight=cfg.goal_weight if isinstance(task, GoalTask) else 0.0,
        )  # fmt: skip
        self.orientations = FootstepOrientations(self.gen.mpc.M, cfg.step_time, cfg.limits.rotation)
        self.finished_at: float | None = None
        """Plan time (s) at which a walk-to's last footsteps were fixed (None: not yet)."""
        self._landed = -1

    @property
    def plan(self) -> FootstepPlan:
        return self.gen.plan

    @property
    def eta(self) -> float:
        return self.gen.eta

    def unicycle(self, j: int) -> FloatArray:
        """The unicycle pose ``[x, y, θ]`` of footstep ``j``: the foot displaced half the
        stance width towards the body."""
        x, y, th = self.plan.poses[j]
        sign = 1.0 if self.plan.sides[j] == LEFT else -1.0
        h = self.half_width
        return np.array([x + sign * h * math.sin(th), y - sign * h * math.cos(th), th])

    def step(self, t: float, measured: FloatArray) -> GaitTick:
        if self.finished_at is not None:
            return self.gen.step(t, measured, goal=np.array(self.task.goal[:2]))
        plan, mpc = self.plan, self.gen.mpc
        last = mpc.landed(t)
        first = last + 1
        free = min(mpc.M, len(plan) - first)
        anchor = self.unicycle(last)
        pose = np.array([measured[0, 0], measured[1, 0], anchor[2]])
        if last > self._landed:
            self._landed = last
            if isinstance(self.task, GoalTask) and self._finish(t, last, anchor):
                return self.gen.step(t, measured, goal=np.array(self.task.goal[:2]))
        times = plan.starts[first : first + free]
        ref = self.task.reference(t, pose, anchor, times)
        robot = pose[:2]
        avoid = [
            avoidance(
                robot,
                float(anchor[2]),
                self._backwards(ref, anchor),
                o.position(t),
                o.radius,
                self.settings.k_obs,
            )
            for o in self.obstacles
        ]
        omega = np.zeros(mpc.M)
        if ref.omega is not None:
            omega[:free] = ref.omega[:free]
        else:
            turns = np.diff(np.concatenate([[anchor[2]], ref.theta[:free]]))
            omega[:free] = turns / self.settings.step_time
        theta = self.orientations.solve(float(anchor[2]), omega, avoid)[:free]
        self._place(last, first, theta, ref)
        planes = []
        for o in self.obstacles:
            centre = o.position(t)
            if np.hypot(*(centre - robot)) < self.settings.obstacle_range:
                planes.append(half_plane(centre, o.radius, robot, self.settings.obstacle_margin))
        tick = self.gen.step(t, measured, goal=ref.goal, half_planes=planes)
        tick.solve_us += self.orientations.solve_us
        return tick

    @staticmethod
    def _backwards(ref: StepReference, anchor: FloatArray) -> bool:
        """Whether the unicycle moves against its orientation (the avoidance terms look
        along the direction of motion)."""
        if ref.speed is not None:
            return bool(np.mean(ref.speed) < 0)
        if ref.path is not None and len(ref.path):
            ahead = np.array([math.cos(anchor[2]), math.sin(anchor[2])])
            return bool((ref.path[-1] - anchor[:2]) @ ahead < 0)
        return False

    def _place(self, last: int, first: int, theta: FloatArray, ref: StepReference) -> None:
        """Write the orientations into the plan and the candidates into IS-MPC."""
        plan, mpc = self.plan, self.gen.mpc
        n = len(theta)
        plan.poses[first : first + n, 2] = theta
        # The landed footstep is its own candidate: IS-MPC's re-anchoring of the candidates
        # at landing then shifts nothing (they are placed from the landed footsteps here).
        mpc.candidates[last] = plan.poses[last]
        prev_th, point = float(self.unicycle(last)[2]), self.unicycle(last)[:2]
        prev = plan.poses[last]
        for m in range(n):
            j, th = first + m, float(theta[m])
            if ref.path is not None:
                point = ref.path[m]
            else:
                mid = (prev_th + th) / 2
                point = point + ref.speed[m] * self.settings.step_time * np.array(
                    [math.cos(mid), math.sin(mid)]
                )
            sign = 1.0 if plan.sides[j] == LEFT else -1.0
            h = self.half_width
            foot = np.array(
                [point[0] - sign * h * math.sin(th), point[1] + sign * h * math.cos(th), th]
            )
            foot = clip_to_limits(prev, foot, plan.sides[j], plan.limits)
            mpc.candidates[j] = foot
            prev, prev_th = foot, th

    def _finish(self, t: float, last: int, anchor: FloatArray) -> bool:
        """End a walk-to whose goal stance is two reachable steps away: those two footsteps
        become the plan's last, and IS-MPC is built again on the fixed footsteps."""
        task, plan = self.task, self.plan
        first = last + 1
        if first + 1 >= len(plan) or not task.arrived(anchor):
            return False
        width = 2 * self.half_width
        feet = [task.stance(plan.sides[first + k], width) for k in (0, 1)]
        prev = [plan.poses[last], feet[0]]
        if not all(
            within_limits(p, f, plan.sides[first + k], plan.limits)
            for k, (p, f) in enumerate(zip(prev, feet))
        ):
            return False
        plan.poses[first : first + 2] = feet
        keep = first + 2
        plan.poses = plan.poses[:keep].copy()
        plan.sides = plan.sides[:keep]
        plan.starts = plan.starts[:keep].copy()
        self.gen.fix_footsteps()
        self.finished_at = t
        return True
