"""IS-MPC, preview control and standard MPC on the LIP alone (no MuJoCo)."""

from __future__ import annotations

import numpy as np
import pytest
import qpsolvers
from conftest import CLARABEL_TIGHT
from ferroqp.gait import (
    ISMPC,
    TAILS,
    FootGeometry,
    FootstepPlan,
    JerkMPC,
    KinematicLimits,
    PreviewController,
    eta_of,
    jerk_model,
    min_preview_horizon,
    plan_from_list,
    plan_from_velocity,
    support_phase,
    swing_pose,
    zmp_inside,
    zmp_velocity_model,
)
from ferroqp.gait.zmp import region_centres

H = 0.66
ETA = eta_of(H)
FOOT = FootGeometry()
DT = 0.01


def _walk(mpc: ISMPC, seconds: float, kick_at: float | None = None) -> tuple[float, float]:
    """Closed loop on the exact LIP; returns (fraction of ticks with ZMP inside, max |x_u − z|)."""
    x = np.zeros((2, 3))
    inside, worst = 0, 0.0
    n = round(seconds / DT)
    for k in range(n):
        t = k * DT
        if kick_at is not None and abs(t - kick_at) < DT / 2:
            x[:, 1] += 0.05  # CoM velocity jump on both axes
        step = mpc.solve(t, x)
        assert step.status in ("solved", "solved_inaccurate"), (k, step.status)
        x = step.next_state
        inside += zmp_inside(mpc.plan, FOOT, t + DT, x[:, 2])
        worst = max(worst, float(np.max(np.abs(x[:, 0] + x[:, 1] / ETA - x[:, 2]))))
    return inside / n, worst


@pytest.mark.parametrize("tail", TAILS)
@pytest.mark.parametrize("kick", [None, 3.0])
def test_ismpc_tails_keep_zmp_inside_and_com_bounded(tail: str, kick: float | None) -> None:
    plan = plan_from_velocity(0.2, 0.0, 0.0, 14.0)
    mpc = ISMPC(plan, ETA, tail=tail)
    seconds = 1.0 + 20 * 0.5  # initial double support + 20 steps
    inside, worst = _walk(mpc, seconds, kick)
    assert inside >= 0.999
    assert worst < 0.25  # x_u stays near the ZMP: the CoM is bounded w.r.t. the footsteps


def test_ismpc_turning_and_auto_footsteps() -> None:
    plan = plan_from_velocity(0.2, 0.0, 0.2, 10.0)
    mpc = ISMPC(plan, ETA, tail="anticipative", auto_footsteps=True)
    inside, worst = _walk(mpc, 6.0, kick_at=3.0)
    assert inside >= 0.999 and worst < 0.25
    assert not plan.violations()[: mpc.plan.step_index(6.0)]


def test_warm_started_ismpc_matches_a_tight_reference() -> None:
    # The per-tick settings (shifted dual warm start, loose checks, no final polish) still
    # give the QP's solution to within a few times eps (1e-5): every 50th tick against
    # Clarabel at 1e-10 on the same QP.
    plan = plan_from_velocity(0.2, 0.0, 0.2, 8.0)
    mpc = ISMPC(plan, ETA, auto_footsteps=True)
    x = np.zeros((2, 3))
    for k in range(400):
        step = mpc.solve(k * DT, x)
        assert step.status == "solved"
        if k % 50 == 25:
            qp = mpc.last_qp()
            ref = qpsolvers.solve_problem(
                qpsolvers.Problem(qp.P, qp.q, qp.G, qp.h, qp.A, qp.b),
                solver="clarabel",
                **CLARABEL_TIGHT,
            )
            assert ref.found
            C = mpc.C
            np.testing.assert_allclose(step.zmp_plan[:, 0], ref.x[:C], atol=5e-5)
            np.testing.assert_allclose(step.zmp_plan[:, 1], ref.x[C : 2 * C], atol=5e-5)
        x = step.next_state


def test_auto_footsteps_run_past_the_end_of_the_plan() -> None:
    # Once the last footstep has landed nothing is left to re-anchor (an IndexError before).
    plan = plan_from_velocity(0.2, 0.0, 0.0, 3.0)
    mpc = ISMPC(plan, ETA, auto_footsteps=True)
    x = np.zeros((2, 3))
    for k in range(round((plan.end() + 0.5) / DT)):
        step = mpc.solve(k * DT, x)
        assert step.status == "solved", k
        x = step.next_state


def test_footstep_pattern_rejects_a_retimed_plan() -> None:
    plan = plan_from_velocity(0.2, 0.0, 0.0, 8.0)
    mpc = ISMPC(plan, ETA, auto_footsteps=True)
    mpc.solve(0.0, np.zeros((2, 3)))
    # Steps three times as fast bring footsteps into rows that were built without them.
    plan.starts[2:] = plan.starts[1] + (plan.starts[2:] - plan.starts[1]) / 3
    with pytest.raises(ValueError, match="plan.*timing changed"):
        for k in range(1, 300):
            mpc.solve(k * DT, np.zeros((2, 3)))


def test_jerk_mpc_short_horizon_diverges_where_ismpc_does_not() -> None:
    seconds = 6.0
    plan = plan_from_velocity(0.2, 0.0, 0.0, 10.0)
    jm = JerkMPC(plan, H, horizon=0.8)
    x = np.zeros((2, 3))
    for k in range(round(seconds / DT)):
        u, _ = jm.solve(k * DT, x)
        x = jm.advance(x, u)
    assert np.max(np.abs(x[:, 0])) > 100.0  # diverged
    mpc = ISMPC(plan_from_velocity(0.2, 0.0, 0.0, 10.0), ETA, t_c=0.8, t_p=2.0, tail="anticipative")
    inside, worst = _walk(mpc, seconds)
    assert inside >= 0.999 and worst < 0.25


def test_jerk_mpc_with_a_long_horizon_keeps_the_zmp_inside_and_the_com_on_the_path() -> None:
    plan = plan_from_velocity(0.2, 0.0, 0.0, 10.0)
    jm = JerkMPC(plan, H, horizon=1.6, method="nnls")
    _, _, c_zmp = jerk_model(H, DT)
    x = np.zeros((2, 3))
    n = 600
    for k in range(n):
        u, status = jm.solve(k * DT, x)
        assert status == "solved", k
        x = jm.advance(x, u)
        assert zmp_inside(plan, FOOT, (k + 1) * DT, x @ c_zmp), k
    # 5 s of walking at 0.2 m/s after the initial second: the CoM is 1 m on, between the feet.
    assert x[0, 0] == pytest.approx(1.0, abs=0.05)
    assert abs(x[1, 0]) < 0.05


def test_jerk_mpc_rejects_a_turning_plan() -> None:
    with pytest.raises(ValueError, match="plan"):
        JerkMPC(plan_from_velocity(0.2, 0.0, 0.3, 4.0), H)


def test_preview_control_tracks_reference() -> None:
    plan = plan_from_velocity(0.2, 0.0, 0.0, 10.0)
    pc = PreviewController(H, DT)
    inside = 0
    for k in range(600):
        t = k * DT
        ref = region_centres(plan, support_phase(plan, t + DT * np.arange(pc.N)), FOOT)
        pc.step(ref)
        inside += zmp_inside(plan, FOOT, t, pc.zmp())
    assert inside / 600 > 0.95


def test_discretization_matches_lip() -> None:
    A, B = zmp_velocity_model(ETA, DT)
    x, zdot, h = np.array([0.01, 0.1, 0.0]), 0.3, 1e-5
    for _ in range(round(DT / h)):  # fine Euler integration of c̈ = η²(c − z), ż = const
        x = x + h * np.array([x[1], ETA**2 * (x[0] - x[2]), zdot])
    np.testing.assert_allclose(A @ np.array([0.01, 0.1, 0.0]) + B * zdot, x, atol=1e-5)


def test_planner_alternates_and_respects_limits() -> None:
    lim = KinematicLimits(length=(-0.1, 0.12))
    plan = plan_from_velocity(0.5, 0.0, 0.3, 5.0, limits=lim)
    assert plan.sides[0] != plan.sides[1] and not plan.violations()
    with pytest.raises(ValueError, match="poses"):
        plan_from_list([[0, -0.12, 0], [0, 0.12, 0], [0.5, -0.12, 0]], "right")


def test_stability_slack_plans_from_states_the_hard_constraint_cannot_hold() -> None:
    # 0.5 s into the initial double support, with the CoM 4 cm off to the right: the hard
    # stability constraint cannot be met inside the support regions, the soft one can.
    state = np.array([[0.0, 0.0, 0.0], [-0.04, -0.1, 0.0]])
    hard = ISMPC(plan_from_velocity(0.2, 0.0, 0.0, 4.0), ETA)
    soft = ISMPC(plan_from_velocity(0.2, 0.0, 0.0, 4.0), ETA, stability_slack=1e8)
    assert hard.solve(0.5, state).status != "solved"
    step = soft.solve(0.5, state)
    assert step.status == "solved"
    assert abs(step.stability_violation[1]) > 1e-3  # the violation is reported
    assert zmp_inside(soft.plan, FOOT, 0.5 + DT, step.zmp_plan[0])
    # From the nominal state the soft constraint is met.
    nominal = soft.solve(0.0, np.zeros((2, 3)))
    np.testing.assert_allclose(nominal.stability_violation, 0.0, atol=1e-4)


def _feasible(mpc: ISMPC, t: float, state: np.ndarray) -> bool:
    """Whether IS-MPC's QP at ``t`` from ``state`` is feasible, by Clarabel on that QP."""
    mpc.solve(t, state)
    qp = mpc.last_qp()
    ref = qpsolvers.solve_problem(
        qpsolvers.Problem(qp.P, qp.q, qp.G, qp.h, qp.A, qp.b), solver="clarabel"
    )
    return bool(ref.found)


@pytest.mark.filterwarnings("ignore:Clarabel.rs terminated")
@pytest.mark.parametrize("auto", [False, True])
@pytest.mark.parametrize(
    ("t", "kick"), [(0.5, (0.0, 0.3)), (2.33, (0.2, -0.4)), (3.61, (-0.3, 0.5))]
)
def test_reachable_fraction_is_the_edge_of_the_feasible_set(auto, t, kick) -> None:
    # From the LIP's own state at t, a CoM velocity kick the supports cannot absorb: the
    # QP is feasible just inside λ of the way and infeasible just beyond (exact test).
    plan = plan_from_velocity(0.2, 0.0, 0.15, 8.0)
    mpc = ISMPC(plan, ETA, auto_footsteps=auto)
    x = np.zeros((2, 3))
    for k in range(round(t / DT)):
        x = mpc.solve(k * DT, x).next_state
    target = x.copy()
    target[:, 1] += kick
    lam = mpc.reachable_fraction(t, x, target)
    assert 0.0 < lam < 1.0
    assert mpc.reachable_fraction(t, x, x + 0.9 * lam * (target - x)) == 1.0
    assert _feasible(mpc, t, x + 0.995 * lam * (target - x))
    assert not _feasible(mpc, t, x + 1.005 * lam * (target - x))
    shrunk = mpc.reachable_fraction(t, x, target, shrink=0.1)
    assert 0.0 < shrunk < lam
    with pytest.raises(ValueError, match="shrink"):
        mpc.reachable_fraction(t, x, target, shrink=1.0)
    with pytest.raises(ValueError, match="target"):
        mpc.reachable_fraction(t, x, target[:, :2])


def test_failed_tick_keeps_the_last_plan_shifted_to_now() -> None:
    # After an infeasible tick the plan is the last solution shifted to now, however often
    # that tick is re-solved (it was shifted once more by each failed attempt).
    mpc = ISMPC(plan_from_velocity(0.2, 0.0, 0.0, 4.0), ETA)
    x = np.zeros((2, 3))
    for k in range(50):
        last = mpc.solve(k * DT, x)
        x = last.next_state
    bad = np.array([[0.0, 0.0, 0.0], [-0.04, -0.1, 0.0]])
    shifted = np.vstack([last.zmp_plan[1:], last.zmp_plan[-1:]])
    for _ in range(2):
        step = mpc.solve(50 * DT, bad)
        assert step.status != "solved"
        np.testing.assert_array_equal(step.zmp_plan, shifted)
    assert mpc.solve(50 * DT, x).status == "solved"


def test_zmp_weight_centres_the_planned_zmp() -> None:
    def offset(weight: float) -> float:
        mpc = ISMPC(plan_from_velocity(0.2, 0.0, 0.0, 6.0), ETA, zmp_weight=weight)
        x, dev = np.zeros((2, 3)), []
        for k in range(300):
            step = mpc.solve(k * DT, x)
            x = step.next_state
            centre = region_centres(mpc.plan, support_phase(mpc.plan, [(k + 1) * DT]), FOOT)
            dev.append(np.linalg.norm(x[:, 2] - centre[0]))
        return float(np.mean(dev))

    assert offset(1000.0) < 0.7 * offset(0.0)
    with pytest.raises(ValueError, match="zmp_weight"):
        ISMPC(plan_from_velocity(0.2, 0.0, 0.0, 2.0), ETA, zmp_weight=-1.0)


def test_swing_is_smooth() -> None:
    start, goal, dur = [0, 0, 0], [0.2, 0, 0.1], 0.3
    for tau in (0.0, 1.0):
        _, vel, acc = swing_pose(start, goal, tau, dur)
        np.testing.assert_allclose(vel, 0.0, atol=1e-12)
        np.testing.assert_allclose(acc, 0.0, atol=1e-12)
    # The derivatives are those of the pose, by central differences in time.
    h = 1e-6
    for tau in (0.2, 0.5, 0.8):
        lo, vlo, _ = swing_pose(start, goal, tau - h / dur, dur)
        hi, vhi, _ = swing_pose(start, goal, tau + h / dur, dur)
        _, vel, acc = swing_pose(start, goal, tau, dur)
        np.testing.assert_allclose(vel, (hi - lo) / (2 * h), rtol=1e-6, atol=1e-8)
        np.testing.assert_allclose(acc, (vhi - vlo) / (2 * h), rtol=1e-5, atol=1e-6)


def test_bad_input_names_argument() -> None:
    plan = plan_from_velocity(0.2, 0.0, 0.0, 2.0)
    with pytest.raises(ValueError, match="tail"):
        ISMPC(plan, ETA, tail="bogus")
    with pytest.raises(ValueError, match="com_height"):
        eta_of(-1.0)
    assert min_preview_horizon(1.6, ETA, 0.5, 0.02) > 1.6


def test_zmp_inside_agrees_with_qhull(rng) -> None:
    from scipy.spatial import ConvexHull

    foot = FootGeometry()
    for _ in range(2000):
        poses = rng.uniform([-0.3, -0.3, -np.pi], [0.3, 0.3, np.pi], (2, 3))
        plan = FootstepPlan(poses, ["left", "right"], np.array([0.0, 1.0]), 0.6)
        corners = np.vstack([foot.corners(p) for p in poses])
        hull = ConvexHull(corners)
        z = rng.uniform(-0.4, 0.4, 2)
        expected = bool(np.all(hull.equations[:, :2] @ z + hull.equations[:, 2] <= 1e-9))
        # Initial double support: the hull of both feet.
        assert zmp_inside(plan, foot, 0.1, z) == expected
