"""Freezing metric (spec/README.md "Freezing"): per-window pose and translation speed, thresholds, frozen rate."""

import argparse
import json
from collections.abc import Sequence

import numpy as np

from nonstop.skeleton import NUM_JOINTS
from nonstop.spec import FREEZING_WINDOW as WINDOW


def frame_angles(rotmat: np.ndarray) -> np.ndarray:
    """local rotations (T,24,3,3) -> geodesic angle of R_{t-1}^T R_t per pair and joint (T-1,24), radians."""
    rel = np.einsum("tjik,tjil->tjkl", rotmat[:-1].astype(np.float64), rotmat[1:].astype(np.float64))
    # atan2(sin, cos) equals arccos((tr-1)/2) on exact rotations and stays accurate near 0 on float32 input
    cos = (np.trace(rel, axis1=-2, axis2=-1) - 1.0) / 2.0
    axis = np.stack(
        [rel[..., 2, 1] - rel[..., 1, 2], rel[..., 0, 2] - rel[..., 2, 0], rel[..., 1, 0] - rel[..., 0, 1]], -1
    )
    return np.arctan2(np.linalg.norm(axis, axis=-1) / 2.0, cos)


def window_deltas(rotmat: np.ndarray, trans: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """motion (T,24,3,3), (T,3) -> (delta_pose (W,), delta_trans (W,)) over non-overlapping 60-frame windows."""
    rotmat, trans = np.asarray(rotmat), np.asarray(trans, dtype=np.float64)
    W = len(rotmat) // WINDOW
    dp, dt = np.zeros(W), np.zeros(W)
    for w in range(W):
        s = slice(w * WINDOW, (w + 1) * WINDOW)
        dp[w] = frame_angles(rotmat[s]).mean()
        dt[w] = np.linalg.norm(np.diff(trans[s], axis=0), axis=-1).mean()
    return dp, dt


def frozen_flags(
    delta_pose: np.ndarray, delta_trans: np.ndarray, pose_threshold: float, trans_threshold: float
) -> np.ndarray:
    """per-window deltas -> bool (W,): frozen when both are at or below their thresholds."""
    return (np.asarray(delta_pose) <= pose_threshold) & (np.asarray(delta_trans) <= trans_threshold)


def thresholds(motions: Sequence[tuple[np.ndarray, np.ndarray]]) -> dict[str, float]:
    """[(rotmat, trans), ...] training motions -> {pose_threshold, trans_threshold}: 25th percentiles over windows."""
    dps, dts = zip(*[window_deltas(r, t) for r, t in motions])
    dp, dt = np.concatenate(dps), np.concatenate(dts)
    if len(dp) == 0:
        raise ValueError("freezing thresholds: no 60-frame window in the training motions")
    return {"pose_threshold": float(np.percentile(dp, 25)), "trans_threshold": float(np.percentile(dt, 25))}


def freezing_rate(
    motions: Sequence[tuple[np.ndarray, np.ndarray]], pose_threshold: float, trans_threshold: float
) -> float:
    """[(rotmat, trans), ...] -> fraction of all windows that are frozen."""
    flags = [frozen_flags(*window_deltas(r, t), pose_threshold, trans_threshold) for r, t in motions]
    flags = np.concatenate(flags) if flags else np.zeros(0, bool)
    return float(flags.mean()) if len(flags) else 0.0


def _rot_y(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def _rot_x(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def vector_motions() -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """the motions of spec/vectors/freezing.json: name -> (rotmat (T,24,3,3), trans (T,3)), all deterministic."""
    rng = np.random.default_rng(7)
    base = np.stack([_rot_y(a) @ _rot_x(b) for a, b in rng.uniform(-0.5, 0.5, (NUM_JOINTS, 2))])

    def make(T: int, speed: float, trans_speed: float, still_from: int | None = None) -> tuple[np.ndarray, np.ndarray]:
        t = np.arange(T, dtype=np.float64)
        if still_from is not None:
            t = np.minimum(t, still_from)
        ph = rng.uniform(0, 2 * np.pi, NUM_JOINTS)
        rot = np.stack(
            [np.stack([base[j] @ _rot_x(speed * np.sin(0.1 * ti + ph[j])) for j in range(NUM_JOINTS)]) for ti in t]
        )
        trans = np.stack([trans_speed * t, 0.9 + 0.0 * t, 0.5 * trans_speed * t], -1)
        return rot, trans

    return {
        "still": make(WINDOW, 0.0, 0.0),
        "moving": make(2 * WINDOW, 0.4, 0.01),
        "moving_then_still": make(2 * WINDOW + 10, 0.4, 0.01, still_from=WINDOW),  # trailing 10 frames dropped
        "sway_in_place": make(WINDOW + 1, 0.4, 0.0),  # moves the joints, not the root
        "slide": make(WINDOW, 0.0, 0.01),  # still joints, moving root: not frozen
        "slow_drift": make(WINDOW, 0.02, 0.001),  # both below the thresholds: frozen
    }


def write_vectors(path: str, pose_threshold: float = 0.005, trans_threshold: float = 0.002) -> None:
    """spec/vectors/freezing.json: motions + expected per-window delta_pose, delta_trans, frozen for given thresholds."""
    out = {
        "description": "Freezing test vectors (spec/README.md Freezing), written by train/nonstop/eval/freezing.py "
        "write_vectors. angle per joint = atan2(|v|/2, (trace-1)/2), v = (r21-r12, r02-r20, r10-r01) of "
        "R_{t-1}^T R_t. rotmat is (T,24,3,3) row-major flattened per frame (216), trans (T,3).",
        "pose_threshold": pose_threshold,
        "trans_threshold": trans_threshold,
        "motions": [],
    }
    for name, (rot, trans) in vector_motions().items():
        rot, trans = np.round(rot, 6), np.round(trans, 6)  # the expectations are computed from the stored numbers
        dp, dt = window_deltas(rot, trans)
        out["motions"].append(
            {
                "name": name,
                "frames": len(rot),
                "rotmat": [[float(v) for v in f] for f in rot.reshape(len(rot), -1)],
                "trans": [[float(v) for v in f] for f in trans],
                "delta_pose": dp.tolist(),
                "delta_trans": dt.tolist(),
                "frozen": frozen_flags(dp, dt, pose_threshold, trans_threshold).tolist(),
            }
        )
    with open(path, "w") as f:
        json.dump(out, f, separators=(",", ":"))


def main() -> None:
    ap = argparse.ArgumentParser(
        description="writes spec/vectors/freezing.json (run evaluation: nonstop.eval.run_report)"
    )
    ap.add_argument("--vectors", required=True)
    write_vectors(ap.parse_args().vectors)


if __name__ == "__main__":
    main()
