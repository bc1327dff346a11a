"""Walk-to, obstacle avoidance and the pursuit–evasion strategies on the LIP alone (no
simulator): the obstacle geometry, the orientation QP against Clarabel, the evasion closed
form against integration of the unicycle, the CoM-goal rows of IS-MPC against the LIP's
forward solution, and closed-loop walks of the navigator on the exact LIP."""

from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest
import qpsolvers
from conftest import CLARABEL_TIGHT
from ferroqp.gait import ISMPC, FootGeometry, plan_from_velocity, zmp_inside, zmp_velocity_model
from ferroqp.gait.lip import eta_of
from ferroqp.gait.navigation import (
    GoalTask,
    NavigationSettings,
    Navigator,
    VelocityTask,
)
from ferroqp.gait.obstacles import Obstacle, disc_polygon_distance, half_plane
from ferroqp.gait.orientation import FootstepOrientations, avoidance
from ferroqp.gait.strategies import (
    Command,
    Evader,
    EvasionTrajectory,
    Pursuer,
    evasion_heading,
    heading_to_goal,
)
from hypothesis import given
from hypothesis import strategies as st

H, DT = 0.64, 0.01
FOOT = FootGeometry()
WIDTH = 0.237


# --- obstacles ----------------------------------------------------------------------


def test_obstacle_options_parse_and_name_themselves_when_malformed():
    assert Obstacle.parse("1.5,-0.2,0.3") == Obstacle(1.5, -0.2, 0.3)
    moving = Obstacle.parse_moving("x=1,y=-3,vx=0,vy=0.4,r=0.3")
    np.testing.assert_allclose(moving.position(5.0), [1.0, -1.0])
    with pytest.raises(ValueError, match=r"--obstacle must look like X,Y,R"):
        Obstacle.parse("1,2")
    with pytest.raises(ValueError, match=r"--moving-obstacle must look like"):
        Obstacle.parse_moving("x=1,y=2,r=0.3")  # velocity missing
    with pytest.raises(ValueError, match="radius"):
        Obstacle(0.0, 0.0, -0.1)


@given(
    st.floats(-1.0, 1.0),
    st.floats(-1.0, 1.0),
    st.floats(0.05, 0.5),
    st.floats(-math.pi, math.pi),
)
def test_disc_to_sole_distance_matches_a_dense_sampling(cx, cy, r, th):
    corners = FOOT.corners(np.array([0.1, -0.05, th]))
    d = disc_polygon_distance(np.array([cx, cy]), r, corners)
    # Sample the rectangle densely: the nearest sample is within the grid step of the truth.
    s = np.linspace(0, 1, 81)
    a, b, c = corners[0], corners[1], corners[3]
    pts = a + s[:, None, None] * (b - a) + s[None, :, None] * (c - a)
    gap = np.hypot(pts[..., 0] - cx, pts[..., 1] - cy).min() - r
    inside = gap < -r + 1e-3  # the centre lies in the rectangle
    if inside:
        assert d < -r + 1e-9
    else:
        assert d == pytest.approx(gap, abs=2.5e-3)


def test_half_plane_separates_the_robot_from_the_grown_disc():
    centre, robot = np.array([1.0, 0.5]), np.array([0.0, 0.0])
    n, b = half_plane(centre, 0.3, robot, 0.2)
    np.testing.assert_allclose(np.hypot(*n), 1.0)
    assert n @ robot >= b  # the robot is on the allowed side
    # Every point of the disc grown by the margin lies on the forbidden side.
    angles = np.linspace(0, 2 * np.pi, 73)
    ring = centre + 0.5 * np.column_stack([np.cos(angles), np.sin(angles)])
    assert np.all(ring @ n <= b + 1e-12)


# --- orientation QP -------------------------------------------------------------------


def _orientation_reference(o: FootstepOrientations, theta0, omega, avoid):
    """The orientation QP in qpsolvers form, solved by Clarabel."""
    M, Ts = o.M, o.Ts
    D = np.eye(M) - np.eye(M, k=-1)
    e1 = np.eye(M)[0]
    w = np.broadcast_to(np.asarray(omega, float), (M,))
    P = 2 / Ts**2 * D.T @ D
    q = -2 / Ts**2 * D.T @ (theta0 * e1 + Ts * w)
    for a in avoid:
        P = P + 2 * a.weight * np.eye(M)
        q = q - 2 * a.weight * a.heading * np.ones(M)
    G = np.vstack([D, -D])
    h = np.concatenate([o.max_rotation + theta0 * e1, o.max_rotation - theta0 * e1])
    sol = qpsolvers.solve_problem(
        qpsolvers.Problem(P, q, G, h), solver="clarabel", **CLARABEL_TIGHT
    )
    return sol.x


def test_orientations_track_the_angular_velocity_within_the_rotation_limit():
    o = FootstepOrientations(6, 0.5, 0.3)
    theta = o.solve(0.2, 0.4)  # 0.2 rad per step: within the limit, tracked exactly
    np.testing.assert_allclose(theta, 0.2 + 0.2 * np.arange(1, 7), atol=1e-7)
    fast = o.solve(0.0, 2.0)  # 1 rad per step asked: every step at the limit
    np.testing.assert_allclose(np.diff(np.concatenate([[0.0], fast])), 0.3, atol=1e-9)


def test_orientations_with_obstacles_agree_with_clarabel():
    o = FootstepOrientations(6, 0.5, 0.3)
    robot = np.array([0.0, 0.0])
    avoid = [
        avoidance(robot, 0.1, False, np.array([1.0, 0.2]), 0.3),
        avoidance(robot, 0.1, False, np.array([0.8, -0.6]), 0.25),
    ]
    assert all(a.weight > 0 for a in avoid)
    theta = o.solve(0.1, 0.05, avoid)
    np.testing.assert_allclose(theta, _orientation_reference(o, 0.1, 0.05, avoid), atol=1e-6)


def test_avoidance_turns_tangent_to_an_obstacle_ahead_and_fades_behind():
    robot = np.array([0.0, 0.0])
    ahead = avoidance(robot, 0.0, False, np.array([1.0, 0.1]), 0.3)
    # Tangent to the disc: at right angles to the line from the obstacle, on the side of
    # the present heading (the obstacle is slightly left, so the robot turns right).
    assert ahead.heading == pytest.approx(math.atan2(0.1, 1.0) - math.pi / 2)
    assert ahead.weight == pytest.approx(
        0.5 * math.cos(math.atan2(0.1, 1.0)) / (math.hypot(1, 0.1) - 0.3) ** 2
    )
    behind = avoidance(robot, 0.0, False, np.array([-1.0, 0.1]), 0.3)
    assert behind.weight == 0.0
    # Walking backwards, the obstacle behind the robot is the one ahead of its motion.
    assert avoidance(robot, 0.0, True, np.array([-1.0, 0.1]), 0.3).weight > 0


# --- strategies -----------------------------------------------------------------------


@pytest.mark.parametrize("turn", [1.2, -0.7, 0.0])
def test_evasion_closed_form_integrates_the_controlled_unicycle(turn):
    start, k, v = (0.4, -0.2, 0.3), 0.6, -0.2
    traj = EvasionTrajectory(start, 1.0, v, k, start[2] + turn)
    x, y, th = start
    dt = 1e-4
    for step in range(round(6.0 / dt)):
        err = turn - (th - start[2])
        omega = k * np.sign(err) if abs(err) > k * dt / 2 else 0.0
        x, y, th = x + v * math.cos(th) * dt, y + v * math.sin(th) * dt, th + omega * dt
    np.testing.assert_allclose(traj.pose(7.0), [x, y, th], atol=2e-4)
    np.testing.assert_allclose(traj.pose(0.5), start)  # before the detection


def test_evasion_headings():
    robot, heading = np.array([0.0, 0.0]), 0.0
    obstacle, velocity = np.array([1.0, -1.5]), np.array([0.0, 0.4])  # crossing from the right
    sight = math.atan2(-1.5, 1.0)
    assert evasion_heading("back", robot, heading, obstacle, velocity) == pytest.approx(sight)
    aside = evasion_heading("aside", robot, heading, obstacle, velocity)
    assert abs(math.cos(aside - sight)) < 1e-12
    # Backing away (motion = heading + π) leads away from where the obstacle is going.
    motion = np.array([math.cos(aside + math.pi), math.sin(aside + math.pi)])
    normal = np.array([1.5, 1.0])  # the line of sight turned left
    assert np.sign(motion @ normal) == -np.sign(velocity @ normal)
    with pytest.raises(ValueError, match="evade"):
        evasion_heading("sideways", robot, heading, obstacle, velocity)


def test_pursuer_intercepts_and_evader_flees_facing_the_pursuer():
    pursuer = Pursuer(0.3, gain=1.0)
    cmd = pursuer.command(np.array([0.0, 0.0, 0.0]), np.array([2.0, 0.0]), np.array([0, 0.2]))
    assert cmd.v == 0.3 and cmd.omega > 0  # the evader moves left: aim ahead of it
    evader = Evader(0.2, gain=1.0)
    cmd = evader.command(np.array([2.0, 0.0, 0.5]), np.array([0.0, 0.0]), np.zeros(2))
    assert cmd.v == -0.2  # backwards
    assert cmd.omega == pytest.approx(math.pi - 0.5)  # to face the pursuer


def test_heading_to_goal_blends_into_the_goal_heading():
    goal = np.array([2.0, 0.0])
    assert heading_to_goal(np.array([0.0, 0.0]), goal, 1.0, 0.6) == pytest.approx(0.0)
    assert heading_to_goal(np.array([1.8, 0.0]), goal, 1.0, 0.6) == pytest.approx(1.0)
    assert 0.0 < heading_to_goal(np.array([1.55, 0.0]), goal, 1.0, 0.6) < 1.0


# --- IS-MPC extensions ----------------------------------------------------------------


@pytest.mark.parametrize("tail", ["periodic", "truncated", "anticipative"])
def test_goal_rows_give_the_lip_com_wherever_the_stability_constraint_holds(tail, rng):
    plan = plan_from_velocity(0.2, 0.0, 0.0, 10.0)
    mpc = ISMPC(plan, eta_of(H), tail=tail, auto_footsteps=True, goal_weight=1.0)
    x0 = np.array([0.01, 0.05, -0.005])
    b = mpc.stability_rhs(0.0, np.array([x0, x0]))[0]
    s = mpc.stability_row
    z = 0.01 * rng.standard_normal(mpc.C)
    z += s * (b - s @ z) / (s @ s)  # onto the stability constraint
    x, prev, com = x0.copy(), x0[2], []
    for zi in z:  # the LIP forward, the ZMP linear between samples
        x = mpc.A_lip @ x + mpc.B_lip * (zi - prev) / mpc.delta
        prev = zi
        com.append(x[0])
    samples = np.round(mpc.goal_times / mpc.delta).astype(int) - 1
    coef, state, lam = mpc.goal_rows()
    rows = state @ x0 - lam * b + coef @ z
    np.testing.assert_allclose(rows, np.array(com)[samples], atol=1e-12)
    # The stable form is well scaled where the forward one grows as e^{ηt}.
    assert np.abs(coef).max() < 1.0


def test_half_planes_keep_the_free_footsteps_out():
    def first_steps(planes):
        plan = plan_from_velocity(0.2, 0.0, 0.0, 10.0)
        mpc = ISMPC(plan, eta_of(H), auto_footsteps=True, half_planes=1)
        step = mpc.solve(1.2, np.zeros((2, 3)), half_planes=planes)
        assert step.status == "solved"
        free = mpc.landed(1.2) + 1
        return plan.poses[free : free + 3, :2]

    # A wall across the path at x = 0.25 (n·p ≥ b with n = −x̂): the footsteps stop short.
    wall = (np.array([-1.0, 0.0]), -0.25)
    free = first_steps([])
    assert np.any(free[:, 0] > 0.25 + 0.01)  # without it they would cross
    np.testing.assert_array_less(first_steps([wall])[:, 0], 0.25 + 1e-4)
    with pytest.raises(ValueError, match="half_planes"):
        plan = plan_from_velocity(0.2, 0.0, 0.0, 10.0)
        ISMPC(plan, eta_of(H), auto_footsteps=True, half_planes=1).solve(
            0.0, np.zeros((2, 3)), half_planes=[wall, wall]
        )


# --- closed loops on the LIP -----------------------------------------------------------


def _lip_run(nav: Navigator, seconds: float):
    """Close the loop on the exact LIP, its ZMP moving as planned over each tick."""
    a, b = zmp_velocity_model(eta_of(H), DT)
    x = np.zeros((2, 2))
    ticks = []
    for k in range(round(seconds / DT)):
        t = k * DT
        tick = nav.step(t, x.copy())
        ticks.append((t, tick, x.copy()))
        zdot = (nav.gen.zmp - tick.zmp) / DT
        x = np.array([(a @ [*x[ax], tick.zmp[ax]] + b * zdot[ax])[:2] for ax in (0, 1)])
    return ticks


WALK_TO_OBSTACLES = (Obstacle(1.2, 0.8, 0.3), Obstacle(2.2, 1.1, 0.3), Obstacle(1.9, 2.0, 0.3))


def test_walk_to_among_obstacles_ends_standing_at_the_goal():
    cfg = NavigationSettings()
    goal = (3.0, 2.0, math.pi / 2)
    nav = Navigator(
        (0.0, 0.0, 0.0), WIDTH, np.zeros(3), H, GoalTask(goal, cfg), duration=40.0,
        obstacles=WALK_TO_OBSTACLES, settings=cfg,
    )  # fmt: skip
    ticks = _lip_run(nav, 30.0)
    assert nav.finished_at is not None  # the last two footsteps were fixed at the goal
    _t, _tick, state = ticks[-1]
    np.testing.assert_allclose(state[:, 0], goal[:2], atol=0.01)  # the CoM at the goal
    np.testing.assert_allclose(state[:, 1], 0.0, atol=1e-3)  # at rest
    np.testing.assert_allclose(nav.plan.poses[-2:, 2], goal[2])
    assert all(tk.measured_weight == 1.0 for _, tk, _ in ticks)
    inside = [zmp_inside(nav.plan, FOOT, t, tk.zmp) for t, tk, _ in ticks]
    assert np.mean(inside) >= 0.999
    assert not nav.plan.violations()
    # Every footstep's sole clears every obstacle, and so does the CoM's 0.15 m disc.
    soles = min(
        disc_polygon_distance(o.position(0.0), o.radius, FOOT.corners(p))
        for o in WALK_TO_OBSTACLES
        for p in nav.plan.poses
    )
    assert soles > 0.05
    for o in WALK_TO_OBSTACLES:
        gaps = [np.hypot(*(s[:, 0] - o.position(0.0))) - o.radius - 0.15 for _, _, s in ticks]
        assert min(gaps) > 0.0


def test_velocity_task_walks_the_unicycle():
    nav = Navigator(
        (0.0, 0.0, 0.0), WIDTH, np.zeros(3), H, VelocityTask(Command(0.2, 0.2)), duration=12.0
    )
    ticks = _lip_run(nav, 8.0)
    t, _tick, state = ticks[-1]
    # 7 s of steps at 0.2 rad/s: the landed footsteps turned with the unicycle, 0.1 rad each.
    landed = nav.gen.mpc.landed(t)
    turns = np.diff(nav.plan.poses[2 : landed + 1, 2])
    np.testing.assert_allclose(turns, 0.1, atol=1e-6)
    assert np.hypot(*state[:, 0]) > 1.0  # walked on along the arc
    assert not [j for j in nav.plan.violations() if j <= landed]


def test_navigation_needs_no_simulator():
    code = (
        "import sys, ferroqp.gait.navigation, ferroqp.gait.strategies; "
        "bad = [m for m in sys.modules if m == 'mujoco' or m.startswith('ferroqp.sim')]; "
        "sys.exit(bool(bad))"
    )
    assert subprocess.run([sys.executable, "-c", code], check=False).returncode == 0
