#!/usr/bin/env python3
"""The gait layer's IS-MPC QPs given to ferroqp dense (as ``ferroqp bench`` does) and as CSC.

Usage (from the repository root, after ``ferroqp bench generate --out bench-out/mpc-problems``)::

    .venv/bin/python benches/ismpc_sparse_input.py

The generated ``.npz`` files store dense matrices, so the harness hands them to ferroqp (which
takes both formats) dense, and to the sparse-only Clarabel as CSC. This times the same
T_c = 1.6 s snapshots both ways through ``qpsolvers.solve_problem`` at high accuracy (best
of 5), to show how much of the gap to Clarabel in the suite table is the input format.
"""

from __future__ import annotations

import argparse
import time
import warnings
from pathlib import Path

import ferroqp  # noqa: F401  (registers the ferroqp backends in qpsolvers)
import qpsolvers
from ferroqp.bench.problems import load_problem, to_sparse
from ferroqp.bench.settings import TOLERANCES, solver_settings

PROBLEMS = ("ismpc_fixed_C160_dt0.01_t083", "ismpc_auto_C160_dt0.01_t083")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--problems", default="bench-out/mpc-problems", help="generated folder")
    parser.add_argument("--reps", type=int, default=5, help="timings per cell (best is kept)")
    args = parser.parse_args()
    warnings.simplefilter("ignore")  # qpsolvers' conversion warnings
    print("| problem | solver | input | best time [ms] | optimal at 1e-9 |")
    print("|---|---|---|---|---|")
    for name in PROBLEMS:
        dense = load_problem(Path(args.problems) / f"{name}.npz").problem
        sparse = to_sparse(dense)
        for solver, form, problem in (
            ("ferroqp_admm", "dense", dense),
            ("ferroqp_admm", "CSC", sparse),
            ("ferroqp_nnls", "dense", dense),
            ("clarabel", "CSC", sparse),
        ):
            settings = solver_settings(solver, "high", 10.0)
            times = []
            for _ in range(args.reps):
                start = time.perf_counter()
                solution = qpsolvers.solve_problem(problem, solver, **settings)
                times.append(time.perf_counter() - start)
            ok = solution.is_optimal(TOLERANCES["high"])
            print(f"| {name} | {solver} | {form} | {min(times) * 1e3:.1f} | {ok} |")


if __name__ == "__main__":
    main()
