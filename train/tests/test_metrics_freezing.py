"""Freezing metric (spec/README.md) and the shared vectors in spec/vectors/freezing.json."""

import json
from pathlib import Path

import numpy as np
import pytest

from nonstop.eval import freezing as metrics

VECTORS = Path(__file__).resolve().parents[2] / "spec" / "vectors" / "freezing.json"


def test_vectors_file_matches_the_metric():
    v = json.loads(VECTORS.read_text())
    assert len(v["motions"]) >= 4
    flags = []
    for m in v["motions"]:
        rot = np.array(m["rotmat"]).reshape(-1, 24, 3, 3)
        dp, dt = metrics.window_deltas(rot, np.array(m["trans"]))
        assert len(dp) == m["frames"] // 60
        assert np.allclose(dp, m["delta_pose"], atol=1e-9) and np.allclose(dt, m["delta_trans"], atol=1e-9)
        f = metrics.frozen_flags(dp, dt, v["pose_threshold"], v["trans_threshold"]).tolist()
        assert f == m["frozen"]
        flags += f
    assert any(flags) and not all(flags)


def test_vectors_file_is_what_write_vectors_writes(tmp_path):
    metrics.write_vectors(tmp_path / "f.json")
    assert json.loads((tmp_path / "f.json").read_text()) == json.loads(VECTORS.read_text())


def test_known_angles_and_speeds():
    a = 0.01  # every joint turns 0.01 rad per frame about y; root moves 2 cm per frame
    rot = np.stack([np.stack([metrics._rot_y(a * t)] * 24) for t in range(120)])
    trans = np.stack([np.array([0.02 * t, 1.0, 0.0]) for t in range(120)])
    dp, dt = metrics.window_deltas(rot, trans)
    assert np.allclose(dp, a, atol=1e-9) and np.allclose(dt, 0.02, atol=1e-12)
    assert metrics.frozen_flags(dp, dt, 0.02, 0.03).all()
    assert not metrics.frozen_flags(dp, dt, 0.02, 0.01).any()  # both must be at or below


def test_thresholds_are_25th_percentiles_and_rate():
    motions = []
    for speed in (0.0, 0.01, 0.02, 0.03):
        t = np.arange(60)
        rot = np.stack([np.stack([metrics._rot_y(speed * ti)] * 24) for ti in t])
        motions.append((rot, np.stack([speed * t, np.ones(60), np.zeros(60)], -1)))
    th = metrics.thresholds(motions)
    assert th["pose_threshold"] == pytest.approx(np.percentile([0, 0.01, 0.02, 0.03], 25))
    assert metrics.freezing_rate(motions, **th) == 0.25
    with pytest.raises(ValueError, match="no 60-frame window"):
        metrics.thresholds([(np.zeros((10, 24, 3, 3)), np.zeros((10, 3)))])
