"""A contact sheet of dances: stick figures every few seconds, one row per motion -> PNG (matplotlib, Agg).

Front view: x to the right (the dancer's left, seen from the front), y up. Each figure's x is relative to its own
pelvis so the figures stand side by side, but y stays absolute and the floor line y = 0 is drawn: sinking into the
floor or floating above it shows.
"""

from pathlib import Path

import numpy as np

from nonstop.fk import fk
from nonstop.skeleton import NUM_JOINTS, PARENTS
from nonstop.spec import DIM, FPS, ROT

SPACING = 1.4  # m between neighbouring figures on a row (a T-pose spans 1.5 m: arms may touch)


def motion_joints(m: np.ndarray) -> np.ndarray:
    """(T,219) canonical frames -> (T,24,3) world joints by the shared FK."""
    m = np.asarray(m, np.float64)
    return fk(m[:, :ROT].reshape(-1, NUM_JOINTS, 3, 3), m[:, ROT:DIM])


def sheet_frames(n_frames: int, every_s: float = 2.0, seconds: float = 36.0, fps: int = FPS) -> list[int]:
    """Motion length -> the frames drawn: 0, every_s, 2 every_s, ... below min(seconds, the motion's length)."""
    step = int(round(every_s * fps))
    return list(range(0, min(n_frames, int(round(seconds * fps))), step))


def front_view(joints: np.ndarray) -> np.ndarray:
    """(24,3) world joints of one frame -> (24,2) drawing coordinates: (x minus the pelvis x, absolute y)."""
    return np.stack([joints[:, 0] - joints[0, 0], joints[:, 1]], -1)


def bone_segments(xy: np.ndarray, dx: float = 0.0) -> list:
    """(24,2) drawing coordinates -> [((x0, y0), (x1, y1))] one per bone (joint to parent), shifted right by dx."""
    return [((xy[j, 0] + dx, xy[j, 1]), (xy[p, 0] + dx, xy[p, 1])) for j, p in enumerate(PARENTS) if p >= 0]


def plot_contact_sheet(
    motions: dict, path, title: str, every_s: float = 2.0, seconds: float = 36.0, start_s: float = 0.0, fps: int = FPS
) -> list[int]:
    """{row name: (T,219) frames} -> PNG at path with one row per motion, a figure every every_s for the first
    `seconds`; start_s labels the columns with song time. Returns the frames drawn (of the longest row)."""
    import matplotlib  # heavy: matplotlib only when a sheet is drawn

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # after use("Agg"): no display needed
    from matplotlib.collections import LineCollection  # heavy: with pyplot

    n = max((len(m) for m in motions.values()), default=0)
    frames = sheet_frames(n, every_s, seconds, fps)
    fig, axes = plt.subplots(
        len(motions), 1, figsize=(0.8 * max(len(frames), 4) + 1.0, 1.45 * len(motions) + 0.6), squeeze=False
    )
    for ax, (name, m) in zip(axes[:, 0], motions.items()):
        pos = motion_joints(m[: frames[-1] + 1]) if len(m) else np.zeros((0, NUM_JOINTS, 3))
        segs = [s for k, f in enumerate(frames) if f < len(pos) for s in bone_segments(front_view(pos[f]), k * SPACING)]
        ax.add_collection(LineCollection(segs, colors="black" if name == "gt" else "tab:blue", linewidths=1.1))
        ax.axhline(0.0, color="tab:brown", lw=1.0)
        ax.set_xlim(-0.6 * SPACING, (len(frames) - 0.4) * SPACING)
        ax.set_ylim(-0.35, 2.1)
        ax.set_aspect("equal")
        ax.set_ylabel(name, rotation=0, ha="right", va="center", fontsize=10)
        ax.set_xticks([k * SPACING for k in range(len(frames))])
        ax.set_xticklabels([f"{start_s + f / fps:.0f}" for f in frames], fontsize=7)
        ax.set_yticks([0, 1])
        ax.tick_params(axis="y", labelsize=7)
        for side in ("top", "right"):
            ax.spines[side].set_visible(False)
    axes[-1, 0].set_xlabel("song time (s); front view, x relative to the pelvis, y absolute (m), brown: floor y = 0")
    axes[0, 0].set_title(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(Path(path), dpi=100)
    plt.close(fig)
    return frames
