"""BVH reading, forward kinematics (as three.js BVHLoader), and retargeting CMU / Bandai BVH to SMPL.

FK matches three's loader: every joint's local position is OFFSET + its position channels (zero when it has none),
its local rotation is the product of its rotation channels in the order listed (intrinsic), and
p_j = p_parent + G_parent @ local_position, G_j = G_parent @ R_j.

Retargeting: BVH world joints -> the mapped SMPL joints -> marker IK (ik.py) on an SMPL skeleton scaled to the source
bone lengths (bone directions set the rest-pose offsets implicitly, so the source's rest pose need not be a T-pose) ->
60 fps -> horizontal path scaled by SMPL/source leg length (this also removes the unit: inches, cm) -> root height from
the feet.
"""

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from nonstop.data.datasets import ik
from nonstop.data.datasets.tang2018 import WEIGHTS, floor_height
from nonstop.data.motion_io import FPS, Motion
from nonstop.rotations import axis_angle_to_matrix, resample_linear, resample_rotations
from nonstop.skeleton import JOINT_INDEX as J
from nonstop.skeleton import NUM_JOINTS, OFFSETS, PARENTS, rest_joints


@dataclass
class Bvh:
    names: list  # J joint names (End Sites excluded)
    parents: np.ndarray  # (J,) int, -1 for the root
    offsets: np.ndarray  # (J, 3)
    channels: list  # per joint: list of channel names
    motion: np.ndarray  # (T, C) float64, C = total channels
    frame_time: float


def read_bvh(path) -> Bvh:
    """Parse a BVH file; errors name the file and the problem."""
    path = Path(path)
    try:
        tokens = path.read_text().split()
    except OSError as e:
        raise ValueError(f"{path}: cannot read BVH ({e})") from None
    names, parents, offsets, channels = [], [], [], []
    stack, i, pending, end_site = [], 0, None, False

    def fail(msg):
        raise ValueError(f"{path}: {msg}")

    if not tokens or tokens[0] != "HIERARCHY":
        fail("does not start with HIERARCHY")
    i = 1
    while i < len(tokens) and tokens[i] != "MOTION":
        t = tokens[i]
        if t in ("ROOT", "JOINT"):
            names.append(tokens[i + 1]), parents.append(stack[-1] if stack else -1)
            offsets.append(None), channels.append([])
            pending, i = len(names) - 1, i + 2
        elif t == "End":
            end_site, pending, i = True, None, i + 2
        elif t == "{":
            stack.append(pending if not end_site else -2)
            i += 1
        elif t == "}":
            if not stack:
                fail("unbalanced braces")
            stack.pop()
            end_site = False
            i += 1
        elif t == "OFFSET":
            vals = [float(v) for v in tokens[i + 1 : i + 4]]
            if not end_site:
                offsets[pending] = vals
            i += 4
        elif t == "CHANNELS":
            n = int(tokens[i + 1])
            channels[pending] = tokens[i + 2 : i + 2 + n]
            i += 2 + n
        else:
            fail(f"unexpected token {t!r} in HIERARCHY")
    # parents recorded from the stack include end-site markers; fix to real joint ids
    parents = [p if p >= 0 else -1 for p in parents]
    if i >= len(tokens):
        fail("no MOTION section")
    try:
        n_frames = int(tokens[i + 2])
        frame_time = float(tokens[i + 5])
        data = np.array(tokens[i + 6 :], dtype=np.float64)
    except (ValueError, IndexError):
        fail("malformed MOTION header (Frames: / Frame Time:)")
    n_ch = sum(len(c) for c in channels)
    if n_frames < 1 or data.size != n_frames * n_ch:
        fail(f"MOTION has {data.size} numbers, expected {n_frames} frames x {n_ch} channels")
    if not np.isfinite(data).all():
        fail("non-finite numbers in MOTION")
    return Bvh(
        names,
        np.array(parents),
        np.array(offsets, dtype=np.float64),
        channels,
        data.reshape(n_frames, n_ch),
        frame_time,
    )


_AXES = {"X": np.array([1.0, 0, 0]), "Y": np.array([0, 1.0, 0]), "Z": np.array([0, 0, 1.0])}


def local_transforms(bvh: Bvh):
    # Bvh -> per joint (T,3,3) local rotations and (T,3) position channels (in file channel order)
    T = len(bvh.motion)
    col = 0
    rots, poss = [], []
    for ch in bvh.channels:
        R = np.tile(np.eye(3), (T, 1, 1))
        p = np.zeros((T, 3))
        for c in ch:
            v = bvh.motion[:, col]
            col += 1
            if c.endswith("position"):
                p[:, "XYZ".index(c[0])] = v
            elif c.endswith("rotation"):
                R = R @ axis_angle_to_matrix(_AXES[c[0]] * np.radians(v)[:, None])
            else:
                raise ValueError(f"unknown BVH channel {c!r}")
        rots.append(R), poss.append(p)
    return rots, poss


def bvh_fk(bvh: Bvh, replace_offsets: bool = False) -> np.ndarray:
    """World joint positions (T, J, 3), in the file's units.

    Default = three.js BVHLoader: local position = OFFSET + position channels. replace_offsets=True: a joint's
    position channels replace its OFFSET (files such as Bandai's that repeat the OFFSET in every joint's channels)."""
    rots, poss = local_transforms(bvh)
    G, P = [None] * len(bvh.names), [None] * len(bvh.names)
    has_pos = [any(c.endswith("position") for c in ch) for ch in bvh.channels]
    for j, p in enumerate(bvh.parents):
        loc = poss[j] if (replace_offsets and has_pos[j]) else bvh.offsets[j] + poss[j]
        if p < 0:
            G[j], P[j] = rots[j], loc
        else:
            G[j] = G[p] @ rots[j]
            P[j] = P[p] + (G[p] @ loc[..., None])[..., 0]
    return np.stack(P, 1)


# SMPL joint -> source joint name
CMU_MAP = {
    "pelvis": "Hips",
    "left_hip": "LeftUpLeg",
    "right_hip": "RightUpLeg",
    "left_knee": "LeftLeg",
    "right_knee": "RightLeg",
    "left_ankle": "LeftFoot",
    "right_ankle": "RightFoot",
    "left_foot": "LeftToeBase",
    "right_foot": "RightToeBase",
    "spine3": "Spine1",
    "neck": "Neck",
    "head": "Head",
    "left_shoulder": "LeftArm",
    "right_shoulder": "RightArm",
    "left_elbow": "LeftForeArm",
    "right_elbow": "RightForeArm",
    "left_wrist": "LeftHand",
    "right_wrist": "RightHand",
    "left_hand": "LeftFingerBase",
    "right_hand": "RightFingerBase",
}
BANDAI_MAP = {
    "pelvis": "Hips",
    "left_hip": "UpperLeg_L",
    "right_hip": "UpperLeg_R",
    "left_knee": "LowerLeg_L",
    "right_knee": "LowerLeg_R",
    "left_ankle": "Foot_L",
    "right_ankle": "Foot_R",
    "left_foot": "Toes_L",
    "right_foot": "Toes_R",
    "spine3": "Chest",
    "neck": "Neck",
    "head": "Head",
    "left_collar": "Shoulder_L",
    "right_collar": "Shoulder_R",
    "left_shoulder": "UpperArm_L",
    "right_shoulder": "UpperArm_R",
    "left_elbow": "LowerArm_L",
    "right_elbow": "LowerArm_R",
    "left_wrist": "Hand_L",
    "right_wrist": "Hand_R",
}


def _mapped_ancestor(j: int, mapped: set) -> int:
    # nearest ancestor of SMPL joint j that is mapped (-1 if none)
    p = int(PARENTS[j])
    while p >= 0 and p not in mapped:
        p = int(PARENTS[p])
    return p


def scaled_skeleton(pts: np.ndarray, smpl_ids: list) -> np.ndarray:
    """Source joints (T,M,3) for SMPL joints smpl_ids -> SMPL offsets (24,3) scaled to the source: each chain between
    two mapped joints is scaled so its rest length matches the median source distance; unmapped leaves keep the scale
    of their parent bone."""
    off = OFFSETS.copy()
    rest = rest_joints(OFFSETS)
    mapped = set(smpl_ids)
    col = {j: i for i, j in enumerate(smpl_ids)}
    scale = np.ones(NUM_JOINTS)
    for j in smpl_ids:
        a = _mapped_ancestor(j, mapped)
        if a < 0:
            continue
        d = np.median(np.linalg.norm(pts[:, col[j]] - pts[:, col[a]], axis=-1))
        s = d / max(np.linalg.norm(rest[j] - rest[a]), 1e-9)
        k = j
        while k != a:
            scale[k] = s
            k = int(PARENTS[k])
    for j in range(1, NUM_JOINTS):
        if j not in mapped and all(j != int(PARENTS[m]) for m in range(NUM_JOINTS) if scale[m] != 1):
            if scale[j] == 1:
                scale[j] = scale[int(PARENTS[j])]
    off[1:] *= scale[1:, None]
    return off


def retarget_positions(pts: np.ndarray, smpl_ids: list, fps: float, iters: int = 40):
    """Source world joints (T,M,3) (y up, any unit) of SMPL joints smpl_ids -> (R60, trans60) on standard SMPL."""
    off = scaled_skeleton(pts, smpl_ids)
    col = {j: i for i, j in enumerate(smpl_ids)}
    mapped = set(smpl_ids)
    markers = ik.Markers(np.array(smpl_ids), np.zeros((len(smpl_ids), 3)), np.ones(len(smpl_ids)))
    rest = rest_joints(off)
    up_j = J["neck"] if J["neck"] in mapped else J["spine3"]
    F_src = ik.frame_from_axes(
        pts[:, col[J["left_hip"]]] - pts[:, col[J["right_hip"]]], pts[:, col[up_j]] - pts[:, col[0]]
    )
    F_rest = ik.frame_from_axes(rest[J["left_hip"]] - rest[J["right_hip"]], rest[up_j] - rest[0])
    aims = {}
    for j in smpl_ids:
        p = int(PARENTS[j])
        if p > 0 and p in mapped:
            aims[p] = (j, pts[:, col[j]] - pts[:, col[p]])
    R0 = ik.aim_init(F_src @ F_rest.T, off, aims)
    has_marker_below = {j for m in smpl_ids for j in _chain_to_root(m)}
    fixed = [
        j
        for j in range(NUM_JOINTS)
        if j not in has_marker_below or not any(int(PARENTS[m]) == j or _is_ancestor(j, m) for m in smpl_ids)
    ]
    w = ik.IKWeights(**{**WEIGHTS.__dict__, "iters": iters})
    R, tr = ik.solve(pts, markers, off, R0, pts[:, col[0]] - off[0], w, fixed)
    n60 = int(np.floor((len(R) - 1) * FPS / fps + 1e-6)) + 1
    R60 = resample_rotations(R, fps, FPS, n60)
    leg = lambda o: sum(np.linalg.norm(o[J[n]]) for n in ("left_knee", "left_ankle", "right_knee", "right_ankle"))
    k = leg(OFFSETS) / leg(off)
    pel = (tr + off[0])[:, [0, 2]] * k
    trans = np.zeros((n60, 3))
    trans[:, [0, 2]] = resample_linear(pel - pel[0], fps, FPS, n60) - OFFSETS[0, [0, 2]]
    trans[:, 1] = floor_height(R60, trans[:, [0, 2]])
    return R60, trans, R, tr, off, markers


def _chain_to_root(j: int) -> list:
    # joint -> itself and all its ancestors
    out = []
    while j >= 0:
        out.append(j)
        j = int(PARENTS[j])
    return out


def _is_ancestor(a: int, b: int) -> bool:
    # is a a strict ancestor of b?
    return a != b and a in _chain_to_root(b)


def convert_bvh(path, joint_map: dict, name: str, source: str, src_step: int = 1, replace_offsets=False) -> Motion:
    """A BVH file -> motion-only canonical Motion (every src_step-th frame goes to IK)."""
    b = read_bvh(path)
    pos = bvh_fk(b, replace_offsets)
    missing = [n for n in joint_map.values() if n not in b.names]
    if missing:
        raise ValueError(f"{path}: joints {missing} not found for the {source} joint map")
    ids = [J[s] for s in joint_map]
    pts = pos[::src_step][:, [b.names.index(n) for n in joint_map.values()]]
    R60, trans, *_ = retarget_positions(pts, ids, round(1.0 / (b.frame_time * src_step), 2))
    return Motion(
        rotmat=R60.astype(np.float32),
        trans=trans.astype(np.float32),
        name=name,
        genre="unknown",
        source=source,
        split="motion_only",
        audio="",
        audio_offset=0.0,
    )
