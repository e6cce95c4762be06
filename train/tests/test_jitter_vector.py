"""Jitter (spec/motion.json "jitter") and the shared vector spec/vectors/jitter.json: the vector is what
nonstop.ship.jitter_vector writes and what quality.jitter gives on its inputs; the spec's rule is quality.py's, and its
ground-truth figure is the one models/eval.json measured."""

import json
from pathlib import Path

import numpy as np
import pytest

from nonstop.eval import quality as Q
from nonstop.fk import fk
from nonstop.rotations import axis_angle_to_matrix
from nonstop.ship import jitter_vector as JV

ROOT = Path(__file__).resolve().parents[2]
VECTOR = ROOT / "spec" / "vectors" / "jitter.json"
RULE = json.loads((ROOT / "spec" / "motion.json").read_text())["jitter"]
EVAL = ROOT / "models" / "eval.json"


def test_vector_file_is_what_jitter_vector_writes():
    have, want = json.loads(VECTOR.read_text()), JV.make_vector()
    # inputs exactly (they are written rounded), figures to float noise
    for k in ("seed", "step", "min_chord_m", "window_frames", "axis_angle", "trans", "description"):
        assert have[k] == want[k], (
            f"spec/vectors/jitter.json {k} differs: run cd train && ../.venv/bin/python -m nonstop.ship.jitter_vector"
        )
    assert have["clip"]["pairs"] == want["clip"]["pairs"]
    assert have["clip"]["jitter"] == pytest.approx(want["clip"]["jitter"], abs=1e-12)
    assert len(have["windows"]) == len(want["windows"]) == JV.FRAMES
    for h, w in zip(have["windows"], want["windows"]):
        assert (h["frames"], h["pairs"]) == (w["frames"], w["pairs"])
        assert (h["jitter"] is None) == (w["jitter"] is None), f"window after {h['frames']} frames"
        if h["jitter"] is not None:
            assert h["jitter"] == pytest.approx(w["jitter"], abs=1e-12), f"window after {h['frames']} frames"


def test_vector_figures_are_quality_jitter_of_its_inputs():
    v = json.loads(VECTOR.read_text())
    pos = fk(axis_angle_to_matrix(np.array(v["axis_angle"])), np.array(v["trans"]))
    assert v["clip"]["jitter"] == pytest.approx(Q.jitter(pos), abs=1e-12)
    W = v["window_frames"]
    for f in (W, W + 25, JV.STILL[1], JV.FRAMES):  # a few windows, recomputed from the stored inputs
        w = v["windows"][f - 1]
        assert w["jitter"] == pytest.approx(Q.jitter(pos[f - W : f]), abs=1e-12)
        assert w["pairs"] == Q.jitter_ratios(pos[f - W : f]).size
    # the vector exercises every branch: no pair yet, partial windows, full ones, and skipped still chords
    assert [w["jitter"] is None for w in v["windows"]] == [f < v["step"] + 1 for f in range(1, JV.FRAMES + 1)]
    full = (W - v["step"]) * 24
    assert max(w["pairs"] for w in v["windows"]) == full
    assert v["windows"][JV.STILL[1] - 1]["pairs"] < full  # the still stretch's chords are skipped


def test_quality_jitter_defaults_are_the_spec_rule():
    # quality.jitter reads its step and min chord from nonstop.spec; the vector is written with the same rule
    v = json.loads(VECTOR.read_text())
    assert JV.spec_jitter() == RULE
    assert (v["step"], v["min_chord_m"]) == (RULE["step"], RULE["min_chord_m"])
    pos = fk(axis_angle_to_matrix(np.array(v["axis_angle"])), np.array(v["trans"]))
    assert Q.jitter(pos) == Q.jitter(pos, RULE["step"], RULE["min_chord_m"])
    assert Q.jitter_ratios(pos).size == Q.jitter_ratios(pos, RULE["step"], RULE["min_chord_m"]).size


def test_spec_truth_is_the_measured_ground_truth_jitter():
    # models/eval.json: the gt row of "What a viewer sees" in both protocols (paper segments, whole songs)
    evals = json.loads(EVAL.read_text())
    gt = {e["protocol"]: next(r["jitter"] for r in e["viewer"] if r["name"] == "gt") for e in evals}
    assert set(gt) == {"paper", "song"}
    assert RULE["truth"] == round(float(np.mean(list(gt.values()))), 3), (
        f"spec/motion.json jitter.truth vs models/eval.json gt {gt}"
    )
    assert RULE["truth_band"] == [1.0, round(1.3 * RULE["truth"], 3)]
