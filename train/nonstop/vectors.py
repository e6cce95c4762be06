"""Writes spec/vectors/fk.json: random poses with every rotation form and FK joints, for the TS tests.

Run from train/: ../.venv/bin/python -m nonstop.vectors
"""
import json

import numpy as np

from .fk import fk
from .rotations import axis_angle_to_matrix, axis_angle_to_quat, matrix_to_6d
from .skeleton import NUM_JOINTS, SPEC_DIR

SEED, COUNT = 20221, 50
DIGITS = 12  # significant digits: far below the 1e-5 the TS test checks, a third smaller than full repr


def make_vectors(count: int = COUNT, seed: int = SEED) -> dict:
    """Random poses (angles up to ~pi, 1 in 8 with a zero joint) -> dict ready for JSON."""
    rng = np.random.default_rng(seed)
    axis = rng.normal(size=(count, NUM_JOINTS, 3))
    axis /= np.linalg.norm(axis, axis=-1, keepdims=True)
    angle = rng.uniform(0, np.pi * 0.999, size=(count, NUM_JOINTS, 1))
    angle[rng.uniform(size=angle.shape) < 0.125] = 0.0
    aa = _round(axis * angle)
    trans = _round(rng.uniform(-2, 2, size=(count, 3)))
    R = axis_angle_to_matrix(aa)
    joints = fk(R, trans)
    poses = [{
        "axis_angle": _list(aa[i]), "quat": _list(axis_angle_to_quat(aa[i])),
        "rotmat": _list(R[i].reshape(NUM_JOINTS, 9)), "sixd": _list(matrix_to_6d(R[i])),
        "trans": _list(trans[i]), "joints": _list(joints[i]),
    } for i in range(count)]
    return {"description": "FK test vectors (train/nonstop/vectors.py, seed %d). float64, 12 significant digits. quat (w,x,y,z); "
            "rotmat row-major; sixd = first two columns; joints = FK world positions (spec/README.md)." % seed,
            "seed": seed, "poses": poses}


def _round(a: np.ndarray) -> np.ndarray:
    # array -> same array rounded to DIGITS significant digits (so the inputs written are the inputs used)
    return np.vectorize(lambda x: float(f"{x:.{DIGITS}g}"))(a)


def _list(a: np.ndarray) -> list:
    # array -> nested lists of floats rounded to DIGITS significant digits
    return _round(np.asarray(a, dtype=np.float64)).tolist()


def main() -> None:
    out = SPEC_DIR / "vectors" / "fk.json"
    out.parent.mkdir(exist_ok=True)
    with open(out, "w") as f:
        json.dump(make_vectors(), f, separators=(",", ":"))
    print(f"wrote {out} ({out.stat().st_size} bytes)")


if __name__ == "__main__":
    main()
