"""Closed-loop walking of the MuJoCo G1: gait generator → whole-body tracker → servos.

Every control tick (``δ`` = 10 ms) IS-MPC is re-solved from the measured CoM state, as much
of it as its stability constraint can hold (after a push, part of it; the rest stays a CoM
error for the tracker and, with automatic footsteps, moves the footsteps); preview control
runs on its own cart-table state (``WalkConfig.state_feedback``). The tracker, the
inverse-dynamics QP (:mod:`.dynamics`), feeds back the CoM, torso and foot errors on the
measured robot and pulls the centre of pressure to IS-MPC's planned ZMP. The physics steps
at the model's timestep in between.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from ..gait import ISMPC, FootGeometry, PreviewController, plan_from_velocity, swing_pose
from ..gait.footsteps import FootstepPlan
from ..gait.zmp import region_centres, support_phase, swing_phase, zmp_inside
from .dynamics import InverseDynamicsWBC
from .g1 import G1
from .wbc import FootTarget, TaskTargets, WholeBodyKinematics, yaw_matrix

FloatArray = npt.NDArray[np.float64]

METHODS = ("ismpc", "preview")


@dataclass(frozen=True)
class Push:
    """A lateral/sagittal force on the torso: ``fx, fy`` newtons from ``t`` for ``dur`` s."""

    t: float
    fx: float = 0.0
    fy: float = 0.0
    dur: float = 0.1

    @classmethod
    def parse(cls, text: str) -> Push:
        """From ``"t=5.0,fy=40,dur=0.1"``; raises ValueError naming ``push`` on bad input."""
        try:
            fields = dict(kv.split("=") for kv in text.replace(" ", "").split(","))
            values = {k: float(v) for k, v in fields.items()}
            push = cls(**values)
        except (ValueError, TypeError) as err:
            raise ValueError(f"push must look like 't=5.0,fy=40,dur=0.1', got {text!r}") from err
        if push.dur <= 0:
            raise ValueError(f"push duration must be positive, got {push.dur}")
        return push


TRACKERS = ("dynamic", "kinematic")

SOLE_MARGIN = (0.02, 0.01)
"""How far (x, y in m) inside the foot rectangle both the planned ZMP and the tracker's
centre of pressure stay: the tracker can only realize a ZMP the plan keeps within its
reach, and the margin keeps the measured ZMP inside the planned rectangle."""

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


KIN_DCM_GAIN = 2.0
"""Kinematic tracker: gain from the measured DCM's error against the state IS-MPC was solved
from (what its stability constraint could not hold, see :class:`_Generator`) to the wanted
ZMP, ``z = z_plan + k(ξ − ξ_solved)``; with k > 1 the error decays as ``e^{−(k−1)ηt}``
(measured: without it the G1 falls after the 4 N·s push with automatic footsteps)."""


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
    delta: float = 0.01
    tracker: str = "dynamic"
    """``"dynamic"``: the inverse-dynamics QP (:mod:`.dynamics`) on the measured robot;
    ``"kinematic"``: the pseudoinverse scheme of seed 000 on a kinematic copy (:mod:`.wbc`),
    its servo targets offset by feedforward torques and the ankles' centre-of-pressure
    feedback (:mod:`.servo_ff`), the copy anchored to the real support foot at each lift-off
    and the DCM error IS-MPC cannot hold fed back through the ZMP (:data:`KIN_DCM_GAIN`)."""
    state_feedback: float | None = None
    """Weight of the measured CoM state against the generator's own prediction (0…1) in the
    state the generator is re-solved from each tick; None: 1 for IS-MPC (of the measured
    state, as much as its stability constraint can hold, see :class:`_Generator`) and 0 for
    preview control (Kajita's controller runs on its own cart-table state; from the measured
    state it falls within 0.2 s)."""
    qp_method: str | None = None
    """ferroqp method for the gait QP; None: NNLS while its constraint matrix stays fixed
    (straight or sideways on fixed footsteps), ADMM when it changes every tick (turning
    rotates the ZMP boxes, footstep variables move their weights). Measured per tick from
    the measured state, update + solve median: 167 µs NNLS against 200 µs ADMM on the
    defaults; turning 593 against 336, automatic footsteps 655 against 547 (NNLS forms its
    least-distance matrix again for each new matrix, ADMM refactors its KKT matrix)."""
    step_feedback: float = 1.0
    """With ``auto_footsteps``: gain from the measured capture-point error (measured minus
    planned DCM, beyond a 1 cm dead band) to the offset of the candidate footsteps, so the
    steps follow a push (0: the footsteps ignore the measured state)."""

    def __post_init__(self) -> None:
        if self.method not in METHODS:
            raise ValueError(f"method must be one of {METHODS}, got {self.method!r}")
        if self.tracker not in TRACKERS:
            raise ValueError(f"tracker must be one of {TRACKERS}, got {self.tracker!r}")
        if not self.seconds > 0:
            raise ValueError(f"seconds must be positive, got {self.seconds}")
        if self.state_feedback is None:
            self.state_feedback = 1.0 if self.method == "ismpc" else 0.0
        if not 0.0 <= self.state_feedback <= 1.0:
            raise ValueError(f"state_feedback must lie in [0, 1], got {self.state_feedback}")


@dataclass
class WalkLog:
    """Per-tick records of a walk, from plan time 0 on."""

    t: list[float] = field(default_factory=list)
    com: list[FloatArray] = field(default_factory=list)
    com_plan: list[FloatArray] = field(default_factory=list)
    zmp: list[FloatArray] = field(default_factory=list)
    zmp_plan: list[FloatArray] = field(default_factory=list)
    region: list[FloatArray] = field(default_factory=list)
    inside: list[bool] = field(default_factory=list)
    solve_us: list[float] = field(default_factory=list)
    held: list[float] = field(default_factory=list)
    """Weight of the measured CoM state in the state the generator was solved from."""
    frames: list[np.ndarray] = field(default_factory=list)


@dataclass
class WalkResult:
    """A finished walk: the plan actually used, the log, the metrics."""

    plan: FootstepPlan
    log: WalkLog
    metrics: dict[str, float | bool]


def _targets(
    plan: FootstepPlan,
    t: float,
    gen: tuple[FloatArray, FloatArray, FloatArray],
    ground: float,
    stance: dict[str, FloatArray],
    zmp: FloatArray | None = None,
) -> TaskTargets:
    """Task targets at plan time ``t`` (``t < 0``: standing on the initial stance): support
    feet where they stand, the swing foot on its trajectory; ``gen`` is the generator's CoM
    position, velocity and acceleration, ``zmp`` the planned ZMP for the centre-of-pressure
    task (None: none)."""
    feet = {}
    sw = swing_phase(plan, t) if t >= 0 else None
    swinging = plan.sides[sw[0]] if sw else None
    for side in ("left", "right"):
        if side == swinging:
            j0, j1, tau = sw
            dur = plan.ss_fraction * plan.duration(plan.step_index(t))
            pose, vel, acc = swing_pose(plan.poses[j0], plan.poses[j1], tau, dur)
            feet[side] = FootTarget(
                np.array([pose[0], pose[1], ground + pose[2]]),
                yaw_matrix(pose[3]),
                vel[:3],
                float(vel[3]),
                acc[:3],
            )
            stance[side] = plan.poses[j1]
        else:
            p = stance[side]
            feet[side] = FootTarget(np.array([p[0], p[1], ground]), yaw_matrix(p[2]))
    yaw = math.atan2(
        math.sin(stance["left"][2]) + math.sin(stance["right"][2]),
        math.cos(stance["left"][2]) + math.cos(stance["right"][2]),
    )
    load = None
    if t >= 0:
        ph = support_phase(plan, [t])
        a, b, w = int(ph.a[0]), int(ph.b[0]), float(ph.s[0])
        load = {"left": 0.0, "right": 0.0}
        load[plan.sides[a]] += 1.0 - w
        load[plan.sides[b]] += w
        if swinging is not None:
            load = {side: float(side != swinging) for side in ("left", "right")}
    com, com_vel, com_acc = gen
    return TaskTargets(com, com_vel, yaw, feet, load, com_acc, zmp)


def _anchor_at_lift_off(
    plan: FootstepPlan,
    t: float,
    robot: G1,
    tracker: WholeBodyKinematics,
    stance: dict[str, FloatArray],
    anchored: int,
) -> int:
    """At the lift-off of step ``j`` (once, ``anchored`` is the last step anchored), move the
    kinematic copy onto the real support foot and hold that foot where it really stands.

    The soft servos misplace each real footstep by centimetres and the support foot slips in
    yaw by degrees while the other swings; an unanchored copy's targets drift away from the
    real robot (measured: 9 cm after 10 s, the ZMP then mostly outside the planned feet).
    Returns the step anchored last."""
    sw = swing_phase(plan, t)
    if sw is None or sw[1] - 1 == anchored:
        return anchored
    j = sw[1] - 1
    side = plan.sides[j]
    pos, R = robot.foot_pose(side)
    tracker.anchor(side, pos, R)
    stance[side] = np.array([pos[0], pos[1], math.atan2(R[1, 0], R[0, 0])])
    return j


class _Generator:
    """The CoM/ZMP generator (IS-MPC or preview control), re-solved each tick from its own
    prediction moved towards the measured CoM state (by ``state_feedback``).

    IS-MPC takes as much of that move as its stability constraint can hold
    (:meth:`ISMPC.reachable_fraction`): all of it while walking, part of it after a push.
    What it cannot hold stays a CoM error for the tracker's feedback and, with automatic
    footsteps, offsets the candidate footsteps. If a solve fails all the same, the tick is
    re-solved from the prediction."""

    def __init__(self, cfg: WalkConfig, plan: FootstepPlan, com0: FloatArray) -> None:
        self.cfg = cfg
        self.eta = math.sqrt(9.81 / cfg.com_height)
        self.plan = plan
        self.mpc = None
        self.preview = None
        if cfg.method == "ismpc":
            self.mpc = ISMPC(
                plan,
                self.eta,
                delta=cfg.delta,
                tail=cfg.tail,
                auto_footsteps=cfg.auto_footsteps,
                margin=SOLE_MARGIN,
                zmp_weight=CENTRING_WEIGHT if cfg.state_feedback > 0 else 0.0,
                method=cfg.qp_method or ("admm" if cfg.auto_footsteps or cfg.turn else "nnls"),
            )
        else:
            self.preview = PreviewController(cfg.com_height, cfg.delta)
            self.preview.reset(com0[:2])
        self.own = np.column_stack([com0[:2], np.zeros(2)])  # [[c, ċ]_x, [c, ċ]_y]
        self.zmp = com0[:2].copy()  # IS-MPC's ZMP: an input integrator, the generator's own
        self.offset = np.zeros(2)  # footstep offset in use (see STEP_RESOLUTION)
        self.held = 0.0  # weight of the measured state in the latest tick's state

    def step(self, t: float, measured: FloatArray) -> tuple[FloatArray, FloatArray, float]:
        """Advance one tick. Returns the CoM state tracked now (position, velocity and
        acceleration rows ``[[c, ċ, c̈]_x, [c, ċ, c̈]_y]``), the CoM at the end of the tick,
        and the solve time in µs; ``self.zmp_plan`` is the ZMP planned for this tick."""
        fb = self.cfg.state_feedback
        if self.mpc is not None:
            held = 0.0
            if fb > 0:
                own = np.column_stack([self.own, self.zmp])
                target = np.column_stack([self.own + fb * (measured - self.own), self.zmp])
                held = fb * self.mpc.reachable_fraction(t, own, target, REACH_SHRINK)
            state = self.own + held * (measured - self.own)
            self.held = held
            offset = None
            if self.cfg.auto_footsteps and self.cfg.step_feedback > 0:
                err = (measured[:, 0] - state[:, 0]) + (measured[:, 1] - state[:, 1]) / self.eta
                err = np.sign(err) * np.maximum(np.abs(err) - STEP_DEAD_BAND, 0.0)
                new = self.cfg.step_feedback * err
                if np.max(np.abs(new - self.offset)) > STEP_RESOLUTION:
                    self.offset = new
                offset = self.offset
            res = self.mpc.solve(t, np.column_stack([state, self.zmp]), offset)
            solve_us = res.solve_time_us
            if res.status != "solved" and fb > 0:
                # Failed all the same (at the edge of the feasible set, numerically): walk on
                # from the prediction.
                state, self.held = self.own, 0.0
                res = self.mpc.solve(t, np.column_stack([state, self.zmp]), offset)
                solve_us += res.solve_time_us
            self.zmp_plan = self.zmp.copy()
            acc = self.eta**2 * (state[:, 0] - self.zmp)
            self.zmp = res.next_state[:, 2]
            self.own = res.next_state[:, :2].copy()
            return np.column_stack([state, acc]), self.own[:, 0], solve_us
        pv = self.preview
        times = t + self.cfg.delta * np.arange(pv.N)
        ref = region_centres(self.plan, support_phase(self.plan, times), FootGeometry())
        pv.state[:, :2] += fb * (measured - pv.state[:, :2])
        self.held = fb
        now = pv.state[:, :3].copy()
        self.zmp_plan = pv.zmp()
        t0 = time.perf_counter()
        nxt = pv.step(ref)
        solve_us = (time.perf_counter() - t0) * 1e6
        return now, nxt[:, 0], solve_us


def walk(cfg: WalkConfig, *, progress: bool = False, render: bool = False) -> WalkResult:
    """Walk the G1 as configured and return the log and metrics."""
    import mujoco

    robot = G1()
    m, d = robot.model, robot.data
    substeps = round(cfg.delta / m.opt.timestep)
    foot = FootGeometry()
    left, _ = robot.foot_pose("left")
    right, _ = robot.foot_pose("right")
    ground = float(left[2])
    start = ((left[0] + right[0]) / 2, (left[1] + right[1]) / 2, 0.0)
    plan = plan_from_velocity(
        cfg.speed,
        cfg.lateral,
        cfg.turn,
        cfg.seconds + 4.0,
        stance_width=float(left[1] - right[1]),
        start=start,
    )
    stance = {plan.sides[0]: plan.poses[0].copy(), plan.sides[1]: plan.poses[1].copy()}
    c0 = robot.com()
    gen = _Generator(cfg, plan, c0)
    dynamic = cfg.tracker == "dynamic"
    tracker = (
        InverseDynamicsWBC(robot, sole_margin=SOLE_MARGIN)
        if dynamic
        else WholeBodyKinematics(robot)
    )
    log = WalkLog()
    renderer = mujoco.Renderer(m, 480, 640) if render else None
    camera = mujoco.MjvCamera()  # follows the pelvis, from the front left
    camera.type = mujoco.mjtCamera.mjCAMERA_TRACKING
    camera.trackbodyid = robot.pelvis
    camera.distance, camera.azimuth, camera.elevation = 2.6, 135.0, -15.0
    ticks = round((cfg.settle + cfg.seconds) / cfg.delta)
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=ticks, unit="tick", desc="walk")
    wall0 = time.perf_counter()
    fell = False
    anchored = -1
    for k in range(ticks):
        t_sim = k * cfg.delta
        t = t_sim - cfg.settle  # plan time; negative while crouching to walking height
        c, cd = robot.com(), robot.com_velocity()
        if t < 0:
            s = min(t_sim / (0.8 * cfg.settle), 1.0)
            ds = 1.0 / (0.8 * cfg.settle) if s < 1.0 else 0.0
            z = c0[2] + (cfg.com_height - c0[2]) * (3 * s * s - 2 * s**3)
            vz = (cfg.com_height - c0[2]) * (6 * s - 6 * s * s) * ds
            com_state = (np.array([c0[0], c0[1], z]), np.array([0.0, 0.0, vz]), np.zeros(3))
            com_next, solve_us = com_state[0], float("nan")
            zmp_plan = c0[:2].copy()
        else:
            measured = np.array([[c[0], cd[0]], [c[1], cd[1]]])
            now, nxt, solve_us = gen.step(t, measured)
            zmp_plan = gen.zmp_plan
            com_state = (
                np.array([*now[:, 0], cfg.com_height]),
                np.array([*now[:, 1], 0.0]),
                np.array([*now[:, 2], 0.0]),
            )
            com_next = np.array([*nxt, cfg.com_height])
        force = np.zeros(3)
        for p in cfg.pushes:
            if p.t <= t < p.t + p.dur:
                force += [p.fx, p.fy, 0.0]
        d.xfrc_applied[robot.torso, :3] = force
        if dynamic:
            # The centre-of-pressure task follows IS-MPC's plan. Measured, it makes the preview
            # baseline fall, so preview control runs without it.
            follow = t >= 0 and gen.mpc is not None
            targets = _targets(plan, t, com_state, ground, stance, zmp_plan if follow else None)
            tracker.compute(targets, cfg.delta)
            for _ in range(substeps):
                tracker.apply()
                mujoco.mj_step(m, d)
        else:
            # The kinematic copy is integrated over the tick towards the end-of-tick target.
            zmp_des = None
            if t >= 0:
                # What IS-MPC could not hold of the measured DCM, the ZMP feeds back.
                xi_err = (measured[:, 0] - now[:, 0]) + (measured[:, 1] - now[:, 1]) / gen.eta
                zmp_des = zmp_plan + KIN_DCM_GAIN * xi_err
                anchored = _anchor_at_lift_off(plan, t, robot, tracker, stance, anchored)
            targets = _targets(plan, t, (com_next, *com_state[1:]), ground, stance, zmp_des)
            d.ctrl[:] = tracker.step(targets, cfg.delta)
            for _ in range(substeps):
                mujoco.mj_step(m, d)
        if t >= 0:
            zmp = robot.zmp()
            log.t.append(t)
            log.com.append(robot.com())
            log.com_plan.append(com_next)
            log.zmp.append(zmp if zmp is not None else np.full(2, np.nan))
            log.zmp_plan.append(zmp_plan)
            log.region.append(region_centres(plan, support_phase(plan, [t]), foot)[0])
            log.inside.append(zmp is not None and zmp_inside(plan, foot, t, zmp))
            log.solve_us.append(solve_us)
            log.held.append(gen.held)
        if renderer is not None and k % 4 == 0:
            renderer.update_scene(d, camera=camera)
            log.frames.append(renderer.render())
        if bar is not None:
            bar.update(1)
        if robot.fallen():
            fell = True
            break
    if bar is not None:
        bar.close()
    wall = time.perf_counter() - wall0
    return WalkResult(plan, log, _metrics(log, fell, wall, k + 1, cfg))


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
    return {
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


def stand(seconds: float = 3.0, com_height: float = 0.64, crouch: float = 0.8) -> dict:
    """Crouch from ``stand`` to ``com_height`` in ``crouch`` s, then hold, for ``seconds``.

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
    substeps = round(0.01 / m.opt.timestep)
    max_tilt, inside = 0.0, True
    for k in range(round(seconds / 0.01)):
        s = min(k * 0.01 / crouch, 1.0)
        z = c0[2] + (com_height - c0[2]) * (3 * s * s - 2 * s**3)
        targets = TaskTargets(
            np.array([c0[0], c0[1], z]),
            np.zeros(3),
            0.0,
            {side: FootTarget(p, R) for side, (p, R) in feet.items()},
        )
        d.ctrl[:] = wbc.step(targets, 0.01)
        for _ in range(substeps):
            mujoco.mj_step(m, d)
        max_tilt = max(max_tilt, robot.tilt())
        c = robot.com()
        inside &= bool(np.all(hull.equations[:, :2] @ c[:2] + hull.equations[:, 2] <= 0))
    return {"max_tilt": max_tilt, "com_inside": inside, "com": robot.com(), "fell": robot.fallen()}
