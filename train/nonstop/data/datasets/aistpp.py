"""AIST++ motion -> canonical motion: the whole release (shared aistpp_motion) and the official .pkl files.

The release (aistpp_motion/): g??.npz, one float16 (N, 75) array per sequence at 30 fps (72 SMPL axis-angle values,
then the root in metres in the capture frame, y up), and index.tsv (genre, situation sBM/sFM, dancer, music ID, bpm,
frames, known_bad_fit). Genre names and the official test music IDs: spec/aistpp.json (nonstop.spec).

- Conversion (to_motion): float64 axis-angle -> rotation matrices; 30 -> 60 fps (upsample: 2N - 1 frames, no frame
  held past the last source frame); the floor under the feet (motion_io.put_on_floor: the lowest ankle or foot joint
  over the sequence at y = 0). Motion.extra: bpm, music, situation, dancer, choreography.
- Split, by motion (assign_splits): a sequence at a test music ID is "test", and so is every other sequence of its
  choreography (genre, situation, dancer, chNN: a basic choreography is danced at several music IDs, so tempos, and
  the same motion at another tempo is the same motion). Known bad fits are "left out" (not converted, counted).
  Every sequence is in exactly one of TRAIN, TEST, LEFT_OUT.

The official .pkl files (motions/*.pkl: smpl_poses, smpl_trans, smpl_scaling at 60 fps; splits/): read_pkl, convert,
list_files. Translation is smpl_trans / smpl_scaling; split from splits/crossmodal_*.txt, ignore_list.txt skipped;
Motion.extra as above less bpm (the .pkl files carry none).
"""

import csv
import pickle
import re
from pathlib import Path
from typing import NamedTuple

import numpy as np

from nonstop.data.motion_io import FPS, Motion, put_on_floor
from nonstop.rotations import axis_angle_to_matrix, resample_linear, resample_rotations
from nonstop.skeleton import NUM_JOINTS
from nonstop.spec import AISTPP_GENRES, AISTPP_TEST_MUSIC  # spec/aistpp.json

SRC_FPS = 30  # the release's frame rate (every other frame of the 60-fps source)
POSE = 3 * NUM_JOINTS  # axis-angle columns, then 3 root columns
TRAIN, TEST, LEFT_OUT = "train", "test", "left out"
NAME = re.compile(r"^(g[A-Z]{2})_(s[A-Z]{2})_c[^_]+_(d\d+)_(m[A-Z]{2}\d)_(ch\d+)$")


class Row(NamedTuple):
    """One index.tsv row."""

    name: str  # gBR_sBM_cAll_d04_mBR0_ch01
    code: str  # gBR
    genre: str  # break
    situation: str  # sBM (basic) or sFM (advanced)
    dancer: str  # d04
    music: str  # mBR0
    bpm: float
    bad_fit: bool  # on the known-bad-fit list
    choreo: str  # gBR_sBM_d04_ch01: the motion, whatever the music
    frames: int  # at 30 fps


def parse_name(name: str) -> tuple[str, str]:
    """gBR_sBM_cAll_d04_mBR2_ch08 -> ("break", "mBR2"); clear error otherwise."""
    m = NAME.match(name)
    if not m:
        raise ValueError(f"{name}: not an AIST++ sequence name (g.._s.._c.._d.._m.._ch..)")
    if m.group(1) not in AISTPP_GENRES:
        raise ValueError(f"{name}: genre code {m.group(1)} is not in spec/aistpp.json")
    return AISTPP_GENRES[m.group(1)], m.group(4)


def choreography(name: str) -> str:
    """gBR_sBM_cAll_d04_mBR2_ch08 -> "gBR_sBM_d04_ch08": genre, situation, dancer and choreography, not the music."""
    m = NAME.match(name)
    if not m:
        raise ValueError(f"{name}: not an AIST++ sequence name (g.._s.._c.._d.._m.._ch..)")
    return "_".join(m.group(1, 2, 3, 5))


def _row(d: dict, where: str) -> Row:
    # one index.tsv record -> Row, checked against its name
    genre, music = parse_name(d["name"])
    code = "g" + d["genre"]
    if (code, d["situation"], d["music"]) != tuple(NAME.match(d["name"]).group(1, 2, 4)) or music != d["music"]:
        raise ValueError(f"{where}: {d['name']}: genre/situation/music columns disagree with the name")
    if d["known_bad_fit"] not in ("True", "False"):
        raise ValueError(f"{where}: {d['name']}: known_bad_fit is {d['known_bad_fit']!r}, expected True or False")
    return Row(
        name=d["name"],
        code=code,
        genre=genre,
        situation=d["situation"],
        dancer=d["dancer"],
        music=music,
        bpm=float(d["bpm"]),
        bad_fit=d["known_bad_fit"] == "True",
        choreo=choreography(d["name"]),
        frames=int(d["frames_30fps_here"]),
    )


def read_index(root) -> list[Row]:
    """aistpp_motion/ -> its index.tsv rows, in file order."""
    path = Path(root) / "index.tsv"
    if not path.exists():
        raise FileNotFoundError(f"{path}: no AIST++ index")
    with open(path, newline="") as f:
        rows = [_row(d, str(path)) for d in csv.DictReader(f, delimiter="\t")]
    if len({r.name for r in rows}) != len(rows):
        raise ValueError(f"{path}: a sequence name is listed twice")
    return rows


def assign_splits(rows: list[Row], test_music=AISTPP_TEST_MUSIC) -> dict[str, str]:
    """rows -> {name: TRAIN | TEST | LEFT_OUT}. A choreography with any sequence at a test music ID (bad fits
    included) is held out whole; known bad fits are LEFT_OUT wherever they are."""
    held = {r.choreo for r in rows if r.music in test_music}
    return {r.name: LEFT_OUT if r.bad_fit else TEST if r.choreo in held else TRAIN for r in rows}


def count_splits(rows: list[Row], splits: dict[str, str]) -> dict[str, dict[str, int]]:
    """rows + their splits -> {genre: {TRAIN: n, TEST: n, LEFT_OUT: n, "total": n}}, genres in spec order."""
    out = {g: {TRAIN: 0, TEST: 0, LEFT_OUT: 0, "total": 0} for g in AISTPP_GENRES.values()}
    for r in rows:
        out[r.genre][splits[r.name]] += 1
        out[r.genre]["total"] += 1
    return out


def upsample(rotmat: np.ndarray, trans: np.ndarray, step: int = FPS // SRC_FPS) -> tuple[np.ndarray, np.ndarray]:
    """(N, J, 3, 3), (N, 3) -> ((N - 1) * step + 1) frames at step times the rate: the source frames as they are at
    every step-th frame, rotations between them by slerp (the short way), translation linearly
    (rotations.resample_rotations, resample_linear). 30 -> 60 fps gives 2N - 1 frames: the last is the last source
    frame, not held."""
    R = resample_rotations(np.asarray(rotmat, np.float64), 1, step)
    return R, resample_linear(np.asarray(trans, np.float64), 1, step)


def decode(arr: np.ndarray, where: str = "<array>") -> tuple[np.ndarray, np.ndarray]:
    """(N, 75) release array -> rotmat (N, 24, 3, 3) float64, trans (N, 3) metres (capture frame), at SRC_FPS."""
    a = np.asarray(arr, np.float64)
    if a.ndim != 2 or a.shape[1] != POSE + 3 or len(a) == 0:
        raise ValueError(f"{where}: shape {a.shape}, expected (N, {POSE + 3}) with N > 0")
    if not np.isfinite(a).all():
        raise ValueError(f"{where}: non-finite values")
    return axis_angle_to_matrix(a[:, :POSE].reshape(len(a), NUM_JOINTS, 3)), a[:, POSE:]


def find_music(music_dir, music_id: str) -> str:
    """Music folder + id -> absolute path of <id>.wav/.mp3, or "" when absent."""
    if not music_dir:
        return ""
    for ext in (".wav", ".mp3"):
        p = Path(music_dir) / f"{music_id}{ext}"
        if p.exists():
            return str(p.resolve())
    return ""


def to_motion(row: Row, arr: np.ndarray, split: str, music_dir=None) -> Motion:
    """One release sequence (index row + its (N, 75) array) -> canonical Motion at FPS, on the floor."""
    R, t = upsample(*decode(arr, row.name))
    t = put_on_floor(R, t)
    extra = {
        "bpm": row.bpm,
        "music": row.music,
        "situation": row.situation,
        "dancer": row.dancer,
        "choreography": row.choreo,
    }
    return Motion(
        rotmat=R.astype(np.float32),
        trans=t.astype(np.float32),
        name=row.name,
        genre=row.genre,
        source="aistpp",
        split=split,
        audio=find_music(music_dir, row.music),
        audio_offset=0.0,
        fps=FPS,
        extra=extra,
    )


def read_sequences(root, rows: list[Row]):
    """aistpp_motion/ + rows -> yields (row, (N, 75) float16 array), opening each genre's .npz once."""
    root, z, code = Path(root), None, None
    try:
        for r in rows:
            if r.code != code:
                if z is not None:
                    z.close()
                z, code = np.load(root / f"{r.code}.npz", allow_pickle=False), r.code
            if r.name not in z.files:
                raise ValueError(f"{root / (r.code + '.npz')}: no array {r.name}")
            arr = z[r.name]
            if len(arr) != r.frames:
                raise ValueError(f"{r.name}: {len(arr)} frames, index.tsv says {r.frames}")
            yield r, arr
    finally:
        if z is not None:
            z.close()


def release(root, limit: int = 0, music_dir=None):
    """aistpp_motion/ -> yields a Motion for every sequence that is not LEFT_OUT (at most `limit`, 0 = all)."""
    rows = read_index(root)
    splits = assign_splits(rows)
    keep = [r for r in rows if splits[r.name] != LEFT_OUT][: limit or None]
    for r, arr in read_sequences(root, keep):
        yield to_motion(r, arr, splits[r.name], music_dir)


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
    if poses.ndim != 2 or poses.shape[1] != POSE or trans.shape != (len(poses), 3) or len(poses) == 0:
        raise ValueError(f"{path}: smpl_poses {poses.shape} / smpl_trans {trans.shape}, expected (N,{POSE}) / (N,3)")
    if not (np.isfinite(poses).all() and np.isfinite(trans).all()) or not np.isfinite(scale) or scale <= 0:
        raise ValueError(f"{path}: non-finite values or bad smpl_scaling {scale}")
    return axis_angle_to_matrix(poses.reshape(-1, NUM_JOINTS, 3)), trans / scale


def read_splits(splits_dir) -> tuple[set, set, set]:
    """splits/ -> (train, test, ignore) name sets (empty where a file is missing)."""

    def names(f):
        p = Path(splits_dir) / f
        return set(p.read_text().split()) if p.exists() else set()

    return names("crossmodal_train.txt"), names("crossmodal_test.txt"), names("ignore_list.txt")


def convert(path, split: str, music_dir=None) -> Motion:
    """One official .pkl -> canonical Motion (already 60 fps)."""
    path = Path(path)
    genre, music = parse_name(path.stem)
    R, t = read_pkl(path)
    t = put_on_floor(R, t)
    m = NAME.match(path.stem)
    extra = {"music": music, "situation": m.group(2), "dancer": m.group(3), "choreography": choreography(path.stem)}
    return Motion(
        rotmat=R.astype(np.float32),
        trans=t.astype(np.float32),
        name=path.stem,
        genre=genre,
        source="aistpp",
        split=split,
        audio=find_music(music_dir, music),
        audio_offset=0.0,
        fps=FPS,
        extra=extra,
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
