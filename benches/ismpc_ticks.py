"""Per-tick IS-MPC solve time on the LIP (no MuJoCo), with and without footstep variables.

The walking demo's gait QP, solved every control tick (δ = 10 ms) of a closed loop on the
exact LIP: the default course (0.2 m/s straight, 1 s initial double support, then 20 steps).
Reports, per QP method, the median and p99 of the QP solve's wall time per tick, the median
of the solver updates before it (with footstep variables the constraint matrix changes every
tick: ADMM refactors its KKT matrix, NNLS recomputes the norms of the rows that changed), and
the median and p99 of the whole tick (`ISMPC.solve`: one call into the compiled core, which
also assembles the QP and shifts the warm start).

    .venv/bin/python benches/ismpc_ticks.py [--seconds 11] [--methods admm,nnls,gpad]
        [--zmp-weight 1000]
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from ferroqp.gait import ISMPC, eta_of, plan_from_velocity


def run(method: str, auto: bool, seconds: float, zmp_weight: float) -> dict[str, float]:
    """One closed-loop walk; solve and whole-tick times in µs, and the QP size."""
    plan = plan_from_velocity(0.2, 0.0, 0.0, seconds + 4.0)
    mpc = ISMPC(plan, eta_of(0.64), auto_footsteps=auto, method=method, zmp_weight=zmp_weight)
    x = np.zeros((2, 3))
    solve, update, tick, failed = [], [], [], 0
    for k in range(round(seconds / mpc.delta)):
        t0 = time.perf_counter()
        step = mpc.solve(k * mpc.delta, x)
        tick.append((time.perf_counter() - t0) * 1e6)
        solve.append(step.solve_time_us)
        update.append(step.update_time_us)
        failed += step.status not in ("solved", "solved_inaccurate")
        x = step.next_state
    s, u, w = np.array(solve), np.array(update), np.array(tick)
    return {
        "n": 2 * mpc.C + 2 * mpc.M,
        "rows": 2 * mpc.C + 2 + 2 * mpc.M,  # ZMP boxes, stability, kinematic limits
        "median": float(np.median(s)),
        "p99": float(np.percentile(s, 99)),
        "update": float(np.median(u)),
        "both": float(np.median(s + u)),
        "tick": float(np.median(w)),
        "tick_p99": float(np.percentile(w, 99)),
        "unsolved": failed,
        "ticks": len(s),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=11.0)
    ap.add_argument("--methods", default="admm,nnls,gpad")
    ap.add_argument(
        "--zmp-weight",
        type=float,
        default=1000.0,
        help="IS-MPC's zmp_weight; 1000 is the walk's (CENTRING_WEIGHT in ferroqp.gait.closed_loop)",
    )
    args = ap.parse_args()
    print(
        "| QP | method | n | rows | solve median µs | solve p99 µs | update median µs "
        "| update + solve median µs | tick median / p99 µs | unsolved |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|")
    for auto in (False, True):
        for method in args.methods.split(","):
            r = run(method, auto, args.seconds, args.zmp_weight)
            name = "footsteps as variables" if auto else "fixed footsteps"
            print(
                f"| {name} | {method} | {r['n']} | {r['rows']} | {r['median']:.0f} | "
                f"{r['p99']:.0f} | {r['update']:.0f} | {r['both']:.0f} | "
                f"{r['tick']:.0f} / {r['tick_p99']:.0f} | "
                f"{r['unsolved']}/{r['ticks']} |",
                flush=True,
            )


if __name__ == "__main__":
    main()
