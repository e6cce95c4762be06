"""AIST++ training frames cut where they are a held-out motion: no held-out 1-s window within RADIUS of a training one.

The split (aistpp.assign_splits) holds out whole choreographies, but some moments are shared all the same: the
ready pose a basic dance starts from is the same still stance in many sequences. As the Tang split does
(nonstop.data.audit), every training window within RADIUS of a held-out window (every STRIDE frames) is cut from the
training motion; what is left of each training sequence is a list of frame ranges, and units are cut only inside
them (aistpp_units.cut). The check (aist_report.split_check) queries held-out windows every audit.QSTRIDE frames, a
subset of these, so it finds none within RADIUS.

Run from train/ (build.py runs it after the grids): ../.venv/bin/python -m nonstop.data.datasets.aistpp_cut --data DIR;
writes DIR/aistpp_cut.json: {name: [[start, end], ...]} for every training sequence, the frames it keeps.
"""

import argparse
import json
from pathlib import Path

import numpy as np

from nonstop.data import audit
from nonstop.data.motion_io import load_motion

STRIDE = 5  # held-out windows every 5 frames for the cut (the audit's own --stride)
CUT = "aistpp_cut.json"


def window_features(path: Path) -> np.ndarray:
    """motion file -> its 1-s windows at every start (audit.window_features)."""
    m = load_motion(path)
    return audit.window_features(*audit.root_relative(m.rotmat, m.trans))


def cut(data: Path, stride: int = STRIDE) -> dict:
    """built release folder -> {training name: [(start, end)] frame ranges it keeps}."""
    rows = [e for e in json.loads((data / "index.json").read_text()) if e["source"] == "aistpp"]
    train = [e["name"] for e in rows if e["split"] == "train"]
    test = [e["name"] for e in rows if e["split"] == "test"]
    feats = [window_features(data / f"{n}.npz") for n in train]
    db = audit.Db(feats)
    Q = np.concatenate([window_features(data / f"{n}.npz")[::stride] for n in test])
    near = db.search(Q)["db_min"] < audit.RADIUS  # every training window within RADIUS of a held-out one
    out = {}
    for i, n in enumerate(train):
        frames = len(feats[i]) + audit.WIN - 1
        keep = np.ones(frames, bool)
        for s in db.start[db.bounds[i] : db.bounds[i + 1]][near[db.bounds[i] : db.bounds[i + 1]]]:
            keep[s : s + audit.WIN] = False
        out[n] = [list(r) for r in audit.ranges_of(keep, 1)]
    return out


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--data", type=Path, required=True, help="built release (index.json, <name>.npz)")
    a = ap.parse_args(argv)
    r = cut(a.data)
    (a.data / CUT).write_text(json.dumps(r, indent=1))
    frames = {e["name"]: e["frames"] for e in json.loads((a.data / "index.json").read_text())}
    lost = sum(1 for n, v in r.items() if v != [[0, frames[n]]])
    print(f"wrote {a.data / CUT}: {len(r)} training sequences, {lost} of them cut")


if __name__ == "__main__":
    main()
