"""Round trip: the TypeScript BVH writer (src/export/bvh.ts) read back by the Python BVH readers gives the
TypeScript FK joint positions to within 1 mm on every frame (gimbal-lock frames included).
The fixture (a random plausible motion, its BVH in cm, and its FK) is written by
`npx tsx tests/export/write-bvh-fixture.ts DIR FRAMES`."""

import importlib
import json
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from nonstop import fk as fkm

REPO = Path(__file__).resolve().parents[2]
FRAMES = 240


@pytest.fixture(scope="module")
def fixture_dir(tmp_path_factory):
    if shutil.which("npx") is None or not (REPO / "node_modules" / ".bin" / "tsx").exists():
        pytest.skip("npx / tsx not installed: cannot run the TypeScript BVH writer")
    out = tmp_path_factory.mktemp("bvh")
    subprocess.run(
        ["npx", "tsx", "tests/export/write-bvh-fixture.ts", str(out), str(FRAMES)], cwd=REPO, check=True, timeout=120
    )
    return out


def ts_joints(fixture_dir):
    """fixture -> the TypeScript FK joints (T, 24, 3), metres, SMPL order"""
    return np.asarray(json.loads((fixture_dir / "fixture_joints.json").read_text())["joints"], dtype=np.float64)


def test_evaluate_reader_then_python_fk_matches_typescript_fk(fixture_dir):
    from nonstop.eval.app_cli import read_bvh  # BVH -> (T, 219) canonical frames

    frames = read_bvh(fixture_dir / "fixture.bvh")
    assert frames.shape == (FRAMES, 219) and np.isfinite(frames).all()
    got = fkm.fk(frames[:, :216].reshape(FRAMES, 24, 3, 3), frames[:, 216:])
    err = np.abs(got - ts_joints(fixture_dir)).max()
    print(
        f"nonstop.eval.app_cli.read_bvh + nonstop.fk.fk: worst joint difference {err * 1000:.2e} mm over {FRAMES} frames"
    )
    assert err < 1e-3


def test_datasets_reader_matches_typescript_fk(fixture_dir):
    try:
        bvh = importlib.import_module("nonstop.data.datasets.bvh")
    except ModuleNotFoundError:
        pytest.skip("nonstop.data.datasets.bvh (read_bvh + bvh_fk, the dataset BVH reader) is not written yet")
    parsed = bvh.read_bvh(fixture_dir / "fixture.bvh")  # uses the file's own OFFSETs and channel order
    assert abs(parsed.frame_time - 1 / 60) < 1e-6 and parsed.motion.shape == (FRAMES, 6 + 23 * 3)
    pos = np.asarray(bvh.bvh_fk(parsed), dtype=np.float64)
    order = [parsed.names.index(n) for n in json.loads((REPO / "spec" / "skeleton.json").read_text())["joint_names"]]
    got = pos[:, order] / 100.0  # the BVH is in centimetres
    err = np.abs(got - ts_joints(fixture_dir)).max()
    print(f"nonstop.data.datasets.bvh: worst joint difference {err * 1000:.2e} mm over {FRAMES} frames")
    assert err < 1e-3
