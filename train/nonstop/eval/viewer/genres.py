"""The ten AIST++ genres as the app dances them, against each genre's held-out truth, on songs at its held-out tempo.

    cd train && ../.venv/bin/python -m nonstop.eval.viewer.genres [--songs N] [--seconds S] [--genres a,b] [--out DIR]

For each genre, the Tang ballroom songs in 4/4 (SONGS: the two held-out ones first) are played at the tempo of the
genre's held-out music ID (nonstop.data.aist_report.test_bpm; app_cli.stretched, ffmpeg atempo, pitch kept; a factor
outside TEMPO_RANGE moves by octaves towards 1), their first S seconds, and danced by the app's CLI (`npm run
generate`, --genre given, take 0; take 1 on the first song for the two-takes check). The truth: the genre's held-out
advanced (sFM) AIST++ sequences, and for FID all its held-out and all its training sequences (sFM and sBM).

Measured per genre (bars in BARS):
- replays (viewer.replay): median share over the dances and the longest replay over all; truth: held-out sFM;
- foot skating (viewer.feet): the median horizontal speed of a planted foot, pooled over the dances and over the
  truth's frames, and their ratio;
- jitter and speed (eval.quality), median over the dances over the truth's median (no bar);
- beat locking (aistpp_units.locking: eval.quality lock ratio = phase locking of the kinematic beats over the larger
  of its 1.15x-spacing control and chance) to the song's tracked grid at the beat and the half beat, and the same
  dance on a control grid: another of the genre's stretched songs' grid shifted by a random fraction of a beat
  (fixed seed). Phase locking ignores a constant phase, so the control differs from the real grid only where the
  two songs' beat timing differs: a control as high as the real figure says the dance keeps a steady pulse at the
  tempo rather than following its own song's beats. Bar: lock ratio >= LOCK at the better level;
- FID_k, FID_g (eval.quality, normalised by the reference) of non-overlapping SEGMENT_S segments (the dances from
  the end of the seed, PAST frames) against the genre's held-out segments; the truth's own figure: the genre's
  training segments, the median over FID_DRAWS random subsets of as many segments as the dances have; Dist_k, Dist_g of
  both (quality.diversity);
- accent agreement: the Pearson correlation over beats of the dance's mean joint speed in each beat with the song's
  mean onset envelope (features column ONSET) in it, against the same dance and another stretched song's per-beat
  onset (beats aligned by index); the share of songs where the real one is higher;
- energy following: the same per bar (METER beats from the tracked downbeat) with the song's mean loudness (features
  column LOUDNESS, mfcc[0]).
Distinct units a minute come from the CLI's --json; a synthetic 3-min song whose every bar repeats is danced too.

Writes OUT/genres.json (every figure, the songs and tempos used), OUT/GENRES.md and OUT/fig_genres.png (a contact
sheet: each genre's dance of the first song after its seed, and its held-out truth), whole, every run. The stretched
songs and their features are cached under CACHE; the dances are generated again on every run.
"""

import argparse
import datetime
import json
import os
import shlex
import sys
import tempfile
import time
import wave
from pathlib import Path

import numpy as np

from nonstop.data.aist_report import test_bpm
from nonstop.data.datasets.aistpp_units import level_grid, locking
from nonstop.data.windows import load_motion
from nonstop.eval import app_cli
from nonstop.eval.contact_sheet import plot_contact_sheet
from nonstop.eval.quality import (
    TEMPO_FAST,
    TEMPO_SLOW,
    diversity,
    fid,
    geometric_features,
    jitter,
    kinetic_features,
    music_sensitivity,
    positions,
    speed,
    speed_signal,
    tempo_following,
    tempo_periods,
    timing_agreement,
)
from nonstop.eval.score import split_motion
from nonstop.eval.viewer.feet import feet
from nonstop.eval.viewer.replay import replays
from nonstop.ship import manifest as manifest_file
from nonstop.spec import AISTPP_GENRES, FPS, PAST

REPO = app_cli.REPO
SHARED = Path(os.environ.get("NONSTOP_SHARED_DATA", REPO / ".." / "shared" / "data"))
TANG = SHARED / "tang2018"
DATA = REPO / "data" / "aistpp"
FEATURES = REPO / "data" / "features"
CACHE = REPO / "data" / "eval_cache" / "genres"
SONGS = ("DANCE_C_7", "DANCE_R_2", "DANCE_C_2", "DANCE_R_4", "DANCE_C_8", "DANCE_T_5")  # Tang 4/4, held-out first
HELD_OUT = ("DANCE_C_7", "DANCE_R_2")  # the Tang test songs among them
DEFAULT_SONGS = 4
DEFAULT_SECONDS = 90.0
TEMPO_RANGE = (0.5, 2.0)  # atempo factors used as they are; outside, the octave nearest 1
TEMPO_NOTE = 0.03  # a stretched song whose tracked tempo is this far off the target is listed in the report's notes
TAKE_CHECK = 1  # the second take danced on the first song
TEMPO_SECONDS = 45.0  # s: the first song played at TEMPO_SLOW and TEMPO_FAST x the genre's tempo, danced this long
LOOP_SECONDS = 180.0  # s: the synthetic song whose bars repeat (a drum loop at the genre's tempo), danced whole
LOOP_SR = 22050  # its sample rate
SHEET = "fig_genres.png"  # the contact sheet: each genre's first dance and its truth, a figure a second
SEGMENT_S = 5.0  # s: the FID segments
FID_DRAWS = 20  # random subsets of the training truth for its own FID and Dist (their median)
SEED = 0  # the control grids' phases and the FID subsets
ONSET, LOUDNESS = 0, 1  # spec/features.json layout: onset_envelope, mfcc[0]
METER = 4  # beats a bar (the songs are in 4/4)
BARS = {
    "replay_points": 0.05,  # replay share at most the truth's plus this
    "longest_s": 6.0,  # the longest replay at most this
    "skate": 1.5,  # planted-foot speed at most this x the truth's
    "lock": 2.0,  # lock ratio at least this at the better level
    "fid": 1.5,  # FID at most this x the truth's own
    "dist": 0.9,  # Dist at least this x the truth's
    "share": 0.8,  # accent and energy: the real song above its control on at least this share of the songs
    "takes": 0.3,  # two takes' timing agreement at least this
    "tempo_pct": 8.0,  # the dance's period ratio at TEMPO_SLOW and TEMPO_FAST within this many % of the tempo ratio
}
PAPER = (  # Li et al. 2021 (AIST++), Table 1: FID_k, FID_g, Dist_k, Dist_g on 20-s segments, with their own music
    ("FACT", 35.35, 22.11, 5.94, 6.18),
    ("FACT+RB+TB", 25.96, 13.42, 7.68, 6.59),
    ("ground truth", None, None, 9.06, 7.31),
)
MACHINE = "the project's 2-core CPU box, no GPU"


def log(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


# ---------------------------------------------------------------- songs


def tempo_factor(target: float, bpm: float, bounds=TEMPO_RANGE) -> float:
    """target BPM, the song's tracked BPM -> the atempo factor target / bpm, moved by octaves to the one nearest 1
    when it falls outside bounds."""
    f = target / bpm
    if bounds[0] <= f <= bounds[1]:
        return float(f)
    options = [f * 2.0**k for k in range(-4, 5)]
    return float(min(options, key=lambda x: abs(np.log2(x))))


def song_bpm(name: str, features=FEATURES) -> float:
    """-> the song's tracked tempo (data/features/<name>.grid.json)."""
    path = Path(features) / f"{name}.grid.json"
    if not path.exists():
        raise SystemExit(f"{path}: missing (npm run features on the Tang songs writes it)")
    return float(json.loads(path.read_text())["bpm"])


def song_at(name: str, target: float, seconds: float, cache=CACHE) -> dict:
    """Tang song name, target BPM, seconds -> {name, factor, wav, features (T,35), grid (tracked, of the stretched
    song), beats (frames)}."""
    factor = tempo_factor(target, song_bpm(name))
    wav, npy = app_cli.stretched(TANG / f"{name}.mp3", factor, seconds, cache)
    grid = json.loads(npy.with_name(f"{npy.stem}.grid.json").read_text())
    beats = np.asarray(grid["beats"], np.float64) * FPS
    return {
        "name": name,
        "factor": factor,
        "wav": wav,
        "npy": npy,
        "features": np.load(npy),
        "grid": grid,
        "beats": beats,
    }


def control_grid(beats: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """beat frames -> the same grid shifted later by a uniform random fraction of its median beat."""
    if len(beats) < 2:
        return beats
    return beats + rng.random() * float(np.median(np.diff(beats)))


def octave_matched(other: dict, bpm: float) -> dict:
    """another song, this song's tracked BPM -> the other song with its tracked beats doubled (a beat between each
    two) or halved (every other beat) until its tempo is within an octave's half of `bpm` (the tracker reads some
    songs at half tempo), its downbeat index moved with them."""
    beats, down, tempo = other["beats"], int(other["grid"]["downbeat"]), float(other["grid"]["bpm"])
    while tempo < bpm / np.sqrt(2) and len(beats) >= 2:
        beats, down, tempo = level_grid(beats, 2.0), 2 * down, 2 * tempo
    while tempo > bpm * np.sqrt(2) and len(beats) >= 4:
        beats, down, tempo = beats[down % 2 :: 2], down // 2, tempo / 2
    if beats is other["beats"]:
        return other
    return other | {"beats": beats, "grid": other["grid"] | {"downbeat": down, "bpm": tempo}}


# ---------------------------------------------------------------- per beat and per bar


def joint_speed(pos: np.ndarray, fps: int = FPS) -> np.ndarray:
    """(T, J, 3) world joints -> (T-1,) mean joint speed per frame step (m/s)."""
    return np.linalg.norm(np.diff(pos, axis=0), axis=-1).mean(-1) * fps


def interval_means(x: np.ndarray, edges) -> np.ndarray:
    """(T,) signal, edge frames (sorted) -> the mean of x over each [edge_k, edge_k+1) that lies inside x."""
    e = np.round(np.asarray(edges, np.float64)).astype(int)
    out = [x[a:b].mean() for a, b in zip(e[:-1], e[1:], strict=True) if 0 <= a < b <= len(x)]
    return np.asarray(out, np.float64)


def bar_edges(beats: np.ndarray, downbeat: int, meter: int = METER) -> np.ndarray:
    """beat frames, index of the first downbeat -> the downbeat frames (bar edges)."""
    return np.asarray(beats, np.float64)[int(downbeat) :: meter]


def correlation(a, b) -> float | None:
    """two series, truncated to the shorter -> Pearson correlation; None under 3 points or for a constant one."""
    n = min(len(a), len(b))
    if n < 3:
        return None
    x, y = np.asarray(a[:n], np.float64), np.asarray(b[:n], np.float64)
    x, y = x - x.mean(), y - y.mean()
    den = float(np.sqrt((x * x).sum() * (y * y).sum()))
    return float((x * y).sum() / den) if den > 1e-12 else None


def following(v: np.ndarray, song: dict, other: dict, column: int, per_bar: bool) -> dict:
    """the dance's joint speed per frame, its song, another song at the same tempo, a features column -> {real,
    control}: correlation of the dance's mean speed with the column's mean per beat (or per bar), on its own song
    and on the other song's (aligned by index)."""

    def edges(s):
        return bar_edges(s["beats"], s["grid"]["downbeat"]) if per_bar else s["beats"]

    motion = interval_means(v, edges(song))
    return {
        "real": correlation(motion, interval_means(song["features"][:, column], edges(song))),
        "control": correlation(motion, interval_means(other["features"][:, column], edges(other))),
    }


def above_control(pairs: list[dict]) -> float | None:
    """[{real, control}] -> the share of them where real > control (None where either is missing counts as not)."""
    if not pairs:
        return None
    ok = [p["real"] is not None and p["control"] is not None and p["real"] > p["control"] for p in pairs]
    return float(np.mean(ok))


# ---------------------------------------------------------------- sets of motions


def segments(pos: np.ndarray, start: int = 0, seconds: float = SEGMENT_S, fps: int = FPS) -> list[np.ndarray]:
    """(T, J, 3) -> the non-overlapping `seconds` segments from `start` that fit."""
    n = int(round(seconds * fps))
    return [pos[s : s + n] for s in range(start, len(pos) - n + 1, n)]


def segment_features(segs: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """segments -> (N, 72) kinetic, (N, 32) geometric features."""
    k = np.stack([kinetic_features(s) for s in segs]) if segs else np.zeros((0, 72))
    g = np.stack([geometric_features(s) for s in segs]) if segs else np.zeros((0, 32))
    return k, g


def fid_block(dance: tuple, train: tuple, ref: tuple, rng: np.random.Generator, draws: int = FID_DRAWS) -> dict:
    """(kinetic, geometric) features of the dances', the training truth's and the held-out reference's segments ->
    {fid_k, fid_g, dist_k, dist_g} of the dances and, as 'truth_*', the mean over `draws` subsets of the training
    segments the size of the dances' set (all of them when fewer), the median over the draws (a rare outlying
    training segment, a break spin say, would otherwise set the truth's mean)."""
    out = {}
    n = len(dance[0])
    for i, key in enumerate(("k", "g")):
        out[f"fid_{key}"] = fid(dance[i], ref[i])
        out[f"dist_{key}"] = diversity(dance[i], ref[i])
        f, d = [], []
        for _ in range(draws):
            pick = rng.choice(len(train[i]), size=min(n, len(train[i])), replace=False)
            f.append(fid(train[i][pick], ref[i]))
            d.append(diversity(train[i][pick], ref[i]))
        out[f"truth_fid_{key}"], out[f"truth_dist_{key}"] = float(np.median(f)), float(np.median(d))
    return out


def planted_speeds(pos: np.ndarray) -> np.ndarray:
    """(T, 24, 3) -> the horizontal speeds (m/s) of the planted feet, every planted foot-frame."""
    f = feet(pos)
    return f["speed"][f["planted"]]


def motion_figures(m: np.ndarray) -> dict:
    """(T, 219) frames -> {pos, replay share, longest_s, planted speeds, jitter, speed}."""
    R, t = split_motion(m)
    pos = positions(R, t)
    r = replays(R, t)
    return {
        "pos": pos,
        "share": r["share"],
        "longest_s": r["longest_s"],
        "planted": planted_speeds(pos),
        "jitter": jitter(pos),
        "speed": speed(pos),
    }


def median(xs) -> float | None:
    """-> the median of the values that are not None; None without any."""
    x = [v for v in xs if v is not None]
    return float(np.median(x)) if x else None


def pooled_median(arrays: list[np.ndarray]) -> float | None:
    """-> the median of all the arrays' values together; None without any."""
    x = np.concatenate(arrays) if arrays else np.zeros(0)
    return float(np.median(x)) if len(x) else None


def ratio(a, b) -> float | None:
    return float(a / b) if a is not None and b is not None and b > 0 else None


# ---------------------------------------------------------------- the truth


def aist_rows(data=DATA) -> list[dict]:
    """-> the AIST++ rows of data/aistpp/index.json."""
    path = Path(data) / "index.json"
    if not path.exists():
        raise SystemExit(f"{path}: missing (npm run data builds the AIST++ motion)")
    return [e for e in json.loads(path.read_text()) if e.get("source", "aistpp") == "aistpp"]


def genre_truth(rows: list[dict], genre: str, data=DATA) -> dict:
    """one genre -> {advanced: motion_figures of each held-out sFM sequence, names, ref: (kinetic, geometric) of
    the held-out segments (sFM and sBM), train: the same of the training segments, counts}."""
    held = [e for e in rows if e["genre"] == genre and e["split"] == "test"]
    train = [e for e in rows if e["genre"] == genre and e["split"] == "train"]
    advanced, ref, tr, first = [], [], [], None
    for e in held:
        m, _ = load_motion(Path(data) / f"{e['name']}.npz")
        if "_sFM_" in e["name"]:
            first = m if first is None else first
            figures = motion_figures(m)
            advanced.append(figures)
            ref += segments(figures["pos"])
        else:
            ref += segments(positions(*split_motion(m)))
    for e in train:
        m, _ = load_motion(Path(data) / f"{e['name']}.npz")
        tr += segments(positions(*split_motion(m)))
    return {
        "advanced": advanced,
        "names": [e["name"] for e in held if "_sFM_" in e["name"]],
        "ref": segment_features(ref),
        "train": segment_features(tr),
        "counts": {"held_out_sequences": len(held), "held_out_segments": len(ref), "train_segments": len(tr)},
        "first": first,  # the first held-out sFM sequence's frames, for the contact sheet
    }


# ---------------------------------------------------------------- the dances


def app_variant(models=REPO / "models") -> str:
    """-> the manifest's app_variant (what the CLI dances without --variant)."""
    return manifest_file.app_variant(manifest_file.read(models))


def dance(song: dict, genre: str, variant: str, take: int = 0) -> tuple[np.ndarray, dict]:
    """a stretched song -> the app CLI's dance of it in `genre` (T, 219), and its --json summary."""
    with tempfile.TemporaryDirectory() as tmp:
        return app_cli.generate(
            song["wav"], variant, tmp, return_summary=True, genre=genre, features=song["npy"], take=take
        )


def dance_row(m: np.ndarray, summary: dict, song: dict, other: dict, rng: np.random.Generator) -> dict:
    """one dance, its song, another song at the same tempo (its beats brought to this song's tracked octave) -> its
    figures (motion_figures, lock ratios on the song's grid and on the control grid, accent and energy following)."""
    f = motion_figures(m)
    v = joint_speed(f["pos"])
    other = octave_matched(other, float(song["grid"]["bpm"]))
    f["lock"] = locking(f["pos"], song["beats"], 0)
    f["lock_control"] = locking(f["pos"], control_grid(other["beats"], rng), 0)
    f["accent"] = following(v, song, other, ONSET, per_bar=False)
    f["energy"] = following(v, song, other, LOUDNESS, per_bar=True)
    f["segments"] = segments(f["pos"], start=PAST)
    s = summary or {}
    f["units_per_min"] = units_per_min(s, len(m))
    f["about"] = {
        "song": song["name"],
        "factor": round(song["factor"], 4),
        "tracked_bpm": song["grid"]["bpm"],
        "beat_level": s.get("beat_level"),
        "genre_why": s.get("genre_why"),
        "frames": int(len(m)),
        "replay_share": f["share"],
        "longest_s": f["longest_s"],
        "planted_speed": pooled_median([f["planted"]]),
        "jitter": f["jitter"],
        "speed": f["speed"],
        "lock": f["lock"],
        "lock_control": f["lock_control"],
        "accent": f["accent"],
        "energy": f["energy"],
    }
    return f


def takes(first: dict, genre: str, variant: str, song: dict) -> dict:
    """take 0's figures on a song -> {pose_distance: same-time pose distance of take 0 and take TAKE_CHECK over a
    random moment's (1: unrelated dances, 0: the same), timing: their speed signals' correlation}."""
    m, _ = dance(song, genre, variant, take=TAKE_CHECK)
    pos = motion_figures(m)["pos"]
    return {
        "take": TAKE_CHECK,
        "song": song["name"],
        "pose_distance": music_sensitivity(first["pos"], pos),
        "timing": timing_agreement(speed_signal(first["pos"]), speed_signal(pos)),
    }


def units_per_min(summary: dict, frames: int) -> float | None:
    """the CLI's --json summary (its "units": every unit danced), the dance's frames -> distinct units a minute."""
    units = summary.get("units")
    return None if not units or frames <= 0 else len({u["tag"] for u in units}) / (frames / FPS / 60.0)


def loop_song(bpm: float, seconds: float = LOOP_SECONDS, cache=CACHE) -> dict:
    """tempo -> {wav, npy, name}: a synthetic 4/4 song whose every bar is the same (kick on 1 and 3, snare on 2 and
    4, closed hats on the eighths, a bass note a bar), cached with its features (npm run features)."""
    folder = Path(cache)
    folder.mkdir(parents=True, exist_ok=True)
    wav = folder / f"loop_{bpm:.0f}bpm_{seconds:.0f}s.wav"
    npy = wav.with_suffix(".npy")
    if not wav.exists():
        sr, beat = LOOP_SR, 60.0 / bpm
        x = np.zeros(int(seconds * sr))
        t = np.arange(int(0.25 * sr)) / sr
        kick = np.sin(2 * np.pi * (50 + 90 * np.exp(-t / 0.02)) * t) * np.exp(-t / 0.08)
        noise = np.random.default_rng(SEED).standard_normal(len(t))
        snare, hat = 0.5 * noise * np.exp(-t / 0.05), 0.15 * noise * np.exp(-t / 0.01)
        bass = 0.3 * np.sin(2 * np.pi * 55 * t) * np.exp(-t / 0.2)
        for i in range(int(seconds / beat * 2)):
            at = int(i * beat / 2 * sr)
            parts = [hat] + ([kick, bass] if i % 4 == 0 else []) + ([snare] if i % 4 == 2 else [])
            for p in parts:
                n = min(len(p), len(x) - at)
                if n > 0:
                    x[at : at + n] += p[:n]
        pcm = (np.clip(x / np.abs(x).max() * 0.8, -1, 1) * 32767).astype("<i2")
        with wave.open(str(wav), "wb") as w:
            w.setnchannels(1)
            w.setsampwidth(2)
            w.setframerate(sr)
            w.writeframes(pcm.tobytes())
    if not npy.exists():
        app_cli.features_of(wav, npy)
    return {"name": wav.stem, "wav": wav, "npy": npy}


def loop_row(genre: str, target: float, variant: str) -> dict:
    """the genre danced to its loop song -> {song, seconds, replay share, longest replay, distinct units a minute}."""
    song = loop_song(target)
    m, summary = dance(song, genre, variant)
    f = motion_figures(m)
    return {
        "song": song["name"],
        "seconds": len(m) / FPS,
        "share": f["share"],
        "longest_s": f["longest_s"],
        "units_per_min": units_per_min(summary, len(m)),
    }


def tempo_follow(name: str, target: float, genre: str, variant: str, seconds: float = TEMPO_SECONDS) -> dict:
    """a song, the genre's tempo -> {slow, fast, ratio, expected, error_pct}: the song played at TEMPO_SLOW and
    TEMPO_FAST x that tempo, each danced, and the ratio of the dances' speed periods against the tempos' (quality.
    tempo_periods, tempo_following: what EVAL.md's timing section reads)."""
    base = tempo_factor(target, song_bpm(name))
    sig, level = {}, {}
    for k in (TEMPO_SLOW, TEMPO_FAST):
        wav, npy = app_cli.stretched(TANG / f"{name}.mp3", base * k, seconds, CACHE)
        m, summary = dance({"wav": wav, "npy": npy}, genre, variant)
        sig[k], level[k] = speed_signal(motion_figures(m)["pos"]), summary.get("beat_level") or 1.0
    ps, pf = tempo_periods(sig[TEMPO_SLOW], sig[TEMPO_FAST])
    t = tempo_following(ps, pf)
    # a song slowed or sped past the genre's tempos is danced at another beat level (double or half time): said
    return {"song": name, "slow": TEMPO_SLOW, "fast": TEMPO_FAST, "levels": [level[TEMPO_SLOW], level[TEMPO_FAST]]} | t


def lock_levels(rows: list[dict], key: str) -> dict:
    """-> {beat, half}: the median lock ratio over the dances."""
    return {level: median([r[key][level] for r in rows]) for level in ("beat", "half")}


def genre_figures(
    genre: str, names: list[str], seconds: float, grids: dict, truth: dict, variant: str, sheet: dict | None = None
) -> dict:
    """one genre, song names -> every figure of the dances and of the truth (see the module's docstring); with
    `sheet`, the first song's dance and the truth's first held-out advanced sequence are put in it for the contact
    sheet."""
    rng = np.random.default_rng(SEED)
    target = test_bpm(grids, genre)
    songs = [song_at(n, target, seconds) for n in names]
    rows = []
    for i, s in enumerate(songs):
        m, summary = dance(s, genre, variant)
        rows.append(dance_row(m, summary, s, songs[(i + 1) % len(songs)], rng))
        if sheet is not None and i == 0:
            sheet[genre] = m[PAST:]
            if truth.get("first") is not None:
                sheet[f"{genre} (truth)"] = truth["first"]
        log(f"  {genre}: {s['name']} x{s['factor']:.3f} -> {len(m)} frames")
    adv = truth["advanced"]
    dance_feats = segment_features([x for r in rows for x in r["segments"]])
    skate = pooled_median([r["planted"] for r in rows])
    truth_skate = pooled_median([a["planted"] for a in adv])
    out = {
        "tempo": target,
        "songs": [r["about"] for r in rows],
        "truth_sequences": truth["names"],
        "counts": truth["counts"] | {"dance_segments": len(dance_feats[0])},
        "replay_share": median([r["share"] for r in rows]),
        "longest_s": max(r["longest_s"] for r in rows),
        "truth_replay_share": median([a["share"] for a in adv]),
        "truth_longest_s": max((a["longest_s"] for a in adv), default=None),
        "skate": skate,
        "truth_skate": truth_skate,
        "skate_ratio": ratio(skate, truth_skate),
    }
    for key in ("jitter", "speed"):
        out[key], out[f"truth_{key}"] = median([r[key] for r in rows]), median([a[key] for a in adv])
        out[f"{key}_ratio"] = ratio(out[key], out[f"truth_{key}"])
    out["lock"], out["lock_control"] = lock_levels(rows, "lock"), lock_levels(rows, "lock_control")
    for key in ("accent", "energy"):
        out[key] = {
            "above_control": above_control([r[key] for r in rows]),
            "real": median([r[key]["real"] for r in rows]),
            "control": median([r[key]["control"] for r in rows]),
        }
    out |= fid_block(dance_feats, truth["train"], truth["ref"], rng)
    out["takes"] = takes(rows[0], genre, variant, songs[0]) if TAKE_CHECK else None
    out["tempo_follow"] = tempo_follow(names[0], target, genre, variant)
    out["units_per_min"] = median([r["units_per_min"] for r in rows])
    out["loop"] = loop_row(genre, target, variant)
    out["bars"] = bars(out)
    return out


# ---------------------------------------------------------------- bars and the report


def better_level(lock: dict) -> str | None:
    """{beat, half} lock ratios -> the level with the higher one; None without either."""
    have = {k: v for k, v in lock.items() if v is not None}
    return max(have, key=have.get) if have else None


def bars(g: dict, b: dict = BARS) -> dict:
    """one genre's figures -> {bar name: True (met) / False (not met) / None (not measurable)}."""

    def at_most(x, limit):
        return None if x is None or limit is None else bool(x <= limit)

    def at_least(x, limit):
        return None if x is None or limit is None else bool(x >= limit)

    level = better_level(g["lock"])
    truth_share = g["truth_replay_share"]
    return {
        "replay_share": at_most(g["replay_share"], None if truth_share is None else truth_share + b["replay_points"]),
        "longest_s": at_most(g["longest_s"], b["longest_s"]),
        "skate": at_most(g["skate_ratio"], b["skate"]),
        "lock": at_least(g["lock"][level], b["lock"]) if level else None,
        "fid_k": at_most(g["fid_k"], b["fid"] * g["truth_fid_k"]),
        "fid_g": at_most(g["fid_g"], b["fid"] * g["truth_fid_g"]),
        "dist_k": at_least(g["dist_k"], b["dist"] * g["truth_dist_k"]),
        "dist_g": at_least(g["dist_g"], b["dist"] * g["truth_dist_g"]),
        "accent": at_least(g["accent"]["above_control"], b["share"]),
        "energy": at_least(g["energy"]["above_control"], b["share"]),
        "takes": at_least((g.get("takes") or {}).get("timing"), b["takes"]),
        "loop": None
        if not g.get("loop") or truth_share is None
        else bool(g["loop"]["share"] <= truth_share + b["replay_points"] and g["loop"]["longest_s"] <= b["longest_s"]),
        "tempo": at_most(
            None if (e := (g.get("tempo_follow") or {}).get("error_pct")) is None else abs(e), b["tempo_pct"]
        ),
    }


def fmt(x, digits: int = 2) -> str:
    return "n/a" if x is None else f"{x:.{digits}f}"


def mark(ok) -> str:
    return "n/a" if ok is None else ("met" if ok else "not met")


def loop_cell(loop: dict | None, ok) -> str:
    """the loop song's figures -> its cell: replay share / longest replay, distinct units a minute."""
    if not loop:
        return "-"
    return f"{fmt(loop['share'], 3)} / {fmt(loop['longest_s'], 1)} s, {fmt(loop['units_per_min'], 1)} a min {mark(ok)}"


def tempo_cell(t: dict, ok) -> str:
    """tempo following -> its cell: the period ratio's error, and the beat levels where they differ."""
    levels = t.get("levels") or [1.0, 1.0]
    at = "" if levels[0] == levels[1] else f" (danced at levels {levels[0]:g} / {levels[1]:g})"
    return f"{fmt(t.get('error_pct'), 1)}%{at} {mark(ok)}"


def table_row(name: str, g: dict) -> str:
    """one genre -> its markdown table row."""
    k = g["bars"]
    cm = lambda x: None if x is None else 100 * x  # noqa: E731
    lv = better_level(g["lock"])
    lock = (
        f"{fmt(g['lock']['beat'])} / {fmt(g['lock']['half'])}; control {fmt(g['lock_control']['beat'])} / "
        f"{fmt(g['lock_control']['half'])}; {lv or 'n/a'} {mark(k['lock'])}"
    )
    follow = lambda f, key: (  # noqa: E731
        f"{fmt(f['above_control'])} (r {fmt(f['real'])} vs {fmt(f['control'])}) {mark(k[key])}"
    )
    t = g["takes"] or {}
    cells = [
        name,
        f"{g['tempo']:.0f}",
        f"{fmt(g['replay_share'], 3)} / {fmt(g['truth_replay_share'], 3)} {mark(k['replay_share'])}",
        f"{fmt(g['longest_s'], 1)} {mark(k['longest_s'])}",
        fmt(g.get("units_per_min"), 1),
        loop_cell(g.get("loop"), k.get("loop")),
        f"{fmt(cm(g['skate']), 1)} / {fmt(cm(g['truth_skate']), 1)} ({fmt(g['skate_ratio'])}x) {mark(k['skate'])}",
        f"{fmt(g['jitter_ratio'])}x",
        f"{fmt(g['speed_ratio'])}x",
        lock,
        f"{fmt(g['fid_k'], 1)} / {fmt(g['truth_fid_k'], 1)} {mark(k['fid_k'])}",
        f"{fmt(g['fid_g'], 1)} / {fmt(g['truth_fid_g'], 1)} {mark(k['fid_g'])}",
        f"{fmt(g['dist_k'])} / {fmt(g['truth_dist_k'])} {mark(k['dist_k'])}",
        f"{fmt(g['dist_g'])} / {fmt(g['truth_dist_g'])} {mark(k['dist_g'])}",
        follow(g["accent"], "accent"),
        follow(g["energy"], "energy"),
        f"{fmt(t.get('pose_distance'))} / {fmt(t.get('timing'))} {mark(k['takes'])}",
        tempo_cell(g.get("tempo_follow") or {}, k["tempo"]),
        f"{sum(v is True for v in k.values())} of {sum(v is not None for v in k.values())}",
    ]
    return "| " + " | ".join(cells) + " |"


HEADER = (
    "| genre | song BPM | replay share: dances / truth | longest replay s | distinct units a minute "
    "| 3-min loop song: replay share / longest, units a minute | planted foot cm/s: dances / truth (ratio) "
    "| jitter vs truth | speed vs truth | lock ratio beat / half: song; control; better level "
    "| FID_k: dances / truth | FID_g: dances / truth | Dist_k: dances / truth | Dist_g: dances / truth "
    "| accent: share above control (median r vs control) | energy: share above control (median r vs control) "
    "| two takes: pose distance / timing | tempo at 0.85x / 1.15x: period ratio error | bars met |"
)


def notes(report: dict, off: float = TEMPO_NOTE) -> list[str]:
    """-> the report's notes: each stretched song whose tracked tempo is over `off` from the genre's target, and
    each dance the CLI danced at another beat level than 1."""
    out = []
    for name, g in report["genres"].items():
        for s in g["songs"]:
            tracked, level = s["tracked_bpm"], s["beat_level"]
            if abs(tracked / g["tempo"] - 1) > off:
                out.append(
                    f"- {name}: {s['song']} at x{s['factor']:.3f} should be {g['tempo']:.0f} BPM; the app's tracker "
                    f"reads {tracked:.1f} BPM and dances it at beat level {level}."
                )
            elif level != 1:
                out.append(f"- {name}: {s['song']} ({tracked:.1f} BPM) danced at beat level {level}.")
    return ["", "Notes:", *out] if out else []


def markdown(report: dict) -> str:
    """the whole report -> GENRES.md."""
    b, s = BARS, report["settings"]
    songs = ", ".join(
        f"{x['name']} ({x['bpm']:.1f} BPM{', held out' if x['held_out'] else ''})" for x in report["songs"]
    )
    lines = [
        "# The AIST++ genres as the app dances them",
        "",
        f"Written by `{report['command']}` on {report['date']} ({MACHINE}; {report['run_seconds']:.0f} s). "
        "Module docstring: train/nonstop/eval/viewer/genres.py.",
        "",
        f"- Songs: {songs}; each played at the tempo of the genre's held-out AIST++ music ID (atempo, pitch kept), "
        f"the first {s['seconds']:.0f} s, danced by the app's CLI with the genre given (models {report['models']}, "
        f"variant {report['variant']}, take 0).",
        "- Truth: the genre's held-out advanced (sFM) sequences for replays, foot skating, jitter and speed; for FID "
        f"and Dist the genre's held-out segments (sFM and sBM, {s['segment_s']:.0f}-s, non-overlapping) are the "
        f"reference, and the truth's own figure is its training segments (sFM and sBM), the median over "
        f"{s['fid_draws']} random subsets as large as the dances' set. The dances' segments start after the seed.",
        f"- Bars: replay share <= truth + {100 * b['replay_points']:.0f} points; longest replay <= "
        f"{b['longest_s']:.0f} s; planted-foot speed <= {b['skate']}x truth; lock ratio >= {b['lock']:.0f} at the "
        f"better level; FID <= {b['fid']}x the truth's own; Dist >= {b['dist']}x the truth's; accent and energy "
        f"following above their control on >= {100 * b['share']:.0f}% of the songs; two takes' timing >= "
        f"{b['takes']}; tempo period ratio within +-{b['tempo_pct']:.0f}%.",
        "- Lock ratio: phase locking of the kinematic beats over the larger of its 1.15x-spacing control and chance, "
        "at the song's beats and half beats. Control: another of the genre's songs' grid at the same tempo, shifted by "
        "a random fraction of a beat. Phase locking ignores a constant shift, so the control reads as high as the song "
        "wherever both grids are steady: it says whether the dance follows its own song's beat timing rather than a "
        "steady pulse.",
        "- Accent: correlation over beats of the dance's mean joint speed with the song's mean onset envelope; energy: "
        "the same over bars with the song's loudness (mfcc[0]). Control: the same dance against another of the "
        "genre's songs, beats (bars) aligned by index.",
        f"- Two takes: take 0 against take {TAKE_CHECK} on the first song: same-time pose distance over a random "
        "moment's (1: unrelated dances, 0: the same dance) and the correlation of their speed signals (timing, "
        "quality.timing_agreement).",
        f"- Tempo: the first song played at {TEMPO_SLOW}x and {TEMPO_FAST}x the genre's tempo, the first "
        f"{TEMPO_SECONDS:.0f} s danced; the error of the dances' speed-period ratio against the tempo ratio "
        "(quality.tempo_periods, tempo_following, as EVAL.md's timing section). A song slowed or sped past a genre's "
        "tempos is danced at another beat level (double or half time), which the cell names; the speed period of "
        "AIST++ moves often reads their bar whatever the level, so the error is given as measured.",
        "- Distinct units a minute: from the CLI's --json, which lists every unit danced (median over the songs).",
        f"- Loop song: a synthetic {LOOP_SECONDS:.0f}-s 4/4 song at the genre's tempo whose every bar is the same (kick, "
        "snare, hats, a bass note), danced whole: its replay share and longest replay against the same bars as the "
        "songs (a song whose bars repeat gets a repeating rhythm, not the same unit again and again).",
        "",
        f"![each genre's dance of the first song and its held-out truth, a figure a second]({SHEET})",
        "",
        HEADER,
        "|" + "---|" * (HEADER.count("|") - 1),
    ]
    lines += [table_row(name, g) for name, g in report["genres"].items()]
    lines += notes(report)
    paper = "; ".join(f"{n} {' / '.join(fmt(x) if x is not None else '-' for x in v)}" for n, *v in PAPER)
    lines += [
        "",
        "Caveat: the paper's Table 1 (AIST++, FID_k / FID_g / Dist_k / Dist_g on 20-s segments of the held-out set, "
        f"each dance on its own music): {paper}. The figures above are on {s['segment_s']:.0f}-s segments, per genre, "
        "of dances to stretched ballroom songs against a small held-out set; they do not compare with the paper's "
        "number for number, only each against the truth's own figure beside it.",
        "",
    ]
    return "\n".join(lines)


# ---------------------------------------------------------------- the command


def parse(argv=None) -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--songs", type=int, default=DEFAULT_SONGS, help=f"how many of {', '.join(SONGS)} (2 or more)")
    p.add_argument("--seconds", type=float, default=DEFAULT_SECONDS, help="the first seconds of each stretched song")
    p.add_argument("--genres", default=None, help="comma-separated genre names (default: all ten)")
    p.add_argument("--out", type=Path, default=REPO / "models", help="where genres.json and GENRES.md go")
    a = p.parse_args(argv)
    if not 2 <= a.songs <= len(SONGS):
        p.error(f"--songs: 2 to {len(SONGS)} (each song's control is another song)")
    names = list(AISTPP_GENRES.values())
    a.genre_list = names if a.genres is None else [g.strip() for g in a.genres.split(",") if g.strip()]
    unknown = [g for g in a.genre_list if g not in names]
    if unknown:
        p.error(f"--genres: unknown {unknown}; the AIST++ genres are {names}")
    return a


def check_inputs(names: list[str]) -> None:
    """exit with a clear message when the Tang songs or the AIST++ grids are not there."""
    if not TANG.is_dir():
        raise SystemExit(
            f"{TANG}: not found. The Tang 2018 songs (../shared/data/tang2018 beside the repository, or "
            "NONSTOP_SHARED_DATA) are needed to dance the genres."
        )
    missing = [n for n in names if not (TANG / f"{n}.mp3").exists()]
    if missing:
        raise SystemExit(f"{TANG}: missing {', '.join(f'{n}.mp3' for n in missing)}")
    if not (DATA / "aistpp_grids.json").exists():
        raise SystemExit(f"{DATA / 'aistpp_grids.json'}: missing (npm run data builds the AIST++ grids)")


def main(argv=None) -> None:
    args = [shlex.quote(x) for x in (sys.argv[1:] if argv is None else argv)]
    a = parse(argv)
    t0 = time.time()
    names = list(SONGS[: a.songs])
    check_inputs(names)
    grids = json.loads((DATA / "aistpp_grids.json").read_text())["sequences"]
    rows = aist_rows()
    variant = app_variant()
    manifest = manifest_file.read(REPO / "models")
    report = {
        "command": " ".join(["cd train && ../.venv/bin/python -m nonstop.eval.viewer.genres", *args]),
        "date": datetime.date.today().isoformat(),
        "machine": MACHINE,
        "models": manifest.get("version"),
        "variant": variant,
        "settings": {
            "songs": a.songs,
            "seconds": a.seconds,
            "segment_s": SEGMENT_S,
            "fid_draws": FID_DRAWS,
            "seed": SEED,
            "tempo_range": list(TEMPO_RANGE),
            "bars": BARS,
        },
        "songs": [{"name": n, "bpm": song_bpm(n), "held_out": n in HELD_OUT} for n in names],
        "paper": [{"row": n, "fid_k": v[0], "fid_g": v[1], "dist_k": v[2], "dist_g": v[3]} for n, *v in PAPER],
        "genres": {},
    }
    sheet = {}
    for genre in a.genre_list:
        log(f"{genre}: truth")
        truth = genre_truth(rows, genre)
        report["genres"][genre] = genre_figures(genre, names, a.seconds, grids, truth, variant, sheet)
        k = report["genres"][genre]["bars"]
        log(f"{genre}: {sum(v is True for v in k.values())} of {len(k)} bars met ({time.time() - t0:.0f} s)")
    report["run_seconds"] = round(time.time() - t0, 1)
    a.out.mkdir(parents=True, exist_ok=True)
    (a.out / "genres.json").write_text(json.dumps(report, indent=1, default=float) + "\n")
    (a.out / "GENRES.md").write_text(markdown(report))
    plot_contact_sheet(
        sheet,
        a.out / SHEET,
        f"each genre on {names[0]} (after the seed) and its held-out truth",
        every_s=1.0,
        seconds=16,
    )
    log(f"wrote {a.out / 'genres.json'} and {a.out / 'GENRES.md'} in {report['run_seconds']:.0f} s")


if __name__ == "__main__":
    main()
