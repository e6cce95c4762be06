"""AIST++ official motions (.pkl: smpl_poses (N,72) axis-angle, smpl_trans (N,3), smpl_scaling) -> canonical motion.

Translation is smpl_trans / smpl_scaling (metres). Floor: y is shifted so the lowest foot joint over the whole
sequence is at y = 0 (AIST++'s own floor is kept flat; only its height is moved). Names look like
gBR_sBM_cAll_d04_mBR2_ch08: genre from the g.. part, music id from the m.. part; the song is <music dir>/<id>.wav
(or .mp3). Split: splits/crossmodal_test.txt -> test, crossmodal_train.txt -> train, ignore_list.txt -> skipped.
"""

import pickle
import re
from pathlib import Path

import numpy as np

from nonstop.data.motion_io import FPS, Motion, put_on_floor
from nonstop.rotations import axis_angle_to_matrix
from nonstop.skeleton import NUM_JOINTS

GENRES = {
    "gBR": "break",
    "gPO": "pop",
    "gLO": "lock",
    "gMH": "middle-hip-hop",
    "gLH": "la-hip-hop",
    "gHO": "house",
    "gWA": "waack",
    "gKR": "krump",
    "gJS": "jazz",
    "gJB": "ballet-jazz",
}
NAME = re.compile(r"^(g[A-Z]{2})_s[A-Z]{2}_c[^_]+_d\d+_(m[A-Z]{2}\d)_ch\d+$")


def parse_name(name: str) -> tuple[str, str]:
    """gBR_sBM_cAll_d04_mBR2_ch08 -> ("break", "mBR2"); clear error otherwise."""
    m = NAME.match(name)
    if not m:
        raise ValueError(f"{name}: not an AIST++ sequence name (g.._s.._c.._d.._m.._ch..)")
    return GENRES.get(m.group(1), m.group(1)[1:].lower()), m.group(2)


def read_pkl(path) -> tuple[np.ndarray, np.ndarray]:
    """.pkl -> rotmat (N,24,3,3), trans (N,3) metres (before the floor shift)."""
    path = Path(path)
    try:
        with open(path, "rb") as f:
            d = pickle.load(f)
    except Exception as e:
        raise ValueError(f"{path}: cannot read AIST++ pickle ({e})") from None
    for k in ("smpl_poses", "smpl_trans", "smpl_scaling"):
        if k not in d:
            raise ValueError(f"{path}: missing key {k!r}")
    poses = np.asarray(d["smpl_poses"], np.float64)
    trans = np.asarray(d["smpl_trans"], np.float64)
    scale = float(np.asarray(d["smpl_scaling"]).reshape(-1)[0])
    if poses.ndim != 2 or poses.shape[1] != 3 * NUM_JOINTS or trans.shape != (len(poses), 3) or len(poses) == 0:
        raise ValueError(
            f"{path}: smpl_poses {poses.shape} / smpl_trans {trans.shape}, expected (N,{3 * NUM_JOINTS}) / (N,3)"
        )
    if not (np.isfinite(poses).all() and np.isfinite(trans).all()) or not np.isfinite(scale) or scale <= 0:
        raise ValueError(f"{path}: non-finite values or bad smpl_scaling {scale}")
    return axis_angle_to_matrix(poses.reshape(-1, NUM_JOINTS, 3)), trans / scale


def read_splits(splits_dir) -> tuple[set, set, set]:
    """splits/ -> (train, test, ignore) name sets (empty where a file is missing)."""

    def names(f):
        p = Path(splits_dir) / f
        return set(p.read_text().split()) if p.exists() else set()

    return names("crossmodal_train.txt"), names("crossmodal_test.txt"), names("ignore_list.txt")


def find_music(music_dir, music_id: str) -> str:
    """Music folder + id -> absolute path of <id>.wav/.mp3, or "" when absent."""
    if not music_dir:
        return ""
    for ext in (".wav", ".mp3"):
        p = Path(music_dir) / f"{music_id}{ext}"
        if p.exists():
            return str(p.resolve())
    return ""


def convert(path, split: str, music_dir=None) -> Motion:
    """One .pkl -> canonical Motion (already 60 fps)."""
    path = Path(path)
    genre, music = parse_name(path.stem)
    R, t = read_pkl(path)
    t = put_on_floor(R, t)
    audio = find_music(music_dir, music)
    return Motion(
        rotmat=R.astype(np.float32),
        trans=t.astype(np.float32),
        name=path.stem,
        genre=genre,
        source="aistpp",
        split=split,
        audio=audio,
        audio_offset=0.0,
        fps=FPS,
    )


def list_files(root) -> list[tuple[Path, str]]:
    """AIST++ folder (motions/ + splits/) -> [(pkl, split)], ignore-listed names dropped; names in neither list are
    train (the partial set here is all train)."""
    root = Path(root)
    mdir = root / "motions" if (root / "motions").is_dir() else root
    train, test, ignore = read_splits(root / "splits")
    out = []
    for p in sorted(mdir.glob("*.pkl")):
        if p.stem in ignore:
            continue
        out.append((p, "test" if p.stem in test else "train"))
    return out
