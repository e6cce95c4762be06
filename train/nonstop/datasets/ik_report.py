"""Converts every Tang 2018 sequence and prints the IK quality figures (per file, per genre, per joint).

Run from train/: ../.venv/bin/python -m nonstop.datasets.ik_report [--shared DIR] [--limit N]
"""
import argparse
import os
import time
from pathlib import Path

import numpy as np

from ..fk import fk
from ..rotations import geodesic_angle
from ..skeleton import JOINT_NAMES
from . import tang2018 as tg
from .ik import marker_positions

MAX_DEG = 30.0
SRC_BONES = list(tg.BONES.values()) + [(0, 1), (3, 12)]


def default_shared() -> Path:
    return Path(os.environ.get("NONSTOP_SHARED_DATA", Path(__file__).resolve().parents[3] / ".." / "shared" / "data"))


def source_bone_speed(P: np.ndarray) -> np.ndarray:
    """(N,23,3) points -> (N-1,) largest direction change of any source bone per frame pair, in degrees per 1/60 s."""
    worst = np.zeros(len(P) - 1)
    for a, b in SRC_BONES:
        d = P[:, b] - P[:, a]
        d /= np.linalg.norm(d, axis=-1, keepdims=True)
        ang = np.degrees(np.arccos(np.clip((d[1:] * d[:-1]).sum(-1), -1, 1)))
        worst = np.maximum(worst, ang)
    return worst * tg.SRC_FPS / tg.FPS


def metrics(motion, fit: tg.Fit, tf: tg.TangFile) -> dict:
    """One converted file -> the report's figures."""
    mk = marker_positions(fit.R, fit.trans, fit.markers, fit.offsets)
    err = np.linalg.norm(mk - fit.targets, axis=-1)  # (N, M) metres
    n_joint = len(tg.JOINT_POINTS)
    R = motion.rotmat.astype(np.float64)
    ang = np.degrees(geodesic_angle(R[:-1], R[1:]))  # (T60-1, 24)
    src = source_bone_speed(tf.points)
    fast = np.argwhere(ang > MAX_DEG)
    src_i = np.minimum((fast[:, 0] * tg.SRC_FPS / tg.FPS).astype(int), len(src) - 1)
    unexcused = int((src[src_i] < MAX_DEG).sum()) if len(fast) else 0
    feet = fk(R, motion.trans)[:, list(tg.FOOT_JOINTS), 1]
    spread = {f"{a}-{b}": float(np.std(np.linalg.norm(tf.points[:, a] - tf.points[:, b], axis=-1)))
              for a, b in tg.BONES.values()}
    lr = [abs(np.median(np.linalg.norm(tf.points[:, a] - tf.points[:, b], axis=-1))
              - np.median(np.linalg.norm(tf.points[:, c] - tf.points[:, d], axis=-1)))
          for (a, b), (c, d) in zip(list(tg.BONES.values())[0::2], list(tg.BONES.values())[1::2])]
    return {
        "name": tf.name, "genre": tg.GENRES.get(tf.genre, "unknown"), "frames25": len(fit.R),
        "mean_err_cm": float(err[:, :n_joint].mean() * 100),
        "all_points_err_cm": float(err.mean() * 100),
        "per_point_err_cm": {int(s): float(e * 100) for s, e in zip(fit.names, err.mean(0))},
        "bone_std_cm": float(np.mean(list(spread.values())) * 100),
        "lr_diff_cm": float(np.mean(lr) * 100),
        "max_deg_per_frame60": float(ang.max()), "max_joint": JOINT_NAMES[int(np.unravel_index(ang.argmax(),
                                                                                               ang.shape)[1])],
        "over_30": int(len(fast)), "over_30_unexcused": unexcused,
        "feet_min_cm": float(feet.min() * 100), "src_max_deg_per_frame60": float(src.max()),
    }


def print_report(rows: list, seconds: float) -> None:
    """Per-file, per-genre and per-point tables (plain text, also pasted into DATA_REPORT.md)."""
    print(f"{'file':<12} {'genre':<8} {'frames':>6} {'err cm':>6} {'all pts':>7} {'bone std':>8} {'L/R diff':>8} "
          f"{'max deg':>7} {'>30':>4} {'>30 src slow':>12} {'feet min cm':>11}")
    for r in rows:
        print(f"{r['name']:<12} {r['genre']:<8} {r['frames25']:>6} {r['mean_err_cm']:>6.2f} {r['all_points_err_cm']:>7.2f}"
              f" {r['bone_std_cm']:>8.2f} {r['lr_diff_cm']:>8.2f} {r['max_deg_per_frame60']:>7.1f} {r['over_30']:>4}"
              f" {r['over_30_unexcused']:>12} {r['feet_min_cm']:>11.2f}")
    print("\nper genre (frame-weighted mean error, worst file, bone std, max deg/frame):")
    for g in sorted({r["genre"] for r in rows}):
        rs = [r for r in rows if r["genre"] == g]
        w = np.array([r["frames25"] for r in rs], float)
        print(f"  {g:<8} files {len(rs):>2}  err {np.average([r['mean_err_cm'] for r in rs], weights=w):.2f} cm"
              f"  worst {max(r['mean_err_cm'] for r in rs):.2f}  bone std {np.mean([r['bone_std_cm'] for r in rs]):.2f}"
              f"  L/R {np.mean([r['lr_diff_cm'] for r in rs]):.2f}  max deg {max(r['max_deg_per_frame60'] for r in rs):.1f}")
    print("\nper source point (mean over files, cm):")
    pts = sorted(rows[0]["per_point_err_cm"])
    names = {**{s: n for s, n in tg.JOINT_POINTS.items()}, 0: "head A", 1: "head B", 19: "L heel", 10: "R heel",
             21: "L hand extra", 22: "R hand extra"}
    for s in pts:
        print(f"  {s:>2} {names[s]:<16} {np.mean([r['per_point_err_cm'][s] for r in rows]):.2f}")
    allw = np.array([r["frames25"] for r in rows], float)
    print(f"\nALL {len(rows)} files: mapped-joint error {np.average([r['mean_err_cm'] for r in rows], weights=allw):.2f}"
          f" cm (worst file {max(r['mean_err_cm'] for r in rows):.2f}); max rotation per 60 fps frame "
          f"{max(r['max_deg_per_frame60'] for r in rows):.1f} deg; >30 deg with slow source: "
          f"{sum(r['over_30_unexcused'] for r in rows)}; lowest foot {min(r['feet_min_cm'] for r in rows):.3f} cm; "
          f"{seconds:.0f} s")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--shared", type=Path, default=default_shared())
    ap.add_argument("--limit", type=int, default=0, help="only the first N files (0 = all)")
    a = ap.parse_args()
    files = tg.list_files(a.shared / "tang2018")
    if not files:
        raise SystemExit(f"{a.shared / 'tang2018'}: no DANCE_*.npz files")
    files = files[: a.limit] if a.limit else files
    t0 = time.time()
    rows = []
    for path, split, audio in files:
        m, fit, tf = tg.convert_file(path, split, audio)
        rows.append(metrics(m, fit, tf))
        print(f"  {tf.name}: {rows[-1]['mean_err_cm']:.2f} cm", flush=True)
    print_report(rows, time.time() - t0)


if __name__ == "__main__":
    main()
