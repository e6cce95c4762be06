#!/usr/bin/env bash
# Trains the beat-time dance (models 0.8.0's app variant) on train/split.json's training list and exports it into
# models/ beside the 0.7.0 predictors: the banks, RefineBank and TransitBank (stages 1-2, configs/banks.json, about
# 20 min on the 2-core box), then the chooser over the units (nonstop.beat.chooser, about 75 s), its bar-pulse and
# bar-echo weights chosen on the validation songs (--tune-pulse, --tune-echo, under 30 s each), then the export
# (models/beat/, chooser.onnx, units.bin, the manifest's "beat_time") and models/BEAT_TIME.md.
# Each step resumes or redoes only its own run. Logs: train/runs/banks/log.txt, train/runs/beat/log.txt.
# Usage: bash tools/train-beat.sh
set -euo pipefail
cd "$(dirname "$0")/../train"
mkdir -p runs
PY=../.venv/bin/python
export OMP_NUM_THREADS=1
$PY -m nonstop.train.train --config configs/banks.json --out runs/banks --no-export >> runs/banks.out 2>&1
$PY -m nonstop.beat.chooser --banks runs/banks --models ../models
$PY -m nonstop.beat.chooser --data ../data --shared ../../shared/data --models ../models --out runs/beat
$PY -m nonstop.beat.chooser --tune-pulse --out runs/beat --models ../models
$PY -m nonstop.beat.chooser --tune-echo --out runs/beat --models ../models
$PY -m nonstop.beat.chooser --export --out runs/beat --models ../models --version 0.8.3
