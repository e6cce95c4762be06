"""Dance-quality metrics as the paper reports them: FID_k, FID_g, Dist_k, Dist_g, BeatAlign, delta_pose, delta_trans.

Reimplemented from the published definitions (no code copied):
- kinetic features (fairmotion / AIST++): per joint the mean squared horizontal speed, the mean squared vertical speed
  and the mean acceleration magnitude, velocities averaged over a +-2 frame sliding window, 60 fps -> 72 numbers.
  Units are SI (m^2/s^2, m/s^2). fairmotion's acceleration has an operator-precedence slip
  (`p[i] - p[i-1] / dt`) that mixes a position term into it; we use the true second difference instead.
- geometric features (Mueller et al. 2005, the 32 boolean relations of fairmotion's manual features as AIST++ and
  Bailando use them on SMPL joints), averaged over frames. Thresholds are multiples of humerus length, shoulder width
  and hip width measured on our rest skeleton (spec/skeleton.json); velocities use the true 60 fps frame time
  (fairmotion hard-codes 1/120 s). F_move(j1, j2, j3, j4) is Mueller's: velocity of j4 relative to j3 along j1 -> j2
  (fairmotion drops j4 and moves j3, which makes "hand moving up" measure the chest).
- FID: features normalised by the reference (ground-truth) set's mean and std, then the Frechet distance of Gaussians.
- Dist: mean pairwise Euclidean distance inside a set (same normalisation).
- BeatAlign (FACT's convention): motion beats are local minima (argrelextrema, order 10 at 60 fps) of the summed joint
  speed; score = mean over motion beats of exp(-d^2 / (2 sigma^2)), d = frames to the nearest music beat, sigma = 3.
- delta_pose / delta_trans: spec/README.md "Freezing" over a whole motion (per window: nonstop.eval.freezing).

Input everywhere: world joint positions (T, 24, 3) in metres (nonstop.fk) or the canonical (rotmat, trans).
"""

import numpy as np
from scipy.signal import argrelextrema
from scipy.spatial.distance import pdist

from nonstop.eval.freezing import frame_angles
from nonstop.fk import fk
from nonstop.skeleton import JOINT_INDEX, NUM_JOINTS, rest_joints
from nonstop.spec import BEAT_COLUMN as BEAT_CHANNEL  # spec/features.json "beat", spec/motion.json "fps"
from nonstop.spec import FPS, JITTER_MIN_CHORD, JITTER_STEP  # spec/motion.json "jitter"

# ---------------------------------------------------------------- input checks


def check_positions(pos, name: str = "motion") -> np.ndarray:
    """Any array -> float64 (T, J, 3) with T >= 3, finite; else ValueError naming `name`."""
    pos = np.asarray(pos, dtype=np.float64)
    if pos.ndim != 3 or pos.shape[-1] != 3:
        raise ValueError(f"{name}: joint positions must be (T, J, 3), got {pos.shape}")
    if pos.shape[0] < 3:
        raise ValueError(f"{name}: needs at least 3 frames, got {pos.shape[0]}")
    if not np.isfinite(pos).all():
        raise ValueError(f"{name}: joint positions contain NaN or inf")
    return pos


def positions(rotmat, trans) -> np.ndarray:
    """Canonical motion (T,24,3,3), (T,3) -> world joints (T,24,3) by the shared FK."""
    return fk(rotmat, trans)


# ---------------------------------------------------------------- kinetic features


def _window_mean(x: np.ndarray, w: int) -> np.ndarray:
    # (N, ...) -> (N, ...): mean of x[k-w .. k+w] clipped to [0, N-1] (fairmotion's truncated sliding window)
    n = len(x)
    c = np.concatenate([np.zeros((1,) + x.shape[1:]), np.cumsum(x, 0)], 0)
    k = np.arange(n)
    lo, hi = np.maximum(k - w, 0), np.minimum(k + w, n - 1) + 1
    shape = (n,) + (1,) * (x.ndim - 1)
    return (c[hi] - c[lo]) / (hi - lo).reshape(shape)


def kinetic_features(pos, fps: int = FPS, sliding_window: int = 2, name: str = "motion") -> np.ndarray:
    """World joints (T,J,3), y up -> (3J,) per joint [mean sq. horizontal speed, mean sq. vertical speed, mean |acc|]."""
    pos = check_positions(pos, name)
    dt = 1.0 / fps
    T = len(pos)
    vel = _window_mean(np.diff(pos, axis=0), sliding_window) / dt  # (T-1, J, 3), one per frame i = 1..T-1
    ke_h = np.mean(vel[..., 0] ** 2 + vel[..., 2] ** 2, axis=0)
    ke_v = np.mean(vel[..., 1] ** 2, axis=0)
    acc = (pos[2:] - 2 * pos[1:-1] + pos[:-2]) / dt**2  # (T-2, J, 3) centred on frames 1..T-2
    # frame i (1..T-1) averages the accelerations centred on [i-w, i+w] within [1, T-2]
    c = np.concatenate([np.zeros((1,) + acc.shape[1:]), np.cumsum(acc, 0)], 0)
    i = np.arange(1, T)
    lo, hi = np.maximum(i - sliding_window, 1) - 1, np.minimum(i + sliding_window, T - 2)
    a_mean = (c[hi] - c[lo]) / (hi - lo)[:, None, None]
    energy = np.linalg.norm(a_mean, axis=-1).sum(0) / (T - 1)
    return np.stack([ke_h, ke_v, energy], -1).reshape(-1).astype(np.float64)


# ---------------------------------------------------------------- geometric features


def body_scale(offsets=None) -> dict:
    """Rest skeleton -> {'hl': humerus length, 'sw': shoulder width, 'hw': hip width} in metres."""
    r = rest_joints() if offsets is None else rest_joints(offsets)
    J = JOINT_INDEX
    d = lambda a, b: float(np.linalg.norm(r[J[a]] - r[J[b]]))
    return {
        "hl": d("left_shoulder", "left_elbow"),
        "sw": d("left_shoulder", "right_shoulder"),
        "hw": d("left_hip", "right_hip"),
    }


_ALIAS = {
    "root": "pelvis",
    "lhip": "left_hip",
    "rhip": "right_hip",
    "belly": "spine1",
    "lknee": "left_knee",
    "rknee": "right_knee",
    "spine": "spine2",
    "lankle": "left_ankle",
    "rankle": "right_ankle",
    "chest": "spine3",
    "ltoes": "left_foot",
    "rtoes": "right_foot",
    "neck": "neck",
    "head": "head",
    "lshoulder": "left_shoulder",
    "rshoulder": "right_shoulder",
    "lelbow": "left_elbow",
    "relbow": "right_elbow",
    "lwrist": "left_wrist",
    "rwrist": "right_wrist",
}


def _point(pos: np.ndarray, key: str) -> np.ndarray:
    # (T,J,3), Mueller point name -> (T,3): a joint, or the fixed points zero / y_unit / minus_y_unit / y_min
    T = len(pos)
    if key == "zero":
        return np.zeros((T, 3))
    if key == "y_unit":
        return np.tile([0.0, 1.0, 0.0], (T, 1))
    if key == "minus_y_unit":
        return np.tile([0.0, -1.0, 0.0], (T, 1))
    if key == "y_min":
        out = np.zeros((T, 3))
        out[:, 1] = pos[..., 1].min(1)
        return out
    return pos[:, JOINT_INDEX[_ALIAS[key]]]


def _unit(v: np.ndarray) -> np.ndarray:
    # (T,3) -> (T,3) unit vectors (zero stays zero)
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    return v / np.maximum(n, 1e-12)


def _plane(P, a, b, c, p, th):
    # plane through a, b, c (normal (c-a) x (b-a)); is p farther than th on the normal's side? -> (T,) bool
    n = _unit(np.cross(P(c) - P(a), P(b) - P(a)))
    return ((P(p) - P(a)) * n).sum(-1) > th


def _nplane(P, a, b, c, p, th):
    # plane with normal (b - a) through c; is p farther than th along the normal? -> (T,) bool
    n = _unit(P(b) - P(a))
    return ((P(p) - P(c)) * n).sum(-1) > th


def _angle(P, a, b, c, d, lo, hi):
    # angle in degrees between bones (b - a) and (d - c) strictly inside (lo, hi)? -> (T,) bool
    u, v = _unit(P(b) - P(a)), _unit(P(d) - P(c))
    ang = np.degrees(np.arccos(np.clip((u * v).sum(-1), -1.0, 1.0)))
    return (ang > lo) & (ang < hi)


def _move(P, Q, a, b, c, p, th, dt):
    # velocity of p relative to c (frame t-1 -> t) along direction (b - a) above th (m/s)? -> (T,) bool
    vel = ((P(p) - P(c)) - (Q(p) - Q(c))) / dt
    return (vel * _unit(P(b) - P(a))).sum(-1) > th


def _nmove(P, Q, a, b, c, p, th, dt):
    # velocity of p relative to a along the normal (c - a) x (b - a) of plane (a, b, c) above th? -> (T,) bool
    vel = ((P(p) - P(a)) - (Q(p) - Q(a))) / dt
    return (vel * _unit(np.cross(P(c) - P(a), P(b) - P(a)))).sum(-1) > th


def _fast(P, Q, p, th, dt):
    # speed of p above th (m/s)? -> (T,) bool
    return np.linalg.norm(P(p) - Q(p), axis=-1) / dt > th


def geometric_features(pos, fps: int = FPS, scale: dict | None = None, name: str = "motion") -> np.ndarray:
    """World joints (T,24,3), y up -> (32,) fraction of frames 1..T-1 where each Mueller relation holds."""
    pos = check_positions(pos, name)
    s = body_scale() if scale is None else scale
    hl, sw, hw, dt = s["hl"], s["sw"], s["hw"], 1.0 / fps
    cur, prev = pos[1:], pos[:-1]
    P = lambda k: _point(cur, k)
    Q = lambda k: _point(prev, k)
    f = [
        _nmove(P, Q, "neck", "rhip", "lhip", "rwrist", 1.8 * hl, dt),
        _nmove(P, Q, "neck", "lhip", "rhip", "lwrist", 1.8 * hl, dt),
        _nplane(P, "chest", "neck", "neck", "rwrist", 0.2 * hl),
        _nplane(P, "chest", "neck", "neck", "lwrist", 0.2 * hl),
        _move(P, Q, "belly", "chest", "chest", "rwrist", 1.8 * hl, dt),
        _move(P, Q, "belly", "chest", "chest", "lwrist", 1.8 * hl, dt),
        _angle(P, "relbow", "rshoulder", "relbow", "rwrist", 0, 110),
        _angle(P, "lelbow", "lshoulder", "lelbow", "lwrist", 0, 110),
        _nplane(P, "lshoulder", "rshoulder", "lwrist", "rwrist", 2.5 * sw),
        _move(P, Q, "lwrist", "rwrist", "rwrist", "lwrist", 1.4 * hl, dt),
        _move(P, Q, "rwrist", "root", "lwrist", "root", 1.4 * hl, dt),
        _move(P, Q, "lwrist", "root", "rwrist", "root", 1.4 * hl, dt),
        _fast(P, Q, "rwrist", 2.5 * hl, dt),
        _fast(P, Q, "lwrist", 2.5 * hl, dt),
        _plane(P, "root", "lhip", "ltoes", "rankle", 0.38 * hl),
        _plane(P, "root", "rhip", "rtoes", "lankle", 0.38 * hl),
        _nplane(P, "zero", "y_unit", "y_min", "rankle", 1.2 * hl),
        _nplane(P, "zero", "y_unit", "y_min", "lankle", 1.2 * hl),
        _nplane(P, "lhip", "rhip", "lankle", "rankle", 2.1 * hw),
        _angle(P, "rknee", "rhip", "rknee", "rankle", 0, 110),
        _angle(P, "lknee", "lhip", "lknee", "lankle", 0, 110),
        _fast(P, Q, "rankle", 2.5 * hl, dt),
        _fast(P, Q, "lankle", 2.5 * hl, dt),
        _angle(P, "neck", "root", "rshoulder", "relbow", 25, 180),
        _angle(P, "neck", "root", "lshoulder", "lelbow", 25, 180),
        _angle(P, "neck", "root", "rhip", "rknee", 50, 180),
        _angle(P, "neck", "root", "lhip", "lknee", 50, 180),
        _plane(P, "rankle", "neck", "lankle", "root", 0.5 * hl),
        _angle(P, "neck", "root", "zero", "y_unit", 70, 110),
        _nplane(P, "zero", "minus_y_unit", "y_min", "rwrist", -1.2 * hl),
        _nplane(P, "zero", "minus_y_unit", "y_min", "lwrist", -1.2 * hl),
        _fast(P, Q, "root", 2.3 * hl, dt),
    ]
    return np.stack(f, -1).astype(np.float64).mean(0)


# ---------------------------------------------------------------- set metrics


def normalise(gen: np.ndarray, ref: np.ndarray):
    """(N,D), (M,D) -> both scaled by the reference set's mean and std (a constant reference feature: std 1)."""
    ref = np.asarray(ref, dtype=np.float64)
    gen = np.asarray(gen, dtype=np.float64)
    mu, sd = ref.mean(0), ref.std(0)
    sd = np.where(sd < 1e-8, 1.0, sd)
    return (gen - mu) / sd, (ref - mu) / sd


def frechet_distance(a: np.ndarray, b: np.ndarray) -> float:
    """Two feature sets (N,D), (M,D) -> |mu_a - mu_b|^2 + tr(S_a + S_b - 2 (S_a S_b)^(1/2))."""
    a, b = np.asarray(a, np.float64), np.asarray(b, np.float64)
    if len(a) < 2 or len(b) < 2:
        raise ValueError(f"FID needs at least 2 motions per set, got {len(a)} and {len(b)}")
    sa, sb = np.cov(a, rowvar=False), np.cov(b, rowvar=False)
    # tr sqrt(Sa Sb) = sum of sqrt eigenvalues of the symmetric PSD matrix Sa^1/2 Sb Sa^1/2
    w, V = np.linalg.eigh(sa)
    ra = (V * np.sqrt(np.clip(w, 0, None))) @ V.T
    ev = np.linalg.eigvalsh(ra @ sb @ ra)
    tr_cross = np.sqrt(np.clip(ev, 0, None)).sum()
    d = a.mean(0) - b.mean(0)
    return float(max(d @ d + np.trace(sa) + np.trace(sb) - 2 * tr_cross, 0.0))


def fid(gen_feats, ref_feats) -> float:
    """Generated and reference raw features -> FID after normalising by the reference statistics."""
    g, r = normalise(gen_feats, ref_feats)
    return frechet_distance(g, r)


def diversity(gen_feats, ref_feats) -> float:
    """Dist: mean pairwise Euclidean distance inside the generated set (normalised by the reference)."""
    g, _ = normalise(gen_feats, ref_feats)
    if len(g) < 2:
        raise ValueError(f"Dist needs at least 2 motions, got {len(g)}")
    return float(pdist(g).mean())


# ---------------------------------------------------------------- beat alignment


def motion_beats(pos, order: int = 10, name: str = "motion") -> np.ndarray:
    """World joints (T,J,3) -> frame indices of local minima of the summed joint speed (frame 0 has speed 0)."""
    pos = check_positions(pos, name)
    env = np.zeros(len(pos))
    env[1:] = np.linalg.norm(np.diff(pos, axis=0), axis=-1).sum(-1)
    return argrelextrema(env, np.less, order=order)[0]


def music_beats(features, name: str = "features") -> np.ndarray:
    """Music features (T,35) -> frame indices where the beat channel (feature 34) is set."""
    f = np.asarray(features)
    if f.ndim != 2 or f.shape[1] <= BEAT_CHANNEL:
        raise ValueError(f"{name}: music features must be (T, 35), got {f.shape}")
    return np.nonzero(f[:, BEAT_CHANNEL] > 0.5)[0]


def beat_align(motion_beat_idx, music_beat_idx, sigma: float = 3.0) -> float | None:
    """Motion and music beat frames -> mean over motion beats of exp(-d^2/(2 sigma^2)); 0 with no motion beat,
    None when there is no music beat to score against."""
    mb, ab = np.asarray(motion_beat_idx, np.float64), np.asarray(music_beat_idx, np.float64)
    if len(ab) == 0:
        return None
    if len(mb) == 0:
        return 0.0
    d = np.abs(mb[:, None] - ab[None, :]).min(1)
    return float(np.exp(-(d**2) / (2 * sigma**2)).mean())


def shift_beats(music_beat_idx, n_frames: int, rng: np.random.Generator, lo: int = 2, hi: int = 10) -> np.ndarray:
    """Music beats shifted by one random +-[lo, hi] frames (beats that leave [0, n_frames) are dropped)."""
    k = int(rng.integers(lo, hi + 1)) * (1 if rng.random() < 0.5 else -1)
    b = np.asarray(music_beat_idx, np.int64) + k
    return b[(b >= 0) & (b < n_frames)]


# ---------------------------------------------------------------- frame-to-frame change


def frame_deltas(rotmat, trans, name: str = "motion"):
    """(T,24,3,3), (T,3) -> per frame pair (T-1,): mean geodesic angle over joints (rad, metrics.frame_angles),
    |trans step| (m)."""
    R = np.asarray(rotmat, np.float64)
    t = np.asarray(trans, np.float64)
    if R.ndim != 4 or R.shape[1:] != (NUM_JOINTS, 3, 3) or t.shape != (len(R), 3):
        raise ValueError(f"{name}: expected rotmat (T,24,3,3) and trans (T,3), got {R.shape} and {t.shape}")
    if len(R) < 2:
        raise ValueError(f"{name}: needs at least 2 frames, got {len(R)}")
    if not (np.isfinite(R).all() and np.isfinite(t).all()):
        raise ValueError(f"{name}: motion contains NaN or inf")
    dp = frame_angles(R).mean(-1)
    dt = np.linalg.norm(np.diff(t, axis=0), axis=-1)
    return dp, dt


def delta_pose_trans(rotmat, trans, name: str = "motion"):
    """Whole motion -> (delta_pose rad, delta_trans m): means over all consecutive frame pairs."""
    dp, dt = frame_deltas(rotmat, trans, name)
    return float(dp.mean()), float(dt.mean())


# ---------------------------------------------------------------- one motion, all per-motion numbers


def motion_features(pos, name: str = "motion") -> dict:
    """World joints (T,24,3) -> {'kinetic': (72,), 'geometric': (32,), 'beats': motion beat frames}."""
    pos = check_positions(pos, name)
    return {
        "kinetic": kinetic_features(pos, name=name),
        "geometric": geometric_features(pos, name=name),
        "beats": motion_beats(pos, name=name),
    }


# ---------------------------------------------------------------- what a viewer sees
#
# Measures of what someone watching the dance notices, on world joints (T, 24, 3) from nonstop.fk at 60 fps, y up:
# - jitter (spec/motion.json "jitter": step s = 10 frames, min chord 1 mm): per joint and frame t,
#   |p_t+1 - p_t| / (|p_t+s - p_t| / s): the one-frame path over the mean one-frame share of the s-frame chord. 1 for
#   a joint moving on a straight line at constant speed, >> 1 for vibration. Pairs whose s-frame chord is under the
#   min chord (a joint standing still, or turning back within s frames) are skipped.
# - speed: per 1-s window (frames [60w, 60w+60), its 59 steps) the mean joint speed over joints and steps, in body
#   heights per second; the median over windows. Body height = the rest skeleton's head joint y minus its lowest
#   ankle/foot joint y (1.50 m on spec/skeleton.json; no head-top margin is added).
# - loop score: the highest mean cosine between the centred root-relative pose at t and at t + lag (the motion's mean
#   pose subtracted first), over lags of 2-20 s that leave at least 2 s of overlap. ~1 for a dance that repeats.
# - motion period: the lag (0.25-4 s) of the highest local maximum of that same autocorrelation, and its height.
# - music sensitivity: the mean distance between two dances' root-relative poses at the same time (10 s to 60 s, or
#   the shorter end) over the mean distance between two random moments of one dance (2000 pairs from a fixed rng,
#   inside the same span, for each dance; the two averaged). Pose distance = mean joint distance (m). ~1 for two
#   unrelated dances, 0 for the same dance twice.
# - grounding: the share of 1-s windows whose lowest foot point (min over the window of the lowest of the ankle and
#   foot joints' y) lies within -3 .. +10 cm of the floor y = 0.
# - travel: the pelvis's horizontal path length (sum of |(dx, dz)| per frame) per minute of motion (m/min).

FEET = ("left_ankle", "right_ankle", "left_foot", "right_foot")
VIEW_WINDOW = FPS  # frames: the 1-s windows of speed and grounding (as nonstop.eval.freezing.window_deltas)
FLOOR_BAND = (-0.03, 0.10)  # m: a window is grounded when its lowest foot point lies in this band around y = 0


def body_height(offsets=None) -> float:
    """Rest skeleton offsets (default spec/skeleton.json) -> head joint y minus the lowest ankle/foot joint y (m)."""
    r = rest_joints() if offsets is None else rest_joints(offsets)
    return float(r[JOINT_INDEX["head"], 1] - min(r[JOINT_INDEX[j], 1] for j in FEET))


def root_relative(pos) -> np.ndarray:
    """World joints (T,J,3) -> (T, 3J) joint positions minus the pelvis (joint 0), flattened per frame."""
    pos = np.asarray(pos, np.float64)
    return (pos - pos[:, :1]).reshape(len(pos), -1)


def jitter_ratios(
    pos, step: int = JITTER_STEP, min_chord: float = JITTER_MIN_CHORD, name: str = "motion"
) -> np.ndarray:
    """World joints (T,J,3) -> 1-D |p_t+1 - p_t| / (|p_t+step - p_t| / step) over joints and t < T - step, skipping
    pairs whose step-frame chord is below min_chord (m)."""
    pos = check_positions(pos, name)
    if len(pos) <= step:
        return np.zeros(0)
    one = np.linalg.norm(pos[1 : len(pos) - step + 1] - pos[: len(pos) - step], axis=-1)
    chord = np.linalg.norm(pos[step:] - pos[:-step], axis=-1)
    keep = chord >= min_chord
    return one[keep] / (chord[keep] / step)


def jitter(pos, step: int = JITTER_STEP, min_chord: float = JITTER_MIN_CHORD, name: str = "motion") -> float | None:
    """World joints (T,J,3) -> mean jitter ratio (1 = smooth straight motion); None when no pair is kept."""
    r = jitter_ratios(pos, step, min_chord, name)
    return float(r.mean()) if r.size else None


def window_speeds(
    pos, fps: int = FPS, window: int = VIEW_WINDOW, height: float | None = None, name: str = "motion"
) -> np.ndarray:
    """World joints (T,J,3) -> (T // window,) mean joint speed per window over joints and its steps, body heights/s."""
    pos = check_positions(pos, name)
    h = body_height() if height is None else height
    W = len(pos) // window
    w = pos[: W * window].reshape(W, window, *pos.shape[1:])
    v = np.linalg.norm(np.diff(w, axis=1), axis=-1) * fps  # (W, window-1, J) m/s
    return v.mean(axis=(1, 2)) / h


def speed(
    pos, fps: int = FPS, window: int = VIEW_WINDOW, height: float | None = None, name: str = "motion"
) -> float | None:
    """World joints (T,J,3) -> median over 1-s windows of the mean joint speed (body heights/s); None under 1 s."""
    s = window_speeds(pos, fps, window, height, name)
    return float(np.median(s)) if len(s) else None


def limb_speed(
    pos, fps: int = FPS, window: int = VIEW_WINDOW, height: float | None = None, name: str = "motion"
) -> float | None:
    """World joints (T,J,3) -> speed() of the root-relative joints: how fast the body moves around its pelvis (a
    statue sliding across the floor scores 0 here, not its sliding speed); None under 1 s."""
    pos = check_positions(pos, name)
    return speed(pos - pos[:, :1], fps, window, height, name)


def sustain(window_speed: np.ndarray, part: float = 0.25) -> float | None:
    """(W,) per-window speeds of one motion -> median of its last `part` of windows over the median of its first
    (1 = the motion keeps its liveliness, -> 0 = it dies down); None with under 4 windows or a still start."""
    w = np.asarray(window_speed, np.float64)
    n = int(len(w) * part)
    if n < 1 or len(w) < 4:
        return None
    first = float(np.median(w[:n]))
    return float(np.median(w[-n:])) / first if first > 1e-9 else None


def cosine_autocorrelation(x, max_lag: int) -> np.ndarray:
    """(T,D) per-frame vectors -> (max_lag+1,) mean over t < T-lag of cos(x_t, x_t+lag), lag 0..max_lag (a zero
    vector counts as cosine 0)."""
    x = np.asarray(x, np.float64)
    T = len(x)
    max_lag = min(int(max_lag), T - 1)
    n = np.linalg.norm(x, axis=1, keepdims=True)
    u = np.where(n > 1e-12, x / np.maximum(n, 1e-12), 0.0)
    size = 1 << int(np.ceil(np.log2(2 * T)))
    F = np.fft.rfft(u, size, axis=0)
    s = np.fft.irfft((F.real**2 + F.imag**2).sum(1), size)[: max_lag + 1]  # sum_t u_t . u_t+lag
    return s / (T - np.arange(max_lag + 1))


def centred_pose(pos) -> np.ndarray:
    """World joints (T,J,3) -> (T,3J) root-relative poses minus the motion's mean root-relative pose."""
    x = root_relative(pos)
    return x - x.mean(0)


def loop_score(
    pos, fps: int = FPS, lo_s: float = 2.0, hi_s: float = 20.0, min_overlap_s: float = 2.0, name: str = "motion"
):
    """World joints (T,J,3) -> (highest centred-pose cosine autocorrelation over lags lo_s..hi_s, its lag in s);
    lags leave >= min_overlap_s of overlap; (None, None) when the motion is too short for any lag."""
    pos = check_positions(pos, name)
    lo, hi = int(round(lo_s * fps)), min(int(round(hi_s * fps)), len(pos) - int(round(min_overlap_s * fps)))
    if hi < lo:
        return None, None
    ac = cosine_autocorrelation(centred_pose(pos), hi)[lo:]
    k = int(np.argmax(ac))
    return float(ac[k]), (lo + k) / fps


def motion_period(pos, fps: int = FPS, lo_s: float = 0.25, hi_s: float = 4.0, name: str = "motion"):
    """World joints (T,J,3) -> (lag in s of the highest local maximum of the centred-pose cosine autocorrelation
    within lo_s..hi_s, its height); (None, None) without a local maximum there."""
    pos = check_positions(pos, name)
    lo, hi = max(int(round(lo_s * fps)), 1), min(int(round(hi_s * fps)), len(pos) - 2)
    if hi < lo:
        return None, None
    ac = cosine_autocorrelation(centred_pose(pos), hi + 1)
    lags = np.arange(lo, hi + 1)
    peak = lags[(ac[lags] > ac[lags - 1]) & (ac[lags] >= ac[lags + 1])]
    if not len(peak):
        return None, None
    k = int(peak[np.argmax(ac[peak])])
    return k / fps, float(ac[k])


def pose_distance(a, b) -> np.ndarray:
    """Two (N,J,3) world-joint arrays -> (N,) mean over joints of the distance of their root-relative joints (m)."""
    ra, rb = root_relative(a).reshape(len(a), -1, 3), root_relative(b).reshape(len(b), -1, 3)
    return np.linalg.norm(ra - rb, axis=-1).mean(-1)


def random_moment_distance(pos, n_pairs: int = 2000, seed: int = 0) -> float:
    """World joints (T,J,3) -> mean pose_distance between n_pairs random pairs of distinct frames (fixed rng)."""
    rng = np.random.default_rng(seed)
    T = len(pos)
    i = rng.integers(0, T, n_pairs)
    j = (i + rng.integers(1, T, n_pairs)) % T  # never the same frame
    return float(pose_distance(pos[i], pos[j]).mean())


def music_sensitivity(
    pos_a, pos_b, fps: int = FPS, start_s: float = 10.0, end_s: float = 60.0, n_pairs: int = 2000, seed: int = 0
) -> float | None:
    """Two dances (Ta,J,3), (Tb,J,3) from the same seed -> mean same-time pose distance over [start_s, end_s) (or the
    shorter end) / mean random-moment distance inside that span (both dances averaged); None under 1 s of span."""
    a, b = check_positions(pos_a, "dance a"), check_positions(pos_b, "dance b")
    lo, hi = int(round(start_s * fps)), min(int(round(end_s * fps)), len(a), len(b))
    if hi - lo < fps:
        return None
    a, b = a[lo:hi], b[lo:hi]
    ref = 0.5 * (random_moment_distance(a, n_pairs, seed) + random_moment_distance(b, n_pairs, seed))
    if ref < 1e-9:
        return None  # both dances hold one pose: nothing to compare against
    return float(pose_distance(a, b).mean() / ref)


def window_floor(pos, window: int = VIEW_WINDOW, name: str = "motion") -> np.ndarray:
    """World joints (T,24,3) -> (T // window,) lowest ankle/foot joint y per window (m)."""
    pos = check_positions(pos, name)
    W = len(pos) // window
    feet = pos[: W * window, [JOINT_INDEX[j] for j in FEET], 1]
    return feet.reshape(W, -1).min(1)


def grounding(
    pos, lo: float = FLOOR_BAND[0], hi: float = FLOOR_BAND[1], window: int = VIEW_WINDOW, name: str = "motion"
) -> float | None:
    """World joints (T,24,3) -> share of 1-s windows whose lowest foot y is in [lo, hi] m; None under one window."""
    f = window_floor(pos, window, name)
    return float(((f >= lo) & (f <= hi)).mean()) if len(f) else None


def path_length(pos, name: str = "motion") -> float:
    """World joints (T,J,3) -> the pelvis's horizontal path length sum |(dx, dz)| (m)."""
    pos = check_positions(pos, name)
    return float(np.linalg.norm(np.diff(pos[:, 0, [0, 2]], axis=0), axis=-1).sum())


def travel(pos, fps: int = FPS, name: str = "motion") -> float:
    """World joints (T,J,3) -> horizontal pelvis path per minute of motion (m/min; duration = (T-1) frame steps)."""
    pos = check_positions(pos, name)
    return path_length(pos, name) / ((len(pos) - 1) / fps / 60.0)


def viewer_parts(pos, fps: int = FPS, name: str = "motion") -> dict:
    """World joints (T,24,3) of one motion -> the pieces viewer_measures pools over a set of motions."""
    pos = check_positions(pos, name)
    r = jitter_ratios(pos, name=name)
    loop, lag = loop_score(pos, fps, name=name)
    period, strength = motion_period(pos, fps, name=name)
    return {
        "frames": len(pos),
        "jitter_sum": float(r.sum()),
        "jitter_n": int(r.size),
        "window_speed": window_speeds(pos, fps, name=name),
        "window_floor": window_floor(pos, name=name),
        "window_limb_speed": window_speeds(pos - pos[:, :1], fps, name=name),
        "path": path_length(pos, name),
        "loop": loop,
        "loop_lag": lag,
        "period": period,
        "period_strength": strength,
    }


def viewer_measures(parts: list[dict], fps: int = FPS) -> dict:
    """[viewer_parts] -> {jitter: pooled mean ratio, speed / limb_speed: median over all windows of the world /
    root-relative joint speed (body heights/s), limb_sustain: median over motions of sustain(limb speed), loop_score:
    mean over motions, loop_lag_s / period_s / period_strength: medians, grounding: share of all windows, travel:
    m/min}; None where undefined."""
    med = lambda k: float(np.median(v)) if (v := [p[k] for p in parts if p[k] is not None]) else None
    n = sum(p["jitter_n"] for p in parts)
    sp = np.concatenate([p["window_speed"] for p in parts]) if parts else np.zeros(0)
    fl = np.concatenate([p["window_floor"] for p in parts]) if parts else np.zeros(0)
    ls = np.concatenate([p["window_limb_speed"] for p in parts]) if parts else np.zeros(0)
    su = [x for p in parts if (x := sustain(p["window_limb_speed"])) is not None]
    steps = sum(p["frames"] - 1 for p in parts)
    loops = [p["loop"] for p in parts if p["loop"] is not None]
    return {
        "jitter": sum(p["jitter_sum"] for p in parts) / n if n else None,
        "speed": float(np.median(sp)) if len(sp) else None,
        "limb_speed": float(np.median(ls)) if len(ls) else None,
        "limb_sustain": float(np.median(su)) if su else None,
        "loop_score": float(np.mean(loops)) if loops else None,
        "loop_lag_s": med("loop_lag"),
        "period_s": med("period"),
        "period_strength": med("period_strength"),
        "grounding": float(((fl >= FLOOR_BAND[0]) & (fl <= FLOOR_BAND[1])).mean()) if len(fl) else None,
        "travel": sum(p["path"] for p in parts) / (steps / fps / 60.0) if steps > 0 else None,
    }


# ---------------------------------------------------------------- in time with the music
#
# Measures a near-random chooser cannot pass (../shared/notes/music-timing.md "Measures"), on world joints (T, 24, 3)
# from nonstop.fk at 60 fps:
# - speed signal: per frame step, the mean over joints of the world joint speed (m/s; the pelvis's travel counts, as
#   a viewer sees it), minus its centred 3-s moving average (the trend; the window is clipped at the ends).
# - speed period / periodicity strength: the lag (0.3-4 s, at most half the signal) of the highest local maximum of
#   the speed signal's autocorrelation (sum x_t x_t+lag / (T - lag) over the variance), refined by a parabola
#   through its neighbours, and the autocorrelation there; a peak at a whole multiple of a shorter peak at least 0.9x
#   as high counts as that shorter one (a steady pulse peaks alike at 1x and 2x its period). (motion_period above is
#   the other periodicity: of the centred pose, in the viewer measures.)
# - tempo following: the speed period of a dance to the song played slower over the one played faster, against the
#   tempo ratio fast / slow (1.15 / 0.85 = 1.353 for atempo 0.85 and 1.15).
# - timing agreement: the Pearson correlation of two dances' speed signals from 10 s on (two takes of one song:
#   a dancer on the song's beats repeats its timing; two different songs: about 0).
# - beat locking: kinematic beats (local minima of the speed signal, order 10 frames) placed in the song's beat grid
#   (phase 0 at a beat, linear to the next); the resultant length |mean exp(2 pi i phase)| of their phases (1: every
#   kinematic beat at one phase of the beat, ~0.9 / sqrt(n) for n beats at random). The control places the same
#   kinematic beats in the song's beats at 1.15x their spacing (from the first beat, over the same span): a dance in
#   time locks to the song's grid and not to the stretched one; a random dance locks to neither. Chance level: the
#   resultant length n random phases exceed with probability 1% (Rayleigh: sqrt(ln(100) / n)); a ratio of two
#   small lengths means nothing, so the lock ratio is plv over the larger of the control and the chance level.
# - music share: the mean total-variation distance between the chooser's probabilities over its options at one
#   fixed past under the song's music and under another song's (0: the music does not move the choice, 1: it decides it).

TREND_S = 3.0  # s: the moving average removed from the speed signal
PERIOD_RANGE_S = (0.3, 4.0)  # s: the lags searched for the speed period
TEMPO_SLOW, TEMPO_FAST = 0.85, 1.15  # atempo factors of the tempo-following protocol
AGREEMENT_START_S = 10.0  # s: timing agreement compares speed signals from here on
CONTROL_SPACING = 1.15  # the beat-locking control's beat spacing, times the song's


def speed_signal(pos, fps: int = FPS, trend_s: float = TREND_S, name: str = "motion") -> np.ndarray:
    """World joints (T,J,3) -> (T-1,) mean joint speed per frame step (m/s) minus its centred trend_s moving
    average (window clipped at the ends)."""
    pos = check_positions(pos, name)
    v = np.linalg.norm(np.diff(pos, axis=0), axis=-1).mean(-1) * fps
    return v - _window_mean(v, int(round(trend_s * fps)) // 2)


def autocorrelation(x, max_lag: int) -> np.ndarray:
    """(T,) signal -> (max_lag+1,) sum_t x_t x_t+lag / (T - lag) over the mean square, x centred first (1 at lag 0;
    zeros for a constant signal)."""
    x = np.asarray(x, np.float64)
    x = x - x.mean()
    T = len(x)
    max_lag = min(int(max_lag), T - 1)
    var = float((x * x).mean())
    if var < 1e-18:
        return np.zeros(max_lag + 1)
    size = 1 << int(np.ceil(np.log2(2 * T)))
    F = np.fft.rfft(x, size)
    s = np.fft.irfft(F.real**2 + F.imag**2, size)[: max_lag + 1]
    return s / (T - np.arange(max_lag + 1)) / var


def speed_period(
    sig, fps: int = FPS, lo_s: float = PERIOD_RANGE_S[0], hi_s: float = PERIOD_RANGE_S[1], octave: float = 0.9
):
    """(T,) speed signal, or a list of them (takes of one dance: their autocorrelations averaged) -> (lag in s of the
    highest local maximum of the autocorrelation within lo_s..hi_s and at most half the shortest signal,
    parabola-refined; the autocorrelation there, the periodicity strength); (None, None) without a positive local
    maximum there. The highest peak defers to a peak at an integer fraction of its lag (1/2, 1/3, ...) that reaches
    `octave` x its height (a lower peak beside it, at a ratio near 1, is a ripple of the same peak and does not
    count)."""
    sigs = [np.asarray(x, np.float64) for x in (sig if isinstance(sig, (list, tuple)) else [sig])]
    lo, hi = max(int(round(lo_s * fps)), 1), min(int(round(hi_s * fps)), min(len(x) for x in sigs) // 2)
    if hi < lo:
        return None, None
    ac = np.mean([autocorrelation(x, hi + 1) for x in sigs], axis=0)
    lags = np.arange(lo, hi + 1)
    peak = lags[(ac[lags] > ac[lags - 1]) & (ac[lags] >= ac[lags + 1])]
    if not len(peak) or ac[peak].max() <= 0:
        return None, None
    k = int(peak[np.argmax(ac[peak])])
    # a peak at a multiple of a shorter one is that one repeating: defer to the shorter peak when it is nearly as high
    # (a steady 1.8-s pulse peaks alike at 1.8 and 3.6 s)
    while True:
        sub = [
            q
            for q in peak
            if q < k and ac[q] >= octave * ac[k] and round(k / q) >= 2 and abs(k / q - round(k / q)) < 0.1
        ]
        if not sub:
            break
        k = int(min(sub))
    a, b, c = ac[k - 1], ac[k], ac[k + 1]
    den = a - 2 * b + c
    off = 0.5 * (a - c) / den if den < 0 else 0.0
    return (k + float(np.clip(off, -0.5, 0.5))) / fps, float(b)


def tempo_periods(sig_slow, sig_fast, fps: int = FPS, slow: float = TEMPO_SLOW, fast: float = TEMPO_FAST):
    """Speed signals (or lists of them: takes, pooled by speed_period) of one song's dance at tempo `slow` and `fast`
    (x the original) -> (period_slow, period_fast), each speed_period over the same span of the music: PERIOD_RANGE_S at `slow`, the same lags times slow / fast at
    `fast`. (With one range in seconds for both, a dance whose two-bar peak is about its one-bar peak's height reads
    one bar where two bars lie past the range, at the slower tempo, and two bars at the faster one: a period ratio of
    about half the tempo ratio for a dance that follows the tempo exactly.)"""
    lo, hi = PERIOD_RANGE_S
    k = slow / fast
    return speed_period(sig_slow, fps, lo, hi)[0], speed_period(sig_fast, fps, lo * k, hi * k)[0]


def tempo_following(period_slow, period_fast, slow: float = TEMPO_SLOW, fast: float = TEMPO_FAST) -> dict:
    """Speed periods of one song's dance at tempo `slow` and `fast` (x the original) -> {ratio: slow / fast period,
    expected: fast / slow tempo, error_pct: 100 (ratio / expected - 1)}; ratio and error None without both periods."""
    expected = fast / slow
    if period_slow is None or period_fast is None or period_fast <= 0:
        return {"ratio": None, "expected": expected, "error_pct": None}
    r = float(period_slow / period_fast)
    return {"ratio": r, "expected": expected, "error_pct": 100.0 * (r / expected - 1.0)}


def timing_agreement(sig_a, sig_b, fps: int = FPS, start_s: float = AGREEMENT_START_S) -> float | None:
    """Two speed signals of dances to one clock -> Pearson correlation over [start_s, the shorter end); None with
    under 2 s there or a constant signal."""
    a, b = np.asarray(sig_a, np.float64), np.asarray(sig_b, np.float64)
    lo, hi = int(round(start_s * fps)), min(len(a), len(b))
    if hi - lo < 2 * fps:
        return None
    a, b = a[lo:hi] - a[lo:hi].mean(), b[lo:hi] - b[lo:hi].mean()
    den = float(np.sqrt((a * a).sum() * (b * b).sum()))
    return float((a * b).sum() / den) if den > 1e-12 else None


def kinematic_beats(sig, order: int = 10) -> np.ndarray:
    """(T,) speed signal (entry i = step i -> i+1) -> frames i+1 where it has a local minimum over +-order steps."""
    return argrelextrema(np.asarray(sig, np.float64), np.less, order=order)[0] + 1


def beat_phases(frames, beat_frames) -> np.ndarray:
    """Frames, music beat frames (sorted) -> phase in [0, 1) of each frame between the beat before it and the next
    one; frames outside [first beat, last beat) are dropped."""
    f, b = np.asarray(frames, np.float64), np.asarray(beat_frames, np.float64)
    if len(b) < 2:
        return np.zeros(0)
    f = f[(f >= b[0]) & (f < b[-1])]
    j = np.searchsorted(b, f, side="right") - 1
    return (f - b[j]) / (b[j + 1] - b[j])


def spaced_beats(beat_frames, factor: float = CONTROL_SPACING) -> np.ndarray:
    """Music beat frames -> the same beats at `factor` x their spacing from the first beat, inside the original span
    (the beat-locking control)."""
    b = np.asarray(beat_frames, np.float64)
    if len(b) < 2:
        return b
    s = b[0] + (b - b[0]) * factor
    return s[s <= b[-1]]


def phase_locking(phases) -> float | None:
    """Phases in [0, 1) -> resultant length |mean exp(2 pi i phase)| (1: one phase; ~0.9 / sqrt(n) at random);
    None with under 2 phases."""
    p = np.asarray(phases, np.float64)
    return float(np.abs(np.exp(2j * np.pi * p).mean())) if len(p) >= 2 else None


def chance_locking(n: int, p: float = 0.01) -> float | None:
    """n phases -> the resultant length that n uniformly random phases exceed with probability p (Rayleigh's
    approximation P(n R^2 > z) = exp(-z)); None under 2 phases."""
    return float(np.sqrt(-np.log(p) / n)) if n >= 2 else None


def beat_locking(sig, beat_frames, factor: float = CONTROL_SPACING, order: int = 10) -> dict:
    """Speed signal, the song's beat frames (same clock) -> {plv: phase locking of the kinematic beats to the song's
    beats, plv_control: to the beats at `factor` x spacing, plv_chance: chance_locking of that many beats, beats:
    how many kinematic beats were placed}."""
    kb = kinematic_beats(sig, order)
    ph = beat_phases(kb, beat_frames)
    return {
        "plv": phase_locking(ph),
        "plv_control": phase_locking(beat_phases(kb, spaced_beats(beat_frames, factor))),
        "plv_chance": chance_locking(len(ph)),
        "beats": int(len(ph)),
    }


def lock_ratio(plv, plv_control, plv_chance) -> float | None:
    """-> plv over the larger of its control and its chance level (>> 1: locked to the song's beats; a random dance
    stays under 1 but for 1% of songs); None where a figure is missing."""
    if plv is None or plv_control is None or plv_chance is None:
        return None
    floor = max(plv_control, plv_chance)
    return float(plv / floor) if floor > 0 else None


def total_variation(p, q) -> np.ndarray:
    """Probability rows (..., M), (..., M) -> (...) total-variation distance 0.5 sum |p - q| (0 same, 1 disjoint)."""
    return 0.5 * np.abs(np.asarray(p, np.float64) - np.asarray(q, np.float64)).sum(-1)


def music_share(p_same, p_other, tol: float = 1e-3) -> float:
    """The chooser's probabilities over its M options at N fixed pasts under the song's music (N,M) and under
    another song's (N,M) -> mean total-variation distance (0: the music does not move the choice, 1: it decides
    it). Rows must be non-negative and sum to 1 within tol; else ValueError."""
    p, q = np.atleast_2d(np.asarray(p_same, np.float64)), np.atleast_2d(np.asarray(p_other, np.float64))
    if p.shape != q.shape or p.ndim != 2 or p.shape[0] < 1 or p.shape[1] < 2:
        raise ValueError(f"music_share: two (N, M) probability arrays with M >= 2 needed, got {p.shape} and {q.shape}")
    for name, x in (("p_same", p), ("p_other", q)):
        if not np.isfinite(x).all() or (x < -tol).any() or np.abs(x.sum(-1) - 1).max() > tol:
            raise ValueError(f"music_share: {name} rows must be probabilities (finite, >= 0, summing to 1)")
    return float(total_variation(p, q).mean())
