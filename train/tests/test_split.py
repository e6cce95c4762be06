"""The honest split (train/split.json, nonstop.data.audit): no test window within 2 cm of a training window.

The real-data test recomputes the distances from data/motion (it does not trust the json's "checked"); the synthetic
test builds two sequences that share a copied clip and checks that the audit finds it and the split cuts it."""

import json
import os
from pathlib import Path

import numpy as np
import pytest

from nonstop.data import audit as A
from nonstop.data import windows
from nonstop.data.windows import _axis_angle_to_matrix

REPO = Path(__file__).resolve().parents[2]
SHARED = Path(os.environ.get("NONSTOP_SHARED_DATA", REPO / ".." / "shared" / "data"))
DATA = REPO / "data"
SPLIT = REPO / "train" / "split.json"


def smooth_dance(T: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """random smooth motion: every joint turns by a sum of slow sines; the root walks and turns."""
    rng = np.random.default_rng(seed)
    t = np.arange(T)[:, None, None] / 60.0
    aa = np.zeros((T, 24, 3))
    for _ in range(3):
        f = rng.uniform(0.3, 1.5, (1, 24, 3))
        aa += rng.uniform(0.1, 0.4, (1, 24, 3)) * np.sin(2 * np.pi * f * t + rng.uniform(0, 6.3, (1, 24, 3)))
    aa[:, 0] = 0.0
    aa[:, 0, 1] = 0.5 * np.sin(0.4 * t[:, 0, 0]) + rng.uniform(0, 6.3)  # root yaw
    trans = np.stack([0.5 * np.sin(0.3 * t[:, 0, 0]), 0.9 + 0 * t[:, 0, 0], 0.5 * np.cos(0.2 * t[:, 0, 0])], -1)
    return _axis_angle_to_matrix(aa), trans


def yaw(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def test_audit_finds_a_copied_clip_and_the_split_cuts_it():
    Ra, ta = smooth_dance(900, 1)
    Rb, tb = smooth_dance(1000, 2)
    # B frames 500-700 are A frames 300-500, danced facing another way somewhere else on the floor
    Y = yaw(2.0)
    Rb[500:700] = Ra[300:500]
    Rb[500:700, 0] = Y @ Ra[300:500, 0]
    tb[500:700] = (ta[300:500] - ta[300]) @ Y.T + tb[500]
    row = lambda n, split: {"name": n, "genre": "waltz", "source": "tang2018", "split": split, "split_old": split}
    seqs = [A.prepare(row("A", "test"), Ra, ta), A.prepare(row("B", "train"), Rb, tb)]
    # the copy is the same motion (to float error) although the root's facing and place differ
    assert A.mean_dist(seqs[0]["feats"][320], seqs[1]["feats"][520]) < 1e-3
    # and unrelated stretches are far apart
    assert A.mean_dist(seqs[0]["feats"][100], seqs[1]["feats"][100]) > 5.0

    db = A.Db([s["feats"] for s in seqs])
    ap = A.all_pairs(seqs, db, log=lambda m: None)
    S = A.sharing(seqs, ap)
    (pair,) = S["pairs"]
    # B's query windows that lie wholly inside the copy: starts 500..640 (15 of 95); A's: 300..440 (15 of 85)
    assert pair["a"] == "A" and pair["b"] == "B"
    assert abs(pair["share_b"] - 15 / len(range(0, 941, 10))) < 0.03
    assert abs(pair["share_a"] - 15 / len(range(0, 841, 10))) < 0.03
    assert S["groups"]["any"][0] == ["A", "B"]
    qb = (ap["qseq"] == 1) & (ap["near"][:, 0] < A.RADIUS)
    assert set(ap["qstart"][qb]) <= set(range(490, 651))
    assert np.all(np.abs(ap["where"][qb, 0] - (ap["qstart"][qb] - 200)) <= 1)
    # the unique minutes count the copy once
    assert S["unique_minutes_all"] < S["minutes_all"]

    # the split: A is held out, so B loses its copy and keeps the rest
    keep = A.cut_near(seqs, [0], stride=2)
    ranges = {1: A.ranges_of(keep[1])}
    assert not keep[1][510:690].any() and keep[1][:440].all() and keep[1][710:].all()
    ok = A.check_split(seqs, [0], ranges)
    assert ok["within_radius"] == 0 and ok["min_cm"] > A.RADIUS
    # the check can fail: with B whole, A's copied windows are found
    bad = A.check_split(seqs, [0], {1: [(0, 1000)]})
    assert bad["within_radius"] >= 14 and bad["min_cm"] < 1e-3


def test_load_dataset_cuts_training_files_to_their_ranges(tmp_path):
    d = windows.make_fixture(tmp_path / "fx", genres=("waltz",), per_genre=3, frames=900)
    split = {
        "test": ["fixture_waltz_2"],
        "train": [
            {"name": "fixture_waltz_0", "start": 0, "end": 300},
            {"name": "fixture_waltz_0", "start": 500, "end": 600},  # under min_frames: dropped
            {"name": "fixture_waltz_0", "start": 650, "end": 900},
        ],
        "motion_only": [],
        "excluded": {"train": ["fixture_waltz_1"], "motion_only": []},
    }
    sp = tmp_path / "split.json"
    sp.write_text(json.dumps(split))
    whole = {s.name: s for s in windows.load_dataset(d, split=False)}
    seqs = {s.name: s for s in windows.load_dataset(d, split=sp)}
    assert set(seqs) == {"fixture_waltz_0@0-300", "fixture_waltz_0@650-900", "fixture_waltz_2"}
    s = seqs["fixture_waltz_0@650-900"]
    w = whole["fixture_waltz_0"]
    assert s.split == "train" and np.array_equal(s.motion, w.motion[650:900]) and s.offset == w.offset + 650
    assert np.array_equal(s.feat, w.feat)  # the whole song: offsets index into it
    assert seqs["fixture_waltz_2"].split == "test" and len(seqs["fixture_waltz_2"].motion) == 900
    assert windows.train_ranges("fixture_waltz_0", split) == [(0, 300), (500, 600), (650, 900)]
    assert (
        windows.train_ranges("fixture_waltz_1", split) == [] and windows.train_ranges("fixture_waltz_2", split) is None
    )
    assert windows.split_of("fixture_waltz_1", split) == "train" and windows.split_of("elsewhere", split) is None


need_real = pytest.mark.skipif(
    not (SHARED / "tang2018").is_dir() or not (DATA / "motion" / "index.json").exists(),
    reason=f"real data not found ({SHARED / 'tang2018'} and {DATA / 'motion/index.json'}; set NONSTOP_SHARED_DATA and "
    "run npm run data)",
)


@need_real
def test_no_test_window_within_2cm_of_training():
    sp = json.loads(SPLIT.read_text())
    seqs = A.load_all(DATA, log=lambda m: None)
    names = [s["name"] for s in seqs]
    test = [names.index(n) for n in sp["test"]]
    assert test, "the split holds no test song"
    ranges = {}
    for i, n in enumerate(names):
        if i in test:
            continue
        r = windows.train_ranges(n, sp)
        ranges[i] = [(0, seqs[i]["frames"])] if r is None else r
    res = A.check_split(seqs, test, ranges, stride=10)
    assert res["windows"] > 1000
    assert res["within_radius"] == 0, res
    assert res["min_cm"] > A.RADIUS, res
    # every Tang file is listed, and its split in load_dataset is the json's
    tang = [s for s in seqs if s["source"] == "tang2018"]
    assert all(windows.split_of(s["name"], sp) is not None for s in tang)
    genres = {seqs[i]["genre"] for i in test}
    assert {"cha-cha", "rumba", "waltz"} <= genres, genres
    assert sum(seqs[i]["genre"] == "waltz" for i in test) >= 1


@need_real
def test_load_dataset_follows_the_split():
    sp = json.loads(SPLIT.read_text())
    seqs = windows.load_dataset(DATA)
    test = sorted(s.name for s in seqs if s.split == "test" and s.source == "tang2018")
    assert test == sorted(sp["test"])
    for s in seqs:
        if s.source == "tang2018" and s.split != "test":
            base, span = s.name.split("@")
            a, b = map(int, span.split("-"))
            assert any(r["name"] == base and r["start"] <= a and b <= r["end"] for r in sp["train"] + sp["motion_only"])
            assert len(s.motion) == b - a
    index = {e["name"]: e for e in json.loads((DATA / "motion" / "index.json").read_text())}
    # the index.json written by build_data carries the same test songs (the evaluation reads them from there)
    assert sorted(n for n, e in index.items() if e["split"] == "test" and e["source"] == "tang2018") == test
