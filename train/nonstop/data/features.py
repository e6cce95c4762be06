"""Reader of the music-feature cache written by `npm run features` (src/audio/cli.ts). Never computes features.

    from nonstop.data.features import load_features, feature_slices
    f = load_features("data/features/DANCE_W_3.npy")      # float32 (T, 35), frame i centred at i / 60 s
    beat = f[:, feature_slices()["beat"]]                  # (T, 1)

The layout (names, offsets, sizes, fps) comes from spec/features.json.
"""

from __future__ import annotations

import json
from functools import lru_cache
from pathlib import Path

import numpy as np

SPEC = Path(__file__).resolve().parents[3] / "spec" / "features.json"


@lru_cache(maxsize=1)
def feature_spec() -> dict:
    """spec/features.json as a dict (fps, dim, layout)."""
    return json.loads(SPEC.read_text())


def feature_slices() -> dict[str, slice]:
    """name -> column slice of a feature row, e.g. {"onset_envelope": slice(0, 1), "mfcc": slice(1, 21), ...}."""
    return {l["name"]: slice(l["start"], l["start"] + l["size"]) for l in feature_spec()["layout"]}


def load_features(path: str | Path) -> np.ndarray:
    """path of a .npy from the cache -> float32 (T, dim). Raises ValueError naming the file for a wrong dtype or
    shape, no frames, NaN/Inf, or one-hot columns (onset_peak, beat) holding anything but 0 and 1."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{path}: feature file not found (run `npm run features`)")
    try:
        a = np.load(path, allow_pickle=False)
    except Exception as e:  # corrupt or not an .npy
        raise ValueError(f"{path}: not a readable .npy file ({e})") from e
    dim = feature_spec()["dim"]
    if a.dtype != np.float32:
        raise ValueError(f"{path}: dtype {a.dtype}, expected float32")
    if a.ndim != 2 or a.shape[1] != dim:
        raise ValueError(f"{path}: shape {a.shape}, expected (T, {dim})")
    if a.shape[0] == 0:
        raise ValueError(f"{path}: no frames")
    bad = ~np.isfinite(a)
    if bad.any():
        t, c = np.argwhere(bad)[0]
        raise ValueError(f"{path}: {int(bad.sum())} non-finite values (first at frame {t}, column {c})")
    s = feature_slices()
    for name in ("onset_peak", "beat"):
        col = a[:, s[name]]
        if not np.isin(col, (0.0, 1.0)).all():
            raise ValueError(f"{path}: column {name} is not one-hot (values other than 0 and 1)")
    return a
