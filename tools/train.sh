#!/usr/bin/env bash
# Trains the shipped models from scratch (or resumes), then exports them into models/ and writes models/REPORT.md.
# Two processes, one torch thread each: runs/ship trains the banks, RefineBank and TransitBank, then the full and tb
# predictors; runs/ship_side trains the baseline predictor at once and the rb predictor once runs/ship has its banks.
# Logs: train/runs/<name>/log.txt (and runs/<name>.out). Usage: bash tools/train.sh
set -euo pipefail
cd "$(dirname "$0")/../train"
mkdir -p runs
PY=../.venv/bin/python
export OMP_NUM_THREADS=1
$PY -m nonstop.train --config configs/ship.json --out runs/ship --no-export >> runs/ship.out 2>&1 &
main=$!
$PY -m nonstop.train --config configs/ship_side.json --out runs/ship_side --no-export >> runs/ship_side.out 2>&1 &
side=$!
wait $main
wait $side
$PY -m nonstop.export --run runs/ship --run runs/ship_side --out ../models
$PY -m nonstop.run_report --run runs/ship --run runs/ship_side --out ../models
