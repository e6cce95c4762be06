"""Feet on the floor: when a foot is planted, and how fast it slides while it is (foot skating).

    f = feet(pos)                       # planted (T, 2), speeds of planted feet (m/s), lowest foot joint (T,)
    s = skating(pos, seams)             # median planted-foot speed, overall and near the seams of a composed dance

A foot is planted where its lowest joint (ankle or ball of the foot) is within CONTACT_M of the floor (y = 0) and
moves up or down under CONTACT_VSPEED; its speed is that joint's horizontal speed (central differences). The same
definition as ../shared/notes/aist.md, so the truth's figures there compare. Read a dance's skating against its
genre's truth: house and ballet jazz slide and spin on purpose.
"""

import numpy as np

from nonstop.skeleton import JOINT_INDEX
from nonstop.spec import FPS

CONTACT_M = 0.04  # m: a foot's lowest joint this near the floor
CONTACT_VSPEED = 0.15  # m/s: and moving up or down slower than this
SEAM_REACH = 10  # frames either side of a seam that count as "at the seam"
FEET = (("left_ankle", "left_foot"), ("right_ankle", "right_foot"))


def feet(pos: np.ndarray, fps: int = FPS) -> dict:
    """(T, 24, 3) world joints -> {planted (T, 2) bool, speed (T, 2) horizontal speed of each foot's lowest joint
    (m/s), lowest (T,) the lowest foot joint's height}."""
    T = len(pos)
    planted, speed, lowest = [], [], []
    for names in FEET:
        idx = [JOINT_INDEX[n] for n in names]
        y = pos[:, idx, 1]
        pick = y.argmin(-1)
        low = y[np.arange(T), pick]
        vy = np.gradient(low) * fps if T > 1 else np.zeros(T)
        vxz = np.gradient(pos[:, idx][..., [0, 2]], axis=0) * fps if T > 1 else np.zeros((T, 2, 2))
        speed.append(np.linalg.norm(vxz[np.arange(T), pick], axis=-1))
        planted.append((low < CONTACT_M) & (np.abs(vy) < CONTACT_VSPEED))
        lowest.append(low)
    return {"planted": np.stack(planted, -1), "speed": np.stack(speed, -1), "lowest": np.min(lowest, 0)}


def skating(pos: np.ndarray, seams=(), fps: int = FPS) -> dict:
    """(T, 24, 3) world joints, seam frames -> {speed: median planted-foot speed (m/s), seam_speed: the same within
    SEAM_REACH frames of a seam (None without seams or planted feet there), contact: planted foot-frames / (2 T)}."""
    f = feet(pos, fps)
    p, v = f["planted"], f["speed"]
    near = np.zeros(len(pos), bool)
    for s in seams:
        near[max(int(s) - SEAM_REACH, 0) : int(s) + SEAM_REACH + 1] = True
    at = p & near[:, None]
    return {
        "speed": float(np.median(v[p])) if p.any() else None,
        "seam_speed": float(np.median(v[at])) if at.any() else None,
        "contact": float(p.mean()),
    }
