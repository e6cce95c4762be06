import json

import numpy as np
import torch

from nonstop import fk as fkm
from nonstop import skeleton as sk
from nonstop.rotations import axis_angle_to_matrix, quat_to_matrix, sixd_to_matrix
from nonstop.ship import vectors


def test_skeleton_reads_spec():
    spec = json.load(open(sk.SPEC_DIR / "skeleton.json"))
    assert sk.JOINT_NAMES == spec["joint_names"] and len(sk.JOINT_NAMES) == 24
    assert np.array_equal(sk.OFFSETS, np.array(spec["offsets"]))
    assert all(sk.PARENTS[j] < j for j in range(1, 24))


def test_identity_pose_is_rest_pose():
    trans = np.array([0.5, 1.0, -2.0])
    pos = fkm.fk(np.tile(np.eye(3), (24, 1, 1)), trans)
    assert np.allclose(pos, sk.rest_joints() + trans)
    assert np.allclose(pos[0], trans + sk.OFFSETS[0])  # SMPL transl convention
    # head above pelvis, left wrist on +x
    assert pos[sk.JOINT_INDEX["head"], 1] > pos[0, 1] + 0.4
    assert pos[sk.JOINT_INDEX["left_wrist"], 0] > 0.5


def test_root_rotation_turns_body_but_not_pelvis():
    R = np.tile(np.eye(3), (24, 1, 1))
    R[0] = axis_angle_to_matrix(np.array([0, np.pi / 2, 0]))  # +90 about y: +x (left) goes to -z
    pos = fkm.fk(R, np.zeros(3))
    rest = sk.rest_joints()
    assert np.allclose(pos[0], rest[0])
    lw = pos[sk.JOINT_INDEX["left_wrist"]] - pos[0]
    lw_rest = rest[sk.JOINT_INDEX["left_wrist"]] - rest[0]
    assert np.allclose(lw, [lw_rest[2], lw_rest[1], -lw_rest[0]])


def test_elbow_90_degrees_moves_only_forearm():
    R = np.tile(np.eye(3), (24, 1, 1))
    e = sk.JOINT_INDEX["left_elbow"]
    R[e] = axis_angle_to_matrix(np.array([0, 0, np.pi / 2]))  # forearm (+x) turns to +y
    pos, G = fkm.fk(R, np.zeros(3), return_global=True)
    rest = sk.rest_joints()
    w = sk.JOINT_INDEX["left_wrist"]
    assert np.allclose(pos[:w], rest[:w]) and np.allclose(pos[w + 1 : 22], rest[w + 1 : 22])
    assert not np.allclose(pos[22], rest[22])
    off = sk.OFFSETS[w]
    assert np.allclose(pos[w] - pos[e], [-off[1], off[0], off[2]])
    assert np.allclose(G[w], R[e])


def test_torch_matches_numpy_batched():
    rng = np.random.default_rng(1)
    R = axis_angle_to_matrix(rng.normal(size=(4, 7, 24, 3)))
    t = rng.normal(size=(4, 7, 3))
    a = fkm.fk(R, t)
    b = fkm.fk_torch(torch.tensor(R), torch.tensor(t)).numpy()
    assert a.shape == (4, 7, 24, 3)
    assert np.abs(a - b).max() < 1e-12


def test_committed_vectors_are_reproducible():
    committed = json.load(open(sk.SPEC_DIR / "vectors" / "fk.json"))
    assert len(committed["poses"]) >= 50
    fresh = vectors.make_vectors()
    assert fresh["poses"][3]["joints"] == committed["poses"][3]["joints"]
    for p in committed["poses"]:
        R = np.array(p["rotmat"]).reshape(24, 3, 3)
        assert np.abs(axis_angle_to_matrix(np.array(p["axis_angle"])) - R).max() < 1e-10
        assert np.abs(quat_to_matrix(np.array(p["quat"])) - R).max() < 1e-10
        assert np.abs(sixd_to_matrix(np.array(p["sixd"])) - R).max() < 1e-10
        assert np.abs(fkm.fk(R, np.array(p["trans"])) - np.array(p["joints"])).max() < 1e-10
