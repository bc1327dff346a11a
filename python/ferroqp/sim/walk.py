"""Closed-loop walking of the MuJoCo G1: gait generator → whole-body tracker → servos.

Every control tick (``δ`` = 10 ms) the generator (:mod:`ferroqp.gait.closed_loop`) plans
from the measured CoM state: IS-MPC re-solved from as much of it as its stability
constraint can hold (after a push, part of it; the rest stays a CoM error for the tracker
and, with automatic footsteps, moves the footsteps), or preview control on its own
cart-table state. The tracker (:mod:`.tracking`: the inverse-dynamics QP of
:mod:`.dynamics` by default) turns the plan into servo commands on the measured robot, and
the physics steps at the model's timestep in between; :mod:`.render` records a video.

Walking to a goal, among obstacles or away from a moving obstacle, the generator is a
:class:`ferroqp.gait.navigation.Navigator`: IS-MPC with automatic footsteps whose
orientations and candidates it plans again every tick. Obstacles are bodies of the scene
(:mod:`.scene`); :mod:`.clearance` measures how close the robot came to them.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from ..gait import FootGeometry, plan_from_velocity
from ..gait.closed_loop import (
    GaitTick,
    Generator,
    ISMPCGenerator,
    PreviewGenerator,
    check_state_feedback,
)
from ..gait.footsteps import FootstepPlan
from ..gait.multimass import SwingLeg
from ..gait.navigation import (
    EvasionTask,
    GoalTask,
    NavigationSettings,
    Navigator,
    Task,
    VelocityTask,
)
from ..gait.obstacles import Obstacle
from ..gait.orientation import wrap
from ..gait.strategies import EVADE, Command
from ..gait.zmp import region_centres, support_phase, zmp_inside
from .clearance import clearance
from .g1 import G1
from .render import Renderer, Video
from .scene import single, yaw_of
from .tracking import DynamicTracker, KinematicTracker, Reference, Tracker
from .wbc import FootTarget, TaskTargets, WholeBodyKinematics

FloatArray = npt.NDArray[np.float64]

METHODS = ("ismpc", "preview")
TRACKERS = ("dynamic", "kinematic")

SOLE_MARGIN = (0.02, 0.01)
"""How far (x, y in m) inside the foot rectangle both the planned ZMP and the tracker's
centre of pressure stay: the tracker can only realize a ZMP the plan keeps within its
reach, and the margin keeps the measured ZMP inside the planned rectangle."""

PLAN_BEYOND = 4.0
"""Footsteps are planned this long (s) past the end of the walk, so the generator's preview
(at most 3.2 s) always sees footsteps."""

CROUCH_FRACTION = 0.8
"""Share of the settling time spent lowering the CoM to walking height (then it holds)."""

STAND_AT_GOAL = 2.0
"""A walk to a goal ends this long (s) after its last footstep's double support."""

GOAL_TOLERANCE = 0.10
"""Largest CoM distance (m) from the goal at which a walk-to counts as arrived."""

HEADING_TOLERANCE = 0.1
"""Largest pelvis heading error (rad) at which a walk-to counts as arrived."""


@dataclass(frozen=True)
class Push:
    """A lateral/sagittal force on the torso: ``fx, fy`` newtons from ``t`` for ``dur`` s."""

    t: float
    fx: float = 0.0
    fy: float = 0.0
    dur: float = 0.1

    @classmethod
    def parse(cls, text: str) -> Push:
        """From ``"t=5.0,fy=40,dur=0.1"``; raises ValueError naming ``--push`` on bad input."""
        try:
            fields = dict(kv.split("=") for kv in text.replace(" ", "").split(","))
            values = {k: float(v) for k, v in fields.items()}
            push = cls(**values)
        except (ValueError, TypeError) as err:
            raise ValueError(f"--push must look like 't=5.0,fy=40,dur=0.1', got {text!r}") from err
        if push.dur <= 0:
            raise ValueError(f"--push duration must be positive, got {push.dur}")
        return push


def push_force(pushes: list[Push], t: float) -> FloatArray:
    """The force (N, world frame) of the pushes acting at plan time ``t``."""
    force = np.zeros(3)
    for p in pushes:
        if p.t <= t < p.t + p.dur:
            force += [p.fx, p.fy, 0.0]
    return force


@dataclass
class WalkConfig:
    """What to walk and how."""

    speed: float = 0.2
    lateral: float = 0.0
    turn: float = 0.0
    seconds: float = 20.0
    method: str = "ismpc"
    tail: str = "periodic"
    auto_footsteps: bool = False
    pushes: list[Push] = field(default_factory=list)
    com_height: float = 0.64
    settle: float = 1.0
    """Seconds on the initial stance before walking, crouching to ``com_height``."""
    delta: float = 0.01
    tracker: str = "dynamic"
    """``"dynamic"``: the inverse-dynamics QP (:mod:`.dynamics`) on the measured robot;
    ``"kinematic"``: the pseudoinverse scheme on a kinematic copy (:mod:`.wbc`), its servo
    targets offset by feedforward torques and the ankles' centre-of-pressure feedback
    (:mod:`.servo_ff`), the copy anchored to the real support foot at each lift-off and the
    DCM error IS-MPC cannot hold fed back through the ZMP (:class:`.tracking.KinematicTracker`)."""
    state_feedback: float | None = None
    """Weight of the measured CoM state against the generator's own prediction (0…1) in the
    state the generator is re-solved from each tick; None: 1 for IS-MPC (of the measured
    state, as much as its stability constraint can hold) and 0 for preview control (Kajita's
    controller runs on its own cart-table state; from the measured state it falls within
    0.2 s)."""
    qp_method: str | None = None
    """ferroqp method for the gait QP; None: NNLS from the measured state, ADMM with
    ``state_feedback=0`` (:class:`ferroqp.gait.ISMPCGenerator`). Measured in the walk (solve
    median, the same walking metrics either way): from the measured state 103 µs NNLS
    against 253 µs ADMM turning at 0.2 rad/s, 159 against 534 µs with automatic footsteps
    (whose constraint values change every tick: ADMM refactors its KKT matrix, NNLS
    recomputes the norms of the rows that changed); with ``state_feedback=0`` ADMM 131
    against 456 µs, and 243 against 493 µs with automatic footsteps after a 40 N push."""
    step_feedback: float = 1.0
    """With ``auto_footsteps``: gain from the measured capture-point error (measured minus
    planned DCM, beyond a 1 cm dead band) to the offset of the candidate footsteps, so the
    steps follow a push (0: the footsteps ignore the measured state)."""
    goal: tuple[float, float, float] | None = None
    """Walk to this CoM position and heading ``(x, y, θ)`` and stop there; ``seconds`` is
    then the longest the walk may take (it ends :data:`STAND_AT_GOAL` s after the robot
    stands at the goal)."""
    obstacles: list[Obstacle] = field(default_factory=list)
    """Fixed obstacles to walk around."""
    moving_obstacle: Obstacle | None = None
    """An obstacle moving at constant velocity; evaded as ``evade`` says once it enters the
    safety area."""
    evade: str | None = "back"
    """Evasion strategy for the moving obstacle: ``"back"``, ``"aside"`` or None (walk on)."""
    navigation: NavigationSettings = field(default_factory=NavigationSettings)
    multi_mass: bool = False
    """IS-MPC on the two-mass model (:mod:`ferroqp.gait.multimass`): the swing leg's
    planned motion as a known ZMP disturbance (velocity walks)."""

    def __post_init__(self) -> None:
        if self.method not in METHODS:
            raise ValueError(f"method must be one of {METHODS}, got {self.method!r}")
        if self.tracker not in TRACKERS:
            raise ValueError(f"tracker must be one of {TRACKERS}, got {self.tracker!r}")
        if not self.seconds > 0:
            raise ValueError(f"seconds must be positive, got {self.seconds}")
        if self.state_feedback is None:
            self.state_feedback = 1.0 if self.method == "ismpc" else 0.0
        check_state_feedback(self.state_feedback)
        if self.multi_mass and self.method != "ismpc":
            raise ValueError("multi_mass is an IS-MPC option: it needs method 'ismpc'")
        if self.evade is not None and self.evade not in EVADE:
            raise ValueError(f"evade must be one of {EVADE} or None, got {self.evade!r}")
        if any(o.moving for o in self.obstacles):
            raise ValueError("obstacles must be fixed; a moving one is moving_obstacle")
        if self.navigates:
            clash = [
                name
                for name, bad in (
                    ("method", self.method != "ismpc"),
                    ("lateral", self.lateral != 0.0),
                    ("pushes", bool(self.pushes)),
                    ("multi_mass", self.multi_mass),
                )
                if bad
            ]
            if clash:
                raise ValueError(
                    "goal, obstacles and moving_obstacle walk IS-MPC with automatic footsteps "
                    f"on a unicycle: {', '.join(clash)} cannot be combined with them"
                )
        if self.goal is not None and self.moving_obstacle is not None:
            raise ValueError("goal and moving_obstacle cannot be combined")

    @property
    def navigates(self) -> bool:
        """Whether the walk re-plans its footsteps every tick (goal, obstacles)."""
        return self.goal is not None or bool(self.obstacles) or self.moving_obstacle is not None

    @property
    def all_obstacles(self) -> tuple[Obstacle, ...]:
        moving = (self.moving_obstacle,) if self.moving_obstacle is not None else ()
        return (*self.obstacles, *moving)


@dataclass
class WalkLog:
    """Per-tick records of a walk, from plan time 0 on."""

    t: list[float] = field(default_factory=list)
    com: list[FloatArray] = field(default_factory=list)
    com_plan: list[FloatArray] = field(default_factory=list)
    zmp: list[FloatArray] = field(default_factory=list)
    zmp_plan: list[FloatArray] = field(default_factory=list)
    region: list[FloatArray] = field(default_factory=list)
    """Centre of the planned support region (IS-MPC's ZMP box)."""
    region_heading: list[float] = field(default_factory=list)
    """Heading (rad) of the planned support region."""
    inside: list[bool] = field(default_factory=list)
    solve_us: list[float] = field(default_factory=list)
    held: list[float] = field(default_factory=list)
    """Weight of the measured CoM state in the state the generator was solved from."""
    heading: list[float] = field(default_factory=list)
    """Pelvis heading (rad)."""
    clearance: list[float] = field(default_factory=list)
    """Clearance from the obstacles (m, :mod:`.clearance`; inf without obstacles)."""
    frames: list[np.ndarray] = field(default_factory=list)

    def record(self, t: float, robot: G1, plan: FootstepPlan, tick: GaitTick, ref: Reference):
        """The tick at plan time ``t``, measured after its physics steps."""
        foot = FootGeometry()
        zmp = robot.zmp()
        self.t.append(t)
        self.com.append(robot.com())
        self.com_plan.append(ref.com_next)
        self.zmp.append(zmp if zmp is not None else np.full(2, np.nan))
        self.zmp_plan.append(tick.zmp)
        phase = support_phase(plan, [t])
        self.region.append(region_centres(plan, phase, foot)[0])
        self.region_heading.append(float(phase.theta[0]))
        self.inside.append(zmp is not None and zmp_inside(plan, foot, t, zmp))
        self.solve_us.append(tick.solve_us)
        self.held.append(tick.measured_weight)
        self.heading.append(yaw_of(robot))


@dataclass
class WalkResult:
    """A finished walk: the plan actually used, the log, the metrics."""

    plan: FootstepPlan
    log: WalkLog
    metrics: dict[str, float | bool | None]
    obstacles: tuple[Obstacle, ...] = ()
    goal: tuple[float, float, float] | None = None
    evasion_start: float | None = None
    """Plan time (s) at which the moving obstacle entered the safety area (None: never)."""


def smooth_crouch(z0: float, z1: float, s: float, rate: float) -> tuple[float, float]:
    """Height and vertical speed along the smoothstep from ``z0`` to ``z1`` at progress
    ``s ∈ [0, 1]`` moving at ``rate`` (progress per second)."""
    s = min(s, 1.0)
    ds = rate if s < 1.0 else 0.0
    return z0 + (z1 - z0) * (3 * s * s - 2 * s**3), (z1 - z0) * (6 * s - 6 * s * s) * ds


def _settling(c0: FloatArray, cfg: WalkConfig, t_sim: float) -> Reference:
    """Standing on the initial stance while the CoM lowers to walking height."""
    duration = CROUCH_FRACTION * cfg.settle
    z, vz = smooth_crouch(c0[2], cfg.com_height, t_sim / duration, 1.0 / duration)
    pos = np.array([c0[0], c0[1], z])
    return Reference(t_sim - cfg.settle, pos, np.array([0.0, 0.0, vz]), np.zeros(3), pos)


def _walking(t: float, tick: GaitTick, height: float, measured: FloatArray) -> Reference:
    return Reference(
        t,
        np.array([*tick.com[:, 0], height]),
        np.array([*tick.com[:, 1], 0.0]),
        np.array([*tick.com[:, 2], 0.0]),
        np.array([*tick.com_next, height]),
        tick.zmp,
        measured,
    )


def swing_leg(robot: G1, com_height: float) -> SwingLeg:
    """The G1's leg as the second mass: its mass, and its CoM's height in the ``stand``
    posture lowered by half the crouch to walking height (the hip drops with the CoM, the
    foot stays)."""
    mass, height = robot.leg()
    crouch = robot.com()[2] - com_height
    total = float(robot.model.body_subtreemass[robot.pelvis])
    return SwingLeg(mass, total, com_height, height - crouch / 2)


def _generator(cfg: WalkConfig, plan: FootstepPlan, c0: FloatArray, robot: G1) -> Generator:
    if cfg.method == "ismpc":
        return ISMPCGenerator(
            plan, c0, cfg.com_height, delta=cfg.delta, tail=cfg.tail,
            auto_footsteps=cfg.auto_footsteps, margin=SOLE_MARGIN,
            state_feedback=cfg.state_feedback, step_feedback=cfg.step_feedback,
            qp_method=cfg.qp_method,
            swing_leg=swing_leg(robot, cfg.com_height) if cfg.multi_mass else None,
        )  # fmt: skip
    return PreviewGenerator(
        plan, c0, cfg.com_height, delta=cfg.delta, state_feedback=cfg.state_feedback
    )


def _tracker(cfg: WalkConfig, robot: G1, plan: FootstepPlan, ground: float, eta: float) -> Tracker:
    if cfg.tracker == "dynamic":
        return DynamicTracker(
            robot, plan, ground, cfg.delta, sole_margin=SOLE_MARGIN,
            follow_zmp=cfg.method == "ismpc",
        )  # fmt: skip
    return KinematicTracker(robot, plan, ground, cfg.delta, eta)


def _task(cfg: WalkConfig) -> Task:
    if cfg.goal is not None:
        return GoalTask(cfg.goal, cfg.navigation)
    task: Task = VelocityTask(Command(cfg.speed, cfg.turn))
    if cfg.moving_obstacle is not None and cfg.evade is not None:
        task = EvasionTask(task, cfg.moving_obstacle, cfg.evade)
    return task


def _navigator(
    cfg: WalkConfig, start: tuple[float, float, float], width: float, c0: FloatArray
) -> Navigator:
    return Navigator(
        start, width, c0, cfg.com_height, _task(cfg), duration=cfg.seconds + PLAN_BEYOND,
        obstacles=tuple(cfg.obstacles), settings=cfg.navigation,
        state_feedback=cfg.state_feedback, qp_method=cfg.qp_method, margin=SOLE_MARGIN,
        delta=cfg.delta, tail=cfg.tail,
    )  # fmt: skip


def stance_of(robot: G1) -> tuple[tuple[float, float, float], float, float]:
    """The robot's initial stance: centre and heading of its feet ``(x, y, θ)``, their
    distance, and the ground height under the ankles."""
    (left, R), (right, _) = robot.foot_pose("left"), robot.foot_pose("right")
    yaw = math.atan2(R[1, 0], R[0, 0])
    centre = (float(left[0] + right[0]) / 2, float(left[1] + right[1]) / 2, yaw)
    return centre, float(np.hypot(*(left[:2] - right[:2]))), float(left[2])


def walk(cfg: WalkConfig, *, progress: bool = False, render: Video | None = None) -> WalkResult:
    """Walk the G1 as configured and return the log and metrics; with ``render``, video
    frames of that size and rate are kept in ``log.frames``."""
    import mujoco

    scene = single(cfg.all_obstacles)
    robot = scene.robots[0]
    m, d = robot.model, robot.data
    substeps = round(cfg.delta / m.opt.timestep)
    c0 = robot.com()
    if cfg.navigates:
        start, width, ground = stance_of(robot)
        gen: Generator = _navigator(cfg, start, width, c0)
        plan = gen.plan
    else:
        left, _ = robot.foot_pose("left")
        right, _ = robot.foot_pose("right")
        ground = float(left[2])
        start = ((left[0] + right[0]) / 2, (left[1] + right[1]) / 2, 0.0)
        plan = plan_from_velocity(
            cfg.speed, cfg.lateral, cfg.turn, cfg.seconds + PLAN_BEYOND,
            stance_width=float(left[1] - right[1]), start=start,
        )  # fmt: skip
        gen = _generator(cfg, plan, c0, robot)
    tracker = _tracker(cfg, robot, plan, ground, gen.eta)
    renderer = Renderer([robot], cfg.delta, render) if render is not None else None
    log = WalkLog()
    ticks = round((cfg.settle + cfg.seconds) / cfg.delta)
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=ticks, unit="tick", desc="walk")
    wall0 = time.perf_counter()
    fell = False
    for k in range(ticks):
        t_sim = k * cfg.delta
        t = t_sim - cfg.settle  # plan time; negative while crouching to walking height
        if t < 0:
            tick, ref = None, _settling(c0, cfg, t_sim)
        else:
            measured = robot.horizontal_com_state()
            tick = gen.step(t, measured)
            ref = _walking(t, tick, cfg.com_height, measured)
        d.xfrc_applied[robot.torso, :3] = push_force(cfg.pushes, t)
        tracker.compute(ref)
        scene.move_obstacles(t)
        for _ in range(substeps):
            tracker.apply()
            mujoco.mj_step(m, d)
        if tick is not None:
            log.record(t, robot, plan, tick, ref)
            if scene.obstacles:
                log.clearance.append(clearance(robot, scene.obstacles, t + cfg.delta))
        if renderer is not None:
            renderer.tick(k)
        if bar is not None:
            bar.update(1)
        if robot.fallen():
            fell = True
            break
        standing = cfg.goal is not None and gen.finished_at is not None
        if standing and t + cfg.delta >= plan.end() + STAND_AT_GOAL:
            break
    if bar is not None:
        bar.close()
    wall = time.perf_counter() - wall0
    if renderer is not None:
        log.frames = renderer.frames
        renderer.close()
    task = getattr(gen, "task", None)
    return WalkResult(
        plan,
        log,
        _metrics(log, fell, wall, k + 1, cfg),
        scene.obstacles,
        cfg.goal,
        getattr(task, "detected_at", None),
    )


def _metrics(log: WalkLog, fell: bool, wall: float, ticks: int, cfg: WalkConfig) -> dict:
    com = np.array(log.com) if log.com else np.zeros((1, 3))
    zmp, zplan = np.array(log.zmp), np.array(log.zmp_plan)
    ok = ~np.isnan(zmp[:, 0]) if len(zmp) else np.zeros(0, bool)
    err = zmp[ok] - zplan[ok] if len(zmp) else np.zeros((0, 2))
    cerr = (com[:, :2] - np.array(log.com_plan)[:, :2]) if log.com_plan else np.zeros((0, 2))
    # com_plan[k] was the target for the end of tick k, where com[k] was measured.
    duration = float(log.t[-1] + cfg.delta) if log.t else 0.0
    distance = float(np.linalg.norm(com[-1, :2] - com[0, :2]))
    solve = np.array([s for s in log.solve_us if np.isfinite(s)]) if log.solve_us else np.zeros(1)
    metrics = {
        "fell": bool(fell),
        "duration_s": duration,
        "distance_m": distance,
        "mean_speed_mps": distance / duration if duration > 0 else 0.0,
        "zmp_inside_fraction": float(np.mean(log.inside)) if log.inside else 0.0,
        "zmp_tracking_rmse_m": float(np.sqrt(np.mean(np.sum(err**2, axis=1))))
        if len(err)
        else float("nan"),
        "com_tracking_rmse_m": float(np.sqrt(np.mean(np.sum(cerr**2, axis=1))))
        if len(cerr)
        else float("nan"),
        "mpc_solve_us_median": float(np.median(solve)),
        "mpc_solve_us_p99": float(np.percentile(solve, 99)),
        "real_time_factor": ticks * cfg.delta / wall if wall > 0 else 0.0,
        "measured_state_weight_mean": float(np.mean(log.held)) if log.held else 0.0,
    }
    if cfg.goal is not None:
        metrics.update(_goal_metrics(log, fell, cfg.goal))
    if cfg.all_obstacles:
        metrics["min_obstacle_clearance_m"] = min(log.clearance, default=float("nan"))
    return metrics


def _goal_metrics(log: WalkLog, fell: bool, goal: tuple[float, float, float]) -> dict:
    """Distance and heading error at the end, whether both are within tolerance, and since
    when they have stayed so (None if they are not at the end)."""
    if not log.t:
        return {"reached_goal": False, "goal_error_m": float("nan"),
                "goal_heading_error_rad": float("nan"), "time_to_goal_s": None}  # fmt: skip
    com = np.array(log.com)[:, :2]
    dist = np.hypot(com[:, 0] - goal[0], com[:, 1] - goal[1])
    head = np.abs([wrap(h - goal[2]) for h in log.heading])
    within = (dist <= GOAL_TOLERANCE) & (head <= HEADING_TOLERANCE)
    reached = bool(within[-1]) and not fell
    since = None
    if reached:
        outside = np.flatnonzero(~within)
        first = outside[-1] + 1 if len(outside) else 0
        since = float(log.t[first])
    return {
        "reached_goal": reached,
        "goal_error_m": float(dist[-1]),
        "goal_heading_error_rad": float(head[-1]),
        "time_to_goal_s": since,
    }


def stand(
    seconds: float = 3.0, com_height: float = 0.64, crouch: float = 0.8, delta: float = 0.01
) -> dict:
    """Crouch from ``stand`` to ``com_height`` in ``crouch`` s, then hold, for ``seconds``,
    tracked kinematically at ticks of ``delta`` s.

    Returns the largest torso tilt (rad), whether the ground projection of the CoM stayed
    inside the convex hull of both feet's support rectangles, and the final CoM.
    """
    import mujoco

    robot = G1()
    m, d = robot.model, robot.data
    wbc = WholeBodyKinematics(robot)
    foot = FootGeometry()
    c0 = robot.com()
    feet = {s: robot.foot_pose(s) for s in ("left", "right")}
    poses = [np.array([p[0], p[1], math.atan2(R[1, 0], R[0, 0])]) for p, R in feet.values()]
    hull_pts = np.vstack([foot.corners(p) for p in poses])
    from scipy.spatial import ConvexHull

    hull = ConvexHull(hull_pts)
    substeps = round(delta / m.opt.timestep)
    max_tilt, inside = 0.0, True
    for k in range(round(seconds / delta)):
        z, _ = smooth_crouch(c0[2], com_height, k * delta / crouch, 1.0 / crouch)
        targets = TaskTargets(
            np.array([c0[0], c0[1], z]),
            np.zeros(3),
            0.0,
            {side: FootTarget(p, R) for side, (p, R) in feet.items()},
        )
        d.ctrl[:] = wbc.step(targets, delta)
        for _ in range(substeps):
            mujoco.mj_step(m, d)
        max_tilt = max(max_tilt, robot.tilt())
        c = robot.com()
        inside &= bool(np.all(hull.equations[:, :2] @ c[:2] + hull.equations[:, 2] <= 0))
    return {"max_tilt": max_tilt, "com_inside": inside, "com": robot.com(), "fell": robot.fallen()}
