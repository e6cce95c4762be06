#!/usr/bin/env bash
# Trains the shipped models from scratch (or resumes), then exports them into models/ and writes models/REPORT.md.
# Two runs side by side, one torch thread each (each resumes from its checkpoint when it is there):
#   runs/ship       banks, RefineBank, TransitBank; then s3_full (it trains TB's read decoder) and s3_tb
#   runs/ship_side  s3_baseline at once, then s3_rb with runs/ship's banks (it waits for them: "banks_from")
# Logs: train/runs/<name>/log.txt, runs/<name>.out.
# Usage: bash tools/train.sh
set -euo pipefail
cd "$(dirname "$0")/../train"
mkdir -p runs
PY=../.venv/bin/python
export OMP_NUM_THREADS=1
run() { $PY -m nonstop.train.train --config "configs/$1.json" --out "runs/$1" --no-export >> "runs/$1.out" 2>&1; }
run ship & a=$!
run ship_side & b=$!
wait $a; wait $b
$PY -m nonstop.ship.export --run runs/ship --run runs/ship_side --out ../models
$PY -m nonstop.eval.run_report --run runs/ship --run runs/ship_side --out ../models
