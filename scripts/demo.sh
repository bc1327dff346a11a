#!/usr/bin/env bash
# The main job on its defaults: the MuJoCo Unitree G1 walks 20 s straight at 0.2 m/s with
# IS-MPC and the inverse-dynamics tracker; metrics are printed, plots and JSON go to walk-out/.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh sim
.venv/bin/ferroqp walk --out walk-out --json walk-out/metrics.json "$@"
