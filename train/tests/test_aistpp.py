import os
import pickle
from pathlib import Path

import numpy as np
import pytest

from nonstop.data.datasets import aistpp
from nonstop.data.motion_io import load_motion, save_motion
from nonstop.fk import fk
from nonstop.skeleton import JOINT_INDEX as J

SHARED = Path(os.environ.get("NONSTOP_SHARED_DATA", Path(__file__).resolve().parents[2] / ".." / "shared" / "data"))
AIST = SHARED / "aistpp"
need = pytest.mark.skipif(
    not (AIST / "motions").is_dir(), reason=f"AIST++ data not found at {AIST} (set NONSTOP_SHARED_DATA)"
)


def test_names():
    assert aistpp.parse_name("gBR_sBM_cAll_d04_mBR2_ch08") == ("break", "mBR2")
    assert aistpp.parse_name("gJS_sFM_cAll_d02_mJS4_ch09") == ("street jazz", "mJS4")
    assert aistpp.choreography("gJS_sFM_cAll_d02_mJS4_ch09") == "gJS_sFM_d02_ch09"
    with pytest.raises(ValueError, match="gXX"):
        aistpp.parse_name("gXX_sBM_cAll_d04_mXX2_ch08")
    with pytest.raises(ValueError, match="DANCE_W_1: not an AIST"):
        aistpp.parse_name("DANCE_W_1")


def test_official_layout_with_music_and_splits(tmp_path):
    """A synthetic release laid out like the official one: motions/, splits/, music folder."""
    (tmp_path / "motions").mkdir()
    (tmp_path / "splits").mkdir()
    (tmp_path / "music").mkdir()
    names = ["gPO_sBM_cAll_d10_mPO1_ch02", "gKR_sFM_cAll_d28_mKR3_ch01", "gHO_sBM_cAll_d19_mHO0_ch03"]
    rng = np.random.default_rng(0)
    for n in names:
        with open(tmp_path / "motions" / f"{n}.pkl", "wb") as f:
            pickle.dump(
                {
                    "smpl_poses": rng.normal(scale=0.2, size=(30, 72)).astype(np.float32),
                    "smpl_trans": (rng.normal(size=(30, 3)) * 10 + [0, 90, 0]).astype(np.float32),
                    "smpl_scaling": np.array([93.0], np.float32),
                    "smpl_loss": 1.0,
                },
                f,
            )
    (tmp_path / "splits" / "crossmodal_test.txt").write_text(names[0] + "\n")
    (tmp_path / "splits" / "crossmodal_train.txt").write_text(names[1] + "\n" + names[2] + "\n")
    (tmp_path / "splits" / "ignore_list.txt").write_text(names[2] + "\n")
    (tmp_path / "music" / "mPO1.wav").write_bytes(b"RIFF")
    files = aistpp.list_files(tmp_path)
    assert [(p.stem, s) for p, s in files] == [(names[1], "train"), (names[0], "test")]
    m = aistpp.convert(files[1][0], files[1][1], tmp_path / "music")
    assert m.genre == "pop" and m.split == "test" and m.audio.endswith("music/mPO1.wav")
    assert aistpp.convert(files[0][0], "train", tmp_path / "music").audio == ""  # mKR3 not there
    # translation is smpl_trans / smpl_scaling, then only y moves (floor)
    raw = pickle.load(open(files[1][0], "rb"))
    assert np.allclose(m.trans[:, [0, 2]], raw["smpl_trans"][:, [0, 2]] / 93.0, atol=1e-5)


def test_bad_pickle_is_named(tmp_path):
    p = tmp_path / "gBR_sBM_cAll_d04_mBR2_ch08.pkl"
    with open(p, "wb") as f:
        pickle.dump({"smpl_poses": np.zeros((5, 69)), "smpl_trans": np.zeros((5, 3)), "smpl_scaling": [90.0]}, f)
    with pytest.raises(ValueError, match="mBR2_ch08.pkl: smpl_poses"):
        aistpp.read_pkl(p)


@need
def test_real_sequences(tmp_path):
    files = aistpp.list_files(AIST)
    assert len(files) == 4 and all(s == "train" for _, s in files)
    for path, split in files:
        m = load_motion(save_motion(tmp_path / f"{path.stem}.npz", aistpp.convert(path, split)))
        assert m.rotmat.shape == (len(pickle.load(open(path, "rb"))["smpl_poses"]), 24, 3, 3)
        pos = fk(m.rotmat, m.trans)
        feet = pos[:, [J["left_ankle"], J["right_ankle"], J["left_foot"], J["right_foot"]], 1]
        assert abs(feet.min()) < 1e-5  # floor at the lowest foot
        assert np.median(feet.min(-1)) < 0.15  # a foot is usually near that floor (break: kicks, floor work)
        # cross-check against the released 3D keypoints (COCO: 15/16 ankles, 0 nose), cm -> m
        kp = pickle.load(open(AIST / "keypoints3d" / f"{path.stem}.pkl", "rb"))["keypoints3d_optim"] / 100
        kp_rel = kp[:, 15] - kp[:, 16]
        ours = pos[:, J["left_ankle"]] - pos[:, J["right_ankle"]]
        assert np.linalg.norm(ours - kp_rel, axis=-1).mean() < 0.06
        if "sBM_cAll_d04" not in path.stem:  # that break sequence spends time upside down
            assert np.median(pos[:, J["head"], 1] - pos[:, 0, 1]) > 0.4
