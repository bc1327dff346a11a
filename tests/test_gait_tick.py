"""The compiled IS-MPC tick against its pure-Python predecessor (tests/ismpc_reference.py):
the same QP data to rounding and the same solutions to 1e-9 over whole walks on the LIP,
for every option the tick writes (footstep variables, turning, tails, slack, walk-to goal,
obstacle half-planes, ZMP disturbance)."""

from __future__ import annotations

import numpy as np
import pytest
from ferroqp.gait import ISMPC, eta_of, plan_from_velocity, support_phase
from ismpc_reference import ReferenceISMPC
from ismpc_reference import support_phase as reference_support_phase

ETA = eta_of(0.66)
DT = 0.01
SOLUTION_TOL = 1e-9
QP_CHECK_EVERY = 25
"""Ticks between two comparisons of the whole QP (dense, so not every tick)."""


def _dense(p) -> tuple[np.ndarray, ...]:
    return tuple(
        m.toarray() if hasattr(m, "toarray") else np.asarray(m)
        for m in (p.P, p.q, p.G, p.h, p.A, p.b)
    )


def _compare_walk(seconds: float, plan_args: tuple, task=None, **options) -> int:
    """Walks both generators on the exact LIP, each from its own state; returns the ticks."""
    plans = [plan_from_velocity(*plan_args), plan_from_velocity(*plan_args)]
    new, old = ISMPC(plans[0], ETA, **options), ReferenceISMPC(plans[1], ETA, **options)
    states = [np.zeros((2, 3)), np.zeros((2, 3))]
    ticks = round(seconds / DT)
    for k in range(ticks):
        t = k * DT
        kwargs = task(t, new) if task else {}
        a = new.solve(t, states[0], **kwargs)
        b = old.solve(t, states[1], **kwargs)
        assert a.status == b.status == "solved", (k, a.status, b.status)
        np.testing.assert_allclose(a.zmp_plan, b.zmp_plan, atol=SOLUTION_TOL, err_msg=f"tick {k}")
        np.testing.assert_allclose(a.next_state, b.next_state, atol=SOLUTION_TOL)
        np.testing.assert_allclose(a.stability_violation, b.stability_violation, atol=SOLUTION_TOL)
        np.testing.assert_allclose(plans[0].poses, plans[1].poses, atol=SOLUTION_TOL)
        np.testing.assert_allclose(new.candidates, old.candidates, atol=SOLUTION_TOL)
        if k % QP_CHECK_EVERY == 0:
            for x, y in zip(_dense(new.last_qp()), _dense(old.last_qp())):
                np.testing.assert_allclose(x, y, rtol=1e-12, atol=1e-9, err_msg=f"tick {k}")
        states = [a.next_state, b.next_state]
    return ticks


@pytest.mark.parametrize(
    ("auto", "method"), [(False, "nnls"), (False, "admm"), (True, "admm"), (True, "nnls")]
)
def test_the_default_course_gives_the_same_solutions_for_20_s(auto, method):
    # The walking demo's gait: 0.2 m/s straight, with the closed loop's centring weight.
    assert _compare_walk(20.0, (0.2, 0.0, 0.0, 24.0), auto_footsteps=auto, method=method,
                         zmp_weight=1000.0) == 2000  # fmt: skip


@pytest.mark.parametrize("tail", ["truncated", "periodic", "anticipative"])
def test_turning_with_footstep_variables_gives_the_same_solutions(tail):
    _compare_walk(4.0, (0.15, 0.0, 0.25, 8.0), auto_footsteps=True, tail=tail, method="nnls")


def test_slack_goal_half_planes_and_disturbance_give_the_same_solutions():
    wall = (np.array([-1.0, 0.0]), -0.9)
    rng = np.random.default_rng(3)
    swing = 1e-3 * rng.standard_normal((160, 2))

    def task(t, mpc):
        return {"goal": np.array([1.5, 0.1]), "half_planes": [wall], "zmp_disturbance": swing,
                "footstep_offset": np.array([0.004, -0.002]) if t > 2.0 else None}  # fmt: skip

    _compare_walk(4.0, (0.2, 0.0, 0.0, 10.0), task, auto_footsteps=True, half_planes=1,
                  goal_weight=10.0, stability_slack=1e6, method="nnls")  # fmt: skip


def test_feasibility_and_com_prediction_agree_with_the_reference(rng):
    for auto in (False, True):
        plans = [plan_from_velocity(0.2, 0.05, 0.1, 6.0) for _ in range(2)]
        new = ISMPC(plans[0], ETA, auto_footsteps=auto, method="nnls")
        old = ReferenceISMPC(plans[1], ETA, auto_footsteps=auto, method="nnls")
        x = np.zeros((2, 3))
        for k in range(150):
            step = new.solve(k * DT, x)
            old.solve(k * DT, x)
            x = step.next_state
            if k % 10:
                continue
            target = x + 0.05 * rng.standard_normal((2, 3))
            dist = 1e-3 * rng.standard_normal((new.C, 2))
            for shrink, d in ((0.0, None), (0.1, dist)):
                lam = new.reachable_fraction(k * DT, x, target, shrink, d)
                assert lam == pytest.approx(
                    old.reachable_fraction(k * DT, x, target, shrink, d), abs=1e-12
                )
            z = step.zmp_plan + 1e-3 * rng.standard_normal(step.zmp_plan.shape)
            np.testing.assert_allclose(new.com_prediction(k * DT, x, z), old.com_prediction(k * DT, x, z),
                                       atol=1e-12)  # fmt: skip


def test_support_phase_matches_the_numpy_timeline(rng):
    plan = plan_from_velocity(0.3, 0.1, 0.4, 8.0)
    times = np.concatenate([rng.uniform(-0.1, plan.end() + 1.0, 500), plan.starts])
    new, old = support_phase(plan, times), reference_support_phase(plan, times)
    for field in ("a", "b", "s", "theta", "single"):
        np.testing.assert_allclose(
            getattr(new, field), getattr(old, field), atol=1e-15, err_msg=field
        )


def test_tick_arguments_are_checked_by_name():
    mpc = ISMPC(plan_from_velocity(0.2, 0.0, 0.0, 4.0), ETA, auto_footsteps=True)
    with pytest.raises(ValueError, match="state"):
        mpc.solve(0.0, np.zeros((3, 2)))
    with pytest.raises(ValueError, match="state"):
        mpc.solve(0.0, np.full((2, 3), np.nan))
    with pytest.raises(ValueError, match="footstep_offset"):
        mpc.solve(0.0, np.zeros((2, 3)), [0.0, np.inf])
    with pytest.raises(ValueError, match="zmp_disturbance"):
        mpc.solve(0.0, np.zeros((2, 3)), zmp_disturbance=np.zeros((3, 2)))
    with pytest.raises(ValueError, match="half_planes"):
        mpc.solve(0.0, np.zeros((2, 3)), half_planes=[(np.array([1.0, 0.0]), 0.0)])
