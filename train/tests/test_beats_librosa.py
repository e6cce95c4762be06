"""Our beat channel (src/audio/beat.ts via the feature cache) against librosa.beat.beat_track on the Tang 2018 songs,
plus the cache reader nonstop.features.load_features.

Songs: every <NONSTOP_SHARED_DATA>/tang2018/*.mp3 (skipped with a message when the data is absent). Our beats come
from data/features/<stem>.npy when that is newer than the song, else the Node CLI computes them into a temp dir.
librosa: sr=22050, default hop 512, only the first 120 s of each song (to keep the runtime modest); ours are cut to
the same 120 s. Both beat lists drop beats before 5 s (mir_eval.beat.trim_beats), scored by mir_eval.beat.f_measure
(+-70 ms). Pass: mean F >= 0.8 (librosa against itself at another sample rate averages ~0.93 here).
"""

import os
import subprocess
import wave
from pathlib import Path

import numpy as np
import pytest

from nonstop.features import feature_slices, feature_spec, load_features

REPO = Path(__file__).resolve().parents[2]
SHARED = Path(os.environ.get("NONSTOP_SHARED_DATA", REPO.parent / "shared" / "data"))
TANG = SHARED / "tang2018"
CACHE = REPO / "data" / "features"
SECONDS = 120.0


def run_cli(args):
    """args -> the features CLI run with them (CompletedProcess)."""
    r = subprocess.run(["node", "--import", "tsx", "src/audio/cli.ts", *args], cwd=REPO, capture_output=True, text=True)
    return r


def our_beats(songs, tmp_path):
    """song paths -> {stem: beat times (s)} from the cache, computing missing or stale entries with the Node CLI."""
    missing = [
        s
        for s in songs
        if not ((CACHE / f"{s.stem}.npy").is_file() and (CACHE / f"{s.stem}.npy").stat().st_mtime > s.stat().st_mtime)
    ]
    out = {}
    if missing:
        r = run_cli([*map(str, missing), "--out", str(tmp_path)])
        assert r.returncode == 0, r.stderr
    fps = feature_spec()["fps"]
    beat = feature_slices()["beat"]
    for s in songs:
        p = tmp_path / f"{s.stem}.npy" if s in missing else CACHE / f"{s.stem}.npy"
        f = load_features(p)
        out[s.stem] = np.flatnonzero(f[:, beat][:, 0]) / fps
    return out


@pytest.mark.skipif(not TANG.is_dir(), reason=f"shared data not found at {TANG} (set NONSTOP_SHARED_DATA)")
def test_beats_agree_with_librosa(tmp_path):
    import librosa
    import mir_eval

    songs = sorted(TANG.glob("*.mp3"))
    assert songs, f"no mp3 in {TANG}"
    ours = our_beats(songs, tmp_path)
    scores = {}
    for s in songs:
        y, sr = librosa.load(s, sr=22050, duration=SECONDS)
        tempo, ref = librosa.beat.beat_track(y=y, sr=sr, units="time")
        est = ours[s.stem][ours[s.stem] < len(y) / sr]
        scores[s.stem] = mir_eval.beat.f_measure(mir_eval.beat.trim_beats(ref), mir_eval.beat.trim_beats(est), 0.07)
        print(
            f"{s.stem:12s} F={scores[s.stem]:.3f}  librosa {float(np.atleast_1d(tempo)[0]):6.1f} BPM, "
            f"{len(ref)} beats; ours {len(est)} beats"
        )
    mean = float(np.mean(list(scores.values())))
    print(f"mean F over {len(scores)} songs (first {SECONDS:.0f} s): {mean:.3f}")
    assert mean >= 0.8


# ---- the cache reader (nonstop.features) on real CLI output and on bad files ----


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
