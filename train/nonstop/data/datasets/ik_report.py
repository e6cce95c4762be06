"""Converts every Tang 2018 sequence and prints the IK quality figures (per file, per genre, per joint).

Run from train/: ../.venv/bin/python -m nonstop.data.datasets.ik_report [--shared DIR] [--limit N] [--files DANCE_R_4,...]
    [--frames A:B] [--iters N]
"""

import argparse
import os
import time
from pathlib import Path

import numpy as np
import torch

from nonstop.data.datasets import tang2018 as tg
from nonstop.data.datasets.ik import marker_positions
from nonstop.fk import fk
from nonstop.rotations import geodesic_angle
from nonstop.skeleton import JOINT_INDEX as J
from nonstop.skeleton import JOINT_NAMES, NUM_JOINTS, PARENTS, children

MAX_DEG = 30.0
VERSION = 2  # of the converter and of these rows: build_data reconverts files whose cached row is older


def _segments() -> list[tuple[object, object, set]]:
    # source segments (end point a, end point b, SMPL joints whose global rotation turns it); a point is an index or a
    # pair of indices (their midpoint)
    segs = [(a, b, {int(PARENTS[J[child]])}) for child, (a, b) in tg.BONES.items()]
    sh, head = (3, 12), (0, 1)
    segs += [
        (2, sh, {J[n] for n in ("pelvis", "spine1", "spine2", "spine3")}),
        (3, 12, {J[n] for n in ("spine1", "spine2", "spine3", "left_collar", "right_collar")}),
        (sh, head, {J["spine3"], J["neck"]}),
        (0, 1, {J["head"]}),
        (18, 19, {J["left_ankle"]}),
        (9, 10, {J["right_ankle"]}),
        (14, 21, {J["left_wrist"]}),
        (5, 22, {J["right_wrist"]}),
    ]
    return segs


SEGMENTS = _segments()


def default_shared() -> Path:
    return Path(os.environ.get("NONSTOP_SHARED_DATA", Path(__file__).resolve().parents[4] / ".." / "shared" / "data"))


def _point(P, a):
    # (N,23,3), index or pair -> (N,3)
    return P[:, a] if isinstance(a, int) else 0.5 * (P[:, a[0]] + P[:, a[1]])


def source_joint_speed(P: np.ndarray) -> np.ndarray:
    """(N,23,3) points -> (N-1, 24): per 25 fps frame pair and SMPL joint j, the fastest direction change of the source
    segments that j's local rotation depends on (those turned by j's parent, by j, or by j's children), in degrees
    per 1/60 s (the 60 fps path is a slerp, so a 25 fps step spreads evenly over 60/25 frames)."""
    speed = np.zeros((len(P) - 1, NUM_JOINTS))
    for a, b, drivers in SEGMENTS:
        d = _point(P, b) - _point(P, a)
        d /= np.maximum(np.linalg.norm(d, axis=-1, keepdims=True), 1e-9)
        ang = np.degrees(np.arccos(np.clip((d[1:] * d[:-1]).sum(-1), -1, 1)))
        for j in range(1, NUM_JOINTS):
            if drivers & ({int(PARENTS[j]), j} | set(children(j))):
                speed[:, j] = np.maximum(speed[:, j], ang)
        if 0 in drivers:
            speed[:, 0] = np.maximum(speed[:, 0], ang)
    return speed * tg.SRC_FPS / tg.FPS


def source_speed_at_60(src: np.ndarray, n60: int) -> np.ndarray:
    """(N-1, 24) per 25 fps pair -> (n60-1, 24) per 60 fps pair: the larger of the (one or two) source steps that the
    60 fps step k -> k+1 overlaps."""
    k = np.arange(n60 - 1)
    i0 = np.minimum((k * tg.SRC_FPS // tg.FPS).astype(int), len(src) - 1)
    i1 = np.minimum(((k + 1) * tg.SRC_FPS - 1) // tg.FPS, len(src) - 1).astype(int)
    return np.maximum(src[i0], src[i1])


def metrics(motion, fit: tg.Fit, tf: tg.TangFile) -> dict:
    """One converted file -> the report's figures."""
    mk = marker_positions(fit.R, fit.trans, fit.markers, fit.offsets)
    err = np.linalg.norm(mk - fit.targets, axis=-1)  # (N, M) metres
    n_joint = len(tg.JOINT_POINTS)
    R = motion.rotmat.astype(np.float64)
    ang = np.degrees(geodesic_angle(R[:-1], R[1:]))  # (T60-1, 24)
    src = source_speed_at_60(source_joint_speed(tf.points), len(R))
    fast = ang > MAX_DEG
    unexcused = fast & (src <= MAX_DEG)
    meas = ~fit.interpolated
    feet = fk(R, motion.trans)[:, list(tg.FOOT_JOINTS), 1]
    spread = {
        f"{a}-{b}": float(np.std(np.linalg.norm(tf.points[:, a] - tf.points[:, b], axis=-1)))
        for a, b in tg.BONES.values()
    }
    lr = [
        abs(
            np.median(np.linalg.norm(tf.points[:, a] - tf.points[:, b], axis=-1))
            - np.median(np.linalg.norm(tf.points[:, c] - tf.points[:, d], axis=-1))
        )
        for (a, b), (c, d) in zip(list(tg.BONES.values())[0::2], list(tg.BONES.values())[1::2])
    ]
    return {
        "version": VERSION,
        "name": tf.name,
        "genre": tg.GENRES.get(tf.genre, "unknown"),
        "frames25": len(fit.R),
        "mean_err_cm": float(err[:, :n_joint].mean() * 100),
        "measured_err_cm": float(err[meas, :n_joint].mean() * 100),
        "interpolated_frames": int(fit.interpolated.sum()),
        "all_points_err_cm": float(err.mean() * 100),
        "per_point_err_cm": {int(s): float(e * 100) for s, e in zip(fit.names, err.mean(0))},
        "bone_std_cm": float(np.mean(list(spread.values())) * 100),
        "lr_diff_cm": float(np.mean(lr) * 100),
        "max_deg_per_frame60": float(ang.max()),
        "max_joint": JOINT_NAMES[int(np.unravel_index(ang.argmax(), ang.shape)[1])],
        "over_30": int(fast.sum()),
        "over_30_unexcused": int(unexcused.sum()),
        "unexcused_cases": [
            [int(k), JOINT_NAMES[j], round(float(ang[k, j]), 1), round(float(src[k, j]), 1)]
            for k, j in np.argwhere(unexcused)
        ],
        "feet_min_cm": float(feet.min() * 100),
        "src_max_deg_per_frame60": float(src.max()),
    }


def point_spread(P: np.ndarray) -> dict:
    """(N,23,3) source points -> {point: mean std (cm) over the frames of the length of each source bone at that
    point}: how much the source itself stretches where a rigid skeleton has to meet it."""
    out = {}
    for s in range(P.shape[1]):
        stds = [
            np.std(np.linalg.norm(P[:, a] - P[:, b], axis=-1))
            for a, b, _ in SEGMENTS
            if isinstance(a, int) and isinstance(b, int) and s in (a, b)
        ]
        out[s] = float(np.mean(stds) * 100) if stds else float("nan")
    return out


def _per_point(r: dict) -> dict:
    # a row's per-point errors keyed by int (json turns the keys into strings)
    return {int(k): v for k, v in r["per_point_err_cm"].items()}


def print_report(rows: list, seconds: float, spreads: list | None = None) -> None:
    """Per-file, per-genre and per-point tables (plain text, also pasted into DATA_REPORT.md); spreads: point_spread
    of each file, printed next to the per-point errors."""
    print(
        f"{'file':<12} {'genre':<8} {'frames':>6} {'interp':>6} {'err cm':>6} {'measured':>8} {'all pts':>7} "
        f"{'bone std':>8} {'L/R diff':>8} {'max deg':>7} {'>30':>4} {'>30 src slow':>12} {'feet min cm':>11}"
    )
    for r in rows:
        print(
            f"{r['name']:<12} {r['genre']:<8} {r['frames25']:>6} {r['interpolated_frames']:>6} {r['mean_err_cm']:>6.2f}"
            f" {r['measured_err_cm']:>8.2f} {r['all_points_err_cm']:>7.2f} {r['bone_std_cm']:>8.2f}"
            f" {r['lr_diff_cm']:>8.2f} {r['max_deg_per_frame60']:>7.1f} {r['over_30']:>4} {r['over_30_unexcused']:>12}"
            f" {r['feet_min_cm']:>11.2f}"
        )
    for r in rows:
        for k, joint, deg, src in r["unexcused_cases"]:
            print(f"  unexcused: {r['name']} 60 fps frame {k} {joint} {deg} deg (source {src} deg)")
    print("\nper genre (frame-weighted mean error, worst file, bone std, max deg/frame):")
    for g in sorted({r["genre"] for r in rows}):
        rs = [r for r in rows if r["genre"] == g]
        w = np.array([r["frames25"] for r in rs], float)
        print(
            f"  {g:<8} files {len(rs):>2}  err {np.average([r['mean_err_cm'] for r in rs], weights=w):.2f} cm"
            f"  worst {max(r['mean_err_cm'] for r in rs):.2f}  bone std {np.mean([r['bone_std_cm'] for r in rs]):.2f}"
            f"  L/R {np.mean([r['lr_diff_cm'] for r in rs]):.2f}  max deg {max(r['max_deg_per_frame60'] for r in rs):.1f}"
        )
    print("\nper source point (mean over files, cm): fit error | std of the source's own bone lengths at that point")
    pts = sorted(int(k) for k in rows[0]["per_point_err_cm"])
    names = {
        **{s: n for s, n in tg.JOINT_POINTS.items()},
        0: "head A",
        1: "head B",
        19: "L heel",
        10: "R heel",
        21: "L hand extra",
        22: "R hand extra",
    }
    for s in pts:
        sp = f"  | {np.mean([x[s] for x in spreads]):5.2f}" if spreads else ""
        print(f"  {s:>2} {names[s]:<16} {np.mean([_per_point(r)[s] for r in rows]):5.2f}{sp}")
    allw = np.array([r["frames25"] for r in rows], float)
    print(
        f"\nALL {len(rows)} files: mapped-joint error {np.average([r['mean_err_cm'] for r in rows], weights=allw):.2f}"
        f" cm (worst file {max(r['mean_err_cm'] for r in rows):.2f}); max rotation per 60 fps frame "
        f"{max(r['max_deg_per_frame60'] for r in rows):.1f} deg; >30 deg with slow source: "
        f"{sum(r['over_30_unexcused'] for r in rows)}; lowest foot {min(r['feet_min_cm'] for r in rows):.3f} cm; "
        f"{seconds:.0f} s"
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--shared", type=Path, default=default_shared())
    ap.add_argument("--limit", type=int, default=0, help="only the first N files (0 = all)")
    ap.add_argument("--files", default="", help="comma-separated names (DANCE_R_4,...) instead of all")
    ap.add_argument("--frames", default="", help="A:B, only source frames A..B-1 of each file (for quick looks)")
    ap.add_argument("--iters", type=int, default=tg.ITERS)
    ap.add_argument("--threads", type=int, default=1)
    a = ap.parse_args()
    torch.set_num_threads(a.threads)
    files = tg.list_files(a.shared / "tang2018")
    if not files:
        raise SystemExit(f"{a.shared / 'tang2018'}: no DANCE_*.npz files")
    if a.files:
        want = a.files.split(",")
        files = [f for f in files if f[0].stem in want]
        missing = set(want) - {f[0].stem for f in files}
        if missing:
            raise SystemExit(f"{a.shared / 'tang2018'}: no such files {sorted(missing)}")
    files = files[: a.limit] if a.limit else files
    lo, hi = (int(x) if x else None for x in a.frames.split(":")) if a.frames else (None, None)
    t0 = time.time()
    rows, spreads = [], []
    for path, split, audio in files:
        tf = tg.read_tang(path)
        tf = tg.TangFile(tf.name, tf.genre, tf.points[lo:hi], tf.center[lo:hi], tf.start_position + (lo or 0))
        fit = tg.fit_points(tf.points, a.iters)
        m = tg.to_motion(tf, fit, split, audio)
        rows.append(metrics(m, fit, tf))
        spreads.append(point_spread(tf.points))
        print(f"  {tf.name}: {rows[-1]['mean_err_cm']:.2f} cm", flush=True)
    print_report(rows, time.time() - t0, spreads)


if __name__ == "__main__":
    main()
