"""Round trip: the TypeScript BVH writer (src/export/bvh.ts) -> the Python BVH reader (nonstop.datasets.bvh)
gives the TypeScript FK joint positions to within 1 mm on every frame (gimbal-lock frames included).
The fixture is written by `npx tsx tests/export/write-bvh-fixture.ts DIR FRAMES`."""
import json
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[2]
bvh = pytest.importorskip("nonstop.datasets.bvh", reason="nonstop.datasets.bvh (the Python BVH reader) is not written yet")


@pytest.fixture(scope="module")
def fixture_dir(tmp_path_factory):
    if shutil.which("npx") is None or not (REPO / "node_modules" / ".bin" / "tsx").exists():
        pytest.skip("npx / tsx not installed: cannot run the TypeScript BVH writer")
    out = tmp_path_factory.mktemp("bvh")
    subprocess.run(["npx", "tsx", "tests/export/write-bvh-fixture.ts", str(out), "240"], cwd=REPO, check=True, timeout=120)
    return out


def test_python_reader_matches_typescript_fk(fixture_dir):
    expected = json.loads((fixture_dir / "fixture_joints.json").read_text())
    want = np.asarray(expected["joints"], dtype=np.float64)  # (T, 24, 3) metres, SMPL order
    parsed = bvh.read_bvh(fixture_dir / "fixture.bvh")
    got, names = bvh_positions(parsed)
    order = [names.index(n) for n in json.load(open(REPO / "spec" / "skeleton.json"))["joint_names"]]
    got = got[:, order] / 100.0  # the BVH is in centimetres
    assert got.shape == want.shape == (240, 24, 3)
    err = np.abs(got - want).max()
    print(f"python BVH reader round trip: worst joint difference {err * 1000:.2e} mm")
    assert err < 1e-3


def bvh_positions(parsed):
    """the reader's result -> (world positions (T, J, 3) in file units, joint names in the same order)"""
    pos = np.asarray(bvh.bvh_fk(parsed), dtype=np.float64)
    return pos, list(parsed["names"] if isinstance(parsed, dict) else parsed.names)
