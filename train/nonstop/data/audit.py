"""Clip-reuse audit of the motion data and the honest split built from it (issue 18).

Run from train/:
    ../.venv/bin/python -m nonstop.data.audit --data ../data --shared ../../shared/data
        [--split split.json] [--report SPLIT_REPORT.md] [--json ../data/audit/audit.json] [--waltzes N]

The Tang 2018 dances are CAU clips laid end to end, so windows of one dance reappear in others. This command
1. cuts every motion of data/motion/index.json into 1-s windows (60 frames) of root-relative joint positions (FK on the
   SMPL skeleton, every joint minus the pelvis, turned about y so that the pelvis faces +z at the window's first
   frame), and measures each window's distance to the nearest window of every other sequence;
2. reports the unique minutes, which sequences share clips and the groups they form;
3. checks the ChoreoNet CAU annotations against the motion (the same tag in two dances, the uniform beat grid);
4. chooses test songs per genre and cuts every window within RADIUS of a test window out of the training motion, so
   training sequences become frame ranges; writes train/split.json and train/SPLIT_REPORT.md whole.

Distance of two windows (`mean_dist`): the mean over 12 frames (every 5th of the 60) and 16 joints (hips, knees, ankles,
feet, neck, head, shoulders, elbows, wrists) of the joint-to-joint distance, in cm. Candidates are found by brute
force (BLAS) on the flattened windows: RMS distance < CAND (the mean is at most the RMS, and pairs with a mean under
2 cm have an RMS well under CAND: the report prints the largest seen), then the mean is computed. The brute force
runs on the first PCS principal components (a projection never lengthens a distance, so it finds a superset).
"""

import argparse
import json
import os
import time
from pathlib import Path

import numpy as np

from nonstop.data.windows import load_motion
from nonstop.fk import fk
from nonstop.skeleton import JOINT_INDEX, NUM_JOINTS
from nonstop.spec import FPS, GENRES, ROT

TRAIN = Path(__file__).resolve().parents[2]
REPO = TRAIN.parent
WIN = FPS  # 1 s
QSTRIDE = 10  # query windows every 10 frames (the database holds every start)
FSUB = 5  # every 5th frame of a window
JOINTS = [
    JOINT_INDEX[n]
    for n in (
        "left_hip",
        "right_hip",
        "left_knee",
        "right_knee",
        "left_ankle",
        "right_ankle",
        "left_foot",
        "right_foot",
        "neck",
        "head",
        "left_shoulder",
        "right_shoulder",
        "left_elbow",
        "right_elbow",
        "left_wrist",
        "right_wrist",
    )
]
NF = len(range(0, WIN, FSUB))
NP = NF * len(JOINTS)  # joint-frame points per window
RADIUS = 2.0  # cm: closer than this is the same motion
CAND = 6.0  # cm RMS: candidate bound for the mean distance
BLOCK = 256  # query windows per matrix product
PCS = 48  # principal components the search runs on
CHUNK = 20000  # candidate pairs per exact distance batch
GENRE_ORDER = tuple(sorted(GENRES.values()))  # the report's genre rows (spec/genres.json)


# ---------------------------------------------------------------------------------------------------------------
# windows


def root_relative(rotmat: np.ndarray, trans: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(T,24,3,3) local rotations, (T,3) -> joints minus the pelvis (T,24,3) in cm, and per frame the turn about y
    (T,3,3) that takes the pelvis's facing (its z axis on the floor) to +z."""
    pos = fk(rotmat, trans)
    rel = (pos - pos[:, :1]) * 100.0
    f = np.asarray(rotmat, np.float64)[:, 0][:, [0, 2], 2]
    f = f / np.maximum(np.linalg.norm(f, axis=1, keepdims=True), 1e-9)
    s, c = f[:, 0], f[:, 1]
    z, o = np.zeros_like(s), np.ones_like(s)
    Yt = np.stack([c, z, -s, z, o, z, s, z, c], 1).reshape(-1, 3, 3)  # transpose of model.facing
    return rel, Yt


def window_features(rel: np.ndarray, Yt: np.ndarray, starts=None) -> np.ndarray:
    """root-relative joints (T,24,3) cm, turns (T,3,3), window starts (default every start) -> (W, NP*3) float32:
    the window's subsampled joints, turned by its first frame's turn."""
    T = len(rel)
    if starts is None:
        starts = np.arange(max(T - WIN + 1, 0))
    starts = np.asarray(starts, int)
    if len(starts) == 0:
        return np.zeros((0, NP * 3), np.float32)
    sub = rel[:, JOINTS].astype(np.float32)  # (T,J,3)
    out = np.empty((len(starts), NF, len(JOINTS), 3), np.float32)
    for k, d in enumerate(range(0, WIN, FSUB)):
        out[:, k] = np.einsum("wab,wjb->wja", Yt[starts].astype(np.float32), sub[starts + d])
    return out.reshape(len(starts), -1)


def mean_dist(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(..., NP*3) windows -> (...) mean joint-to-joint distance (cm)."""
    d = (a - b).reshape(*np.broadcast_shapes(a.shape, b.shape)[:-1], NP, 3)
    return np.linalg.norm(d, axis=-1).mean(-1)


class Db:
    """Every window of a list of sequences (features at every start), searchable by radius.

    The search runs on the windows' first PCS principal components: a projection never lengthens a difference, so
    every window within `cand` RMS is among those within `cand` there; their exact RMS and mean distance follow."""

    def __init__(self, feats: list[np.ndarray], limits: list[np.ndarray] | None = None) -> None:
        # feats[i]: (W_i, D) windows of sequence i at starts 0..W_i-1; limits[i]: optional bool mask of usable starts
        self.n = len(feats)
        keep = [np.ones(len(f), bool) if limits is None else limits[i] for i, f in enumerate(feats)]
        self.seq = np.concatenate([np.full(int(k.sum()), i) for i, k in enumerate(keep)]).astype(np.int32)
        self.start = np.concatenate([np.nonzero(k)[0] for k in keep]).astype(np.int32)
        self.X = np.concatenate([f[k] for f, k in zip(feats, keep)]) if len(self.seq) else np.zeros((0, NP * 3))
        self.X = self.X.astype(np.float32)
        self.bounds = np.searchsorted(self.seq, np.arange(self.n + 1))  # windows of seq i: bounds[i]:bounds[i+1]
        sample = self.X[:: max(len(self.X) // 20000, 1)].astype(np.float64)
        self.mu = sample.mean(0) if len(sample) else np.zeros(self.X.shape[1])
        if len(sample) > 1:
            c = sample - self.mu
            w, v = np.linalg.eigh(c.T @ c)
            self.V = v[:, ::-1][:, :PCS].astype(np.float32)  # orthonormal: the projection is a contraction
        else:
            self.V = np.eye(self.X.shape[1], PCS, dtype=np.float32)
        self.Z = self.project(self.X)
        self.zsq = (self.Z**2).sum(1)

    def project(self, X: np.ndarray) -> np.ndarray:
        return ((X - self.mu) @ self.V).astype(np.float32)

    def search(self, Q: np.ndarray, skip=None, cand: float = CAND) -> dict:
        """query windows (q,D), skip (q,) sequence to ignore per query (or None) -> dict of
        near (q,n): the smallest mean distance to a window of each sequence (inf: no window with RMS < cand),
        where (q,n): that window's start, db_min (N,): each db window's smallest mean distance to a query (inf: none
        with RMS < cand), ratio: the largest RMS of the pairs with a mean under RADIUS, pairs: how many
        pairs were within cand in the projection and how many in full."""
        q = len(Q)
        out = {
            "near": np.full((q, self.n), np.inf),
            "where": np.full((q, self.n), -1, np.int64),
            "db_min": np.full(len(self.X), np.inf),
            "ratio": 0.0,
            "pairs": [0, 0],
        }
        lim = np.float32(cand * cand * NP)
        for b0 in range(0, q, BLOCK):
            B = Q[b0 : b0 + BLOCK].astype(np.float32)
            Zb = self.project(B)
            d2 = (Zb**2).sum(1)[:, None] + self.zsq[None] - 2.0 * (Zb @ self.Z.T)
            if skip is not None:
                for r, s in enumerate(skip[b0 : b0 + BLOCK]):
                    if s >= 0:
                        d2[r, self.bounds[s] : self.bounds[s + 1]] = np.inf
            r, c = np.nonzero(d2 < lim * 1.0001 + 1.0)  # float32 slack: a superset
            out["pairs"][0] += len(r)
            if not len(r):
                continue
            full = np.concatenate(
                [((B[r[k : k + CHUNK]] - self.X[c[k : k + CHUNK]]) ** 2).sum(1) for k in range(0, len(r), CHUNK)]
            )
            ok = full < cand * cand * NP
            r, c, full = r[ok], c[ok], full[ok]
            out["pairs"][1] += len(r)
            if not len(r):
                continue
            md = np.concatenate(
                [mean_dist(B[r[k : k + CHUNK]], self.X[c[k : k + CHUNK]]) for k in range(0, len(r), CHUNK)]
            )
            close = md < RADIUS
            if close.any():
                out["ratio"] = max(out["ratio"], float(np.sqrt(full[close].max() / NP)))
            np.minimum.at(out["db_min"], c, md)
            sq = self.seq[c]
            order = np.lexsort((md, sq, r))  # by query, then sequence, then distance
            r, c, md, sq = r[order], c[order], md[order], sq[order]
            first = np.ones(len(r), bool)
            first[1:] = (r[1:] != r[:-1]) | (sq[1:] != sq[:-1])
            out["near"][b0 + r[first], sq[first]] = md[first]
            out["where"][b0 + r[first], sq[first]] = self.start[c[first]]
        return out


# ---------------------------------------------------------------------------------------------------------------
# data


def load_all(data_dir: Path, log=print) -> list[dict]:
    """data/motion/index.json -> [{name, genre, source, split, frames, audio_offset, feats (every start)}]."""
    entries = json.loads((data_dir / "motion" / "index.json").read_text())
    out = []
    for e in entries:
        m, _ = load_motion(data_dir / "motion" / f"{e['name']}.npz")
        out.append(prepare(e, m[:, :ROT].reshape(-1, NUM_JOINTS, 3, 3), m[:, ROT:]))
    log(f"{len(out)} sequences, {sum(s['frames'] for s in out)} frames")
    return out


def prepare(entry: dict, rotmat: np.ndarray, trans: np.ndarray) -> dict:
    """index.json row + motion -> the audit's sequence: the row plus frames, rel and Yt (root_relative) and feats
    (a window at every start)."""
    rel, Yt = root_relative(rotmat, trans)
    return {**entry, "frames": len(rel), "feats": window_features(rel, Yt), "rel": rel, "Yt": Yt}


def original_split(shared: Path) -> dict:
    """the shared tang2018/split.json (the old split, by file)."""
    p = shared / "tang2018" / "split.json"
    return json.loads(p.read_text()) if p.exists() else {"train": [], "test": []}


# ---------------------------------------------------------------------------------------------------------------
# 1-2: all pairs, unique minutes, shares, groups


class Union:
    def __init__(self, n: int) -> None:
        self.p = np.arange(n)

    def find(self, a: int) -> int:
        while self.p[a] != a:
            self.p[a] = self.p[self.p[a]]
            a = self.p[a]
        return a

    def join(self, a: int, b: int) -> None:
        a, b = self.find(a), self.find(b)
        if a != b:
            self.p[max(a, b)] = min(a, b)


def all_pairs(seqs: list[dict], db: Db, log=print) -> dict:
    """query windows every QSTRIDE frames of every sequence against every window of every other one ->
    per query: nearest mean distance per other sequence (inf beyond the candidate bound) and its start there."""
    n = len(seqs)
    qseq, qstart = [], []
    for i, s in enumerate(seqs):
        st = np.arange(0, len(s["feats"]), QSTRIDE)
        qseq.append(np.full(len(st), i))
        qstart.append(st)
    qseq, qstart = np.concatenate(qseq), np.concatenate(qstart)
    Q = np.concatenate([seqs[i]["feats"][qstart[qseq == i]] for i in range(n)])
    t0 = time.time()
    r = db.search(Q, skip=qseq)
    log(f"all pairs: {len(Q)} query windows x {len(db.X)} windows in {time.time() - t0:.0f} s")
    log(f"  candidate pairs: {r['pairs'][0]} in the projection, {r['pairs'][1]} within {CAND} cm RMS")
    return {"qseq": qseq, "qstart": qstart, "near": r["near"], "where": r["where"], "ratio": r["ratio"]}


def sharing(seqs: list[dict], ap: dict) -> dict:
    """-> unique minutes, the pair table, groups."""
    n = len(seqs)
    qseq, near = ap["qseq"], ap["near"]
    match = near < RADIUS
    # each cluster of matching windows counted once: a window is new unless it matches a sequence earlier in the
    # index (the first occurrence counts)
    novel = ~(match & (np.arange(n)[None, :] < qseq[:, None])).any(1)
    sec = QSTRIDE / FPS
    tang = np.array([s["source"] == "tang2018" for s in seqs])
    in_tang = tang[qseq]
    genre_q = np.array([s["genre"] for s in seqs])[qseq]
    per_seq = []
    for i, s in enumerate(seqs):
        m = match[qseq == i]
        per_seq.append(
            {
                "name": s["name"],
                "genre": s["genre"],
                "split_old": s.get("split_old", s.get("split")),
                "minutes": s["frames"] / (FPS * 60),
                "shared_any": float(m.any(1).mean()) if len(m) else 0.0,
                "median_nearest_cm": float(np.median(np.minimum(near[qseq == i].min(1), CAND))) if len(m) else CAND,
            }
        )
    pairs = []
    for i in range(n):
        mi = match[qseq == i]
        for j in range(i + 1, n):
            a = float(mi[:, j].mean()) if len(mi) else 0.0
            mj = match[qseq == j]
            b = float(mj[:, i].mean()) if len(mj) else 0.0
            if a > 0 or b > 0:
                pairs.append({"a": seqs[i]["name"], "b": seqs[j]["name"], "share_a": a, "share_b": b})
    pairs.sort(key=lambda p: -max(p["share_a"], p["share_b"]))

    def groups(th: float) -> list[list[str]]:
        g = Union(n)
        for p in pairs:
            if max(p["share_a"], p["share_b"]) > th:
                g.join(names.index(p["a"]), names.index(p["b"]))
        comp = {}
        for i in range(n):
            comp.setdefault(g.find(i), []).append(names[i])
        return sorted(comp.values(), key=lambda c: (-len(c), c))

    names = [s["name"] for s in seqs]
    return {
        "windows": int(len(qseq)),
        "minutes_tang": float(in_tang.sum() * sec / 60),
        "unique_minutes_tang": float(novel[in_tang].sum() * sec / 60),
        "unshared_minutes_tang": float((~match[in_tang].any(1)).sum() * sec / 60),
        "minutes_all": float(len(qseq) * sec / 60),
        "unique_minutes_all": float(novel.sum() * sec / 60),
        "unique_per_genre": {
            g: {
                "minutes": float((in_tang & (genre_q == g)).sum() * sec / 60),
                "unique": float((novel & in_tang & (genre_q == g)).sum() * sec / 60),
            }
            for g in GENRE_ORDER
            if (in_tang & (genre_q == g)).any()
        },
        "per_seq": per_seq,
        "pairs": pairs,
        "groups": {"any": groups(0.0), "5%": groups(0.05), "20%": groups(0.2)},
        "rms_of_close_max": ap["ratio"],
    }


# ---------------------------------------------------------------------------------------------------------------
# 3: CAU annotations


def cau_table(seqs: list[dict], shared: Path) -> list[dict]:
    """-> one row per CAU occurrence: name, tag, beats, position (beats, seconds), motion frames [f0, f1)."""
    by = {s["name"]: s for s in seqs}
    rows = []
    for g in "CRTW":
        p = shared / "choreonet_annotations" / "choreography" / f"{g}.json"
        if not p.exists():
            continue
        for d in json.loads(p.read_text()):
            s = by.get(d["name"])
            if s is None:
                continue
            dur = np.asarray(d["durations"], float)
            B = np.concatenate([[0], np.cumsum(dur)])
            per = (d["end_pos"] - d["start_pos"]) / 25.0 / B[-1]
            f = np.round(FPS * per * B).astype(int)
            for i, tag in enumerate(d["movements"]):
                rows.append(
                    {
                        "name": d["name"],
                        "tag": tag,
                        "beats": float(dur[i]),
                        "beat_s": per,
                        "f0": int(f[i]),
                        "f1": int(f[i + 1]),
                        "t0": f[i] / FPS,
                        "rel": f[i] / max(s["frames"], 1),
                        "frames": s["frames"],
                    }
                )
    return rows


def _seg(s: dict, f0: int, f1: int, n: int = WIN) -> np.ndarray:
    # occurrence -> (n, NP*3 / NF ...) time-scaled to n frames: subsampled joints turned by its first frame
    pos = f0 + (f1 - 1 - f0) * np.arange(n) / (n - 1)
    i0 = np.floor(pos).astype(int)
    a = (pos - i0)[:, None, None]
    i1 = np.minimum(i0 + 1, s["frames"] - 1)
    x = s["rel"][i0][:, JOINTS] * (1 - a) + s["rel"][i1][:, JOINTS] * a
    return x @ s["Yt"][f0].T


def cau_check(seqs: list[dict], rows: list[dict], db: Db, rng: np.random.Generator) -> dict:
    """Same tag in two dances: distance after time-scaling to one length; the shift that aligns them best (windows,
    no scaling); the same for random pairs of different tags (the control); by position in the dance."""
    by = {s["name"]: i for i, s in enumerate(seqs)}
    occ = [r for r in rows if r["tag"] not in ("START", "HOLD") and r["f1"] <= r["frames"] and r["f1"] - r["f0"] >= 30]
    tags = {}
    for k, r in enumerate(occ):
        tags.setdefault(r["tag"], []).append(k)
    pairs = []
    for ks in tags.values():
        for x in range(len(ks)):
            for y in range(x + 1, len(ks)):
                if occ[ks[x]]["name"] != occ[ks[y]]["name"]:
                    pairs.append((ks[x], ks[y], True))
    same = len(pairs)
    for _ in range(min(same, 3000)):
        a, b = rng.integers(0, len(occ), 2)
        if occ[a]["tag"] != occ[b]["tag"] and occ[a]["name"] != occ[b]["name"] and occ[a]["beats"] == occ[b]["beats"]:
            pairs.append((int(a), int(b), False))
    if len(pairs) > 6000:  # keep it a few seconds
        idx = np.sort(rng.choice(len(pairs), 6000, replace=False))
        pairs = [pairs[i] for i in idx]
    out = []
    for a, b, is_same in pairs:
        ra, rb = occ[a], occ[b]
        sa, sb = seqs[by[ra["name"]]], seqs[by[rb["name"]]]
        scaled = float(np.linalg.norm(_seg(sa, ra["f0"], ra["f1"]) - _seg(sb, rb["f0"], rb["f1"]), axis=-1).mean())
        # best shift: the window 1/4 into A's occurrence against B's windows within +-1.5 s of the same spot
        fa = min(ra["f0"] + (ra["f1"] - ra["f0"]) // 4, len(sa["feats"]) - 1)
        fb = rb["f0"] + (fa - ra["f0"])
        lo, hi = max(fb - 90, 0), min(fb + 91, len(sb["feats"]))
        if hi <= lo:
            continue
        d = mean_dist(sa["feats"][fa][None], sb["feats"][lo:hi])
        k = int(np.argmin(d))
        at0 = float(d[fb - lo]) if lo <= fb < hi else float("nan")
        out.append(
            {
                "same": is_same,
                "tag": ra["tag"],
                "genre": sa["genre"],
                "scaled_cm": scaled,
                "best_cm": float(d[k]),
                "shift_frames": lo + k - fb,
                "at_grid_cm": at0,
                "t_a": ra["t0"],
                "t_b": rb["t0"],
                "len_ratio": (rb["f1"] - rb["f0"]) / (ra["f1"] - ra["f0"]),
            }
        )
    return {"occurrences": len(occ), "tags": len(tags), "pairs": out}


def cau_summary(cc: dict) -> dict:
    P = cc["pairs"]
    same = [p for p in P if p["same"]]
    control = [p for p in P if not p["same"]]
    med = lambda v: float(np.median(v)) if len(v) else float("nan")
    q = lambda v, x: float(np.mean(np.asarray(v) < x)) if len(v) else float("nan")
    res = {
        "occurrences": cc["occurrences"],
        "tags": cc["tags"],
        "same_pairs": len(same),
        "control_pairs": len(control),
        "same": {},
        "control": {},
        "by_time": [],
    }
    for key, L in (("same", same), ("control", control)):
        res[key] = {
            "scaled_median_cm": med([p["scaled_cm"] for p in L]),
            "best_median_cm": med([p["best_cm"] for p in L]),
            "best_within_2cm": q([p["best_cm"] for p in L], RADIUS),
            "scaled_within_2cm": q([p["scaled_cm"] for p in L], RADIUS),
        }
    per_genre = {}
    for g in GENRE_ORDER:
        L = [p for p in same if p["genre"] == g]
        if L:
            per_genre[g] = {
                "pairs": len(L),
                "scaled_median_cm": med([p["scaled_cm"] for p in L]),
                "best_median_cm": med([p["best_cm"] for p in L]),
                "best_within_2cm": q([p["best_cm"] for p in L], RADIUS),
                "median_abs_shift_s": med([abs(p["shift_frames"]) / FPS for p in L]),
            }
    res["same_per_genre"] = per_genre
    # the uniform grid along the dance: copies found (best < 2 cm), by the later of the two occurrences' start
    M = [p for p in same if p["best_cm"] < RADIUS]
    for a, b in ((0, 15), (15, 30), (30, 45), (45, 60), (60, 90), (90, 1e9)):
        L = [p for p in same if a <= max(p["t_a"], p["t_b"]) < b]
        Lm = [p for p in M if a <= max(p["t_a"], p["t_b"]) < b]
        if not L:
            continue
        res["by_time"].append(
            {
                "from_s": a,
                "to_s": b if b < 1e9 else None,
                "pairs": len(L),
                "at_grid_median_cm": med([p["at_grid_cm"] for p in L]),
                "best_median_cm": med([p["best_cm"] for p in L]),
                "found": q([p["best_cm"] for p in L], RADIUS),
                "median_abs_shift_s": med([abs(p["shift_frames"]) / FPS for p in Lm]),
                "p90_abs_shift_s": float(np.percentile([abs(p["shift_frames"]) / FPS for p in Lm], 90)) if Lm else None,
            }
        )
    return res


# ---------------------------------------------------------------------------------------------------------------
# 4: the split


def ranges_of(keep: np.ndarray, min_len: int = WIN) -> list[tuple[int, int]]:
    """bool per frame -> maximal runs [a, b) of True at least min_len long."""
    k = np.concatenate([[False], keep, [False]]).astype(np.int8)
    d = np.diff(k)
    a, b = np.nonzero(d == 1)[0], np.nonzero(d == -1)[0]
    return [(int(x), int(y)) for x, y in zip(a, b) if y - x >= min_len]


def cut_near(seqs: list[dict], test: list[int], stride: int = 2, radius: float = RADIUS) -> dict:
    """test sequence indices -> {non-test index: bool per frame (True = kept)}: every window of a non-test sequence
    within `radius` of a test window (test windows every `stride` frames) is cut out, all its 60 frames."""
    test = sorted(set(test))
    others = [i for i in range(len(seqs)) if i not in test]
    db = Db([seqs[i]["feats"] for i in others])
    Q = np.concatenate([seqs[i]["feats"][::stride] for i in test])
    bad = db.search(Q)["db_min"] < radius
    keep = {i: np.ones(seqs[i]["frames"], bool) for i in others}
    for j, st in zip(db.seq[bad], db.start[bad]):
        keep[others[j]][st : st + WIN] = False
    return keep


def check_split(seqs: list[dict], test: list[int], ranges: dict, stride: int = QSTRIDE) -> dict:
    """test windows every `stride` frames against every window inside the training ranges ->
    {windows, within_radius, min_cm (nearest training window, over all test windows)}."""
    others = [i for i in range(len(seqs)) if i not in test]
    limits = []
    for i in others:
        ok = np.zeros(len(seqs[i]["feats"]), bool)
        for a, b in ranges.get(i, []):
            ok[a : max(b - WIN + 1, a)] = True
        limits.append(ok)
    db = Db([seqs[i]["feats"] for i in others], limits)
    Q = np.concatenate([seqs[i]["feats"][::stride] for i in test])
    r = db.search(Q)
    nearest = r["near"].min(1) if r["near"].size else np.full(len(Q), np.inf)
    return {
        "windows": int(len(Q)),
        "within_radius": int((nearest < RADIUS).sum()),
        "min_cm": float(nearest.min()) if len(Q) else float("inf"),
        "median_nearest_cm": float(np.median(np.minimum(nearest, CAND))) if len(Q) else CAND,
    }


def cut_masks(seqs: list[dict], ap: dict) -> dict:
    """-> {(i, t): bool per frame of i, True where the all-pairs table puts a window within RADIUS of sequence t}
    (a query window of i matching t, or a window of i that a query window of t matched; padded by QSTRIDE / 2)."""
    qseq, qstart, near, where = ap["qseq"], ap["qstart"], ap["near"], ap["where"]
    match = near < RADIUS
    h = QSTRIDE // 2
    out = {}
    for q, t in zip(*np.nonzero(match)):
        i = int(qseq[q])
        for a, b, st in ((i, int(t), int(qstart[q])), (int(t), i, int(where[q, t]))):
            m = out.get((a, b))
            if m is None:
                m = out[(a, b)] = np.zeros(seqs[a]["frames"], bool)
            m[max(st - h, 0) : st + WIN + h] = True
    return out


def approx_cut(seqs: list[dict], masks: dict, test: set, paired: list[int], min_len: int, by_genre: bool = False):
    """fast estimate from the all-pairs table: training minutes of `paired` left (runs >= min_len) when `test` is
    held out (by_genre: {genre: minutes})."""
    out = {}
    for i in paired:
        if i in test:
            continue
        keep = np.ones(seqs[i]["frames"], bool)
        for t in test:
            m = masks.get((i, t))
            if m is not None:
                keep &= ~m
        g = seqs[i]["genre"]
        out[g] = out.get(g, 0.0) + sum(b - a for a, b in ranges_of(keep, min_len)) / (FPS * 60)
    return out if by_genre else sum(out.values())


def choose_test(seqs: list[dict], masks: dict, want: dict, min_len: int, log=print) -> tuple[list[int], float]:
    """greedy, then swaps: per slot (genre) the candidate song that leaves the most training minutes with the songs
    chosen; then any test song is swapped for another of its genre while that leaves more. -> (test, estimate)"""
    paired = [i for i, s in enumerate(seqs) if s["source"] == "tang2018" and s["split_old"] != "motion_only"]
    test = set()
    score = lambda t: approx_cut(seqs, masks, t, paired, min_len)
    cur = score(test)
    for g, n in want.items():
        for _ in range(n):
            cands = [i for i in paired if seqs[i]["genre"] == g and i not in test]
            if not cands:
                break
            sc = {i: score(test | {i}) for i in cands}
            best = max(cands, key=lambda i: (sc[i], -i))
            test.add(best)
            cur = sc[best]
            log(f"test {seqs[best]['name']}: about {cur:.1f} training minutes left")
    better = True
    while better:
        better = False
        for t in sorted(test):
            for c in paired:
                if c in test or seqs[c]["genre"] != seqs[t]["genre"]:
                    continue
                sc = score((test - {t}) | {c})
                if sc > cur + 1e-6:
                    test, cur, better = (test - {t}) | {c}, sc, True
                    log(f"swap {seqs[t]['name']} for {seqs[c]['name']}: about {cur:.1f} training minutes left")
                    break
            if better:
                break
    return sorted(test), cur


def tradeoff(seqs: list[dict], masks: dict, want: dict, min_len: int, most: int = 8) -> list[dict]:
    """training minutes left (estimate) for 1..most test waltzes, with the other genres as in want."""
    out = []
    for nw in range(1, most + 1):
        t, sc = choose_test(seqs, masks, {**want, "waltz": nw}, min_len, log=lambda m: None)
        paired = [i for i, s in enumerate(seqs) if s["source"] == "tang2018" and s["split_old"] != "motion_only"]
        g = approx_cut(seqs, masks, set(t), paired, min_len, by_genre=True)
        out.append({"waltzes": nw, "test": [seqs[i]["name"] for i in t], "train_minutes": sc, "per_genre": g})
    return out


def leave_group_out(seqs: list[dict], groups: list[list[str]]) -> list[dict]:
    """per group of two or more (sequences linked by any shared window): hold it out whole -> paired minutes held
    out and left, genres."""
    paired = {s["name"]: s for s in seqs if s["source"] == "tang2018" and s["split_old"] != "motion_only"}
    total = sum(s["frames"] for s in paired.values()) / (FPS * 60)
    out = []
    for g in groups:
        held = sum(paired[n]["frames"] for n in g if n in paired) / (FPS * 60)
        if len(g) > 1 and held > 0:
            genres = sorted({paired[n]["genre"] for n in g if n in paired})
            out.append({"size": len(g), "genres": genres, "held_out": held, "train_minutes": total - held})
    return out


def make_split(seqs: list[dict], test: list[int], min_len: int, stride: int) -> tuple[dict, dict]:
    keep = cut_near(seqs, test, stride)
    ranges = {i: ranges_of(k, WIN) for i, k in keep.items()}
    return keep, ranges


def minutes(seqs, ranges, idx, min_len) -> float:
    return sum(b - a for i in idx for a, b in ranges.get(i, []) if b - a >= min_len) / (FPS * 60)


# ---------------------------------------------------------------------------------------------------------------
# report


def _f(x, d=2):
    return "-" if x is None or (isinstance(x, float) and not np.isfinite(x)) else f"{x:.{d}f}"


def _fc(x, d=2):
    # a nearest distance, capped at the candidate bound
    return f">= {CAND:.0f}" if x is not None and x >= CAND else _f(x, d)


def write_report(path: Path, R: dict) -> None:
    S, C, P = R["sharing"], R["cau"], R["split"]
    L = [
        "# Split report: clip reuse in the Tang 2018 dances, and the honest split",
        "",
        f"Written whole by `{R['command']}` ({R['seconds']:.0f} s on this machine); the split it chose is",
        "`train/split.json`. Nothing here is typed by hand.",
        "",
    ]
    w = L.append
    _method_lines(S, w)
    _unique_lines(S, w)
    _shared_lines(S, w)
    _cau_lines(C, R["cau_reading"], w)
    _split_lines(P, w)
    _split_tables(P, w)
    path.write_text("\n".join(L) + "\n")


def _method_lines(S: dict, w) -> None:
    # how windows are cut, measured and searched
    w("## Method")
    w(f"- Every motion in `data/motion/index.json` ({len(S['per_seq'])} sequences) is cut into 1-s windows")
    w(
        f"  ({WIN} frames at {FPS} fps): joint positions from FK on the SMPL skeleton, minus the pelvis, turned about the"
    )
    w("  vertical so that the pelvis faces +z at the window's first frame.")
    w(f"- Distance of two windows: the mean joint-to-joint distance (cm) over {NF} frames (every {FSUB}th) and")
    w(f"  {len(JOINTS)} joints (hips, knees, ankles, feet, neck, head, shoulders, elbows, wrists).")
    w(f"- Query windows every {QSTRIDE} frames; they are searched against every window (every start) of every other")
    w(f"  sequence by brute force. A candidate is any window with an RMS distance under {CAND} cm; the mean is")
    w("  computed for those (the mean is at most the RMS). The search runs on the windows' first")
    w(f"  {PCS} principal components, which never lengthen a distance, so it misses no window within the bound.")
    w(f"  Among all pairs with a mean under {RADIUS} cm the largest RMS was {S['rms_of_close_max']:.2f} cm, inside")
    w(f"  the {CAND} cm bound.")
    w(f"- Same motion: a mean distance under {RADIUS} cm.")
    w("")


def _unique_lines(S: dict, w) -> None:
    # unique minutes, per genre and per sequence
    w("## Unique minutes")
    w(
        f"- Tang 2018 (paired and motion-only): {S['minutes_tang']:.1f} min of windows. Windows with no match in any other"
    )
    w(f"  sequence: {S['unshared_minutes_tang']:.1f} min. Counting each cluster of matching windows once:")
    w(f"  **{S['unique_minutes_tang']:.1f} unique minutes**.")
    w(f"- All sources: {S['minutes_all']:.1f} min of windows, {S['unique_minutes_all']:.1f} unique.")
    w("- A window counts once: it is unique unless it matches a sequence earlier in `index.json` (so a clip in ten")
    w("  dances counts in the first of them). Repeats within one sequence are not looked for.")
    w("")
    w("| genre (Tang) | minutes | unique minutes |")
    w("|---|---|---|")
    for g, r in S["unique_per_genre"].items():
        w(f"| {g} | {r['minutes']:.1f} | {r['unique']:.1f} |")
    w("")
    w("Per sequence: the share of its 1-s windows that lie within 2 cm of a window of some other sequence, and the")
    w("median distance of its windows to the nearest window elsewhere (old split from `tang2018/split.json`).")
    w("")
    w("| sequence | genre | old split | minutes | shared share | median nearest cm |")
    w("|---|---|---|---|---|---|")
    for r in S["per_seq"]:
        w(
            f"| {r['name']} | {r['genre']} | {r['split_old']} | {r['minutes']:.2f} | {100 * r['shared_any']:.0f}% | "
            f"{_fc(r['median_nearest_cm'])} |"
        )
    w("")


def _shared_lines(S: dict, w) -> None:
    # the pairs of sequences that share clips, and their groups
    w("## Sequences that share clips")
    w(f"{len(S['pairs'])} pairs share at least one window. share a / share b: the share of a's windows with a match in")
    w("b, and of b's in a. The pairs with at least 10% either way:")
    w("")
    w("| a | b | share a | share b |")
    w("|---|---|---|---|")
    for p in S["pairs"]:
        if max(p["share_a"], p["share_b"]) >= 0.10:
            w(f"| {p['a']} | {p['b']} | {100 * p['share_a']:.0f}% | {100 * p['share_b']:.0f}% |")
    w("")
    w("Groups (connected components of sequences linked by a pair sharing more than the threshold):")
    w("")
    for th, gs in S["groups"].items():
        big = [g for g in gs if len(g) > 1]
        w(f"- more than {th} of windows: {len(big)} groups of 2 or more, {len(gs) - len(big)} sequences alone")
        for g in big:
            w(f"  - {len(g)}: {', '.join(g)}")
    w("")


def _cau_lines(C: dict, reading: str, w) -> None:
    # the CAU annotations against the motion, and what they say
    w("## The CAU annotations against the motion")
    w("ChoreoNet's `choreography/{C,R,T,W}.json`: CAU i of a dance spans beats [B_i, B_i+1); with a uniform beat")
    w(
        f"period p = (end_pos - start_pos) / 25 / (total beats) s, motion frames [round({FPS} p B_i), round({FPS} p B_i+1))."
    )
    w(f"{C['occurrences']} occurrences of {C['tags']} tags (START and HOLD left out). For every pair of occurrences of")
    w(f"one tag in two dances ({C['same_pairs']} pairs), and for {C['control_pairs']} random pairs of two different")
    w("tags of the same length in beats (the control):")
    w(f"- *scaled*: both occurrences resampled to {WIN} frames (time-scaled to one length), mean joint distance;")
    w("- *best*: the window a quarter into the first occurrence against the second dance's windows within 1.5 s of the")
    w("  same spot of its occurrence (no scaling): the nearest, and its shift from the grid's spot.")
    w("")
    w("| pairs | scaled median cm | scaled < 2 cm | best median cm | best < 2 cm |")
    w("|---|---|---|---|---|")
    for k in ("same", "control"):
        c = C[k]
        w(
            f"| {k} tag | {_f(c['scaled_median_cm'])} | {100 * c['scaled_within_2cm']:.0f}% | "
            f"{_f(c['best_median_cm'])} | {100 * c['best_within_2cm']:.0f}% |"
        )
    w("")
    w("| genre (same tag) | pairs | scaled median cm | best median cm | best < 2 cm | median shift s |")
    w("|---|---|---|---|---|---|")
    for g, c in C["same_per_genre"].items():
        w(
            f"| {g} | {c['pairs']} | {_f(c['scaled_median_cm'])} | {_f(c['best_median_cm'])} | "
            f"{100 * c['best_within_2cm']:.0f}% | {_f(c['median_abs_shift_s'])} |"
        )
    w("")
    w("The uniform grid along the dance (same-tag pairs, by the later occurrence's start): the distance at the grid's")
    w("own spot, the best within 1.5 s, how many are found (best < 2 cm), and the shift of the found ones.")
    w("")
    w("| later start s | pairs | at grid median cm | best median cm | found | median shift s | 90% shift s |")
    w("|---|---|---|---|---|---|---|")
    for r in C["by_time"]:
        span = f"{r['from_s']}-{r['to_s']}" if r["to_s"] else f"{r['from_s']}+"
        w(
            f"| {span} | {r['pairs']} | {_f(r['at_grid_median_cm'])} | {_f(r['best_median_cm'])} | "
            f"{100 * r['found']:.0f}% | {_f(r['median_abs_shift_s'])} | {_f(r['p90_abs_shift_s'])} |"
        )
    w("")
    w(reading)
    w("")


def _split_lines(P: dict, w) -> None:
    # the split chosen, against the old one
    w("## The split")
    w(f"Rule: {P['rule']}")
    w("")
    w(f"- Test songs ({len(P['test'])}, {P['test_minutes']:.1f} min): {', '.join(P['test'])}.")
    w(f"- Training (paired, ranges of at least {P['min_frames']} frames, what `load_dataset` keeps):")
    w(f"  **{P['train_minutes']:.1f} min** in {P['train_ranges']} ranges of {P['train_files']} files:")
    w("  " + ", ".join(f"{g} {m:.1f}" for g, m in P["train_per_genre"].items()) + ". Cut out near the test songs:")
    w(f"  {P['cut_minutes']:.1f} min. Motion-only (the 5 Tang files without audio, CMU, Bandai):")
    w(f"  {P['motion_only_minutes']:.1f} min left of {P['motion_only_before']:.1f}. Sources other than Tang 2018 that")
    w(f"  lost frames to the cut: {', '.join(P['other_cut']) or 'none'}.")
    w(
        f"- The old split's training had {P['old']['train_minutes']:.1f} min: "
        + ", ".join(f"{g} {m:.1f}" for g, m in P["old"]["train_per_genre"].items())
        + "."
    )
    w(f"- Old split (`tang2018/split.json`): {P['old']['train_minutes']:.1f} training minutes, test")
    w(f"  {', '.join(P['old']['test'])} ({P['old']['test_minutes']:.1f} min). Of its test windows,")
    w(f"  {100 * P['old']['check']['within_radius'] / max(P['old']['check']['windows'], 1):.0f}% lie within 2 cm")
    w(f"  of a training window (median nearest {_fc(P['old']['check']['median_nearest_cm'])} cm). Made honest the")
    w(f"  same way (its test songs held out, their matches cut), it would keep {P['old']['honest_train_minutes']:.1f}")
    w("  training minutes.")
    d_old, d_honest = (
        P["old"]["train_minutes"] - P["train_minutes"],
        P["train_minutes"] - P["old"]["honest_train_minutes"],
    )
    w(f"- So the new split has {d_old:.1f} training minutes fewer than the old (in-sample) one, and {d_honest:.1f}")
    w("  more than the old test songs made honest would leave.")
    w(f"- Leave-one-group-out (below) would hold out all {P['leave_group_out'][0]['size']} sequences of the largest")
    w(f"  group at once ({', '.join(P['leave_group_out'][0]['genres'])}) and keep")
    w(f"  {P['leave_group_out'][0]['train_minutes']:.1f} training minutes, none of that genre.")
    w("")


def _split_tables(P: dict, w) -> None:
    # the check of the split written, how it was chosen, its trade-offs and its ranges
    w("Check (recomputed from the ranges written): test windows against every window inside the training ranges")
    w("(paired and motion-only, every start):")
    w("")
    w("| test windows every | windows | within 2 cm | nearest cm | median nearest cm |")
    w("|---|---|---|---|---|")
    for k, c in P["checked"].items():
        w(
            f"| {k} frames | {c['windows']} | {c['within_radius']} | {_fc(c['min_cm'])} | {_fc(c['median_nearest_cm'])} |"
        )
    w("")
    w("Choosing: greedy (per slot, the song that leaves the most training minutes with those chosen), then swaps")
    w("within a genre while one leaves more. The minutes here are the estimate from the all-pairs table (query windows")
    w("every 10 frames); the figures above are the exact cut's.")
    w("")
    for line in P["choice_log"]:
        w(f"- {line.strip()}")
    w("")
    w("What more test waltzes cost (the same choice for 1 to 8 waltzes, with the cha-cha and rumba counts above):")
    w("")
    gs = [g for g in GENRE_ORDER if any(g in r["per_genre"] for r in P["tradeoff"])]
    w(f"| test waltzes | training minutes left (estimate) | {' | '.join(gs)} | test songs |")
    w("|---|---|" + "---|" * len(gs) + "---|")
    for r in P["tradeoff"]:
        per = " | ".join(f"{r['per_genre'].get(g, 0.0):.1f}" for g in gs)
        w(f"| {r['waltzes']} | {r['train_minutes']:.1f} | {per} | {', '.join(r['test'])} |")
    w("")
    w("Leave-one-group-out instead (each group of sequences linked by any shared window, held out whole; nothing")
    w("else needs cutting):")
    w("")
    w("| group size | genres | held out min | training minutes left |")
    w("|---|---|---|---|")
    for r in P["leave_group_out"]:
        w(f"| {r['size']} | {', '.join(r['genres'])} | {r['held_out']:.1f} | {r['train_minutes']:.1f} |")
    w("")
    w("Per test song: minutes, and the share of its windows that match another test song.")
    w("")
    w("| test song | genre | minutes | shared with other test songs |")
    w("|---|---|---|---|")
    for r in P["test_rows"]:
        w(f"| {r['name']} | {r['genre']} | {r['minutes']:.2f} | {100 * r['shared_test']:.0f}% |")
    w("")
    w(f"Training ranges per file ({FPS}-fps motion frames [start, end); ranges under {WIN} frames are not listed):")
    w("")
    w("| file | frames | kept | ranges |")
    w("|---|---|---|---|")
    for r in P["train_rows"]:
        w(f"| {r['name']} | {r['frames']} | {100 * r['kept']:.0f}% | {r['ranges']} |")
    w("")


def cau_reading(C: dict) -> str:
    """a few sentences of what the CAU figures say, each chosen by the figures."""
    s, c, t, g = C["same"], C["control"], C["by_time"], C["same_per_genre"]
    out = [
        f"Reading: aligned (the best within 1.5 s), two occurrences of one tag lie {s['best_median_cm']:.2f} cm apart "
        f"(median; {100 * s['best_within_2cm']:.0f}% under 2 cm), two different tags {c['best_median_cm']:.2f} cm "
        f"({100 * c['best_within_2cm']:.0f}%)."
    ]
    if g:
        hi = max(g, key=lambda k: g[k]["best_within_2cm"])
        lo = min(g, key=lambda k: g[k]["best_within_2cm"])
        out.append(
            f"Most {hi} occurrences of a tag are copies of one clip ({100 * g[hi]['best_within_2cm']:.0f}% under 2 cm); "
            f"{lo} ones least ({100 * g[lo]['best_within_2cm']:.0f}%)."
        )
    if s["scaled_median_cm"] > 2 * s["best_median_cm"]:
        out.append(
            f"Cut at the uniform grid and time-scaled to one length they lie {s['scaled_median_cm']:.2f} cm apart, "
            "much further than aligned: the grid's CAU boundaries do not fall where the clip starts and ends."
        )
    else:
        out.append(f"Cut at the uniform grid and time-scaled they lie {s['scaled_median_cm']:.2f} cm apart.")
    if len(t) >= 2:
        a, b = t[0], t[-1]
        more = b["at_grid_median_cm"] > a["at_grid_median_cm"] and b["found"] < a["found"]
        out.append(
            f"Along the dance, at the grid's own spot, the pairs whose later occurrence starts in the first "
            f"{a['to_s']} s lie {a['at_grid_median_cm']:.2f} cm apart ({100 * a['found']:.0f}% found within 1.5 s, "
            f"shift {_f(a['median_abs_shift_s'])} s); from {b['from_s']} s on {b['at_grid_median_cm']:.2f} cm "
            f"({100 * b['found']:.0f}% found, shift {_f(b['median_abs_shift_s'])} s)"
            + (": the uniform beat grid drifts from the motion over long dances." if more else ".")
        )
    return " ".join(out)


# ---------------------------------------------------------------------------------------------------------------


def mark_old_split(seqs, old: dict) -> None:
    """sequences, tang2018/split.json -> each sequence's "split_old": its Tang split (test, train, else
    motion_only), another source's own split; motion-only data stays motion_only."""
    for s in seqs:
        if s["source"] == "tang2018":
            s["split_old"] = (
                "test"
                if s["name"] in old.get("test", [])
                else "train"
                if s["name"] in old.get("train", [])
                else "motion_only"
            )
        else:
            s["split_old"] = s.get("split", "train")
        if s.get("split") == "motion_only":
            s["split_old"] = "motion_only"


def split_file(seqs, want: dict, stride: int, test, train_like, mo_like, ranges: dict, checked: dict) -> dict:
    """-> train/split.json: the rule, the test songs, the training and motion-only ranges, what the cut left empty,
    every listed sequence's frames and the check of the ranges."""
    names = [s["name"] for s in seqs]
    return {
        "rule": (
            f"test songs chosen per genre ({', '.join(f'{g} {n}' for g, n in want.items() if n)}) greedily to leave the "
            f"most training motion; every window (1 s, every start) of any other sequence within {RADIUS} cm (mean joint "
            f"distance of root-relative, facing-normalised joints; nonstop.data.audit) of a test window (every {stride} "
            f"frames) is cut out; training is what is left, as frame ranges [start, end) of {FPS}-fps motion frames"
        ),
        "test": [names[i] for i in test],
        "train": [{"name": names[i], "start": a, "end": b} for i in train_like for a, b in ranges.get(i, [])],
        "motion_only": [{"name": names[i], "start": a, "end": b} for i in mo_like for a, b in ranges.get(i, [])],
        "excluded": {
            "train": [names[i] for i in train_like if not ranges.get(i)],
            "motion_only": [names[i] for i in mo_like if not ranges.get(i)],
        },
        "frames": {names[i]: seqs[i]["frames"] for i in test + train_like + mo_like},
        "checked": {
            "max_test_windows_within_2cm": max(c["within_radius"] for c in checked.values()),
            "radius_cm": RADIUS,
            "nearest_training_window_cm": min(c["min_cm"] for c in checked.values()),
            "test_window_strides": [int(k) for k in checked],
            "window_frames": WIN,
            "measure": (
                f"mean distance over {NF} frames (every {FSUB}th) x {len(JOINTS)} joints of pelvis-relative joints, "
                "turned so that the pelvis faces +z at the window's first frame (nonstop.data.audit.mean_dist)"
            ),
        },
    }


def split_rows(seqs, test, listed, ranges: dict, match_t, qseq) -> tuple[list[dict], list[dict]]:
    """-> (per test song: minutes and the share of its windows that match another test song; per listed sequence not
    in test: frames, the share kept and its ranges)."""
    names = [s["name"] for s in seqs]
    test_rows = []
    for i in test:
        m = match_t[qseq == i][:, [t for t in test if t != i]]
        test_rows.append(
            {
                "name": names[i],
                "genre": seqs[i]["genre"],
                "minutes": seqs[i]["frames"] / (FPS * 60),
                "shared_test": float(m.any(1).mean()) if m.size else 0.0,
            }
        )
    train_rows = [
        {
            "name": names[i],
            "frames": seqs[i]["frames"],
            "kept": sum(b - a for a, b in ranges.get(i, [])) / seqs[i]["frames"],
            "ranges": ", ".join(f"{a}-{b}" for a, b in ranges.get(i, [])) or "(none)",
        }
        for i in listed
        if i not in test
    ]
    return test_rows, train_rows


def run(data: Path, shared: Path, split_out: Path, report: Path, json_out: Path, want: dict, min_frames: int,
        stride: int, log=print) -> dict:  # fmt: skip
    t0 = time.time()
    seqs = load_all(data, log)
    old = original_split(shared)
    mark_old_split(seqs, old)
    db = Db([s["feats"] for s in seqs])
    ap = all_pairs(seqs, db, log)
    S = sharing(seqs, ap)
    log(f"unique minutes (Tang): {S['unique_minutes_tang']:.1f} of {S['minutes_tang']:.1f}")
    rows = cau_table(seqs, shared)
    C = cau_summary(cau_check(seqs, rows, db, np.random.default_rng(0)))
    log(f"CAU: {C['same_pairs']} same-tag pairs, best median {C['same']['best_median_cm']:.2f} cm")
    del db

    names = [s["name"] for s in seqs]
    paired = [i for i, s in enumerate(seqs) if s["source"] == "tang2018" and s["split_old"] != "motion_only"]
    mo = [i for i, s in enumerate(seqs) if s["split_old"] == "motion_only"]
    choice = []
    masks = cut_masks(seqs, ap)
    test, _ = choose_test(seqs, masks, want, min_frames, log=lambda m: (choice.append(m), log("  " + m)))
    trade = tradeoff(seqs, masks, {"cha-cha": want.get("cha-cha", 0), "rumba": want.get("rumba", 0)}, min_frames)
    logo = leave_group_out(seqs, S["groups"]["any"])
    keep, ranges = make_split(seqs, test, min_frames, stride)
    checked = {str(k): check_split(seqs, test, ranges, k) for k in sorted({QSTRIDE, stride})}
    log(f"check: {checked}")
    # the old split, as it is and made honest
    old_test = [names.index(n) for n in old.get("test", []) if n in names]
    full = {i: [(0, seqs[i]["frames"])] for i in range(len(seqs)) if i not in old_test}
    old_check = check_split(seqs, old_test, full, QSTRIDE)
    _, old_ranges = make_split(seqs, old_test, min_frames, stride)
    old_train = [i for i in paired if i not in old_test]
    tm = lambda idx: sum(seqs[i]["frames"] for i in idx) / (FPS * 60)
    # listed: every Tang file, and any other sequence the cut touched (the rest stays whole, unlisted)
    touched = lambda i: seqs[i]["source"] == "tang2018" or ranges.get(i) != [(0, seqs[i]["frames"])]
    is_train = lambda i: i in paired or (seqs[i]["source"] != "tang2018" and seqs[i]["split_old"] == "train")
    train_like = [i for i in range(len(seqs)) if i not in test and touched(i) and is_train(i)]
    mo_like = [i for i in range(len(seqs)) if i not in test and touched(i) and not is_train(i)]
    split = split_file(seqs, want, stride, test, train_like, mo_like, ranges, checked)
    split_out.write_text(json.dumps(split, indent=1) + "\n")
    test_rows, train_rows = split_rows(seqs, test, paired + mo, ranges, ap["near"] < RADIUS, ap["qseq"])
    P = {
        "rule": split["rule"],
        "test": split["test"],
        "test_minutes": tm(test),
        "min_frames": min_frames,
        "train_minutes": minutes(seqs, ranges, [i for i in paired if i not in test], min_frames),
        "train_ranges": sum(1 for i in paired if i not in test for a, b in ranges.get(i, []) if b - a >= min_frames),
        "train_files": sum(
            1 for i in paired if i not in test and any(b - a >= min_frames for a, b in ranges.get(i, []))
        ),
        "motion_only_minutes": minutes(seqs, ranges, mo, min_frames),
        "motion_only_before": tm(mo),
        "other_cut": [
            names[i]
            for i in range(len(seqs))
            if seqs[i]["source"] != "tang2018" and ranges.get(i) != [(0, seqs[i]["frames"])]
        ],
        "train_per_genre": {
            g: minutes(seqs, ranges, [i for i in paired if i not in test and seqs[i]["genre"] == g], min_frames)
            for g in GENRE_ORDER
            if any(seqs[i]["genre"] == g for i in paired)
        },
        "cut_minutes": tm([i for i in paired if i not in test])
        - sum(b - a for i in paired if i not in test for a, b in ranges.get(i, [])) / (FPS * 60),
        "checked": checked,
        "choice_log": choice,
        "tradeoff": trade,
        "leave_group_out": logo,
        "test_rows": test_rows,
        "train_rows": train_rows,
        "old": {
            "test": [names[i] for i in old_test],
            "test_minutes": tm(old_test),
            "train_minutes": tm(old_train),
            "train_per_genre": {
                g: tm([i for i in old_train if seqs[i]["genre"] == g])
                for g in GENRE_ORDER
                if any(seqs[i]["genre"] == g for i in old_train)
            },
            "check": old_check,
            "honest_train_minutes": minutes(seqs, old_ranges, old_train, min_frames),
        },
    }
    R = {
        "command": "python -m nonstop.data.audit",
        "seconds": time.time() - t0,
        "sharing": S,
        "cau": C,
        "split": P,
        "cau_reading": cau_reading(C),
    }
    json_out.parent.mkdir(parents=True, exist_ok=True)
    json_out.write_text(json.dumps(R, indent=1, default=float) + "\n")
    write_report(report, R)
    log(f"wrote {split_out}, {report}, {json_out} in {time.time() - t0:.0f} s")
    return R


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--data", type=Path, default=REPO / "data")
    ap.add_argument(
        "--shared", type=Path, default=Path(os.environ.get("NONSTOP_SHARED_DATA", REPO / ".." / "shared" / "data"))
    )
    ap.add_argument("--split", type=Path, default=TRAIN / "split.json")
    ap.add_argument("--report", type=Path, default=TRAIN / "SPLIT_REPORT.md")
    ap.add_argument("--json", type=Path, default=REPO / "data" / "audit" / "audit.json")
    ap.add_argument("--cha-cha", type=int, default=1)
    ap.add_argument("--rumba", type=int, default=1)
    ap.add_argument(
        "--waltzes",
        type=int,
        default=1,
        help="test waltzes: each costs many training minutes (they share a few clips; SPLIT_REPORT.md)",
    )
    ap.add_argument("--min-frames", type=int, default=160, help="training ranges shorter than this are not counted")
    ap.add_argument("--stride", type=int, default=5, help="test windows every N frames for the cut")
    a = ap.parse_args(argv)
    want = {"cha-cha": a.cha_cha, "rumba": a.rumba, "waltz": a.waltzes}
    run(a.data, a.shared, a.split, a.report, a.json, want, a.min_frames, a.stride)


if __name__ == "__main__":
    main()
