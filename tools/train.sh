#!/usr/bin/env bash
# Trains the shipped models from scratch (or resumes), then exports them into models/ and writes models/REPORT.md.
# Four runs, two at a time, one torch thread each (each resumes from its checkpoint when it is there):
#   runs/ship       banks, RefineBank, TransitBank; then s3_full (1300 steps; it trains TB's read decoder) and s3_tb
#   runs/ship_side  s3_baseline (900 steps, superseded by ship_base2) and s3_rb, with runs/ship's banks
#   runs/ship_base2 s3_baseline, 700 steps          } after runs/ship: the 700-step predictors freeze far less on
#   runs/ship_full2 s3_full, 700 steps, read frozen } whole songs than the longer 3-step-rollout ones (models/NOTES.md)
# Export takes each predictor from the last run that finished it. Logs: train/runs/<name>/log.txt, runs/<name>.out.
# Usage: bash tools/train.sh
set -euo pipefail
cd "$(dirname "$0")/../train"
mkdir -p runs
PY=../.venv/bin/python
export OMP_NUM_THREADS=1
run() { $PY -m nonstop.train --config "configs/$1.json" --out "runs/$1" --no-export >> "runs/$1.out" 2>&1; }
run ship & a=$!
run ship_side & b=$!
wait $a
run ship_full2 & c=$!
run ship_base2 & d=$!
wait $b; wait $c; wait $d
$PY -m nonstop.export --run runs/ship --run runs/ship_side --run runs/ship_base2 --run runs/ship_full2 --out ../models
$PY -m nonstop.run_report --run runs/ship --run runs/ship_side --run runs/ship_base2 --run runs/ship_full2 --out ../models
