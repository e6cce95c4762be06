import os
from pathlib import Path

import numpy as np
import pytest

from nonstop.data.datasets import bvh
from nonstop.data.motion_io import validate
from nonstop.fk import fk
from nonstop.rotations import axis_angle_to_matrix
from nonstop.skeleton import JOINT_INDEX as J

SHARED = Path(os.environ.get("NONSTOP_SHARED_DATA", Path(__file__).resolve().parents[2] / ".." / "shared" / "data"))

TINY = """HIERARCHY
ROOT Hips
{
  OFFSET 1 2 3
  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
  JOINT Arm
  {
    OFFSET 10 0 0
    CHANNELS 3 Yrotation Xrotation Zrotation
    End Site
    {
      OFFSET 0 5 0
    }
  }
  JOINT Leg
  {
    OFFSET 0 -10 0
    CHANNELS 3 Zrotation Yrotation Xrotation
    JOINT Foot
    {
      OFFSET 0 -8 2
      CHANNELS 3 Zrotation Yrotation Xrotation
    }
  }
}
MOTION
Frames: 2
Frame Time: 0.0333333
0 0 0 0 0 0 0 0 0 0 0 0 0 0 0
5 6 7 90 0 0 0 0 90 0 0 -90 0 0 0
"""


def test_read_and_fk_known_answers(tmp_path):
    p = tmp_path / "tiny.bvh"
    p.write_text(TINY)
    b = bvh.read_bvh(p)
    assert b.names == ["Hips", "Arm", "Leg", "Foot"]
    assert list(b.parents) == [-1, 0, 0, 2]
    assert b.channels[1] == ["Yrotation", "Xrotation", "Zrotation"] and b.motion.shape == (2, 15)
    assert abs(b.frame_time - 0.0333333) < 1e-9
    pos = bvh.bvh_fk(b)
    # frame 0: rest; the root's position channels are added to its OFFSET (three.js BVHLoader)
    assert np.allclose(pos[0], [[1, 2, 3], [11, 2, 3], [1, -8, 3], [1, -16, 5]])
    # frame 1: root at offset + (5,6,7), turned +90 about z: +x -> +y, -y -> +x
    root = np.array([6, 8, 10])
    assert np.allclose(pos[1, 0], root)
    assert np.allclose(pos[1, 1], root + [0, 10, 0])
    # Leg sits at root + Rz90 (0,-10,0); its channels Z Y X = 0 0 -90 give G_leg = Rz90 Rx(-90), so the Foot
    # offset (0,-8,2) -> Rx(-90) -> (0,2,8) -> Rz90 -> (-2,0,8)
    assert np.allclose(pos[1, 2], root + [10, 0, 0])
    assert np.allclose(pos[1, 3], root + [10, 0, 0] + [-2, 0, 8])


def test_channel_order_is_intrinsic(tmp_path):
    p = tmp_path / "order.bvh"
    p.write_text(TINY.replace("0 0 0 0 0 0 0 0 0 0 0 0 0 0 0\n5 6 7", "0 0 0 30 40 50 0 0 0 0 0 0 0 0 0\n5 6 7"))
    b = bvh.read_bvh(p)
    pos = bvh.bvh_fk(b)
    Rz, Rx, Ry = (axis_angle_to_matrix(np.array(a) * np.pi / 180) for a in ([0, 0, 30], [40, 0, 0], [0, 50, 0]))
    G = Rz @ Rx @ Ry  # Zrotation Xrotation Yrotation in file order
    assert np.allclose(pos[0, 1], np.array([1, 2, 3]) + G @ [10, 0, 0])


def test_bad_bvh_is_named(tmp_path):
    p = tmp_path / "short.bvh"
    p.write_text(TINY.replace("Frames: 2", "Frames: 3"))
    with pytest.raises(ValueError, match="short.bvh: MOTION has 30 numbers, expected 3 frames"):
        bvh.read_bvh(p)
    q = tmp_path / "junk.bvh"
    q.write_text("hello")
    with pytest.raises(ValueError, match="junk.bvh: does not start with HIERARCHY"):
        bvh.read_bvh(q)


def _check_retarget(path, mp, step, rep, frames):
    b = bvh.read_bvh(path)
    pos = bvh.bvh_fk(b, rep)[: frames * step : step]
    ids = [J[s] for s in mp]
    pts = pos[:, [b.names.index(n) for n in mp.values()]]
    R60, trans, R, tr, off, mk = bvh.retarget_positions(pts, ids, round(1 / (b.frame_time * step), 2))
    from nonstop.data.datasets.ik import marker_positions

    err = np.linalg.norm(marker_positions(R, tr, mk, off) - pts, axis=-1).mean()
    leg = np.linalg.norm(off[J["left_knee"]]) + np.linalg.norm(off[J["left_ankle"]])
    assert err / leg < 0.06  # under ~4.5 cm on an SMPL-sized leg
    m = bvh.Motion(rotmat=R60, trans=trans, name="x", source="cmu", split="motion_only")
    validate(m, str(path))
    p = fk(R60, trans)
    assert (p[:, J["head"], 1] > p[:, 0, 1] + 0.3).mean() > 0.95
    assert p[:, [7, 8, 10, 11], 1].min() > -0.02
    return R60


@pytest.mark.skipif(not (SHARED / "cmu_bvh").is_dir(), reason=f"CMU BVH not found at {SHARED} (NONSTOP_SHARED_DATA)")
def test_cmu_retarget():
    R60 = _check_retarget(SHARED / "cmu_bvh" / "05_01.bvh", bvh.CMU_MAP, 2, False, 100)
    assert len(R60) == 100  # 120 fps -> every 2nd frame = 60 fps


@pytest.mark.skipif(not (SHARED / "bandai_dance").is_dir(), reason=f"Bandai BVH not found at {SHARED}")
def test_bandai_retarget():
    R60 = _check_retarget(
        SHARED / "bandai_dance" / "dataset-1_dance-short_normal_001.bvh", bvh.BANDAI_MAP, 1, True, 100
    )
    assert len(R60) == 199  # 30 -> 60 fps
