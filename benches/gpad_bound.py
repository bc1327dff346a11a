#!/usr/bin/env python3
"""GPAD's a-priori ``iteration_bound(1e-6)`` against the observed iterations of a cold solve.

On every ``--every``-th QP of each family's receding-horizon sequence (benches/mpc_families.py,
plan by DAQP, as in gpad_mpc.py): the bound (with the phase-1 Slater-point search its first
call runs), the time that call takes, and the iterations of the solve that follows.

    .venv/bin/python benches/gpad_bound.py --steps 20 --every 5 [--families lip_ismpc]
"""

from __future__ import annotations

import argparse
import time

import ferroqp
from ferroqp._convert import from_qpsolvers_form
from gpad_mpc import daqp_sequences

EPS = 1e-6


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--steps", type=int, default=20)
    ap.add_argument("--every", type=int, default=5)
    ap.add_argument("--families", nargs="+", help="family names to run (default: all)")
    args = ap.parse_args()
    print(
        "| family | n | QPs | bound found | max observed | min bound | max bound | bound call ms |"
    )
    print("|---|---|---|---|---|---|---|---|")
    for name, fam, seq in daqp_sequences(args.families, args.steps):
        qps = seq[:: args.every]
        bounds, observed, ms = [], [], []
        for qp in qps:
            c = from_qpsolvers_form(*qp.problem().unpack()[:8])
            s = ferroqp.Solver(
                c.P, c.q, c.A, c.l, c.u, c.lb, c.ub, method="gpad", eps_abs=EPS,
                eps_rel=0.0, max_iter=10**7, warm_start=False,
            )  # fmt: skip
            t = time.perf_counter()
            b = s.iteration_bound(EPS)
            ms.append(1e3 * (time.perf_counter() - t))
            res = s.solve()
            if b is not None and res.iterations > b:
                raise AssertionError(f"{name} n={fam.n}: {res.iterations} > bound {b}")
            bounds.append(b)
            observed.append(res.iterations)
        found = [b for b in bounds if b is not None]
        lo = f"{min(found):.2g}" if found else "—"
        hi = f"{max(found):.2g}" if found else "—"
        print(
            f"| {name} | {fam.n} | {len(qps)} | {len(found)} | {max(observed)} | {lo} | {hi}"
            f" | {min(ms):.1f}–{max(ms):.1f} |",
            flush=True,
        )


if __name__ == "__main__":
    main()
