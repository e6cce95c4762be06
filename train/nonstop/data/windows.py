"""Training windows from the canonical motion files + the feature cache, with augmentations.

Model-space motion (spec/README.md): (T,219) = 216 rotation-matrix entries + 3 translation; in every window the
translation x,z is relative to the window's first frame. Motion frame i <-> feature frame round(audio_offset*60) + i.
"""

import hashlib
import json
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np
import torch

from nonstop.data.features import load_features  # the reader of the cache that npm run features writes
from nonstop.frames import recentre  # (T,219) window -> the same with trans x,z relative to frame 0
from nonstop.model.networks import facing  # match_anchors turns the anchors as the predictor turns them back
from nonstop.phase import music_input
from nonstop.skeleton import NUM_JOINTS
from nonstop.spec import FEAT, FPS, FUTURE, MUSIC, PAST, ROT

SKELETON = Path(__file__).resolve().parents[3] / "spec" / "skeleton.json"
SPLIT = Path(__file__).resolve().parents[2] / "split.json"  # written by python -m nonstop.data.audit
ONE_HOT = (33, 34)  # onset_peak, beat (spec/features.json)


@dataclass
class Seq:
    name: str
    genre: str
    split: str
    source: str
    motion: np.ndarray  # (T,219) float32, world translation
    feat: np.ndarray | None  # (Tf,MUSIC_DIM) float32 music input (35 features ++ beat phase), or None (motion only)
    offset: int  # feature frame of motion frame 0


# ---------------------------------------------------------------------------------------------------------------
# loading


def load_motion(path: str | Path) -> tuple[np.ndarray, dict]:
    """canonical .npz -> (T,219) float32 model-space (world translation) and its metadata; clear errors."""
    try:
        z = np.load(path, allow_pickle=False)
        rot, trans = z["rotmat"], z["trans"]
        meta = {
            k: z[k].item() if z[k].shape == () else z[k]
            for k in ("genre", "split", "source", "audio", "audio_offset")
            if k in z.files
        }
    except Exception as e:
        raise ValueError(f"{path}: cannot read canonical motion ({e})") from e
    if rot.ndim != 4 or rot.shape[1:] != (NUM_JOINTS, 3, 3) or trans.shape != (len(rot), 3):
        raise ValueError(f"{path}: expected rotmat (T,24,3,3) and trans (T,3), got {rot.shape} and {trans.shape}")
    m = np.concatenate([rot.reshape(len(rot), ROT), trans], 1).astype(np.float32)
    if not np.isfinite(m).all():
        raise ValueError(f"{path}: motion has NaN or Inf")
    return m, meta


def load_feature_file(path: str | Path) -> np.ndarray:
    """data/features/<stem>.npy -> (T,35) float32, read by nonstop.data.features.load_features."""
    f = np.asarray(load_features(path), dtype=np.float32)
    if f.ndim != 2 or f.shape[1] != FEAT:
        raise ValueError(f"{path}: expected features (T,{FEAT}), got {f.shape}")
    if not np.isfinite(f).all():
        raise ValueError(f"{path}: features have NaN or Inf")
    return f


@lru_cache(maxsize=8)
def _read_split(path: str, mtime: float) -> dict:
    return json.loads(Path(path).read_text())


def load_split(path: str | Path | None = None) -> dict | None:
    """train/split.json (or `path`) -> the split dict (spec: nonstop.data.audit), or None where the file is absent."""
    p = Path(path) if path is not None else SPLIT
    if not p.exists():
        return None
    return _read_split(str(p.resolve()), p.stat().st_mtime)


def split_of(name: str, split: dict | None = None) -> str | None:
    """sequence name -> "test", "train" or "motion_only" as train/split.json says, or None where it does not list
    the name (then the index's split stands)."""
    sp = load_split() if split is None else split
    if sp is None:
        return None
    if name in sp.get("test", []):
        return "test"
    for key in ("train", "motion_only"):
        if any(r["name"] == name for r in sp.get(key, [])) or name in sp.get("excluded", {}).get(key, []):
            return key
    return None


def range_of(seq_name: str) -> tuple[str, int]:
    """a Seq's name ("<name>@<start>-<end>" for a training range, load_dataset) -> (file name, its first frame)."""
    name, at, span = seq_name.rpartition("@")
    return (name, int(span.split("-")[0])) if at else (seq_name, 0)


def train_ranges(name: str, split: dict | None = None) -> list[tuple[int, int]] | None:
    """sequence name -> its training frame ranges [(start, end)] (60-fps motion frames, end exclusive) from
    train/split.json; [] where the whole file is cut out; None where the file is whole (a test song, or a name the
    split does not list)."""
    sp = load_split() if split is None else split
    if sp is None or name in sp.get("test", []):
        return None
    rows = sp.get("train", []) + sp.get("motion_only", [])
    out = [(int(r["start"]), int(r["end"])) for r in rows if r["name"] == name]
    if out or any(name in v for v in sp.get("excluded", {}).values()):
        return sorted(out)
    return None


def load_dataset(data_dir: str | Path, min_frames: int = 160, split: str | Path | bool | None = None) -> list[Seq]:
    """data dir with motion/index.json (+ features/) -> list of Seq (>= min_frames: room for a 140-frame window
    stretched by 10%); stops at once on an empty list or a bad file.

    split: train/split.json by default (a path: another one; False: none, the index's splits). Where it lists a
    sequence, its split comes from there: a test song stays whole; a training (or motion-only) file gives one Seq per
    training frame range, named "<name>@<start>-<end>", its motion and feature offset cut to the range (ranges shorter
    than min_frames are dropped). Sequences it does not list stay whole with the index's split."""
    data_dir = Path(data_dir)
    index = data_dir / "motion" / "index.json"
    if not index.exists():
        raise FileNotFoundError(f"{index}: no motion index (run python -m nonstop.data.build)")
    entries = json.loads(index.read_text())
    if not entries:
        raise ValueError(f"{index}: the motion list is empty")
    sp = None if split is False else load_split(None if split in (None, True) else split)
    seqs = []
    for e in entries:
        path = data_dir / "motion" / f"{e['name']}.npz"
        if int(e.get("frames", min_frames)) < min_frames:
            continue
        name, kind = e["name"], e.get("split", "train")
        ranges = None
        if sp is not None:
            kind = split_of(name, sp) or kind
            ranges = train_ranges(name, sp)
        if ranges == []:
            continue
        motion, _ = load_motion(path)
        if len(motion) < min_frames:
            continue
        want = (sp or {}).get("frames", {}).get(name)
        if want is not None and int(want) != len(motion):
            raise ValueError(
                f"{path}: {len(motion)} frames, but the split ({SPLIT.name}) was made on {want}: "
                "rerun python -m nonstop.data.audit"
            )
        feat, offset = None, 0
        if e.get("audio"):
            fpath = data_dir / "features" / f"{Path(e['audio']).stem}.npy"
            if fpath.exists():
                feat = music_input(load_feature_file(fpath))
                offset = int(round(float(e.get("audio_offset", 0.0)) * FPS))
        genre, source = e.get("genre", "unknown"), e.get("source", "")
        if ranges is None:
            seqs.append(Seq(name, genre, kind, source, motion, feat, offset))
            continue
        for a, b in ranges:
            b = min(b, len(motion))
            if b - a >= min_frames:
                seqs.append(Seq(f"{name}@{a}-{b}", genre, kind, source, motion[a:b], feat, offset + a))
    if not seqs:
        raise ValueError(f"{index}: no motion of at least {min_frames} frames")
    return seqs


def data_hash(data_dir: str | Path) -> str:
    """sha256 of the sorted training data list (name, frames, split, and the split's training ranges) in index.json
    and train/split.json."""
    entries = json.loads((Path(data_dir) / "motion" / "index.json").read_text())
    sp = load_split()
    rows = []
    for e in entries:
        kind = (split_of(e["name"], sp) if sp else None) or e.get("split")
        ranges = train_ranges(e["name"], sp) if sp else None
        rows.append(f"{e['name']}|{e.get('frames')}|{kind}" + ("" if ranges is None else f"|{ranges}"))
    return hashlib.sha256("\n".join(sorted(rows)).encode()).hexdigest()


# ---------------------------------------------------------------------------------------------------------------
# windows and augmentation


def mirror_tables() -> tuple[np.ndarray, np.ndarray]:
    """-> (joint permutation (24,), sign per rotation entry (216,)) for left-right mirroring across x=0."""
    names = json.loads(SKELETON.read_text())["joint_names"]
    swap = {n: n.replace("left_", "right_") if n.startswith("left_") else n.replace("right_", "left_") for n in names}
    perm = np.array([names.index(swap[n]) for n in names])
    m = np.array([-1.0, 1.0, 1.0])
    sign = np.tile(np.outer(m, m).reshape(9), NUM_JOINTS).astype(np.float32)  # R' = M R M
    return perm, sign


_PERM, _SIGN = mirror_tables()


def mirror(x: np.ndarray) -> np.ndarray:
    """model-space motion (T,219) -> its left-right mirror image (swap joints, reflect rotations and trans x)."""
    rot = (x[:, :ROT] * _SIGN).reshape(len(x), NUM_JOINTS, 9)[:, _PERM].reshape(len(x), ROT)
    trans = x[:, ROT:] * np.array([-1.0, 1.0, 1.0], np.float32)
    return np.concatenate([rot, trans], 1)


def resample(x: np.ndarray, start: float, step: float, n: int) -> np.ndarray:
    """(T,D) -> (n,D) linearly interpolated at start + step*i (clamped to the ends)."""
    pos = np.clip(start + step * np.arange(n), 0, len(x) - 1)
    i0 = np.floor(pos).astype(int)
    i1 = np.minimum(i0 + 1, len(x) - 1)
    a = (pos - i0)[:, None].astype(np.float32)
    return x[i0] * (1 - a) + x[i1] * a


def music_window(feat: np.ndarray, start: float, step: float, n: int, pad: np.ndarray) -> np.ndarray:
    """song music input (Tf,MUSIC_DIM), first frame, time step -> (n,MUSIC_DIM), padded with pad outside the song,
    one-hots kept."""
    pos = start + step * np.arange(n)
    out = np.tile(pad, (n, 1)).astype(np.float32)
    inside = (pos >= 0) & (pos <= len(feat) - 1)
    if inside.any():
        out[inside] = resample(feat, pos[inside][0], step, int(inside.sum()))
        for d in ONE_HOT:  # one-hot dims: a source 1 lands on the nearest output frame
            out[inside, d] = 0.0
            src = np.nonzero(feat[:, d] > 0.5)[0]
            j = np.round((src - start) / step).astype(int)
            j = j[(j >= 0) & (j < n)]
            out[j[inside[j]], d] = 1.0
    return out


class Windows:
    """Random training windows: rb_batch for the banks, pred_batch for the predictor."""

    def __init__(
        self, seqs: list[Seq], genres: list[str], feat_mean: np.ndarray, mirror_aug: bool = True, tempo: float = 0.1
    ) -> None:
        self.seqs, self.genres, self.feat_mean = seqs, list(genres), feat_mean
        self.mirror_aug, self.tempo = mirror_aug, tempo
        self.paired = [s for s in seqs if s.feat is not None and s.split == "train"]
        self.motion = [s for s in seqs if s.split in ("train", "motion_only")]
        self.held_out = [s for s in seqs if s.split == "test"]

    def genre_id(self, s: Seq, rng: np.random.Generator, p_all: float) -> int:
        # sequence -> bank index: its genre, or 'all' (index len(genres)) with probability p_all or when unknown
        if s.genre in self.genres and rng.random() >= p_all:
            return self.genres.index(s.genre)
        return len(self.genres)

    def stretch(self, rng: np.random.Generator, aug: bool) -> float:
        return float(rng.uniform(1 - self.tempo, 1 + self.tempo)) if aug and self.tempo > 0 else 1.0

    def rb_window(self, s: Seq, rng: np.random.Generator, aug: bool, n: int = PAST) -> np.ndarray:
        # sequence -> (n,219) recentred window at a random start
        step = self.stretch(rng, aug)
        span = step * (n - 1)
        t0 = rng.uniform(0, len(s.motion) - 1 - span)
        x = resample(s.motion, t0, step, n)
        if aug and self.mirror_aug and rng.random() < 0.5:
            x = mirror(x)
        return recentre(x)

    def rb_batch(
        self, rng: np.random.Generator, B: int, pool: list[Seq] | None = None, aug: bool = True, p_all: float = 0.5
    ) -> tuple[np.ndarray, np.ndarray]:
        """-> motion (B,120,219), bank index (B,)"""
        pool = pool if pool is not None else self.motion
        ss = [pool[i] for i in rng.integers(0, len(pool), B)]
        return (
            np.stack([self.rb_window(s, rng, aug) for s in ss]),
            np.array([self.genre_id(s, rng, p_all) for s in ss]),
        )

    def pred_sample(
        self, s: Seq, rng: np.random.Generator, aug: bool, steps: int = 1
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        # paired sequence -> past (120,219), music (240+(steps-1)FUTURE,MUSIC_DIM), future (steps*FUTURE,219), relative to past frame 0
        n = PAST + steps * FUTURE
        # a training range of train/split.json can be too short for a stretched window of several steps: its stretch is
        # capped so the window fits (the range keeps its share of the batch)
        step = min(self.stretch(rng, aug), (len(s.motion) - 1) / (n - 1))
        t0 = rng.uniform(0, len(s.motion) - 1 - step * (n - 1))
        x = resample(s.motion, t0, step, n)
        music = music_window(s.feat, s.offset + t0, step, MUSIC + (steps - 1) * FUTURE, self.feat_mean)
        if aug and self.mirror_aug and rng.random() < 0.5:
            x = mirror(x)
        x = recentre(x)
        return x[:PAST], music, x[PAST:]

    def pred_batch(
        self,
        rng: np.random.Generator,
        B: int,
        pool: list[Seq] | None = None,
        aug: bool = True,
        p_all: float = 0.3,
        steps: int = 1,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """-> past (B,120,219), music (B,240+(steps-1)FUTURE,MUSIC_DIM), future (B,steps*FUTURE,219), bank index (B,)"""
        pool = pool if pool is not None else self.paired
        if not pool:
            raise ValueError("no paired training sequence (motion with features) for the predictor")
        ss = [pool[i] for i in rng.integers(0, len(pool), B)]
        past, music, fut = zip(*[self.pred_sample(s, rng, aug, steps) for s in ss])
        return np.stack(past), np.stack(music), np.stack(fut), np.array([self.genre_id(s, rng, p_all) for s in ss])


def motion_stats(win: Windows, rng: np.random.Generator, n: int = 512) -> tuple[np.ndarray, np.ndarray]:
    """-> (mean, std) (219,) over random recentred windows (std floored at 0.02)."""
    x = np.concatenate([win.rb_window(win.motion[i], rng, False) for i in rng.integers(0, len(win.motion), n)])
    return x.mean(0), np.maximum(x.std(0), 0.02)


def velocity_stats(win: Windows, rng: np.random.Generator, n: int = 512) -> tuple[np.ndarray, np.ndarray]:
    """-> std (219,) of frame-to-frame differences and std (219,) of second differences over random windows
    (floored at 1e-3 and 1e-4)."""
    x = np.stack([win.rb_window(win.motion[i], rng, False) for i in rng.integers(0, len(win.motion), n)])
    v = np.diff(x, axis=1)
    a = np.diff(v, axis=1)
    return np.maximum(v.reshape(-1, x.shape[-1]).std(0), 1e-3), np.maximum(a.reshape(-1, x.shape[-1]).std(0), 1e-4)


def match_anchors(win: Windows, modes: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """-> anchors (modes, FUTURE, 219) and starts (modes, 432) float32 for a predictor that blends into real futures
    (model.Predictor.match): the futures of `modes` random paired training windows, turned about y so that the root
    faces +z at the window's last past frame. anchors: the future's poses, and its root translation as offsets from
    that frame's; starts: that frame's rotations and their velocity (mean of the last 4 frame differences)."""
    futs, starts = [], []
    for i in rng.integers(0, len(win.paired), modes):
        past, _, fut = win.pred_sample(win.paired[i], rng, False)
        x = np.concatenate([past[-5:], fut]).astype(np.float64)  # (5 + FUTURE, 219)
        Yt = facing(torch.as_tensor(x[4, :9].reshape(3, 3))).numpy().T  # the turn that takes the facing to +z
        rot = x[:, :ROT].reshape(-1, NUM_JOINTS, 3, 3).copy()
        rot[:, 0] = Yt @ rot[:, 0]
        rot = rot.reshape(-1, ROT)
        trans = (x[:, ROT:] - x[4, ROT:]) @ Yt.T
        futs.append(np.concatenate([rot[5:], trans[5:]], axis=1))
        starts.append(np.concatenate([rot[4], np.diff(rot[:5], axis=0).mean(0)]))
    return np.stack(futs).astype(np.float32), np.stack(starts).astype(np.float32)


def feature_stats(seqs: list[Seq]) -> tuple[np.ndarray, np.ndarray]:
    """-> (mean, std) (MUSIC_DIM,) over every training song frame (std floored at 1e-3). The beat-phase channels'
    mean is 0 (spec/features.json: the padding past a song's end is the mean, and 0 in those channels)."""
    f = np.concatenate([s.feat for s in seqs if s.feat is not None and s.split == "train"])
    mean = f.mean(0)
    mean[FEAT:] = 0.0
    return mean, np.maximum(f.std(0), 1e-3)


# ---------------------------------------------------------------------------------------------------------------
# fixtures (synthetic data in the canonical layout, for tests and the tiny config)


def _axis_angle_to_matrix(v: np.ndarray) -> np.ndarray:
    """(...,3) rotation vectors -> (...,3,3) matrices (Rodrigues)."""
    a = np.linalg.norm(v, axis=-1, keepdims=True)
    k = v / np.maximum(a, 1e-9)
    Kx = np.zeros(v.shape[:-1] + (3, 3))
    Kx[..., 0, 1], Kx[..., 0, 2], Kx[..., 1, 2] = -k[..., 2], k[..., 1], -k[..., 0]
    Kx = Kx - np.swapaxes(Kx, -1, -2)
    a = a[..., None]
    return np.eye(3) + np.sin(a) * Kx + (1 - np.cos(a)) * Kx @ Kx


def make_fixture(
    out_dir: str | Path,
    genres: tuple[str, ...] = ("waltz", "tango"),
    per_genre: int = 3,
    frames: int = 900,
    seed: int = 0,
) -> Path:
    """writes <out_dir>/motion/*.npz + index.json and <out_dir>/features/*.npy: smooth random dances to synthetic
    songs with a beat, where the motion's speed follows the music's onset envelope."""
    rng = np.random.default_rng(seed)
    out = Path(out_dir)
    (out / "motion").mkdir(parents=True, exist_ok=True)
    (out / "features").mkdir(parents=True, exist_ok=True)
    index = []
    for g, genre in enumerate(genres):
        for i in range(per_genre):
            name = f"fixture_{genre}_{i}"
            split = "test" if i == per_genre - 1 else "train"
            T, Tf = frames, frames + MUSIC
            bpm = 90 + 30 * g + 5 * i
            t = np.arange(Tf) / FPS
            phase = 2 * np.pi * t * bpm / 60
            feat = rng.normal(0, 0.3, (Tf, FEAT)).astype(np.float32)
            feat[:, 0] = np.maximum(np.cos(phase), 0) ** 4
            feat[:, 1:21] += np.sin(phase[:, None] * (1 + np.arange(20)) / 7)
            feat[:, 33] = 0
            feat[:, 34] = 0
            beats = np.nonzero(np.diff(np.floor(phase / (2 * np.pi))) > 0)[0] + 1
            feat[beats, 34] = 1
            feat[beats[::2], 33] = 1
            np.save(out / "features" / f"{name}.npy", feat)
            offset = 2.0
            o = int(offset * FPS)
            amp = rng.uniform(0.1, 0.5, (NUM_JOINTS, 3))
            ph = rng.uniform(0, 2 * np.pi, (NUM_JOINTS, 3))
            tm = t[o : o + T]
            aa = amp * np.sin(
                2 * np.pi * (bpm / 60 / (1 + (np.arange(NUM_JOINTS) % 3)))[None, :, None] * tm[:, None, None] + ph
            )
            rot = _axis_angle_to_matrix(aa).astype(np.float32)
            trans = np.stack(
                [0.3 * np.sin(0.2 * tm + g), 0.9 + 0.02 * np.sin(phase[o : o + T]), 0.3 * np.cos(0.2 * tm)], -1
            )
            np.savez(
                out / "motion" / f"{name}.npz",
                rotmat=rot,
                trans=trans.astype(np.float32),
                fps=FPS,
                name=name,
                genre=genre,
                source="fixture",
                split=split,
                audio=f"/fixture/{name}.wav",
                audio_offset=offset,
            )
            index.append(
                {
                    "name": name,
                    "genre": genre,
                    "source": "fixture",
                    "split": split,
                    "frames": T,
                    "audio": f"/fixture/{name}.wav",
                    "audio_offset": offset,
                }
            )
    (out / "motion" / "index.json").write_text(json.dumps(index, indent=1))
    return out
