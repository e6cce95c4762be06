"""The SMPL 24-joint skeleton, read from spec/skeleton.json (the numbers live there, not here)."""

import json
from functools import lru_cache
from pathlib import Path

import numpy as np

SPEC_DIR = Path(__file__).resolve().parents[2] / "spec"


@lru_cache(maxsize=None)
def _load() -> dict:
    # spec/skeleton.json -> dict with joint_names, parents, offsets
    with open(SPEC_DIR / "skeleton.json") as f:
        return json.load(f)


JOINT_NAMES: list[str] = list(_load()["joint_names"])
PARENTS: np.ndarray = np.array(_load()["parents"], dtype=np.int64)
OFFSETS: np.ndarray = np.array(_load()["offsets"], dtype=np.float64)  # (24, 3) metres, parent-relative
NUM_JOINTS = len(JOINT_NAMES)
JOINT_INDEX = {n: i for i, n in enumerate(JOINT_NAMES)}


def rest_joints(offsets: np.ndarray = OFFSETS) -> np.ndarray:
    """Rest-pose world joint positions (24, 3) with trans = 0: cumulative sum of offsets along the tree."""
    out = np.zeros_like(offsets)
    for j in range(len(offsets)):
        p = PARENTS[j]
        out[j] = offsets[j] if p < 0 else out[p] + offsets[j]
    return out


def children(j: int) -> list[int]:
    """Joint indices whose parent is j."""
    return [int(c) for c in np.nonzero(PARENTS == j)[0]]
