"""The chooser's data: the library of units and the boundary examples of the training dances, and their batches.

1. Library: every CAU of the training ranges (units.cut_units), one unit per tag (its first occurrence).
2. Examples: every CAU boundary with 120 frames of past before it: (past, the music around that beat in beat time,
   its bar position, the genre) -> the tag that came next. One right answer per boundary.
3. Validation songs: training songs held out of the fit, on which the music's weights are chosen.
"""

import json
from pathlib import Path

import numpy as np
import torch

from nonstop.beat.dance import FrameGrid, allowed_units, beat_music
from nonstop.beat.units import Unit, align_phases, boundary_offsets, cau_frames, cut_units, load_annotations
from nonstop.data import windows
from nonstop.spec import FEAT, FPS, FUTURE, PAST


def dance_grid(ann: dict, offset: int) -> FrameGrid:
    """annotation + the feature frame of motion frame 0 -> the dance's annotated grid in feature frames (the first
    beat a downbeat)."""
    return FrameGrid(
        offset + cau_frames(ann)[:1] + np.arange(sum(ann["beats"]) + 1) * ann["period_s"] * FPS, ann["meter"], 0
    )


def build(data_dir, shared) -> tuple[list[Unit], list[dict], dict, dict]:
    """-> (library: one unit per tag of the training ranges, boundary examples of every annotated paired Seq,
    {file name: (full motion, 35 features, feature offset, split, genre)}, the boundary check's report). Boundaries
    are the annotated ones moved onto the motion (units.boundary_offsets, fitted on the training files)."""
    ann = load_annotations(shared)
    seqs = windows.load_dataset(data_dir)
    files, ranges = {}, {}
    for s in seqs:
        name, start = windows.range_of(s.name)
        if name not in ann or s.feat is None:
            continue
        if name not in files:
            full, _ = windows.load_motion(Path(data_dir) / "motion" / f"{name}.npz")
            files[name] = (full, s.feat[:, :FEAT], s.offset - start, s.split, s.genre)
        ranges.setdefault(name, []).append((start, start + len(s.motion)))
    disagree = {n: r for n in files if (r := tempo_disagrees(Path(data_dir), n, ann[n]))}
    train_files = {n: f[0] for n, f in files.items() if f[3] == "train"}
    offsets, report = boundary_offsets(train_files, ann)
    library, seen = [], set()
    for name in sorted(files, key=lambda n: (n in disagree, n)):  # a tag's unit from a dance whose grid fits its song
        full, _, _, split, _ = files[name]
        if split != "train":
            continue
        for u in cut_units(full, ann[name], name, ranges[name], offset=offsets[name]):
            if u.tag not in seen:
                seen.add(u.tag)
                library.append(u)
    library.sort(key=lambda u: (u.genre, u.tag))
    library, report["phase"] = align_phases(library, {n: f[0] for n, f in files.items()})
    tag_index = {u.tag: i for i, u in enumerate(library)}
    examples = []
    for name in sorted(n for n in files if n not in disagree):  # the music in beat time needs a grid that fits it
        full, feat, off, split, genre = files[name]
        a = ann[name]
        cut, B = cau_frames(a), np.concatenate([[0], np.cumsum(a["beats"])])
        if name in offsets:
            cut = cut + offsets[name](cut)
        grid = dance_grid(a, off)
        for i, tag in enumerate(a["tags"]):
            f = int(round(cut[i]))
            inside = any(s + PAST <= f and f + FUTURE < e for s, e in ranges[name])
            if not inside:
                continue
            examples.append(
                {
                    "name": name,
                    "split": split,
                    "genre": a["genre"],
                    "frame": f,
                    "beat": int(B[i]),
                    "bar": int(B[i] % a["meter"]),
                    "target": tag_index.get(tag, -1),
                    "grid": grid,
                }
            )
    report["annotation_tempo_disagrees"] = disagree
    return library, examples, files, report


def tempo_disagrees(data_dir: Path, name: str, ann: dict, tol: float = 0.06) -> dict | None:
    """-> {annotated, tracked} BPM where the song has a clear beat (its .grid.json from npm run features) and the
    annotation's beat period matches it at no level (x 1/2, 2/3, 1, 3/2, 2) within `tol`: the annotated grid does
    not fit the music, so its boundaries teach no choice (the music in beat time would be misplaced) and its units
    are used only for tags no other dance has; None otherwise."""
    path = data_dir / "features" / f"{name}.grid.json"
    if not path.exists():
        return None
    g = json.loads(path.read_text())
    if not g.get("clear_beat", False):
        return None
    annotated = 60.0 / ann["period_s"]
    if any(abs(annotated * k / g["bpm"] - 1) <= tol for k in (0.5, 2 / 3, 1.0, 1.5, 2.0)):
        return None
    return {"annotated": round(annotated, 2), "tracked": round(float(g["bpm"]), 2)}


def sample(
    ex: dict, files: dict, rng: np.random.Generator | None, feat_override=None, grid_override=None, stretch: float = 0.0
):
    """example -> (past (120,219) recentred, beat-time music (240,MUSIC_DIM)); with rng the past is stretched in time
    by up to `stretch` (ChooserConfig.stretch; ending at the boundary)."""
    full, feat, _, _, _ = files[ex["name"]]
    f = ex["frame"]
    step = float(rng.uniform(1 - stretch, 1 + stretch)) if rng is not None else 1.0
    start = f - step * PAST
    past = windows.resample(full, start, step, PAST) if start >= 0 else full[f - PAST : f]
    music = beat_music(
        feat if feat_override is None else feat_override,
        ex["grid"] if grid_override is None else grid_override,
        ex["beat"],
    )
    return windows.recentre(past.astype(np.float32)), music


def masks(library, exs) -> np.ndarray:
    """-> (B,U) bool: the units allowed at each example's boundary, its own target always among them."""
    m = np.stack([allowed_units(library, e["genre"], e["bar"]) for e in exs])
    for i, e in enumerate(exs):
        if e.get("target", -1) >= 0:
            m[i, e["target"]] = True
    return m


def batch(exs, files, library, tb, rng, stretch: float = 0.0):
    """boundary examples -> (past, music, prior, allowed units, target) tensors; tb: TransitBank (network.TB)."""
    past, music = zip(*[sample(e, files, rng, stretch=stretch) for e in exs])
    past = np.stack(past)
    prior = np.concatenate([tb(past[i : i + 1], e["genre"]) for i, e in enumerate(exs)])
    return (
        torch.as_tensor(past),
        torch.as_tensor(np.stack(music)),
        torch.as_tensor(prior),
        torch.as_tensor(masks(library, exs)),
        torch.as_tensor([e["target"] for e in exs]),
    )


def validation_songs(examples: list[dict]) -> list[str]:
    """boundary examples -> the training songs held out of the chooser's fit: every fifth or so, at most 5, and one
    of every genre with at least 3 songs there (its middle one, in place of the last pick of the genre picked most),
    so that each genre's weights can be chosen on a song of that genre."""
    songs = sorted({e["name"] for e in examples if e["split"] == "train" and e["target"] >= 0})
    genre = {e["name"]: e["genre"] for e in examples}
    picks = songs[:: max(2, len(songs) // 5)][:5]
    for g in sorted({genre[n] for n in songs}):
        own = [n for n in songs if genre[n] == g]
        if len(own) >= 3 and not any(genre[n] == g for n in picks):
            most = max({genre[n] for n in picks}, key=lambda x: sum(genre[n] == x for n in picks))
            picks.remove(next(n for n in reversed(picks) if genre[n] == most))
            picks.append(own[len(own) // 2])
    return sorted(picks)
