import numpy as np
import pytest

from nonstop.data.motion_io import Motion, MotionError, load_motion, put_on_floor, save_motion
from nonstop.rotations import axis_angle_to_matrix
from nonstop.spec import FPS


def make(T=30, **kw):
    rng = np.random.default_rng(2)
    R = axis_angle_to_matrix(rng.normal(scale=0.3, size=(T, 24, 3)))
    t = np.cumsum(rng.normal(scale=0.01, size=(T, 3)), 0)
    args = dict(
        rotmat=R,
        trans=t,
        name="synthetic_walk",
        genre="waltz",
        source="tang2018",
        split="train",
        audio="/x/song.mp3",
        audio_offset=1.25,
    )
    args.update(kw)
    return Motion(**args)


def test_round_trip(tmp_path):
    m = make()
    p = save_motion(tmp_path / "a.npz", m)
    back = load_motion(p)
    assert back.rotmat.dtype == np.float32 and back.rotmat.shape == (30, 24, 3, 3)
    assert back.trans.dtype == np.float32
    assert np.allclose(back.rotmat, m.rotmat, atol=1e-6)
    assert (back.name, back.genre, back.source, back.split, back.audio, back.fps) == (
        "synthetic_walk",
        "waltz",
        "tang2018",
        "train",
        "/x/song.mp3",
        60,
    )
    assert back.audio_offset == 1.25
    z = np.load(p)
    assert set(z.files) == {"rotmat", "trans", "fps", "name", "genre", "source", "split", "audio", "audio_offset"}


@pytest.mark.parametrize(
    "bad, words",
    [
        (dict(rotmat=np.full((30, 24, 3, 3), np.nan)), "non-finite"),
        (dict(trans=np.full((30, 3), np.inf)), "trans has"),
        (dict(rotmat=np.zeros((30, 23, 3, 3))), "shape"),
        (dict(trans=np.zeros((29, 3))), "frames"),
        (dict(rotmat=np.zeros((0, 24, 3, 3)), trans=np.zeros((0, 3))), "zero frames"),
        (dict(rotmat=np.tile(np.eye(3) * 1.1, (30, 24, 1, 1))), "not a rotation"),
        (dict(rotmat=np.tile(np.diag([1.0, 1, -1]), (30, 24, 1, 1))), "not a rotation"),
        (dict(split="val"), "split"),
    ],
)
def test_bad_motion_names_file_and_problem(tmp_path, bad, words):
    p = tmp_path / "bad_one.npz"
    with pytest.raises(MotionError) as e:
        save_motion(p, make(**bad))
    assert "bad_one.npz" in str(e.value) and words in str(e.value)
    assert not p.exists()


def test_load_rejects_broken_files(tmp_path):
    p = tmp_path / "broken.npz"
    p.write_bytes(b"not a zip")
    with pytest.raises(MotionError, match="broken.npz"):
        load_motion(p)
    q = tmp_path / "nan.npz"
    m = make()
    R = m.rotmat.astype(np.float32)
    R[5, 3, 0, 0] = np.nan
    np.savez(
        q, rotmat=R, trans=m.trans, fps=FPS, name="x", genre="g", source="s", split="train", audio="", audio_offset=0.0
    )
    with pytest.raises(MotionError, match=r"nan.npz: rotmat has 1 non-finite.*frame 5"):
        load_motion(q)
    with pytest.raises(MotionError, match="missing keys"):
        np.savez(tmp_path / "short.npz", rotmat=R)
        load_motion(tmp_path / "short.npz")
    with pytest.raises(MotionError, match="not found"):
        load_motion(tmp_path / "nothing.npz")


def test_put_on_floor():
    m = make()
    t = put_on_floor(m.rotmat, m.trans + [0, 3.0, 0])
    from nonstop.fk import fk

    feet = fk(m.rotmat, t)[:, [7, 8, 10, 11], 1]
    assert abs(feet.min()) < 1e-9


def test_extra_metadata_round_trips_and_is_absent_when_empty(tmp_path):
    m = make(extra={"bpm": 120.0, "music": "mJS4"})
    assert load_motion(save_motion(tmp_path / "a.npz", m)).extra == {"bpm": 120.0, "music": "mJS4"}
    p = save_motion(tmp_path / "b.npz", make())
    assert "extra" not in np.load(p).files and load_motion(p).extra == {}
    with pytest.raises(MotionError, match="c.npz: extra is not JSON"):
        save_motion(tmp_path / "c.npz", make(extra={"x": object()}))
