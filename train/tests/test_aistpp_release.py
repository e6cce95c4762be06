"""The whole AIST++ motion release (shared aistpp_motion: index.tsv + g??.npz at 30 fps) -> canonical motion."""

import csv
import json
import os
from pathlib import Path

import numpy as np
import pytest

from nonstop.data import aist_report, build
from nonstop.data.datasets import aistpp
from nonstop.data.motion_io import load_motion, save_motion
from nonstop.fk import fk
from nonstop.rotations import axis_angle_to_matrix
from nonstop.spec import AISTPP_GENRES, AISTPP_TEST_MUSIC, FPS

SHARED = Path(os.environ.get("NONSTOP_SHARED_DATA", Path(__file__).resolve().parents[2] / ".." / "shared" / "data"))
RELEASE = SHARED / "aistpp_motion"
need = pytest.mark.skipif(
    not (RELEASE / "index.tsv").exists(), reason=f"AIST++ release not found at {RELEASE} (set NONSTOP_SHARED_DATA)"
)
COLUMNS = [
    "name",
    "genre",
    "situation",
    "dancer",
    "music",
    "bpm",
    "frames_60fps_source",
    "frames_30fps_here",
    "seconds",
    "smpl_scaling",
    "known_bad_fit",
    "source_sha256",
]


def write_release(root: Path, seqs: dict, bad=()) -> None:
    """{name: (N, 75) array} -> a release folder like the shared one (index.tsv, one .npz per genre code)."""
    root.mkdir(parents=True, exist_ok=True)
    by_code: dict = {}
    with open(root / "index.tsv", "w", newline="") as f:
        w = csv.writer(f, delimiter="\t")
        w.writerow(COLUMNS)
        for name, arr in seqs.items():
            code, sit, _, dancer, music, _ = name.split("_")
            bpm = 80 + 10 * int(music[-1])
            w.writerow(
                [
                    name,
                    code[1:],
                    sit,
                    dancer,
                    music,
                    bpm,
                    2 * len(arr),
                    len(arr),
                    f"{len(arr) / 30:.2f}",
                    93.0,
                    name in bad,
                    "0" * 64,
                ]
            )
            by_code.setdefault(code, {})[name] = arr.astype(np.float16)
    for code, arrs in by_code.items():
        np.savez(root / f"{code}.npz", **arrs)


def dance(rng, n=40, lift=1.9) -> np.ndarray:
    """(n, 75): smooth random joint angles and a root at `lift` metres, drifting."""
    t = np.linspace(0, 1, n)[:, None]
    pose = 0.3 * np.sin(2 * np.pi * (t * rng.uniform(0.5, 2, 72) + rng.uniform(0, 1, 72)))
    root = np.concatenate([0.2 * t, lift + 0.05 * np.sin(6 * t), -0.1 * t], 1)
    return np.concatenate([pose, root], 1)


SEQS = [
    "gBR_sBM_cAll_d04_mBR0_ch01",  # test music
    "gBR_sBM_cAll_d04_mBR1_ch01",  # same choreography at another tempo: held out with it
    "gBR_sBM_cAll_d04_mBR2_ch02",  # training
    "gHO_sFM_cAll_d19_mHO3_ch05",  # training, advanced
    "gHO_sBM_cAll_d19_mHO1_ch02",  # known bad fit
    "gHO_sBM_cAll_d19_mHO5_ch02",  # test music; its choreography's bad fit stays left out
]


def test_split_by_motion_and_every_sequence_counted(tmp_path):
    rng = np.random.default_rng(0)
    write_release(tmp_path, {n: dance(rng) for n in SEQS}, bad={SEQS[4]})
    rows = aistpp.read_index(tmp_path)
    s = aistpp.assign_splits(rows)
    T, H, L = aistpp.TRAIN, aistpp.TEST, aistpp.LEFT_OUT
    assert [s[n] for n in SEQS] == [H, H, T, T, L, H]
    c = aistpp.count_splits(rows, s)
    assert list(c) == list(AISTPP_GENRES.values())
    assert c["break"] == {T: 1, H: 2, L: 0, "total": 3} and c["house"] == {T: 1, H: 1, L: 1, "total": 3}
    assert sum(v["total"] for v in c.values()) == len(SEQS)
    # a row whose columns disagree with its name is named
    text = (tmp_path / "index.tsv").read_text().replace("\tBR\tsBM\td04\tmBR0", "\tPO\tsBM\td04\tmBR0", 1)
    (tmp_path / "index.tsv").write_text(text)
    with pytest.raises(ValueError, match="gBR_sBM_cAll_d04_mBR0_ch01: genre/situation/music"):
        aistpp.read_index(tmp_path)


def test_release_to_motion_at_60_fps_on_the_floor(tmp_path):
    rng = np.random.default_rng(1)
    seqs = {n: dance(rng) for n in SEQS}
    write_release(tmp_path / "rel", seqs, bad={SEQS[4]})
    ms = list(aistpp.release(tmp_path / "rel"))
    assert [m.name for m in ms] == [n for n in SEQS if n != SEQS[4]]
    m = load_motion(save_motion(tmp_path / "m.npz", ms[3]))
    assert m.fps == FPS and m.frames == 2 * 40 - 1 and m.genre == "house" and m.split == "train"
    assert m.extra == {
        "bpm": 110.0,
        "choreography": "gHO_sFM_d19_ch05",
        "dancer": "d19",
        "music": "mHO3",
        "situation": "sFM",
    }
    src = seqs[SEQS[3]].astype(np.float16).astype(np.float64)
    R = axis_angle_to_matrix(src[:, :72].reshape(-1, 24, 3))
    assert np.abs(m.rotmat[::2] - R).max() < 1e-5  # source frames kept as they are
    mid = m.rotmat[1::2]
    assert np.abs(mid - (R[:-1] + R[1:]) / 2).max() < 0.02  # the made frames lie between their neighbours
    assert np.allclose(m.trans[::2, [0, 2]], src[:, [72, 74]], atol=1e-5)  # only y moves (the floor)
    feet = fk(m.rotmat, m.trans)[:, [7, 8, 10, 11], 1]
    assert abs(feet.min()) < 1e-5
    assert load_motion(save_motion(tmp_path / "n.npz", ms[0])).split == "test"


def test_upsample_keeps_the_ends_and_takes_the_short_way():
    a = np.array([[0, 0, 0.1], [0, 0, 3.0]])  # the second turn is 3 rad about z
    R = axis_angle_to_matrix(a)[:, None]
    up, t = aistpp.upsample(R, np.array([[0, 0, 0], [1, 2, 3.0]]))
    assert up.shape == (3, 1, 3, 3) and np.allclose(up[[0, 2]], R) and np.allclose(t[1], [0.5, 1, 1.5])
    half = axis_angle_to_matrix(np.array([0, 0, 1.55]))
    assert np.allclose(up[1, 0], half, atol=1e-9)
    R2 = axis_angle_to_matrix(np.array([[0, 0, 3.0], [0, 0, -3.0]]))[:, None]  # 0.28 rad apart the short way
    mid = aistpp.upsample(R2, np.zeros((2, 3)))[0][1, 0]
    assert np.allclose(mid, axis_angle_to_matrix(np.array([0, 0, np.pi])), atol=1e-9)


def test_decode_names_bad_arrays():
    with pytest.raises(ValueError, match="seqX: shape"):
        aistpp.decode(np.zeros((5, 74)), "seqX")
    bad = np.zeros((5, 75))
    bad[2, 3] = np.nan
    with pytest.raises(ValueError, match="seqY: non-finite"):
        aistpp.decode(bad, "seqY")


def test_build_puts_the_release_apart_with_its_grids(tmp_path):
    rng = np.random.default_rng(2)
    shared = tmp_path / "shared"
    write_release(shared / "aistpp_motion", {n: dance(rng) for n in SEQS}, bad={SEQS[4]})
    out, rel = tmp_path / "motion", tmp_path / "aistpp"
    out.mkdir()
    (out / "index.json").write_text('[{"name": "x", "source": "cmu"}]')
    build.main(["--shared", str(shared), "--out", str(out), "--release-out", str(rel), "--only", "release"])
    assert (out / "index.json").read_text() == '[{"name": "x", "source": "cmu"}]'  # data/motion as it was
    idx = json.loads((rel / "index.json").read_text())
    assert [e["name"] for e in idx] == [n for n in SEQS if n != SEQS[4]]
    assert [e["split"] for e in idx] == ["test", "test", "train", "train", "test"]
    grids = json.loads((rel / "aistpp_grids.json").read_text())
    assert sorted(grids["sequences"]) == sorted(e["name"] for e in idx) and set(grids["check"]) == {"break", "house"}
    g = grids["sequences"][SEQS[3]]
    assert g["bpm"] == 110.0 and 0 <= g["beat0_s"] < g["period_s"] and 0 <= g["bar0_s"] < 4 * g["period_s"]
    with pytest.raises(SystemExit, match="sources are"):
        build.main(["--shared", str(shared), "--out", str(out), "--only", "aist"])


def test_a_held_out_copy_of_a_training_motion_is_cut_from_training_and_the_check_sees_it(tmp_path):
    rng = np.random.default_rng(3)
    seqs = {n: dance(rng, n=90) for n in SEQS}
    seqs[SEQS[0]] = seqs[SEQS[2]].copy()  # a held-out break sequence that is a training one
    seqs[SEQS[0]][45:] = dance(rng, n=45)  # ... for its first 1.5 s
    write_release(tmp_path / "shared" / "aistpp_motion", seqs, bad={SEQS[4]})
    rel = tmp_path / "aistpp"
    build.main(
        [
            "--shared",
            str(tmp_path / "shared"),
            "--out",
            str(tmp_path / "m"),
            "--release-out",
            str(rel),
            "--only",
            "release",
        ]
    )
    kept = json.loads((rel / "aistpp_cut.json").read_text())
    assert sorted(kept) == sorted([SEQS[2], SEQS[3]])
    assert kept[SEQS[3]] == [[0, 179]]  # the house training dance shares nothing: whole
    assert kept[SEQS[2]] and kept[SEQS[2]][0][0] > 60  # the copied start is gone, the rest kept
    r = aist_report.split_check(rel)
    assert r["break"]["within_radius"] == 0 and r["house"]["windows"] > 0 and r["house"]["within_radius"] == 0
    assert r["all"]["windows"] == sum(r[g]["windows"] for g in AISTPP_GENRES.values())
    (rel / "aistpp_cut.json").unlink()  # without the cut, the check finds the copy
    assert aist_report.split_check(rel)["break"]["within_radius"] > 0


@need
def test_the_real_release_every_sequence_accounted_for():
    rows = aistpp.read_index(RELEASE)
    assert len(rows) == 1408
    s = aistpp.assign_splits(rows)
    c = aistpp.count_splits(rows, s)
    assert sum(v[aistpp.LEFT_OUT] for v in c.values()) == 45
    assert all(v[aistpp.TRAIN] > 40 and v[aistpp.TEST] > 40 for v in c.values())  # about 2/5 train, 3/5 held out
    test_choreo = {r.choreo for r in rows if s[r.name] == aistpp.TEST}
    assert not [r for r in rows if s[r.name] == aistpp.TRAIN and r.choreo in test_choreo]
    assert all(s[r.name] == aistpp.TEST for r in rows if r.music in AISTPP_TEST_MUSIC and not r.bad_fit)
    one = [r for r in rows if r.name == "gJS_sFM_cAll_d02_mJS4_ch09"]
    ((r, arr),) = aistpp.read_sequences(RELEASE, one)
    m = aistpp.to_motion(r, arr, s[r.name])
    assert m.frames == 2 * len(arr) - 1 and m.extra["bpm"] == 120.0
    pos = fk(m.rotmat, m.trans)
    assert np.median(pos[:, 15, 1] - pos[:, 0, 1]) > 0.4  # the head is above the pelvis
