"""The canonical motion file (.npz, spec/README.md): save, load, validate.

Keys: rotmat float32 (T,24,3,3) local rotations, trans float32 (T,3) metres (SMPL transl, feet on y=0), fps (spec's),
name, genre, source, split, audio, audio_offset; and `extra` (a JSON object as a string: source metadata such as
AIST++'s bpm and music ID) only where Motion.extra is not empty, so files without metadata are written as before.
"""

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from nonstop.fk import fk
from nonstop.rotations import is_rotation
from nonstop.skeleton import NUM_JOINTS
from nonstop.spec import FPS  # spec/motion.json

SPLITS = ("train", "test", "motion_only")


class MotionError(ValueError):
    """A motion file or array is malformed; the message names the file and the problem."""


@dataclass
class Motion:
    rotmat: np.ndarray  # (T, 24, 3, 3) float32
    trans: np.ndarray  # (T, 3) float32
    name: str
    genre: str = "unknown"
    source: str = ""
    split: str = "train"
    audio: str = ""
    audio_offset: float = 0.0
    fps: int = FPS
    extra: dict = field(default_factory=dict)

    @property
    def frames(self) -> int:
        return int(self.rotmat.shape[0])


def validate(m: Motion, where: str = "<memory>") -> None:
    """Raise MotionError naming `where` for NaN/inf, wrong shapes, zero frames, non-rotations, bad metadata."""

    def fail(msg):
        raise MotionError(f"{where}: {msg}")

    R, t = np.asarray(m.rotmat), np.asarray(m.trans)
    if R.ndim != 4 or R.shape[1:] != (NUM_JOINTS, 3, 3):
        fail(f"rotmat has shape {R.shape}, expected (T, {NUM_JOINTS}, 3, 3)")
    if t.ndim != 2 or t.shape[1] != 3:
        fail(f"trans has shape {t.shape}, expected (T, 3)")
    if R.shape[0] == 0:
        fail("zero frames")
    if t.shape[0] != R.shape[0]:
        fail(f"rotmat has {R.shape[0]} frames but trans has {t.shape[0]}")
    for key, a in (("rotmat", R), ("trans", t)):
        bad = ~np.isfinite(a)
        if bad.any():
            frame = int(np.argwhere(bad)[0][0])
            fail(f"{key} has {int(bad.sum())} non-finite values (NaN/inf), first at frame {frame}")
    ok = is_rotation(R, tol=1e-3)
    if not ok.all():
        f, j = (int(v) for v in np.argwhere(~ok)[0])
        fail(
            f"rotmat[{f}, {j}] is not a rotation matrix ({int((~ok).sum())} bad of {ok.size}; "
            f"need R^T R = I within 1e-3 and det +1)"
        )
    if int(m.fps) != FPS:
        fail(f"fps is {m.fps}, expected {FPS}")
    if not m.name:
        fail("empty name")
    if m.split not in SPLITS:
        fail(f"split {m.split!r} is not one of {SPLITS}")
    if not np.isfinite(m.audio_offset):
        fail(f"audio_offset is {m.audio_offset}")


def save_motion(path, m: Motion) -> Path:
    """Validate then write the canonical .npz; returns the path."""
    path = Path(path)
    validate(m, str(path))
    try:
        extra = {"extra": np.str_(json.dumps(m.extra, sort_keys=True))} if m.extra else {}
    except TypeError as e:
        raise MotionError(f"{path}: extra is not JSON ({e})") from None
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "wb") as f:
        np.savez_compressed(
            f,
            rotmat=np.asarray(m.rotmat, np.float32),
            trans=np.asarray(m.trans, np.float32),
            fps=np.int64(m.fps),
            name=np.str_(m.name),
            genre=np.str_(m.genre),
            source=np.str_(m.source),
            split=np.str_(m.split),
            audio=np.str_(m.audio),
            audio_offset=np.float64(m.audio_offset),
            **extra,
        )
    return path


REQUIRED = ("rotmat", "trans", "fps", "name", "genre", "source", "split", "audio", "audio_offset")


def load_motion(path, check: bool = True) -> Motion:
    """Read a canonical .npz (validated unless check=False; Motion.extra from its `extra` key, else {}); errors name
    the file."""
    path = Path(path)
    try:
        z = np.load(path, allow_pickle=False)
    except FileNotFoundError:
        raise MotionError(f"{path}: file not found") from None
    except Exception as e:  # not a zip / corrupt
        raise MotionError(f"{path}: not a readable .npz ({e})") from None
    with z:
        missing = [k for k in REQUIRED if k not in z.files]
        if missing:
            raise MotionError(f"{path}: missing keys {missing}")
        m = Motion(
            rotmat=z["rotmat"],
            trans=z["trans"],
            fps=int(z["fps"]),
            name=str(z["name"]),
            genre=str(z["genre"]),
            source=str(z["source"]),
            split=str(z["split"]),
            audio=str(z["audio"]),
            audio_offset=float(z["audio_offset"]),
            extra=json.loads(str(z["extra"])) if "extra" in z.files else {},
        )
    if check:
        validate(m, str(path))
    return m


def put_on_floor(rotmat: np.ndarray, trans: np.ndarray, foot_joints=(7, 8, 10, 11)) -> np.ndarray:
    """Shift trans y so the lowest foot joint (ankles and feet) over the whole sequence sits at y = 0."""
    pos = fk(rotmat, trans)
    low = pos[:, list(foot_joints), 1].min()
    out = np.array(trans, dtype=np.float64)
    out[:, 1] -= low
    return out
