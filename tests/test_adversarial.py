"""The adversarial battery at CI size: every method, dense and sparse, three tolerances.

Each answer is judged by ``adversarial.judge`` on the unscaled data, independently of
ferroqp: ``solved`` within the tolerances, ``solved_inaccurate`` within 10x, no
``primal_infeasible`` where a point meets every row within the tolerance, no
``dual_infeasible`` on a problem bounded below, no answer on a known infeasible problem, no
exception (every generated problem is valid input). The full-size run is
``benches/reliability/adversarial.py``.
"""

from __future__ import annotations

import adversarial as adv
import ferroqp
import numpy as np
import pytest

METHODS = ("auto", *ferroqp.METHODS)
KINDS = ("dense", "sparse")
#: Seeds per family at CI size: small problems (n ≤ 12) and a few of up to 60 variables.
SMALL_SEEDS = range(30)
LARGE_SEEDS = range(1000, 1004)


def _violations(family: str, method: str, kind: str) -> list[str]:
    found = []
    cases = [adv.make_case(family, s) for s in SMALL_SEEDS]
    cases += [adv.make_case(family, s, large=True) for s in LARGE_SEEDS]
    for case in cases:
        for tol in adv.TOLERANCES:
            out = adv.run(case, method, kind == "sparse", tol)
            if out.violation is not None:
                found.append(f"{case.name} (n={case.n}) {tol}: {out.violation}")
    return found


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("family", list(adv.FAMILIES))
def test_every_answer_keeps_the_status_rule(family, method, kind):
    found = _violations(family, method, kind)
    assert not found, f"{len(found)} violations ({method}, {kind}):\n" + "\n".join(found)


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("method", ferroqp.METHODS)
def test_rows_one_ulp_wide_or_crossing_by_one_ulp_are_solved(method, kind):
    found = []
    for seed in SMALL_SEEDS:
        for direction in (-1.0, 1.0):
            case = adv.ulp_rows(seed, direction=direction)
            for tol in adv.TOLERANCES:
                out = adv.run_canonical(case, method, kind == "sparse", tol)
                if out.violation is not None:
                    found.append(f"{case.name} {tol}: {out.violation}")
    assert not found, f"{len(found)} violations ({method}, {kind}):\n" + "\n".join(found)


# ----------------------------------------------------------------------------
# The battery's own instruments: the generator's claims and the checker
# ----------------------------------------------------------------------------

_VERDICT = {
    "Solved": adv.OPTIMAL,
    "AlmostSolved": adv.OPTIMAL,
    "PrimalInfeasible": adv.PRIMAL_INFEASIBLE,
    "AlmostPrimalInfeasible": adv.PRIMAL_INFEASIBLE,
    "DualInfeasible": adv.DUAL_INFEASIBLE,
    "AlmostDualInfeasible": adv.DUAL_INFEASIBLE,
}


@pytest.mark.parametrize("family", list(adv.FAMILIES))
def test_generator_claims_agree_with_the_clarabel_reference(family):
    """What each case is known to be (optimal, primal or dual infeasible) is what Clarabel
    at tight tolerances finds; Clarabel may give no verdict (InsufficientProgress) on a few
    badly scaled cases, never the opposite one."""
    verdicts = []
    for seed in range(10):
        case = adv.make_case(family, seed)
        ref = adv.clarabel_reference(case)
        verdict = _VERDICT.get(ref.status)
        assert verdict in (None, case.expect), f"{case.name}: expected {case.expect}, {ref.status}"
        verdicts.append(verdict)
        if case.x_feasible is not None:
            c = adv.primal_check(case, case.x_feasible, 1e-12, 0.0)
            assert c.prim_ratio() <= 1.0, f"{case.name}: its feasible point violates: {c}"
    assert sum(v is not None for v in verdicts) >= 9


@pytest.mark.parametrize(
    "family", ["duplicate_rows", "redundant_equalities", "rank_deficient", "thin_slab"]
)
def test_checker_accepts_the_reference_answer(family):
    """Clarabel's tight answer passes the rule at 1e-6 (the checker's signs and terms agree
    with an independent solver)."""
    for seed in range(5):
        case = adv.make_case(family, seed)
        ref = adv.clarabel_reference(case)
        assert ref.status == "Solved", f"{case.name}: {ref.status}"
        c = adv.check(case, ref.x, ref.z, ref.y, ref.z_box, 1e-6, 1e-6)
        assert c.passes(), f"{case.name}: {c}"


def test_checker_rejects_wrong_answers():
    """Each part of the rule can fail on its own: a shifted x (primal), flipped multipliers
    (dual sign), and multipliers on two opposite slack rows that cancel in stationarity (gap)."""
    case = adv.make_case("duplicate_rows", 3)
    ref = adv.clarabel_reference(case)
    tol = (1e-6, 1e-6)
    assert adv.check(case, ref.x, ref.z, ref.y, ref.z_box, *tol).passes()
    assert adv.check(case, ref.x + 0.1, ref.z, ref.y, ref.z_box, *tol).prim_ratio() > 1.0
    flipped = adv.check(case, ref.x, -ref.z - 1.0, ref.y, ref.z_box, *tol)
    assert flipped.dual > flipped.eps_dual
    # min x²/2 s.t. -1 <= x <= 1 (as two G rows): x = 0 with z = (1, 1) is stationary and
    # feasible, but its gap is 2.
    slab = adv.Case("hand", 0, np.eye(1), np.zeros(1), np.array([[1.0], [-1.0]]), np.ones(2))
    wrong = adv.check(slab, np.zeros(1), np.ones(2), None, None, *tol)
    assert wrong.prim == 0.0 and wrong.dual == 0.0 and wrong.gap == 2.0 and not wrong.passes()
    assert adv.check(slab, np.zeros(1), np.zeros(2), None, None, *tol).passes()


def test_judge_flags_the_three_kinds_of_wrong_status():
    zero = adv.make_case("zero_rows", 0)
    assert adv.judge(zero, "primal_infeasible", None, None, None, None, adv.TOLERANCES["tight"])
    infeasible = adv.make_case("primal_infeasible", 0)
    assert (
        adv.judge(infeasible, "primal_infeasible", None, None, None, None, adv.TOLERANCES["tight"])
        is None
    )
    assert adv.judge(
        infeasible, "solved", np.zeros(infeasible.n), None, None, None, adv.TOLERANCES["default"]
    )
    bounded = adv.make_case("rank_deficient", 0)
    assert adv.judge(bounded, "dual_infeasible", None, None, None, None, adv.TOLERANCES["default"])


#: Problems the full-size battery found answered wrongly, kept as regressions (family, seed).
FOUND_BY_THE_FULL_BATTERY = [
    # P has a curvature of 0.4 along a column scaled by 1e-4, which looks like 4e-9 and
    # passed ‖P dx‖ ≤ eps as a direction of unbounded descent for every method.
    ("mixed_scale", 182),
    # Columns scaled by 1e-4 put feasible points at 1e4: a Farkas certificate whose
    # ‖Aᵀy‖ passed eps_prim_inf was taken with no allowance for rᵀx at that size.
    ("mixed_scale", 237),
    ("mixed_scale", 556),
    ("mixed_scale", 360),
    # A certificate's residual r = Aᵀy + y_box was bounded by |r_j| times the largest bound
    # of boxed variables only: a variable bounded below at -2.3e4 with r_j > 0 lowers rᵀx by
    # more than the support (192), and unboxed columns got no allowance at all (188, 270,
    # 346, 717: residuals a third of the column's own terms, at feasible points of 1e4).
    ("mixed_scale", 188),
    ("mixed_scale", 192),
    ("mixed_scale", 270),
    ("mixed_scale", 346),
    ("mixed_scale", 717),
    # Curvature 1.1e-8 along a column 1e16 times smaller than another put the minimum at
    # 3.6e4, past a reach of 1e4 from NNLS's early iterate: a false unbounded direction.
    ("mixed_scale", 617),
]


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize(("family", "seed"), FOUND_BY_THE_FULL_BATTERY)
def test_answers_the_full_battery_found_wrong(family, seed, method, kind):
    case = adv.make_case(family, seed)
    found = [
        f"{tol}: {out.violation}"
        for tol in adv.TOLERANCES
        if (out := adv.run(case, method, kind == "sparse", tol)).violation is not None
    ]
    assert not found, found
