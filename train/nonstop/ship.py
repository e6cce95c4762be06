"""How models/ stores what it ships, each constant once.  python -m nonstop.ship ../models (rewrites it in place)

1. The app variant danced in beat time (manifest "beat_time") never runs a frame-time predictor: its
   predictor_<variant>.onnx, its "variants" entry and its parity future are not shipped (drop_beat_time_predictor).
2. units.bin holds the units' rotations as float16 (the loop orthonormalises every frame) and their root translations
   as float32 (a float16 step of up to 1 mm a frame shows as jitter), manifest beat_time.units_dtype (write_units,
   read_units; TypeScript twin src/model/seed.ts readUnits).

Run on a folder that is already so, it changes nothing.
"""

import argparse
import json
from pathlib import Path

import numpy as np

from .spec import DIM, ROT

# beat_time.units_dtype: the file is every frame's rotations [frames, 216], then every frame's translation [frames, 3]
UNITS_DTYPE = {"rotations": "float16", "translation": "float32"}
_NUMPY = {"float16": "<f2", "float32": "<f4"}


def _read(models: Path) -> dict:
    return json.loads((models / "manifest.json").read_text())


def _write(models: Path, man: dict) -> None:
    (models / "manifest.json").write_text(json.dumps(man, indent=1) + "\n")


def drop_beat_time_predictor(models, log=print) -> list[str]:
    """models dir -> the files removed: where the manifest has "beat_time", the app variant's frame-time predictor,
    its "variants" entry and parity/future_<variant>.bin with its index entry (the chooser dances that variant)."""
    models = Path(models)
    man = _read(models)
    v = man.get("app_variant", "full")
    if not man.get("beat_time") or v not in man["variants"]:
        return []
    gone = [man["variants"].pop(v)["predictor"]]
    index_path = models / "parity" / "index.json"
    if index_path.exists():
        index = json.loads(index_path.read_text())
        entry = index["arrays"].pop(f"future_{v}", None)
        if entry:
            gone.append(f"parity/{entry['file']}")
            index_path.write_text(json.dumps(index, indent=1))
    for f in gone:
        (models / f).unlink(missing_ok=True)
    _write(models, man)
    log(f"{models}: variant {v} dances in beat time; removed {', '.join(gone)}")
    return gone


def write_units(path, frames: np.ndarray, dtype: dict = UNITS_DTYPE) -> dict:
    """(frames, 219) -> path holding them as `dtype` (beat_time.units_dtype: rotations, then translation); -> dtype."""
    frames = np.asarray(frames).reshape(-1, DIM)
    with open(path, "wb") as f:
        f.write(frames[:, :ROT].astype(_NUMPY[dtype["rotations"]]).tobytes())
        f.write(frames[:, ROT:].astype(_NUMPY[dtype["translation"]]).tobytes())
    return dict(dtype)


def read_units(path, dtype: dict | None) -> np.ndarray:
    """units.bin + beat_time.units_dtype (None: float32 frames [frames, 219], models 0.8.1) -> (frames, 219) float32;
    a clear error naming the file when its size does not fit."""
    raw = Path(path).read_bytes()
    if dtype is None:
        if len(raw) % (4 * DIM):
            raise ValueError(f"{path}: {len(raw)} bytes is not a whole number of float32 frames of {DIM}")
        return np.frombuffer(raw, "<f4").reshape(-1, DIM).copy()
    rot, tr = (np.dtype(_NUMPY[dtype[k]]) for k in ("rotations", "translation"))
    per = ROT * rot.itemsize + (DIM - ROT) * tr.itemsize
    if len(raw) % per:
        raise ValueError(f"{path}: {len(raw)} bytes is not a whole number of frames of {per} bytes ({dtype})")
    n = len(raw) // per
    out = np.empty((n, DIM), np.float32)
    out[:, :ROT] = np.frombuffer(raw, rot, n * ROT).reshape(n, ROT)
    out[:, ROT:] = np.frombuffer(raw, tr, n * (DIM - ROT), offset=n * ROT * rot.itemsize).reshape(n, DIM - ROT)
    return out


def units_to_half(models, log=print) -> bool:
    """models dir -> True when it rewrote units.bin from float32 frames to UNITS_DTYPE (same table, same offsets)."""
    models = Path(models)
    man = _read(models)
    bt = man.get("beat_time")
    if not bt or bt.get("units_dtype") == UNITS_DTYPE:
        return False
    path = models / bt["units"]
    frames = read_units(path, bt.get("units_dtype"))
    bt["units_dtype"] = write_units(path, frames)
    _write(models, man)
    log(f"{path}: {len(frames)} frames as {UNITS_DTYPE}")
    return True


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("models", help="the models folder to rewrite in place (e.g. ../models)")
    a = ap.parse_args()
    models = Path(a.models)
    before = sum(p.stat().st_size for p in models.rglob("*") if p.is_file())
    drop_beat_time_predictor(models)
    units_to_half(models)
    after = sum(p.stat().st_size for p in models.rglob("*") if p.is_file())
    print(f"{models}: {before / 1e6:.2f} MB -> {after / 1e6:.2f} MB")


if __name__ == "__main__":
    main()
