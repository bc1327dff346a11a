#!/usr/bin/env python3
"""Per-family breakdown of a ``ferroqp bench`` run on the generated MPC problems.

Usage (from the repository root)::

    .venv/bin/python benches/suite_by_family.py bench-out/mpc-high/results.csv

The harness's report aggregates over the whole folder; this groups its ``results.csv`` by
family (the problem name without its size and snapshot suffix) and prints, per family and
solver, the number of successful solves and their median runtime, as a Markdown table.
"""

from __future__ import annotations

import argparse
import re
import statistics
from collections import defaultdict

from ferroqp.bench.runner import read_csv

# lip_ismpc_N16_dt0.0625_t000, ismpc_auto_C50_dt0.02_t041, random_nx4_nu2_N20_t000, ...
_SUFFIX = re.compile(r"_(?:N|C|nx)\d.*$")


def family(problem: str) -> str:
    """The family a generated problem belongs to."""
    return _SUFFIX.sub("", problem)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("csv", help="results.csv of a ferroqp bench run")
    args = parser.parse_args()
    results = read_csv(args.csv)
    solvers = list(dict.fromkeys(r.solver for r in results))
    families = list(dict.fromkeys(family(r.problem) for r in results))
    runs = defaultdict(list)
    for r in results:
        runs[family(r.problem), r.solver].append(r)
    print("| family | problems | " + " | ".join(solvers) + " |")
    print("|---|---|" + "---|" * len(solvers))
    for f in families:
        cells = []
        for s in solvers:
            times = [r.runtime_s for r in runs[f, s] if r.success]
            cells.append(f"{len(times)} · {statistics.median(times) * 1e3:.2g}" if times else "0")
        print(f"| {f} | {len(runs[f, solvers[0]])} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
