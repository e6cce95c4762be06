"""Beat phase: the channels appended to the 35 music features to make the predictor's music input
(spec/features.json "beat_phase"; the TypeScript twin is src/audio/phase.ts, pinned by spec/vectors/phase.json).

    from nonstop.phase import beat_phase, music_input
    ph = beat_phase(features)      # (T, 2 * len(cycles)): sin, cos of the phase within 1, 2, 3, 4 beats
    m = music_input(features)      # (T, MUSIC_DIM) = features ++ ph
"""

from __future__ import annotations

import numpy as np

from nonstop.spec import BEAT_COLUMN, FEAT, MUSIC_DIM, PHASE_CYCLES


def beat_positions(beat: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
    """beat column (T,) of 0/1 -> (beat index (T,) int, phase in [0, 1) (T,)), or None with fewer than 2 beats."""
    b = np.nonzero(beat > 0.5)[0]
    if len(b) < 2:
        return None
    t = np.arange(len(beat), dtype=np.float64)
    p = float(np.median(np.diff(b)))
    j = np.searchsorted(b, t, side="right") - 1
    idx = np.empty(len(t), np.int64)
    ph = np.empty(len(t))
    inside = (j >= 0) & (j < len(b) - 1)
    ji = j[inside]
    idx[inside] = ji
    ph[inside] = (t[inside] - b[ji]) / (b[ji + 1] - b[ji])
    before = j < 0
    u = (t[before] - b[0]) / p
    idx[before], ph[before] = np.floor(u).astype(np.int64), u - np.floor(u)
    after = j >= len(b) - 1
    u = (t[after] - b[-1]) / p
    idx[after], ph[after] = len(b) - 1 + np.floor(u).astype(np.int64), u - np.floor(u)
    return idx, ph


def beat_phase(features: np.ndarray) -> np.ndarray:
    """song features (T, 35) -> float32 (T, 2 * len(cycles)): per cycle M, sin and cos of 2 pi ((j mod M) + phase) / M."""
    if features.ndim != 2 or features.shape[1] != FEAT:
        raise ValueError(f"beat_phase: features must be (T, {FEAT}), got {features.shape}")
    out = np.zeros((len(features), 2 * len(PHASE_CYCLES)), np.float32)
    grid = beat_positions(features[:, BEAT_COLUMN])
    if grid is None:
        return out
    idx, ph = grid
    for i, M in enumerate(PHASE_CYCLES):
        c = 2 * np.pi * (np.mod(idx, M) + ph) / M
        out[:, 2 * i], out[:, 2 * i + 1] = np.sin(c), np.cos(c)
    return out


def music_input(features: np.ndarray) -> np.ndarray:
    """song features (T, 35) -> float32 (T, MUSIC_DIM): the features followed by their beat phase."""
    out = np.concatenate([features.astype(np.float32), beat_phase(features)], axis=1)
    assert out.shape[1] == MUSIC_DIM
    return out
