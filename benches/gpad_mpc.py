#!/usr/bin/env python3
"""GPAD against DAQP, quadprog, OSQP and Clarabel on the MPC families (benches/mpc_families.py).

Median time per solve over a receding-horizon sequence, eps 1e-6, through qpsolvers (cold:
every QP solved from scratch). ferroqp is also timed warm through its own API (one Solver,
update(q, bounds) then solve, warm-started from the previous solve), and with each
``gpad_form`` / ``gpad_precondition`` choice to back the defaults.

    .venv/bin/python benches/gpad_mpc.py --steps 30 [--families lip_ismpc afti16]
"""

from __future__ import annotations

import argparse
import statistics
import time
import warnings

import ferroqp
import qpsolvers
from mpc_families import standard_families

EPS = 1e-6
PEERS = {
    "ferroqp_gpad": {"eps_abs": EPS, "eps_rel": 0.0, "max_iter": 200_000},
    "daqp": {},
    "quadprog": {},
    "osqp": {"eps_abs": EPS, "eps_rel": 0.0, "polish": True},
    "clarabel": {"tol_gap_abs": EPS, "tol_gap_rel": EPS, "tol_feas": EPS},
}


def timed(fn):
    t = time.perf_counter()
    out = fn()
    return time.perf_counter() - t, out


def cold(qps, solver, opts):
    times = []
    for qp in qps:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            dt, _ = timed(
                lambda qp=qp: qpsolvers.solve_qp(*qp.problem().unpack(), solver=solver, **opts)
            )
        times.append(dt)
    return statistics.median(times)


def gpad_warm(qps, **settings):
    """One Solver over the sequence: update the vectors, solve warm."""
    from ferroqp._convert import from_qpsolvers_form

    first = from_qpsolvers_form(*qps[0].problem().unpack()[:8])
    solver = ferroqp.Solver(
        first.P,
        first.q,
        first.A,
        first.l,
        first.u,
        first.lb,
        first.ub,
        method="gpad",
        eps_abs=EPS,
        eps_rel=0.0,
        max_iter=200_000,
        **settings,
    )
    times, iters = [], []
    for qp in qps:
        c = from_qpsolvers_form(*qp.problem().unpack()[:8])
        dt, res = timed(
            lambda c=c: (solver.update(q=c.q, l=c.l, u=c.u, lb=c.lb, ub=c.ub), solver.solve())[1]
        )
        times.append(dt)
        iters.append(res.iterations)
    return statistics.median(times), statistics.median(iters)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--steps", type=int, default=30)
    ap.add_argument("--families", nargs="+", help="family names to run (default: all)")
    args = ap.parse_args()
    print(
        "| family | n | m | "
        + " | ".join(PEERS)
        + " | gpad warm (iters) | osqp/gpad | form 1/2/3 warm | no precond warm |"
    )
    print("|" + "---|" * (len(PEERS) + 7))
    for name, members in standard_families().items():
        if args.families and name not in args.families:
            continue
        for fam in members:

            def solve(qp):
                return qpsolvers.solve_qp(*qp.problem().unpack(), solver="daqp")

            qps = fam.sequence(args.steps, solve)
            m = 0 if qps[0].G is None else qps[0].G.shape[0]
            m += 0 if qps[0].A is None else qps[0].A.shape[0]
            t = {s: cold(qps, s, o) for s, o in PEERS.items()}
            tw, it = gpad_warm(qps)
            forms = [gpad_warm(qps, gpad_form=k)[0] for k in (1, 2, 3)]
            nop = gpad_warm(qps, gpad_precondition=False)[0]
            us = lambda v: f"{1e6 * v:.0f}"
            print(
                f"| {name} | {fam.n} | {m} | "
                + " | ".join(us(t[s]) for s in PEERS)
                + f" | {us(tw)} ({it:.0f}) | {t['osqp'] / tw:.1f} | "
                + "/".join(us(v) for v in forms)
                + f" | {us(nop)} |",
                flush=True,
            )


if __name__ == "__main__":
    main()
