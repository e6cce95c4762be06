"""Tang et al. 2018 "Dance with Melody" points (25 fps, cm, 23 root-relative points + drifting centre) -> SMPL motion.

Steps: per-file SMPL skeleton scaled to the dancer (bone lengths = median source distances) -> find the source's
interpolated frames (runs where every point moves on a straight line: the source filled gaps linearly, so bones
shrink to chords there) -> aim initialisation -> batched LBFGS marker IK over the measured frames (pass 1 on joint points and head points; pass 2 adds heel and extra hand
points with offsets measured from pass 1) -> interpolated frames slerped between the measured frames around them
-> slerp to 60 fps -> horizontal path from the centre, scaled by leg length
to the standard SMPL skeleton -> root height re-derived from the feet (lower envelope of the lowest foot, so feet touch
y = 0 and never go under). Motion frame 0 plays at start_position / 25 s of the song.
"""

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.ndimage import gaussian_filter1d, maximum_filter1d, minimum_filter1d

from nonstop.data.datasets import ik
from nonstop.data.motion_io import FPS, Motion
from nonstop.fk import fk
from nonstop.rotations import matrix_to_quat, quat_to_matrix, resample_linear, resample_rotations, slerp_quat
from nonstop.skeleton import JOINT_INDEX as J
from nonstop.skeleton import OFFSETS, PARENTS, rest_joints
from nonstop.spec import GENRES  # one-letter genre code -> genre (spec/genres.json)

SRC_FPS = 25
ITERS = 40  # LBFGS iterations of pass 1 (pass 2 gets half): 2.0 cm on DANCE_W_3 against 1.7 cm at 150, 3x faster
FOOT_JOINTS = (J["left_ankle"], J["right_ankle"], J["left_foot"], J["right_foot"])

# source point index -> SMPL joint it marks (the inferred table in tang2018/README.md)
JOINT_POINTS = {
    2: "pelvis",
    16: "left_hip",
    7: "right_hip",
    17: "left_knee",
    8: "right_knee",
    18: "left_ankle",
    9: "right_ankle",
    20: "left_foot",
    11: "right_foot",
    12: "left_shoulder",
    3: "right_shoulder",
    13: "left_elbow",
    4: "right_elbow",
    14: "left_wrist",
    5: "right_wrist",
    15: "left_hand",
    6: "right_hand",
}
HEAD_POINTS = {0: -1.0, 1: +1.0}  # head point A is on the right (-x), B on the left (+x)
EXTRA_POINTS = {19: "left_ankle", 10: "right_ankle", 21: "left_wrist", 22: "right_wrist"}  # heels, hand points
# SMPL child joint -> source pair whose median distance is that bone's length
BONES = {
    "left_hip": (2, 16),
    "right_hip": (2, 7),
    "left_knee": (16, 17),
    "right_knee": (7, 8),
    "left_ankle": (17, 18),
    "right_ankle": (8, 9),
    "left_foot": (18, 20),
    "right_foot": (9, 11),
    "left_elbow": (12, 13),
    "right_elbow": (3, 4),
    "left_wrist": (13, 14),
    "right_wrist": (4, 5),
    "left_hand": (14, 15),
    "right_hand": (5, 6),
}
TORSO = ("spine1", "spine2", "spine3", "neck", "left_collar", "right_collar", "left_shoulder", "right_shoulder")
# (joint, child) pairs whose twist about the joint's bone no marker sees: unwrapped for continuity after each pass
TWIST_PAIRS = tuple(
    (J[a], J[b])
    for side in ("left", "right")
    for a, b in (
        (f"{side}_elbow", f"{side}_wrist"),
        (f"{side}_shoulder", f"{side}_elbow"),
        (f"{side}_knee", f"{side}_ankle"),
        (f"{side}_hip", f"{side}_knee"),
    )
)
FIXED = ("left_foot", "right_foot", "left_hand", "right_hand")  # no marker sees these rotations
WEIGHTS = ik.IKWeights(
    strong_prior=(J["left_collar"], J["right_collar"]),
    strong=2e-3,
    equal_groups=((J["spine1"], J["spine2"], J["spine3"]),),
    equal=1e-2,
)


@dataclass
class TangFile:
    name: str
    genre: str  # one letter
    points: np.ndarray  # (N,23,3) metres, root-relative
    center: np.ndarray  # (N,3) metres
    start_position: int


@dataclass
class Fit:
    R: np.ndarray  # (N,24,3,3) at 25 fps
    trans: np.ndarray  # (N,3) in the root-relative frame, scaled skeleton
    offsets: np.ndarray  # (24,3) scaled skeleton
    markers: ik.Markers
    targets: np.ndarray  # (N,M,3)
    names: list  # source index per marker
    interpolated: np.ndarray  # (N,) bool: frames the source filled by linear interpolation (no measurement)


def read_tang(path) -> TangFile:
    """DANCE_*.npz -> TangFile (cm to m); clear errors for missing keys, wrong shapes, NaN."""
    path = Path(path)
    try:
        z = np.load(path)
    except Exception as e:
        raise ValueError(f"{path}: cannot read Tang 2018 npz ({e})") from None
    for k in ("positions", "center", "start_position", "fps", "genre"):
        if k not in z.files:
            raise ValueError(f"{path}: missing key {k!r}")
    P, c = z["positions"].astype(np.float64), z["center"].astype(np.float64)
    if P.ndim != 3 or P.shape[1:] != (23, 3) or c.shape != (len(P), 3) or len(P) < 2:
        raise ValueError(f"{path}: positions {P.shape} / center {c.shape}, expected (N>=2,23,3) / (N,3)")
    if not (np.isfinite(P).all() and np.isfinite(c).all()):
        raise ValueError(f"{path}: non-finite values in positions or center")
    if int(z["fps"]) != SRC_FPS:
        raise ValueError(f"{path}: fps {int(z['fps'])}, expected {SRC_FPS}")
    return TangFile(path.stem, str(z["genre"]), P / 100.0, c / 100.0, int(z["start_position"]))


def _dist(P, a, b):
    # (N,23,3), two point indices -> (N,) distances
    return np.linalg.norm(P[:, a] - P[:, b], axis=-1)


def dancer_skeleton(P: np.ndarray) -> np.ndarray:
    """Source points (N,23,3) -> SMPL offsets (24,3) scaled to the dancer: limb bones take the median source lengths
    (SMPL directions kept); the torso is scaled to the pelvis-shoulder height and shoulder width; the neck-head bone to
    the shoulder-head distance."""
    off = OFFSETS.copy()
    for child, (a, b) in BONES.items():
        j = J[child]
        off[j] *= np.median(_dist(P, a, b)) / np.linalg.norm(OFFSETS[j])
    rest = rest_joints(OFFSETS)
    mid_sh = 0.5 * (rest[J["left_shoulder"]] + rest[J["right_shoulder"]])
    s_t = np.median(np.linalg.norm(P[:, 2] - 0.5 * (P[:, 3] + P[:, 12]), axis=-1)) / np.linalg.norm(mid_sh - rest[0])
    for n in TORSO:
        off[J[n]] = OFFSETS[J[n]] * s_t
    width = np.linalg.norm(rest_joints(off)[J["left_shoulder"]] - rest_joints(off)[J["right_shoulder"]])
    s_w = np.median(_dist(P, 3, 12)) / width
    for n in ("left_collar", "right_collar", "left_shoulder", "right_shoulder"):
        off[J[n], 0] *= s_w
    # neck->head length h so that |neck + h*u - mid_shoulders| = source shoulder-head distance
    r = rest_joints(off)
    msh = 0.5 * (r[J["left_shoulder"]] + r[J["right_shoulder"]])
    u = OFFSETS[J["head"]] / np.linalg.norm(OFFSETS[J["head"]])
    target = np.median(np.linalg.norm(0.5 * (P[:, 0] + P[:, 1]) - 0.5 * (P[:, 3] + P[:, 12]), axis=-1))
    a = r[J["neck"]] - msh
    bq = a @ u
    h = -bq + np.sqrt(max(bq * bq - (a @ a - target**2), 0.0))
    off[J["head"]] = u * h
    return off


def interpolated_frames(P: np.ndarray, tol: float = 1e-5) -> np.ndarray:
    """Points (N,23,3) metres -> (N,) bool: frames strictly inside a straight-line run, where the second difference
    of every point is below tol (the source's linear gap filling; the runs' end frames are measured)."""
    out = np.zeros(len(P), bool)
    if len(P) > 2:
        acc = np.linalg.norm(P[2:] - 2 * P[1:-1] + P[:-2], axis=-1)
        out[1:-1] = (acc < tol).all(-1)
    return out


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    # (N,) bool -> [(first, last)] of each run of True
    d = np.diff(np.r_[0, mask.astype(np.int8), 0])
    return list(zip(np.nonzero(d == 1)[0], np.nonzero(d == -1)[0] - 1))


def fill_gaps(R: np.ndarray, trans: np.ndarray, gap: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Rotations (N,24,3,3) and trans (N,3) -> copies with each run of gap frames slerped (rotations) and lerped
    (trans) between the frames just before and after it."""
    R, trans = R.copy(), trans.copy()
    for a, b in _runs(gap):
        lo, hi = max(a - 1, 0), min(b + 1, len(R) - 1)
        t = (np.arange(a, b + 1) - lo) / max(hi - lo, 1)
        q0, q1 = matrix_to_quat(R[lo]), matrix_to_quat(R[hi])
        w = np.broadcast_to(t[:, None], (len(t), R.shape[1]))
        R[a : b + 1] = quat_to_matrix(slerp_quat(q0[None], q1[None], w))
        trans[a : b + 1] = (1 - t[:, None]) * trans[lo] + t[:, None] * trans[hi]
    return R, trans


def unwrap_twists(R: np.ndarray, off: np.ndarray) -> np.ndarray:
    """(N,24,3,3) -> the same FK with the unseen limb twists made continuous (ik.unwrap_twist on TWIST_PAIRS)."""
    for j, c in TWIST_PAIRS:
        R = ik.unwrap_twist(R, off, j, c)
    return R


def _markers(P: np.ndarray, extra_local: dict | None = None) -> tuple[ik.Markers, np.ndarray, list]:
    # points (N,23,3) [+ measured offsets of the extra points] -> markers, targets (N,M,3), source index per marker
    idx, joint, local, weight = [], [], [], []
    for s, n in JOINT_POINTS.items():
        idx.append(s), joint.append(J[n]), local.append(np.zeros(3)), weight.append(1.0)
    half = 0.5 * np.median(_dist(P, 0, 1))
    for s, side in HEAD_POINTS.items():
        idx.append(s), joint.append(J["head"]), local.append(np.array([side * half, 0, 0])), weight.append(1.0)
    for s, loc in (extra_local or {}).items():
        idx.append(s), joint.append(J[EXTRA_POINTS[s]]), local.append(loc), weight.append(0.5)
    m = ik.Markers(np.array(joint), np.array(local, dtype=np.float64), np.array(weight))
    return m, P[:, idx], idx


def _init(P: np.ndarray, off: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    # points, skeleton -> starting rotations (root frame from hips + spine, limbs aimed) and trans
    rest = rest_joints(off)
    up = lambda X: 0.5 * (X[..., 3, :] + X[..., 12, :]) - X[..., 2, :]
    F_src = ik.frame_from_axes(P[:, 16] - P[:, 7], up(P))
    rest_pts = np.zeros((23, 3))
    rest_pts[2], rest_pts[3], rest_pts[12] = rest[0], rest[J["right_shoulder"]], rest[J["left_shoulder"]]
    F_rest = ik.frame_from_axes(rest[J["left_hip"]] - rest[J["right_hip"]], up(rest_pts))
    root = F_src @ F_rest.T
    aims = {}
    for child, (a, b) in BONES.items():
        j = J[child]
        p = int(PARENTS[j])
        if p != 0:
            aims[p] = (j, P[:, b] - P[:, a])
    aims[J["neck"]] = (J["head"], 0.5 * (P[:, 0] + P[:, 1]) - 0.5 * (P[:, 3] + P[:, 12]))
    R = ik.aim_init(root, off, aims)
    return R, P[:, 2] - off[0]


def _local_offsets(fit_R, fit_t, off, P) -> dict:
    # pass-1 fit on measured frames -> median offset of each extra point in its joint's frame
    pos, G = fk(fit_R, fit_t, off, return_global=True)
    out = {}
    for s, n in EXTRA_POINTS.items():
        j = J[n]
        out[s] = np.median((np.swapaxes(G[:, j], -1, -2) @ (P[:, s] - pos[:, j])[..., None])[..., 0], axis=0)
    return out


def fit_points(P: np.ndarray, iters: int = ITERS) -> Fit:
    """Root-relative source points (N,23,3) metres -> IK fit on the dancer-scaled SMPL skeleton (25 fps)."""
    gap = interpolated_frames(P)
    meas = ~gap if (~gap).any() else np.ones(len(P), bool)
    off = dancer_skeleton(P[meas])
    R0, t0 = fill_gaps(*_init(P, off), gap)
    fixed = [J[n] for n in FIXED]
    w = ik.IKWeights(**{**WEIGHTS.__dict__, "iters": iters})
    m1, _, idx1 = _markers(P[meas])
    R1, t1 = fill_gaps(*ik.solve(P[:, idx1], m1, off, R0, t0, w, fixed, meas.astype(float)), gap)
    R1 = unwrap_twists(R1, off)
    m2, _, names = _markers(P[meas], _local_offsets(R1[meas], t1[meas], off, P[meas]))
    tg2 = P[:, names]
    w2 = ik.IKWeights(**{**w.__dict__, "iters": max(iters // 2, 10)})
    R2, t2 = fill_gaps(*ik.solve(tg2, m2, off, R1, t1, w2, fixed, meas.astype(float)), gap)
    return Fit(unwrap_twists(R2, off), t2, off, m2, tg2, names, gap)


def floor_height(rotmat: np.ndarray, trans_xz: np.ndarray, window: int = 15) -> np.ndarray:
    """Root height per frame from the feet: the lower envelope (opening over `window` frames, lightly smoothed) of the
    lowest foot joint, so one foot touches y = 0 and none goes under. (T,24,3,3), (T,2) -> (T,) trans y."""
    t = np.zeros((len(rotmat), 3))
    t[:, [0, 2]] = trans_xz
    h = fk(rotmat, t)[:, list(FOOT_JOINTS), 1].min(-1)
    env = maximum_filter1d(minimum_filter1d(h, window, mode="nearest"), window, mode="nearest")
    env = np.minimum(gaussian_filter1d(env, 3.0, mode="nearest"), h)
    return -env


def to_motion(tf: TangFile, fit: Fit, split: str, audio: str) -> Motion:
    """25 fps fit -> canonical 60 fps Motion on the standard SMPL skeleton."""
    n60 = int(np.floor((len(fit.R) - 1) * FPS / SRC_FPS)) + 1
    R60 = resample_rotations(fit.R, SRC_FPS, FPS, n60)
    leg = lambda o: sum(np.linalg.norm(o[J[n]]) for n in ("left_knee", "left_ankle", "right_knee", "right_ankle"))
    k = leg(OFFSETS) / leg(fit.offsets)
    pelvis_xz = (fit.trans + fit.offsets[0] + tf.center)[:, [0, 2]] * k
    xz = resample_linear(pelvis_xz - pelvis_xz[0], SRC_FPS, FPS, n60)
    trans = np.zeros((n60, 3))
    trans[:, [0, 2]] = xz - OFFSETS[0, [0, 2]]
    trans[:, 1] = floor_height(R60, trans[:, [0, 2]])
    return Motion(
        rotmat=R60.astype(np.float32),
        trans=trans.astype(np.float32),
        name=tf.name,
        genre=GENRES.get(tf.genre, "unknown"),
        source="tang2018",
        split=split,
        audio=audio,
        audio_offset=tf.start_position / SRC_FPS,
    )


def split_of(root: Path, name: str, motion_only: bool) -> str:
    """Split from split.json (motion_only files, and names not listed, are motion_only)."""
    if motion_only:
        return "motion_only"
    sp = root / "split.json"
    if sp.exists():
        s = json.load(open(sp))
        if name in s.get("test", []):
            return "test"
        if name in s.get("train", []):
            return "train"
    return "train"


def convert_file(path, split: str, audio: str = "", iters: int = ITERS) -> tuple[Motion, Fit, TangFile]:
    """One DANCE_*.npz -> (Motion, Fit, TangFile)."""
    tf = read_tang(path)
    fit = fit_points(tf.points, iters)
    return to_motion(tf, fit, split, audio), fit, tf


def list_files(root) -> list[tuple[Path, str, str]]:
    """tang2018 folder -> [(npz, split, audio path or "")] for paired and motion_only files."""
    root = Path(root)
    out = []
    for p in sorted(root.glob("DANCE_*.npz")):
        mp3 = p.with_suffix(".mp3")
        out.append((p, split_of(root, p.stem, False), str(mp3.resolve()) if mp3.exists() else ""))
    for p in sorted((root / "motion_only").glob("DANCE_*.npz")):
        out.append((p, "motion_only", ""))
    return out
