"""The whole chain on fixtures: python -m nonstop.train.train --config configs/tiny.json --out <tmp> (all stages + export),
resume from a mid-stage checkpoint, and clear errors for bad data and corrupt checkpoints."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch

from nonstop.train import train as T

TRAIN = Path(__file__).resolve().parents[1]
TINY = T.load_config(TRAIN / "configs" / "tiny.json")


def test_tiny_chain_cli(tmp_path):
    out = tmp_path / "run"
    r = subprocess.run(
        [sys.executable, "-m", "nonstop.train.train", "--config", "configs/tiny.json", "--out", str(out)],
        cwd=TRAIN,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert r.returncode == 0, r.stderr[-3000:]
    log = (out / "log.txt").read_text()
    for stage in ("s1_ae", "s1_vq", "s2", "s3_baseline", "s3_rb", "s3_full", "s3_tb"):
        assert f"{stage}: done" in log, stage
    assert "s1_init bank all" in log and "s1_tb: keys/values derived" in log
    rows = [json.loads(l) for l in (out / "losses.jsonl").read_text().splitlines()]
    assert {r["stage"] for r in rows} >= {"s1_ae", "s1_vq", "s2", "s3_full"}
    assert all(np.isfinite(v) for r in rows for k, v in r.items() if k not in ("stage", "step", "t"))
    # training moved the predictor away from its "repeat the last frame" start and lowered the AE loss
    ae = [r["loss"] for r in rows if r["stage"] == "s1_ae"]
    assert ae[-1] < ae[0]
    ex = out / "export"
    m = json.loads((ex / "manifest.json").read_text())
    assert m["training"]["done"] == [
        "s1_ae",
        "s1_init",
        "s1_vq",
        "s1_tb",
        "s2",
        "s3_full",
        "s3_baseline",
        "s3_rb",
        "s3_tb",
    ]
    assert m["version"].endswith("fixture-placeholder")
    assert m["app_variant"] == "full"
    for f in ["rb.onnx", "tb.onnx"] + [v["predictor"] for v in m["variants"].values()]:
        assert (ex / f).stat().st_size > 10000, f
    assert set(m["genres"]) == {"tango", "waltz", "all"}
    bank = m["bank"]
    assert bank == {"window": 120, "latents": 4, "codes": 16, "latent_width": 16}  # configs/tiny.json's sizes
    assert (m["dims"]["future"], m["dims"]["prior_tokens"], m["dims"]["prior_d"]) == (20, 2, 32)
    for g in m["genres"].values():
        assert (ex / g["banks"]).stat().st_size == 3 * bank["codes"] * bank["latent_width"] * 4
        seed = np.fromfile(ex / g["seed"], "<f4").reshape(120, 219)
        assert np.isfinite(seed).all() and seed[0, 216] == 0 and seed[0, 218] == 0
        R = seed[:, :216].reshape(120, 24, 3, 3)
        assert np.allclose(R @ np.swapaxes(R, -1, -2), np.eye(3), atol=1e-4)
    fz = m["freezing"]
    assert fz["pose_threshold"] > 0 and fz["trans_threshold"] > 0 and 0 <= fz["ground_truth_rate"] <= 0.3
    # the predictors read the features and their beat phase (spec/features.json), normalised with these
    assert len(m["feature_norm"]["mean"]) == m["dims"]["music_input"] == 43 and len(m["motion_norm"]["std"]) == 219
    assert m["beat_phase"] == [1, 2, 3, 4] and m["dims"]["music"] == 35
    # a second run finds everything done and trains nothing
    r2 = subprocess.run(
        [
            sys.executable,
            "-m",
            "nonstop.train.train",
            "--config",
            "configs/tiny.json",
            "--out",
            str(out),
            "--no-export",
        ],
        cwd=TRAIN,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert r2.returncode == 0, r2.stderr[-3000:]
    assert "resumed from" in r2.stdout and "steps 0.." not in r2.stdout.split("resumed from")[1]


def test_tiny_models_dance_without_nan_or_freezing(tmp_path):
    """the tiny run's models rolled out for 8 s per variant from the test song's first 2 s through model.rollout (the
    app's step in PyTorch; the export parity tests hold the ONNX graphs to it): finite and grounded everywhere; the
    predictor-only variants frozen in at most half of the 1-s windows. (The tiny RefineBank, 30 steps per stage,
    slows every window it refines, so rb and full are not held to the freezing bound here; models/EVAL.md measures
    the shipped ones.)"""
    from nonstop.data import windows
    from nonstop.eval.freezing import freezing_rate
    from nonstop.fk import fk
    from nonstop.model.rollout import generate_dance
    from nonstop.ship.export import freezing_stats, load_run
    from nonstop.spec import GROUND_BAND, GROUND_HEIGHT, GROUND_JOINTS
    from nonstop.train.checkpoint import step_modules

    out = tmp_path / "run"
    T.train(TINY, out)
    ck, c, rb, tb, preds = load_run(out)
    song = next(s for s in windows.load_dataset(out / "fixture_data") if s.split == "test")
    th = freezing_stats(ck["data_dir"])
    bank, keys, values = ck["banks"][-1], ck["keys"][-1], ck["values"][-1]
    seed = windows.recentre(song.motion[:120])
    feat_mean = np.asarray(ck["stats"]["feat_mean"])
    for v, p in preds.items():
        m = generate_dance(
            p, seed, song.feat[song.offset :], feat_mean, 600, **step_modules(v, rb, tb, bank, keys, values)
        )
        assert m.shape == (600, 219) and np.isfinite(m).all(), v
        low = fk(m[120:, :216].reshape(-1, 24, 3, 3), m[120:, 216:])[:, list(GROUND_JOINTS), 1].min(1)
        assert low.min() > GROUND_HEIGHT - 1e-4 and low.max() < GROUND_HEIGHT + GROUND_BAND + 1e-4, v  # on the floor
        rate = freezing_rate(
            [(m[120:, :216].reshape(-1, 24, 3, 3), m[120:, 216:])], th["pose_threshold"], th["trans_threshold"]
        )
        if v in ("baseline", "tb"):
            assert rate <= 0.5, f"{v}: the tiny model's 8-s rollout is frozen in {rate:.0%} of its windows"


def tiny_cfg(**steps):
    cfg = json.loads(json.dumps(TINY))
    cfg["steps"] = {"ae": 4, "vq": 4, "s2": 4, "s3": 4, **steps}
    cfg["fixture"]["frames"] = 300
    return cfg


def test_resumes_mid_stage(tmp_path, capsys):
    cfg = tiny_cfg()
    T.train(cfg, tmp_path)
    ck = torch.load(tmp_path / "ckpt.pt", weights_only=False)
    # pretend the run was killed at step 2 of s2
    ck["done"] = ck["done"][: ck["done"].index("s2")]
    ck["cur"] = {"stage": "s2", "step": 2, "opt": None, "rng": None}
    torch.save(ck, tmp_path / "ckpt.pt")
    capsys.readouterr()
    T.train(cfg, tmp_path)
    out = capsys.readouterr().out
    assert "s2: steps 2..4" in out and "s3_tb: steps" in out and "s1_vq: steps" not in out


def test_corrupt_checkpoint_and_nan_data_stop_with_the_file_named(tmp_path):
    (tmp_path / "ckpt.pt").write_bytes(b"not a checkpoint")
    with pytest.raises(ValueError, match="ckpt.pt: corrupt or unreadable checkpoint"):
        T.train(tiny_cfg(), tmp_path)
    from nonstop.data import windows

    d = windows.make_fixture(tmp_path / "d", genres=("waltz",), per_genre=2, frames=200)
    f = np.load(d / "features" / "fixture_waltz_0.npy")
    f[3, 3] = np.nan
    np.save(d / "features" / "fixture_waltz_0.npy", f)
    cfg = tiny_cfg()
    cfg["data"] = str(d)
    with pytest.raises(ValueError, match=r"fixture_waltz_0.npy: .*(NaN|non-finite)"):
        T.train(cfg, tmp_path / "run2")
