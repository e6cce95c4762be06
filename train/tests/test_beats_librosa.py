"""Our beats (the grid of src/audio/grid.ts, via the feature cache) and librosa.beat.beat_track, both scored against
the ChoreoNet derived truth grid of the Tang 2018 songs (nonstop.beat.grid_score), plus the cache reader
nonstop.data.features.load_features.

librosa doubles most waltzes (172 for 86 BPM), so agreement with librosa no longer measures our beats; both are
scored against the truth instead. Songs: every <NONSTOP_SHARED_DATA>/tang2018/*.mp3 with an annotation (skipped with
a message when the data is absent); our grids come from data/features/<stem>.grid.json when fresh, else the Node CLI
computes them into a temp dir. Pass: our tempo Acc1 at least librosa's, and our mean beat F (+-70 ms, over the
annotated span) within 0.05 of librosa's (the derived grid drifts by a fraction of a beat over a song, which caps
both F-measures; BEAT_REPORT.md).
"""

import os
import subprocess
import wave
from pathlib import Path

import numpy as np
import pytest

from nonstop.data.features import feature_slices, feature_spec, load_features

REPO = Path(__file__).resolve().parents[2]
SHARED = Path(os.environ.get("NONSTOP_SHARED_DATA", REPO.parent / "shared" / "data"))
TANG = SHARED / "tang2018"


def run_cli(args):
    """args -> the features CLI run with them (CompletedProcess)."""
    r = subprocess.run(["node", "--import", "tsx", "src/audio/cli.ts", *args], cwd=REPO, capture_output=True, text=True)
    return r


@pytest.mark.skipif(not TANG.is_dir(), reason=f"shared data not found at {TANG} (set NONSTOP_SHARED_DATA)")
def test_beats_against_truth_with_librosa_reference(tmp_path):
    from test_beat_score import grids_dir

    from nonstop.beat import grid_score as beat_score

    rows = beat_score.score(SHARED, grids_dir(tmp_path), with_librosa=True)
    s = beat_score.summary(rows)
    for r in rows:
        print(
            f"{r['song']:12s} truth {r['truth_bpm']:6.1f}  ours {r['bpm']:6.1f} F={r['f']:.3f}  librosa {r['librosa_bpm']:6.1f} F={r['librosa_f']:.3f}"
        )
    print(
        f"Acc1 ours {s['acc1']:.3f} librosa {s['librosa_acc1']:.3f}; mean F ours {s['f']:.3f} librosa {s['librosa_f']:.3f}"
    )
    assert s["acc1"] >= s["librosa_acc1"]
    assert s["f"] >= s["librosa_f"] - 0.05


# ---- the cache reader (nonstop.data.features) on real CLI output and on bad files ----


def test_layout_from_spec():
    s = feature_slices()
    assert feature_spec()["dim"] == 35 and feature_spec()["fps"] == 60
    assert s["mfcc"] == slice(1, 21) and s["chroma"] == slice(21, 33) and s["beat"] == slice(34, 35)


def test_reads_cli_output(tmp_path):
    sr = 44100  # 3 s of clicks every 0.5 s as a 16-bit WAV, through the Node CLI
    x = np.zeros(3 * sr, np.float32)
    clicks = np.arange(0.25, 3, 0.5)
    for t in clicks:
        i = int(t * sr)
        x[i : i + 400] = np.exp(-np.arange(400) / 80) * np.sin(np.arange(400) * 0.7)
    wav = tmp_path / "clicks.wav"
    with wave.open(str(wav), "wb") as w:
        w.setnchannels(1)
        w.setsampwidth(2)
        w.setframerate(sr)
        w.writeframes((x * 32767).astype("<i2").tobytes())
    out = tmp_path / "clicks.npy"
    r = run_cli([str(wav), "--out", str(out)])
    assert r.returncode == 0, r.stderr
    f = load_features(out)
    assert f.shape == (180, 35) and f.dtype == np.float32
    peaks = np.flatnonzero(f[:, feature_slices()["onset_peak"]][:, 0])
    assert len(peaks) >= 5 and all(np.min(np.abs(p - 60 * clicks)) <= 2 for p in peaks)


def test_bad_files_are_named(tmp_path):
    onehot = np.zeros((4, 35), np.float32)
    onehot[1, 34] = 0.5
    cases = {
        "nan.npy": np.full((4, 35), np.nan, np.float32),
        "shape.npy": np.zeros((4, 34), np.float32),
        "dtype.npy": np.zeros((4, 35), np.float64),
        "empty.npy": np.zeros((0, 35), np.float32),
        "onehot.npy": onehot,
    }
    for name, a in cases.items():
        np.save(tmp_path / name, a)
        with pytest.raises(ValueError, match=name):
            load_features(tmp_path / name)
    (tmp_path / "junk.npy").write_bytes(b"not numpy")
    with pytest.raises(ValueError, match="junk.npy"):
        load_features(tmp_path / "junk.npy")
    with pytest.raises(FileNotFoundError, match="missing.npy"):
        load_features(tmp_path / "missing.npy")
