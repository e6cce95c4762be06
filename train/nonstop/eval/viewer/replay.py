"""Replays: how much of a dance repeats its own earlier moves, as a viewer would notice.

    r = replays(rotmat, trans)        # {share, longest_s, windows}

A dance is cut into WINDOW_S windows every STEP_S. Each window is its joints relative to the pelvis, turned about y so
the pelvis faces +z at the window's first frame (nonstop.data.audit.root_relative), every FSUB-th frame. A window
replays when some window that starts at least GAP_S earlier is within RADIUS_CM of it: the RMS over its joints and
frames of the joint-to-joint distance. share: the replaying windows' fraction; longest_s: the longest run of
consecutive replaying windows, from its first window's start to its last window's end.

A dance that loops a few seconds of motion replays nearly everywhere after its first loop; a captured advanced AIST++
dance nowhere.
"""

import numpy as np

from nonstop.data.audit import root_relative
from nonstop.spec import FPS

WINDOW_S = 2.0  # s: a window
STEP_S = 0.25  # s: between window starts
GAP_S = 4.0  # s: an earlier window starts at least this long before
RADIUS_CM = 3.0  # cm: RMS joint distance under which two windows are the same move
FSUB = 5  # every 5th frame of a window


def windows(rotmat: np.ndarray, trans: np.ndarray, fps: int = FPS) -> tuple[np.ndarray, np.ndarray]:
    """(T, 24, 3, 3), (T, 3) -> (W, n) facing-normalised pelvis-relative windows (cm), their start frames."""
    rel, Yt = root_relative(rotmat, trans)
    win, step = int(round(WINDOW_S * fps)), max(int(round(STEP_S * fps)), 1)
    starts = np.arange(0, len(rel) - win + 1, step)
    if not len(starts):
        return np.zeros((0, 0), np.float32), starts
    offs = np.arange(0, win, FSUB)
    x = np.einsum("wab,wfjb->wfja", Yt[starts], rel[starts[:, None] + offs[None]])
    return x.reshape(len(starts), -1).astype(np.float32), starts


def replays(rotmat: np.ndarray, trans: np.ndarray, fps: int = FPS) -> dict:
    """one dance -> {share: replaying windows / windows, longest_s, windows} (share 0 and longest 0 when it is shorter
    than GAP_S plus a window)."""
    X, starts = windows(rotmat, trans, fps)
    if len(X) < 2:
        return {"share": 0.0, "longest_s": 0.0, "windows": int(len(X))}
    points = X.shape[1] // 3
    sq = (X.astype(np.float64) ** 2).sum(1)
    d2 = (sq[:, None] + sq[None] - 2.0 * X.astype(np.float64) @ X.T.astype(np.float64)) / points
    earlier = starts[None, :] <= starts[:, None] - GAP_S * fps  # [i, j]: window j starts GAP_S or more before i
    hit = (np.where(earlier, d2, np.inf) < RADIUS_CM**2).any(1)
    longest, run = 0, 0
    for h in hit:
        run = run + 1 if h else 0
        longest = max(longest, run)
    span = (longest - 1) * STEP_S + WINDOW_S if longest else 0.0
    return {"share": float(hit.mean()), "longest_s": float(span), "windows": int(len(X))}
