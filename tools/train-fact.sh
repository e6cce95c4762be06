#!/usr/bin/env bash
# Trains the paper's regressing predictor (FACT-style: modes 0, no noise input; L2 on the motion with the velocity and
# acceleration terms, on its own rollouts) in the four variants of the paper's ablation, on train/split.json, with the
# beat-time run's banks, RefineBank and TransitBank (runs/banks, `npm run train:beat` stages 1-2). Two runs side by
# side, one torch thread each; each resumes from its checkpoint when it is there:
#   runs/fact       s3_full (FACT+RB+TB; it also trains TB's read decoder), then s3_tb (FACT+TB)
#   runs/fact_side  s3_baseline (FACT), then s3_rb (FACT+RB)
# Logs: train/runs/<name>/log.txt, runs/<name>.out. Nothing is exported into models/.
# Usage: bash tools/train-fact.sh
set -euo pipefail
cd "$(dirname "$0")/../train"
mkdir -p runs
PY=../.venv/bin/python
export OMP_NUM_THREADS=1
test -f runs/banks/ckpt.pt || { echo "runs/banks/ckpt.pt missing: run npm run train:beat first (its stages 1-2)" >&2; exit 1; }
run() { nice -n 10 $PY -m nonstop.train.train --config "configs/$1.json" --out "runs/$1" --no-export >> "runs/$1.out" 2>&1; }
run fact & a=$!
run fact_side & b=$!
wait $a; wait $b
