#!/usr/bin/env python3
"""Where the time of one small ``ferroqp.solve_qp(..., solver="nnls")`` call goes.

Usage (from the repository root)::

    .venv/bin/python benches/nnls_stages.py
    .venv/bin/python benches/nnls_stages.py --families afti16,lip_jerk --reps 1000

For each instance (the sixth QP of a receding-horizon sequence of
``mpc_families.standard_families()``), the median over ``--reps`` calls of: the whole
``solve_qp``; DAQP's direct ``daqp.solve`` on the same QP; ``CoreSolver.dense_qp`` alone
(argument extraction, validation, copies and the NNLS setup, whose own ``setup_time`` is
shown in brackets); ``dense_qp`` followed by ``solve()`` (the difference is the solve with
its result dict, ``solve_time`` in brackets); and the glue, ``solve_qp`` minus both. To
compare two builds in one sitting, run this script alternately with each build first on
``PYTHONPATH``.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
if str(HERE) not in sys.path:
    sys.path.insert(0, str(HERE))

import daqp
import ferroqp
import mpc_families
import nnls_mpc
from ferroqp._core import CoreSolver

PICK = {
    "afti16": 10,
    "lip_jerk": 16,
    "double_integrator": 10,
    "balance": 50,
    "random": 20,
    "lip_ismpc": 16,
}
EXTRA = [("lip_jerk", 50), ("double_integrator", 30)]


def median_us(fn, reps: int) -> float:
    ts = []
    for _ in range(reps):
        t = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t)
    return 1e6 * float(np.median(ts))


def stage_row(label: str, mpc, reps: int) -> str:
    """The table row of one instance (see the module docstring)."""
    tight = nnls_mpc.TIGHT

    def drive(qp):
        return ferroqp.solve_qp(qp.P, qp.q, qp.G, qp.h, qp.A, qp.b, qp.lb, qp.ub, **tight)

    qp = mpc.sequence(6, drive)[5]
    qp_args = (qp.P, qp.q, qp.G, qp.h, qp.A, qp.b, qp.lb, qp.ub)
    A, bu, bl, sense = nnls_mpc.daqp_data(qp)
    st = {**tight, "verbose": False}

    def make():
        return CoreSolver.dense_qp("nnls", *qp_args, st)

    t_all = median_us(lambda: ferroqp.solve_qp(*qp_args, solver="nnls", **tight), reps)
    t_daqp = median_us(
        lambda: daqp.solve(qp.P, qp.q, A, bu, bl, sense, primal_tol=nnls_mpc.TOL), reps
    )
    t_core = median_us(make, reps)
    t_both = median_us(lambda: make().solve(), reps)
    raws = [make().solve() for _ in range(reps)]
    setup = 1e6 * float(np.median([r.setup_time for r in raws]))
    solve = 1e6 * float(np.median([r.solve_time for r in raws]))
    return (
        f"| {label} | {qp.q.shape[0]} | {t_all:.1f} µs | "
        f"{t_daqp:.1f} µs | {t_all - t_both:.1f} | {t_core:.1f} ({setup:.1f}) | "
        f"{t_both - t_core:.1f} ({solve:.1f}) | {raws[0].iterations} |"
    )


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--families", default="", help="comma-separated subset")
    ap.add_argument("--reps", type=int, default=600)
    args = ap.parse_args(argv)
    picks = [*PICK.items(), *EXTRA]
    if args.families:
        keep = set(args.families.split(","))
        picks = [p for p in picks if p[0] in keep]
    fams = mpc_families.standard_families()
    print(f"# ferroqp from {Path(ferroqp.__file__).parent}")
    print(
        "| instance | n | solve_qp | daqp | glue | dense_qp (setup) | solve() (solve_time) "
        "| changes |"
    )
    print("|---|---|---|---|---|---|---|---|")
    for fam, horizon in picks:
        mpc = next(m for m in fams[fam] if m.horizon == horizon)
        print(stage_row(f"{fam} N={horizon}", mpc, args.reps), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
