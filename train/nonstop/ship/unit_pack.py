"""Beat-time units stored compactly: half the frame rate, quaternions, float16; and the error that costs.

    blob, table = pack(units)            # one genre's units -> float16 bytes and a row per unit
    frames = unpack(blob, table[i])      # -> that unit's (n, 219) frames at the full frame rate again
    e = error(units)                     # joint position error of the round trip (cm), and the bytes

A unit's frames (context frame, its frames, one after; 60 fps, 219 numbers each) are stored every STEP-th frame, on
the frames its sequence had before it was upsampled (an AIST++ sequence's even frames: source_phase), with its first
and last frame always, as 24 unit quaternions (w >= 0 is not needed: sign made continuous per joint
along the unit so that neighbours blend the short way) then the root translation, FRAME = 24 x 4 + 3 float16 each.
Unpacking blends neighbouring stored frames linearly (quaternions renormalised: nlerp) back to every frame, the last
one included. 99 float16 a stored frame against 219 float32 a frame: about 9x smaller at STEP 2.
"""

import numpy as np

from nonstop.beat.units import Unit, table_row
from nonstop.fk import fk
from nonstop.rotations import continuous_quats, quat_to_matrix
from nonstop.skeleton import NUM_JOINTS
from nonstop.spec import DIM, ROT

STEP = 2  # stored frames: every STEP-th frame (60 -> 30 fps)
FRAME = 4 * NUM_JOINTS + 3  # float16 values a stored frame


def kept(n: int, step: int = STEP, phase: int = 0) -> np.ndarray:
    """frames n, the first source frame's index -> the indices stored: 0, every step-th from `phase`, and n - 1."""
    idx = np.arange(phase % step, n, step)
    return np.unique(np.concatenate([[0], idx, [n - 1]]))


def encode(frames: np.ndarray, step: int = STEP, phase: int = 0) -> np.ndarray:
    """(n, 219) frames -> (m, FRAME) float16: the kept frames' quaternions (sign continuous) and translation."""
    x = np.asarray(frames, np.float64)[kept(len(frames), step, phase)]
    q = continuous_quats(x[:, :ROT].reshape(-1, NUM_JOINTS, 3, 3))
    return np.concatenate([q.reshape(len(x), -1), x[:, ROT:]], 1).astype(np.float16)


def decode(stored: np.ndarray, n: int, step: int = STEP, phase: int = 0) -> np.ndarray:
    """(m, FRAME) float16, the unit's frame count -> (n, 219) float32 frames, blended between stored frames."""
    s = np.asarray(stored, np.float64)
    at, f = kept(n, step, phase), np.arange(n, dtype=np.float64)
    x = np.stack([np.interp(f, at, col) for col in s.T], 1)
    q = x[:, : 4 * NUM_JOINTS].reshape(n, NUM_JOINTS, 4)
    R = quat_to_matrix(q / np.linalg.norm(q, axis=-1, keepdims=True)).reshape(n, ROT)
    return np.concatenate([R, x[:, 4 * NUM_JOINTS :]], 1).astype(np.float32)


def source_phase(u: Unit, step: int = STEP) -> int:
    """-> the index in the unit's frames of its first frame that is a source frame (the sequence's frames at
    multiples of step, where it was upsampled by step: AIST++), so those are the ones stored."""
    return (step - (u.start - 1) % step) % step


def pack(units: list[Unit], step: int = STEP) -> tuple[bytes, list[dict]]:
    """units -> (their stored frames, float16 little-endian, end to end; one row each: tag, genre, source, beats,
    bar, period, offset and stored (in stored frames), phase (source_phase), frames (at the full rate))."""
    rows, parts, off = [], [], 0
    for u in units:
        phase = source_phase(u, step)
        e = encode(u.frames, step, phase)
        parts.append(e)
        rows.append(table_row(u, off) | {"stored": len(e), "phase": phase})
        off += len(e)
    blob = np.concatenate(parts).astype("<f2").tobytes() if parts else b""
    return blob, rows


def unpack(blob: bytes, row: dict, step: int = STEP) -> np.ndarray:
    """pack's bytes and one unit's row -> its (frames, 219) frames."""
    a = np.frombuffer(blob, "<f2").reshape(-1, FRAME)
    return decode(a[row["offset"] : row["offset"] + row["stored"]], row["frames"], step, row.get("phase", 0))


def error(units: list[Unit], step: int = STEP) -> dict:
    """units -> {cm: (median, 99th percentile, max) joint position error of the round trip (FK world joints), bytes
    stored, bytes as float32 at the full rate}."""
    blob, rows = pack(units, step)
    errs = []
    for u, r in zip(units, rows, strict=True):
        back = unpack(blob, r, step)
        a = fk(u.frames[:, :ROT].reshape(-1, NUM_JOINTS, 3, 3), u.frames[:, ROT:])
        b = fk(back[:, :ROT].reshape(-1, NUM_JOINTS, 3, 3), back[:, ROT:])
        errs.append(np.linalg.norm(a - b, axis=-1).reshape(-1) * 100)
    e = np.concatenate(errs) if errs else np.zeros(1)
    full = sum(len(u.frames) for u in units) * DIM * 4
    return {
        "cm": (float(np.median(e)), float(np.percentile(e, 99)), float(e.max())),
        "bytes": len(blob),
        "bytes_full": full,
    }
