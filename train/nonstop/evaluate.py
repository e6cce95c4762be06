"""Score the shipped models like the paper: the "paper" and "song" protocols -> models/eval.json, EVAL.md, figure.

    cd train && ../.venv/bin/python -m nonstop.evaluate --models ../models --data ../data --out ../models

Every generated motion comes from the shipped ONNX graphs through the app's own generation code, the Node CLI
(`npm run generate`, src/model/cli.ts), and is read back from its output file; nothing is generated in PyTorch.
- paper: every test song (data/motion/index.json, split test) is cut into non-overlapping 20-s segments; segment k is
  motion frames [120 + 1200 k, 120 + 1200 (k+1)), seeded with the 120 ground-truth frames right before it. The FID
  reference is all ground-truth dance (train and test) cut the same way.
- song: every test song from start to end with the app's own seed; freezing per minute per variant. The
  FID/Dist/BeatAlign columns score the generated songs cut into the same 20-s segments.
Both protocols also get the viewer measures (quality.py "what a viewer sees": jitter, speed, loop score, motion
period, music sensitivity, grounding, travel), the bar targets for `full`, and models/fig_dance.png (a contact sheet of
stick figures on one test song).
- music sensitivity, paper: each segment is generated a second time from the same ground-truth seed on the music of
  the next segment (in list order) of another test song; the two are compared 10-20 s into the segment. The gt row
  compares the two ground-truth segments themselves.
- music sensitivity, song: every pair of test songs that share the app's seed (the same genre bank) is compared
  10-60 s into the song; the gt row compares the captured dances of those pairs. One song is generated a second time
  by a separate CLI call (another cache key) to check that the same song gives 0.
"""

import argparse
import json
import math
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from . import data as D
from . import metrics, quality
from .fk import fk
from .spec import FPS, PAST

REPO = Path(__file__).resolve().parents[2]
VARIANTS = ("baseline", "rb", "tb", "full")
ROW_KEYS = (
    "fid_k",
    "fid_g",
    "dist_k",
    "dist_g",
    "beat_align",
    "beat_align_shifted",
    "delta_pose",
    "delta_trans",
    "freeze",
)
VIEW_KEYS = (
    "jitter",
    "jitter_ratio",
    "speed",
    "speed_ratio",
    "limb_speed",
    "limb_speed_ratio",
    "limb_sustain",
    "loop_score",
    "loop_lag_s",
    "period_s",
    "period_strength",
    "music_sensitivity",
    "music_pairs",
    "grounding",
    "travel",
    "travel_ratio",
)
TARGET_VARIANT = "full"
SEED, SEG = PAST, 20 * FPS  # the seed's frames; the paper's 20-s segments


# ---------------------------------------------------------------- segments


def segment_starts(n_frames: int, seg: int = SEG, seed: int = SEED) -> list[int]:
    """Motion length -> first frames s of the non-overlapping segments [s, s+seg), s = seed + k*seg, that fit."""
    return [s for s in range(seed, n_frames - seg + 1, seg)]


def split_motion(m: np.ndarray):
    """(T,219) model-space frames -> rotmat (T,24,3,3) float64, trans (T,3) float64."""
    m = np.asarray(m, np.float64)
    return m[:, :216].reshape(-1, 24, 3, 3), m[:, 216:219]


def seed_frames(m: np.ndarray, s: int, seed: int = SEED) -> np.ndarray:
    """Ground truth (T,219), segment start s -> float32 (seed,219) frames [s-seed, s), trans x,z from 0 (world)."""
    x = np.array(m[s - seed : s], np.float32)
    x[:, 216] -= x[0, 216]
    x[:, 218] -= x[0, 218]
    return x


# ---------------------------------------------------------------- generation through the app's CLI


def read_bvh(path) -> np.ndarray:
    """A BVH on the SMPL joints (src/export/bvh.ts: any Euler channel order, cm or m) -> (N,219) canonical frames.

    Parsed by nonstop.datasets.bvh; the root position is the pelvis, so trans = position - offset_0.
    """
    from .datasets import bvh as bvh_io
    from .skeleton import JOINT_INDEX, OFFSETS

    b = bvh_io.read_bvh(path)
    unknown = [j for j in b.names if j not in JOINT_INDEX]
    if unknown or len(b.names) != 24:
        raise ValueError(f"{path}: expected the 24 SMPL joints, got {len(b.names)} (unknown: {unknown[:5]})")
    ref = b.names.index("left_hip")
    scale = np.linalg.norm(b.offsets[ref]) / np.linalg.norm(OFFSETS[JOINT_INDEX["left_hip"]])  # file units per metre
    rots, poss = bvh_io.local_transforms(b)
    n = len(b.motion)
    rot = np.empty((n, 24, 3, 3))
    for name, R in zip(b.names, rots):
        rot[:, JOINT_INDEX[name]] = R
    trans = poss[b.names.index("pelvis")] / scale - OFFSETS[0]
    return np.concatenate([rot.reshape(n, 216), trans], 1)


def cli_flags(cli=REPO / "src" / "model" / "cli.ts") -> set[str]:
    """Which of the paper protocol's options (--seed, --start, --frames) the CLI parses."""
    text = Path(cli).read_text() if Path(cli).exists() else ""
    return {f for f in ("--seed", "--start", "--frames", "--features") if f"'{f}'" in text or f'"{f}"' in text}


def cli_command(
    song,
    variant: str,
    out_bvh,
    models=None,
    seed=None,
    start: float | None = None,
    frames: int | None = None,
    genre: str | None = None,
    features=None,
) -> list[str]:
    """Arguments -> the `npm run generate` command line (src/model/cli.ts); song may be None with features+frames."""
    absolute = lambda p: str(Path(p).resolve())  # the CLI runs from the repository root
    cmd = (
        ["npm", "run", "-s", "generate", "--"]
        + ([absolute(song)] if song is not None else [])
        + ["--variant", variant, "--out", absolute(out_bvh), "--json", "--quiet"]
    )
    if features is not None:
        cmd += ["--features", absolute(features)]
    if models is not None:
        cmd += ["--models", str(Path(models).resolve())]
    if genre:
        cmd += ["--genre", genre]
    if seed is not None:
        cmd += ["--seed", absolute(seed)]
    if start is not None:
        cmd += ["--start", f"{start:.6f}"]
    if frames is not None:
        cmd += ["--frames", str(int(frames))]
    return cmd


def excerpt(song, start: float, seconds: float, out_wav) -> Path:
    """ffmpeg: song [start, start + seconds) -> mono 44.1 kHz WAV of exactly that many samples."""
    n = int(round(seconds * 44100))
    cmd = [
        "ffmpeg",
        "-v",
        "error",
        "-y",
        "-ss",
        f"{start:.6f}",
        "-i",
        str(song),
        "-ac",
        "1",
        "-ar",
        "44100",
        "-af",
        f"apad=whole_len={n}",
        "-frames:a",
        str(n),
        str(out_wav),
    ]
    r = subprocess.run(cmd, capture_output=True, text=True)
    if r.returncode != 0:
        raise RuntimeError(f"{song}: ffmpeg could not cut [{start:.2f}, {start + seconds:.2f}) s: {r.stderr[-500:]}")
    return Path(out_wav)


def generate(song, variant: str, workdir, models=None, return_summary: bool = False, **kw):
    """One CLI call -> (N,219) frames read back from the BVH it writes [, the CLI's --json summary].
    Raises with the CLI's own message on failure."""
    workdir = Path(workdir)
    workdir.mkdir(parents=True, exist_ok=True)
    bvh = workdir / f"{Path(song if song is not None else kw.get('features')).stem}_{variant}.bvh"
    cmd = cli_command(song, variant, bvh, models=models, **kw)
    r = subprocess.run(cmd, cwd=REPO, capture_output=True, text=True)
    if r.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} failed ({r.returncode}):\n{r.stderr.strip()[-2000:]}")
    x = read_bvh(bvh)
    try:
        summary = json.loads(r.stdout.strip().splitlines()[-1])
    except (json.JSONDecodeError, IndexError):
        summary = None
    if summary and int(summary.get("frames", len(x))) != len(x):
        raise ValueError(f"{bvh}: {len(x)} frames, but the CLI reported {summary['frames']}")
    return (x, summary) if return_summary else x


# ---------------------------------------------------------------- scoring


def record(m: np.ndarray, beats, name: str) -> dict:
    """(T,219) frames + the music beat frames inside them -> everything the rows need for this motion."""
    rot, trans = split_motion(m)
    pos = fk(rot, trans)
    f = quality.motion_features(pos, name=name)
    dp, dt = quality.delta_pose_trans(rot, trans, name=name)
    return {
        "name": name,
        "kinetic": f["kinetic"],
        "geometric": f["geometric"],
        "motion_beats": f["beats"],
        "music_beats": np.asarray(beats, np.int64),
        "frames": len(m),
        "delta_pose": dp,
        "delta_trans": dt,
    }


def music_beats_in(feat, first: int, n: int) -> np.ndarray:
    """Song features (Tf,35), first feature frame, length -> beat frames relative to `first` within [0, n)."""
    if feat is None:
        return np.zeros(0, np.int64)
    b = quality.music_beats(feat)
    b = b[(b >= first) & (b < first + n)] - first
    return b.astype(np.int64)


def _mean(xs):
    xs = [x for x in xs if x is not None]
    return float(np.mean(xs)) if xs else None


def _safe(fn, *a):
    # a set metric, or None where it is undefined (fewer than 2 motions)
    try:
        v = fn(*a)
    except ValueError:
        return None
    return None if v is None or not math.isfinite(v) else float(v)


def score_row(
    name: str, recs: list[dict], ref_k: np.ndarray, ref_g: np.ndarray, freeze: float | None, shift_seed: int = 0
) -> dict:
    """One set of motion records -> a table row (every key of ROW_KEYS; None where undefined, never NaN)."""
    k = np.stack([r["kinetic"] for r in recs])
    g = np.stack([r["geometric"] for r in recs])
    rng = np.random.default_rng(shift_seed)  # the same shifts, in the same order, for every row
    ba, bas = [], []
    for r in recs:
        ba.append(quality.beat_align(r["motion_beats"], r["music_beats"]))
        bas.append(quality.beat_align(r["motion_beats"], quality.shift_beats(r["music_beats"], r["frames"], rng)))
    return {
        "name": name,
        "fid_k": _safe(quality.fid, k, ref_k),
        "fid_g": _safe(quality.fid, g, ref_g),
        "dist_k": _safe(quality.diversity, k, ref_k),
        "dist_g": _safe(quality.diversity, g, ref_g),
        "beat_align": _mean(ba),
        "beat_align_shifted": _mean(bas),
        "delta_pose": _mean([r["delta_pose"] for r in recs]),
        "delta_trans": _mean([r["delta_trans"] for r in recs]),
        "freeze": freeze,
    }


def freeze_flags(m: np.ndarray, th: dict) -> np.ndarray:
    """(T,219) -> per 60-frame window frozen flags under the manifest thresholds."""
    rot, trans = split_motion(m)
    dp, dt = metrics.window_deltas(rot, trans)
    return metrics.frozen_flags(dp, dt, th["pose_threshold"], th["trans_threshold"])


def freeze_rate(motions: list[np.ndarray], th: dict) -> float | None:
    """[(T,219)] -> fraction of all their windows that are frozen (None with no window)."""
    flags = [freeze_flags(m, th) for m in motions]
    flags = np.concatenate(flags) if flags else np.zeros(0, bool)
    return float(flags.mean()) if len(flags) else None


def freeze_per_minute(motions: list[np.ndarray], th: dict) -> list[float]:
    """[(T,219)] -> frozen fraction per song minute (windows 60m .. 60m+59 of every song that reaches them)."""
    flags = [freeze_flags(m, th) for m in motions]
    n = max((len(f) for f in flags), default=0)
    out = []
    for m in range(math.ceil(n / 60)):
        sel = np.concatenate([f[60 * m : 60 * (m + 1)] for f in flags])
        out.append(float(sel.mean()))
    return out


# ---------------------------------------------------------------- what a viewer sees (quality.py)


def view_parts(m: np.ndarray, name: str = "motion") -> dict:
    """(T,219) frames -> quality.viewer_parts of their FK joints (what viewer_measures pools)."""
    return quality.viewer_parts(fk(*split_motion(m)), name=name)


def sensitivity_over_pairs(pairs: list, start_s: float = 10.0, end_s: float = 60.0) -> tuple:
    """[((T,219), (T,219))] dances from one seed on two songs -> (mean music sensitivity over the pairs that define
    one, that number of pairs); (None, 0) with none."""
    vals = []
    for a, b in pairs:
        v = quality.music_sensitivity(fk(*split_motion(a)), fk(*split_motion(b)), start_s=start_s, end_s=end_s)
        if v is not None:
            vals.append(v)
    return (float(np.mean(vals)) if vals else None), len(vals)


def same_key_pairs(keys: list) -> list[tuple[int, int]]:
    """Per-song keys (the seed each was generated from) -> every index pair i < j with the same key."""
    return [(i, j) for i in range(len(keys)) for j in range(i + 1, len(keys)) if keys[i] == keys[j]]


def music_partners(songs: list[str]) -> list[int | None]:
    """Song name of each paper segment -> the index of the next segment (cyclically) of another song, or None."""
    n = len(songs)
    return [next(((i + k) % n for k in range(1, n) if songs[(i + k) % n] != songs[i]), None) for i in range(n)]


def _ratio(a, b):
    # a / b, or None where either is missing or b is 0
    return None if a is None or b is None or b == 0 else float(a / b)


def view_row(name: str, parts: list[dict], sensitivity, pairs: int, gt: dict | None = None) -> dict:
    """One set's viewer_parts + its music sensitivity -> a viewer row (every VIEW_KEYS key; ratios against the gt
    viewer row, or against itself when gt is None)."""
    v = quality.viewer_measures(parts)
    ref = v if gt is None else gt
    return {
        "name": name,
        **{
            k: v[k]
            for k in (
                "jitter",
                "speed",
                "limb_speed",
                "limb_sustain",
                "loop_score",
                "loop_lag_s",
                "period_s",
                "period_strength",
                "grounding",
                "travel",
            )
        },
        "jitter_ratio": _ratio(v["jitter"], ref["jitter"]),
        "speed_ratio": _ratio(v["speed"], ref["speed"]),
        "limb_speed_ratio": _ratio(v["limb_speed"], ref["limb_speed"]),
        "travel_ratio": _ratio(v["travel"], ref["travel"]),
        "music_sensitivity": sensitivity,
        "music_pairs": int(pairs),
    }


def bar_targets(entry: dict, variant: str = TARGET_VARIANT) -> list[dict]:
    """One protocol entry (rows, viewer rows, freeze_per_minute) -> [{target, value, bound, pass}] for `variant`
    against gt and baseline; pass is None where a number is missing."""
    rows = {r["name"]: r for r in entry.get("rows", [])}
    view = {r["name"]: r for r in entry.get("viewer", [])}
    f, g, b = rows.get(variant, {}), rows.get("gt", {}), rows.get("baseline", {})
    fv, gv = view.get(variant, {}), view.get("gt", {})
    out = []

    def add(target, value, bound, ok):
        known = value is not None and bound is not None and None not in np.atleast_1d(bound).tolist()
        out.append({"target": target, "value": value, "bound": bound, "pass": bool(ok()) if known else None})

    scale = lambda x, k: None if x is None else k * x
    sp = fv.get("speed_ratio")
    add(
        "jitter <= 1.3 x gt", fv.get("jitter"), scale(gv.get("jitter"), 1.3), lambda: fv["jitter"] <= 1.3 * gv["jitter"]
    )
    add("speed 0.7-1.3 x gt", sp, [0.7, 1.3], lambda: 0.7 <= sp <= 1.3)
    lp = fv.get("limb_speed_ratio")  # a body sliding across the floor passes the world speed, not this one
    add("limb speed 0.7-1.3 x gt", lp, [0.7, 1.3], lambda: 0.7 <= lp <= 1.3)
    plus = lambda x, k: None if x is None else x + k
    add(
        "loop score <= gt + 0.2",
        fv.get("loop_score"),
        plus(gv.get("loop_score"), 0.2),
        lambda: fv["loop_score"] <= gv["loop_score"] + 0.2,
    )
    add("music sensitivity >= 0.6", fv.get("music_sensitivity"), 0.6, lambda: fv["music_sensitivity"] >= 0.6)
    add("grounding >= 95%", fv.get("grounding"), 0.95, lambda: fv["grounding"] >= 0.95)
    add(
        "freeze <= gt + 3 points",
        f.get("freeze"),
        plus(g.get("freeze"), 0.03),
        lambda: f["freeze"] <= g["freeze"] + 0.03,
    )
    pm = (entry.get("freeze_per_minute") or {}).get(variant) or []
    if len(pm) >= 2:
        add("freeze in the last minute <= the first", pm[-1], pm[0], lambda: pm[-1] <= pm[0])
    add("FID_k <= 3 x gt", f.get("fid_k"), scale(g.get("fid_k"), 3.0), lambda: f["fid_k"] <= 3 * g["fid_k"])
    add("FID_k below baseline", f.get("fid_k"), b.get("fid_k"), lambda: f["fid_k"] < b["fid_k"])
    return out


def target_lines(targets: list[dict]) -> list[str]:
    """bar_targets output -> markdown checklist lines '- [x] PASS target: value (bound)'."""
    out = []
    for t in targets:
        mark = {True: "[x] PASS", False: "[ ] FAIL", None: "[ ] n/a"}[t["pass"]]
        bound = t["bound"]
        bound = "-".join(_fmt(x) for x in bound) if isinstance(bound, (list, tuple)) else _fmt(bound)
        out.append(f"- {mark} {t['target']}: {_fmt(t['value'])} (bound {bound})")
    return out


def view_table(rows: list[dict]) -> str:
    """Viewer rows -> a markdown table with the VIEW_KEYS columns."""
    head = "| name | " + " | ".join(VIEW_KEYS) + " |"
    sep = "|---|" + "---|" * len(VIEW_KEYS)
    body = ["| " + r["name"] + " | " + " | ".join(_fmt(r[k]) for k in VIEW_KEYS) + " |" for r in rows]
    return "\n".join([head, sep, *body])


def protocol_entry(protocol: str, count: int, rows: list[dict], **extra) -> dict:
    """-> one eval.json object {"protocol", "count", "rows", ...extra}, checked against the schema."""
    if protocol not in ("paper", "song"):
        raise ValueError(f"protocol must be 'paper' or 'song', got {protocol!r}")
    for r in rows:
        missing = [k for k in ("name",) + ROW_KEYS if k not in r]
        if missing:
            raise ValueError(f"row {r.get('name')!r} lacks {missing}")
    return {"protocol": protocol, "count": int(count), "rows": rows, **extra}


def write_json(entries: list[dict], path) -> None:
    """eval.json: the list of protocol entries; refuses NaN/inf (they become null before this point)."""
    Path(path).write_text(json.dumps(entries, indent=1, allow_nan=False) + "\n")


# ---------------------------------------------------------------- the markdown report


def _fmt(v, nd=3):
    if v is None:
        return "n/a"
    if isinstance(v, float):
        return f"{v:.{nd}f}" if abs(v) < 1e4 else f"{v:.3g}"
    return str(v)


def table(rows: list[dict]) -> str:
    """Rows -> a markdown table with the ROW_KEYS columns."""
    head = "| name | " + " | ".join(ROW_KEYS) + " |"
    sep = "|---|" + "---|" * len(ROW_KEYS)
    body = ["| " + r["name"] + " | " + " | ".join(_fmt(r[k]) for k in ROW_KEYS) + " |" for r in rows]
    return "\n".join([head, sep, *body])


def aims(entries: list[dict]) -> list[str]:
    """eval.json entries -> one line per aim of the issue: met / not met, with the numbers."""
    out = []
    by = {e["protocol"]: {r["name"]: r for r in e["rows"]} for e in entries}

    def cmp(label, a, b, ok):
        if a is None or b is None:
            return f"- {label}: not measurable here (n/a)."
        return f"- {label}: {'**met**' if ok(a, b) else '**not met**'} ({_fmt(a)} vs {_fmt(b)})."

    for p, rows in by.items():
        if "full" not in rows or "baseline" not in rows:
            continue
        f, b = rows["full"], rows["baseline"]
        out.append(
            cmp(
                f"[{p}] full freezes >= 25% less than baseline (full vs baseline)",
                f["freeze"],
                b["freeze"],
                lambda x, y: (y == 0 and x == 0) or (y > 0 and x <= 0.75 * y),
            )
        )
        out.append(
            cmp(f"[{p}] FID_k lower than baseline (full vs baseline)", f["fid_k"], b["fid_k"], lambda x, y: x < y)
        )
        out.append(
            cmp(
                f"[{p}] BeatAlign >= baseline (full vs baseline)", f["beat_align"], b["beat_align"], lambda x, y: x >= y
            )
        )
    song = next((e for e in entries if e["protocol"] == "song"), None)
    if song and "full" in song.get("freeze_per_minute", {}):
        pm = song["freeze_per_minute"]["full"]
        if len(pm) >= 2:
            line = cmp(
                "[song] full's last minute no worse than its first (last vs first)", pm[-1], pm[0], lambda x, y: x <= y
            )
            if min(pm) == 1.0:
                line = line[:-1] + ", but only because full is frozen from its first minute on)."
            out.append(line)
    return out


def repeat_line(r: dict) -> str:
    """repeat_check output -> the EVAL.md sentence on one song generated twice."""
    where = "" if r["fresh_call"] else " (that second output was read from an earlier run's cache)"
    return (
        f"Same song twice: {r['song']} ({r['frames']} frames, {r['variant']}) generated by a second CLI call under "
        f"another cache key{where}: music sensitivity {_fmt(r['music_sensitivity'])}, largest frame difference "
        f"{_fmt(r['max_abs_diff'], 6)} (0 and 0 when the CLI is deterministic)."
    )


def write_markdown(entries: list[dict], path, info: dict) -> None:
    """eval.json entries + run info -> EVAL.md (tables, freezing per minute, aims, caveats)."""
    L = [
        "# Evaluation of the shipped models",
        "",
        f"Generated by `{info['command']}` on {info['machine']}, {info['date']}; took {info['seconds']:.0f} s.",
        f"Models: `{info['models']}` (manifest version `{info['version']}`). {info.get('label', '')}".rstrip(),
        "",
        "Metrics (train/nonstop/quality.py): FID_k / FID_g = Frechet distance of kinetic (72) / geometric (32) "
        "features, normalised by the reference set's mean and std; Dist = mean pairwise distance inside the set; "
        "BeatAlign = FACT's score (sigma 3 frames); beat_align_shifted = the same motions against their music's beats "
        "shifted 2-10 frames (a control: alignment above it is real); delta_pose (rad/frame), delta_trans "
        "(m/frame); freeze = frozen fraction of 60-frame windows under the manifest thresholds "
        f"(pose {info['thresholds']['pose_threshold']:.5f} rad, trans {info['thresholds']['trans_threshold']:.5f} m).",
        "",
        "What a viewer sees (quality.py, on FK joints at 60 fps): jitter = mean over joints and frames of the "
        "one-frame path over a tenth of the 10-frame chord (1 = smooth; chords under 1 mm skipped); speed = median "
        f"over 1-s windows of the mean joint speed in body heights per second (body height {quality.body_height():.3f}"
        " m: head joint to lowest foot joint at rest); loop_score = highest cosine autocorrelation of the centred "
        "root-relative pose at lags 2-20 s (at least 2 s of overlap), loop_lag_s its lag; period_s / "
        "period_strength = the highest autocorrelation peak at 0.25-4 s (medians over motions); music_sensitivity = "
        "same-time pose distance of two dances from one seed on different songs over the distance between random "
        "moments of one dance (music_pairs pairs; ~1 for unrelated dances, 0 for the same); grounding = share of 1-s "
        "windows whose lowest foot joint is within -3..+10 cm of the floor; travel = the pelvis's horizontal path "
        "(m/min).",
        "",
    ]
    for e in entries:
        L += [
            f"## Protocol `{e['protocol']}` ({e['count']} {'segments' if e['protocol'] == 'paper' else 'songs'})",
            "",
            e.get("description", ""),
            "",
            table(e["rows"]),
            "",
        ]
        if e.get("viewer"):
            L += ["What a viewer sees (quality.py; *_ratio = against the gt row):", "", view_table(e["viewer"]), ""]
        if e.get("targets"):
            L += [f"Bar targets for `{TARGET_VARIANT}` ({e['protocol']}):", "", *target_lines(e["targets"]), ""]
        if e.get("repeat"):
            L += [repeat_line(e["repeat"]), ""]
        if "freeze_per_minute" in e:
            pm = e["freeze_per_minute"]
            n = max(len(v) for v in pm.values()) if pm else 0
            L += [
                "Frozen fraction per song minute (all test songs that reach that minute; gt: minutes of the "
                "captured dance):",
                "",
                "| variant | " + " | ".join(f"min {i + 1}" for i in range(n)) + " |",
                "|---|" + "---|" * n,
            ]
            for v, xs in pm.items():
                cells = [_fmt(x) for x in xs] + ["-"] * (n - len(xs))  # '-': no song (or capture) that long
                L.append(f"| {v} | " + " | ".join(cells) + " |")
            L.append("")
    L += [
        "## Ground truth's own freezing",
        "",
        f"Under the manifest thresholds the ground truth freezes {_fmt(info['gt_freeze_train'])} of its training "
        f"windows and {_fmt(info['gt_freeze_test'])} of its test windows (the thresholds are the 25th percentiles "
        "of training windows, so a frozen window needs both quantities in their lowest quarter).",
        "",
        "## Against the aims",
        "",
        *aims(entries),
        "",
        "## Discussion",
        "",
        *info.get("discussion", []),
        "",
    ]
    if info.get("figure") or info.get("dance_figure"):
        L += ["## Figures", ""]
    if info.get("figure"):
        L += [f"![delta_pose and delta_trans over time]({info['figure']})", "", info.get("figure_caption", ""), ""]
    if info.get("dance_figure"):
        L += [
            f"![stick figures of every variant on one song]({info['dance_figure']})",
            "",
            info.get("dance_caption", ""),
            "",
        ]
    Path(path).write_text("\n".join(L))


def plot_freezing(curves: dict, th: dict, path, title: str) -> None:
    """{variant: (T,219)} for one song -> Figure-5-style plot: per-window delta_pose, delta_trans; frozen shaded."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    colors = {"baseline": "tab:red", "full": "tab:blue", "rb": "tab:green", "tb": "tab:orange", "gt": "black"}
    fig, axes = plt.subplots(2, 1, figsize=(10, 5.5), sharex=True)
    band = 1.0 / max(len(curves), 1)
    for i, (v, m) in enumerate(curves.items()):
        rot, trans = split_motion(m)
        dp, dt = metrics.window_deltas(rot, trans)
        frozen = metrics.frozen_flags(dp, dt, th["pose_threshold"], th["trans_threshold"])
        t = np.arange(len(dp)) + 0.5
        c = colors.get(v, None)
        axes[0].plot(t, dp, color=c, label=f"{v} ({frozen.mean():.0%} frozen)")
        axes[1].plot(t, dt, color=c, label=v)
        for ax in axes:  # each variant shades its own horizontal band (first variant at the bottom)
            for w in np.nonzero(frozen)[0]:
                ax.axvspan(w, w + 1, ymin=i * band, ymax=(i + 1) * band, color=c, alpha=0.18, lw=0)
    axes[0].axhline(th["pose_threshold"], color="gray", ls="--", lw=1, label="threshold")
    axes[1].axhline(th["trans_threshold"], color="gray", ls="--", lw=1)
    axes[0].set_ylabel("delta_pose (rad/frame)")
    axes[1].set_ylabel("delta_trans (m/frame)")
    axes[1].set_xlabel(
        "song time (s); shaded: frozen 1-s windows ("
        + ", ".join(
            f"{v}: {'lower' if i == 0 else 'upper'} band" if len(curves) == 2 else v for i, v in enumerate(curves)
        )
        + ")"
    )
    axes[0].set_title(title)
    axes[0].legend(fontsize=8, loc="upper right")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


# ---------------------------------------------------------------- the driver


def load_thresholds(manifest: dict, path="manifest.json") -> dict:
    """manifest -> {pose_threshold, trans_threshold} (either key spelling of src/model/manifest.ts)."""
    fz = manifest.get("freezing") or {}
    p = fz.get("pose_threshold", fz.get("delta_pose"))
    t = fz.get("trans_threshold", fz.get("delta_trans"))
    if not (isinstance(p, (int, float)) and isinstance(t, (int, float)) and math.isfinite(p) and math.isfinite(t)):
        raise ValueError(f"{path}: freezing.pose_threshold / trans_threshold missing or not numbers")
    return {"pose_threshold": float(p), "trans_threshold": float(t)}


class Generator:
    """Runs the CLI once per (song, variant, segment), caching what it reads back under `cache` (.npy).

    The paper protocol needs the CLI's --seed/--start/--frames. Where the CLI lacks them, it falls back to cutting the
    song to the segment's [start, start + frames) with ffmpeg and generating from the app's own seed (self.fallback).
    """

    def __init__(self, models, cache, log=print):
        self.models, self.cache, self.log = Path(models), Path(cache), log
        self.calls, self.seconds, self.fallback = 0, 0.0, False
        self.flags = cli_flags()

    def __call__(self, song, variant, genre=None, seed=None, start=None, frames=None, tag="", features=None):
        seeded = seed is not None and {"--seed", "--start", "--frames"} <= self.flags
        feats = features if features is not None and "--features" in self.flags and Path(features).exists() else None
        mode = "song" if seed is None else ("seeded" if seeded else "cut")
        hit = self.cache / f"{Path(song).stem}__{variant}__{tag}__{mode}.npy"
        if seed is not None and not seeded:
            self.fallback = True
        if hit.exists():
            return np.load(hit).astype(np.float64)
        t0 = time.time()
        with tempfile.TemporaryDirectory() as tmp:
            if seeded:
                np.save(Path(tmp) / "seed.npy", np.asarray(seed, np.float32))
                x = generate(
                    None if feats else song,
                    variant,
                    tmp,
                    models=self.models,
                    genre=genre,
                    seed=Path(tmp) / "seed.npy",
                    start=start,
                    frames=frames,
                    features=feats,
                )
            elif seed is not None:
                wav = excerpt(song, start, frames / FPS, Path(tmp) / f"{Path(song).stem}_{tag}.wav")
                x = generate(wav, variant, tmp, models=self.models, genre=genre)
            elif feats is not None:  # the whole song from its precomputed features (npm run features)
                x = generate(
                    None,
                    variant,
                    tmp,
                    models=self.models,
                    genre=genre,
                    features=feats,
                    frames=int(np.load(feats, mmap_mode="r").shape[0]),
                )
            else:
                x = generate(song, variant, tmp, models=self.models, genre=genre)
        self.calls += 1
        self.seconds += time.time() - t0
        self.cache.mkdir(parents=True, exist_ok=True)
        x = x.astype(np.float32)  # score exactly what the cache holds, so a rerun from cache gives the same numbers
        np.save(hit, x)
        return x.astype(np.float64)


def feature_file(data, entry: dict) -> Path:
    """data dir + index entry -> data/features/<song stem>.npy (npm run features; the same file BeatAlign reads)."""
    return Path(data) / "features" / f"{Path(entry['audio']).stem}.npy"


def genre_for(seq, manifest: dict) -> str:
    """A motion's genre if the models have a bank for it, else 'all'."""
    return seq.genre if seq.genre in (manifest.get("genres") or {}) else "all"


def paper_segment(gen, index: dict, data, manifest: dict, variant: str, s, a: int, music=None) -> np.ndarray:
    """Test motion s, segment start a [, (motion, start) whose music to dance to instead] -> the (SEG,219) segment
    generated from s's 120 ground-truth frames before a (s's genre bank either way)."""
    ms, mb = music or (s, a)
    tag = f"paper{a}" if music is None else f"paper{mb}_seed_{s.name}@{a}"
    x = gen(
        index[ms.name]["audio"],
        variant,
        genre=genre_for(s, manifest),
        seed=seed_frames(s.motion, a),
        start=(ms.offset + mb - SEED) / FPS,
        frames=SEED + SEG,
        tag=tag,
        features=feature_file(data, index[ms.name]),
    )
    x = x[SEED : SEED + SEG] if len(x) >= SEED + SEG else x
    if len(x) != SEG:
        raise ValueError(
            f"{ms.name}@{mb} (seed {s.name}@{a}) {variant}: the CLI returned {len(x)} frames, expected {SEG} (+{SEED})"
        )
    return x


def repeat_check(gen, index: dict, data, manifest: dict, songs: list, variants: tuple, curves: dict) -> dict:
    """The shortest test song generated again under another cache key (a second CLI call) with the app's variant ->
    {song, variant, frames, fresh_call, music_sensitivity, max_abs_diff}: 0 and 0 when the CLI is deterministic."""
    v = manifest.get("app_variant") if manifest.get("app_variant") in variants else variants[-1]
    s = min(songs, key=lambda q: len(curves[q.name][v]))
    calls = gen.calls
    again = gen(
        index[s.name]["audio"],
        v,
        genre=genre_for(s, manifest),
        features=feature_file(data, index[s.name]),
        tag="repeat",
    )
    first = np.asarray(curves[s.name][v], np.float64)
    same = len(again) == len(first)
    return {
        "song": s.name,
        "variant": v,
        "frames": len(again),
        "fresh_call": gen.calls > calls,
        "music_sensitivity": quality.music_sensitivity(fk(*split_motion(first)), fk(*split_motion(again))),
        "max_abs_diff": float(np.abs(again - first).max()) if same else None,
    }


def plot_dance(s, generated: dict, path, seconds: float = 36.0) -> None:
    """Test motion s + {variant: (T,219) its whole generated song} -> the contact sheet PNG: gt first, every row
    in song time from the capture's start."""
    from .contact_sheet import plot_contact_sheet

    motions = {"gt": s.motion, **{v: x[s.offset :] for v, x in generated.items()}}
    plot_contact_sheet(
        motions,
        path,
        f"{s.name}: every 2 s from song time {s.offset / FPS:.1f} s",
        seconds=seconds,
        start_s=s.offset / FPS,
    )


def evaluate(
    models,
    data,
    out,
    variants=VARIANTS,
    protocols=("paper", "song"),
    max_segments=None,
    max_songs=None,
    cache=None,
    songs=None,
    song_variants=None,
    music_swap: bool = True,
    log=print,
) -> list[dict]:
    """Run the protocols; write eval.json, EVAL.md, fig_freezing.png and fig_dance.png into `out`; return the
    eval.json entries."""
    t0 = time.time()
    models, data, out = Path(models), Path(data), Path(out)
    mpath = models / "manifest.json"
    if not mpath.exists():
        raise FileNotFoundError(f"{mpath}: no manifest (export the models first: python -m nonstop.export)")
    manifest = json.loads(mpath.read_text())
    th = load_thresholds(manifest, mpath)
    version = str(manifest.get("version", "unknown"))
    index = {e["name"]: e for e in json.loads((data / "motion" / "index.json").read_text())}
    seqs = D.load_dataset(data, min_frames=60)
    test = [s for s in seqs if s.split == "test" and s.feat is not None and index[s.name].get("audio")]
    if not test:
        raise ValueError(f"{data}: no test song with features (run npm run data)")
    test = test[:max_songs] if max_songs else test
    stamp = f"{version}_{manifest.get('created', '')}".replace(":", "").replace("/", "_")
    gen = Generator(models, cache or (data / "eval_cache" / stamp), log)

    # FID reference: all ground-truth dance (train and test) cut into the same 20-s segments
    ref = []
    for s in seqs:
        if s.split in ("train", "test"):
            for a in segment_starts(len(s.motion)):
                ref.append(record(s.motion[a : a + SEG], music_beats_in(s.feat, s.offset + a, SEG), f"{s.name}@{a}"))
    if len(ref) < 2:
        raise ValueError(f"{data}: only {len(ref)} ground-truth 20-s segments; FID needs at least 2")
    ref_k, ref_g = np.stack([r["kinetic"] for r in ref]), np.stack([r["geometric"] for r in ref])
    log(f"reference: {len(ref)} ground-truth segments of {SEG} frames")

    entries, curves = [], {}
    if "paper" in protocols:
        segs = [(s, a) for s in test for a in segment_starts(len(s.motion))]
        segs = segs[:max_segments] if max_segments else segs
        sets = {
            "gt": [
                record(s.motion[a : a + SEG], music_beats_in(s.feat, s.offset + a, SEG), f"{s.name}@{a}")
                for s, a in segs
            ]
        }
        gt_motion = [s.motion[a : a + SEG] for s, a in segs]
        rows = [score_row("gt", sets["gt"], ref_k, ref_g, freeze_rate(gt_motion, th))]
        partner = music_partners([s.name for s, _ in segs]) if music_swap else [None] * len(segs)
        gt_view = view_row(
            "gt",
            [view_parts(m) for m in gt_motion],
            *sensitivity_over_pairs(
                [(gt_motion[i], gt_motion[j]) for i, j in enumerate(partner) if j is not None], end_s=SEG / FPS
            ),
        )
        view = [gt_view]
        for v in variants:
            recs, motions, twins = [], [], []
            for i, (s, a) in enumerate(segs):
                x = paper_segment(gen, index, data, manifest, v, s, a)
                motions.append(x)
                recs.append(record(x, music_beats_in(s.feat, s.offset + a, SEG), f"{s.name}@{a}:{v}"))
                if partner[i] is not None:  # the same seed on another song's music
                    twins.append((x, paper_segment(gen, index, data, manifest, v, s, a, music=segs[partner[i]])))
            rows.append(score_row(v, recs, ref_k, ref_g, freeze_rate(motions, th)))
            view.append(
                view_row(
                    v, [view_parts(m) for m in motions], *sensitivity_over_pairs(twins, end_s=SEG / FPS), gt=gt_view
                )
            )
            log(f"paper {v}: {len(recs)} segments, {gen.calls} CLI calls, {time.time() - t0:.0f} s")
        entries.append(
            protocol_entry(
                "paper",
                len(segs),
                rows,
                viewer=view,
                description=f"{len(segs)} non-overlapping 20-s segments of {len(test)} test songs, "
                + (
                    "**each generated from the app's own seed on the song cut to [segment start - 2 s, segment end) "
                    "(the CLI has no --seed/--start/--frames yet), not from its ground-truth frames**; "
                    if gen.fallback
                    else "each seeded with its own 120 ground-truth frames; "
                )
                + f"{SEG} generated frames scored against the music of the segment. FID reference: {len(ref)} "
                "ground-truth segments (train and test). Music sensitivity: "
                + (
                    "each segment generated again from the same seed on the music of the next segment of another "
                    "test song, the two compared 10-20 s into the segment (gt: the two ground-truth segments)."
                    if music_swap
                    else "not measured (--no-music-swap)."
                ),
            )
        )
        entries[-1]["targets"] = bar_targets(entries[-1])

    if "song" in protocols:
        song_test = [s for s in test if not songs or s.name in songs]
        if not song_test:
            raise ValueError(f"--songs {sorted(songs)}: none of them is a test song with features")
        gt_whole = [s.motion for s in song_test]
        gt_recs = [
            record(s.motion[a : a + SEG], music_beats_in(s.feat, s.offset + a, SEG), f"{s.name}@{a}")
            for s in song_test
            for a in segment_starts(len(s.motion))
        ]
        rows = [score_row("gt", gt_recs, ref_k, ref_g, freeze_rate(gt_whole, th))]
        per_minute = {"gt": freeze_per_minute(gt_whole, th)}
        pairs = same_key_pairs([genre_for(s, manifest) for s in song_test])  # songs of one genre share its seed
        gt_view = view_row(
            "gt",
            [view_parts(m) for m in gt_whole],
            *sensitivity_over_pairs([(gt_whole[i], gt_whole[j]) for i, j in pairs]),
        )
        view = [gt_view]
        for v in song_variants or variants:
            whole, recs = [], []
            for s in song_test:
                x = gen(
                    index[s.name]["audio"], v, genre=genre_for(s, manifest), features=feature_file(data, index[s.name])
                )
                whole.append(x)
                recs += [
                    record(x[a : a + SEG], music_beats_in(s.feat, a, SEG), f"{s.name}@{a}:{v}")
                    for a in segment_starts(len(x))
                ]
                curves.setdefault(s.name, {})[v] = x.astype(np.float32)  # what the cache holds, half the memory
            rows.append(score_row(v, recs, ref_k, ref_g, freeze_rate(whole, th)))
            per_minute[v] = freeze_per_minute(whole, th)
            view.append(
                view_row(
                    v,
                    [view_parts(m) for m in whole],
                    *sensitivity_over_pairs([(whole[i], whole[j]) for i, j in pairs]),
                    gt=gt_view,
                )
            )
            log(f"song {v}: {len(whole)} songs, {gen.calls} CLI calls, {time.time() - t0:.0f} s")
        repeat = repeat_check(gen, index, data, manifest, song_test, tuple(song_variants or variants), curves)
        entries.append(
            protocol_entry(
                "song",
                len(song_test),
                rows,
                freeze_per_minute=per_minute,
                viewer=view,
                repeat=repeat,
                description=f"{len(song_test)} whole test songs ({', '.join(s.name for s in song_test)}) from start "
                "to end with the app's own seed (its genre's, or all); freeze over whole songs, the other "
                "columns over their 20-s segments. The gt row covers only the span the dancers were "
                "captured (part of each song). Music sensitivity: every pair of test songs sharing a seed "
                f"(the same genre; {len(pairs)} pairs), compared 10-60 s into the song; gt: the captured "
                "dances of the same pairs.",
            )
        )
        entries[-1]["targets"] = bar_targets(entries[-1])
        sheet_song = max(song_test, key=lambda s: len(s.motion))

    out.mkdir(parents=True, exist_ok=True)
    write_json(entries, out / "eval.json")
    fig = dance_fig = None
    if curves:
        song = max(curves, key=lambda n: len(next(iter(curves[n].values()))))
        pick = {v: curves[song][v] for v in ("baseline", "full") if v in curves[song]}
        if pick:
            fig = "fig_freezing.png"
            plot_freezing(pick, th, out / fig, f"{song}: per-window change, baseline vs full")
        dance_fig = "fig_dance.png"
        plot_dance(sheet_song, curves[sheet_song.name], out / dance_fig)
    train_gt = [s.motion for s in seqs if s.split == "train"]
    info = {
        "command": "cd train && ../.venv/bin/python -m nonstop.evaluate " + " ".join(sys.argv[1:]),
        "machine": os.environ.get("NONSTOP_MACHINE", "2-core CPU, Debian 12"),
        "date": time.strftime("%Y-%m-%d %H:%M"),
        "seconds": time.time() - t0,
        "models": str(models),
        "version": version,
        "thresholds": th,
        "gt_freeze_train": freeze_rate(train_gt, th),
        "gt_freeze_test": freeze_rate([s.motion for s in test], th),
        "figure": fig,
        "figure_caption": "Per 1-s window: mean joint rotation change and root translation change per frame "
        "(spec/README.md Freezing) on one whole test song; shaded windows are frozen.",
        "dance_figure": dance_fig,
        "dance_caption": (
            f"Stick figures every 2 s over the first 36 s of {sheet_song.name} (the longest "
            "captured test dance), in song time from the capture's start; gt first, then every "
            "variant on the same music. A dance repeating with a period that divides 2 s shows the "
            "same pose in every column: read the sheet with period_s and loop_score."
            if dance_fig
            else ""
        ),
        "label": (
            "**These are placeholder/fixture models, not trained ones: the numbers test the pipeline, not the method.**"
            if is_placeholder(version)
            else ""
        ),
        "discussion": discussion(entries, len(ref), gen),
    }
    write_markdown(entries, out / "EVAL.md", info)
    figs = "".join(f", {out / f}" for f in (fig, dance_fig) if f)
    log(
        f"wrote {out / 'eval.json'}, {out / 'EVAL.md'}{figs} "
        f"in {time.time() - t0:.0f} s ({gen.calls} CLI calls, {gen.seconds:.0f} s in the CLI)"
    )
    return entries


def is_placeholder(version: str) -> bool:
    """Manifest version -> True for fixture / placeholder / partial exports."""
    v = version.lower()
    return any(w in v for w in ("fixture", "placeholder", "partial"))


def _rel(a, b):
    # a relative to b as a signed percentage string, or n/a
    if a is None or b is None or b == 0:
        return "n/a"
    return f"{100 * (a - b) / b:+.0f}%"


def discussion(entries: list[dict], n_ref: int, gen) -> list[str]:
    """Observations that follow from the run's own numbers (no judgement typed in by hand), as report lines."""
    out = []
    if gen.fallback:
        out.append(
            "- The paper protocol here is **not** seeded from ground truth: the CLI has no --seed/--start/--frames, "
            "so each segment is generated from the app's seed on the song cut 2 s before the segment. Numbers "
            "measure 20 s of generation after a 2-s seed, on the right music, not continuation of the dancer."
        )
    for e in entries:
        rows = {r["name"]: r for r in e["rows"]}
        b = rows.get("baseline")
        for v in ("rb", "tb", "full"):
            r = rows.get(v)
            if r and b:
                out.append(
                    f"- [{e['protocol']}] {v} vs baseline: freeze {_fmt(r['freeze'])} vs {_fmt(b['freeze'])} "
                    f"({_rel(r['freeze'], b['freeze'])}), FID_k {_fmt(r['fid_k'])} vs {_fmt(b['fid_k'])}, "
                    f"FID_g {_fmt(r['fid_g'])} vs {_fmt(b['fid_g'])}, Dist_k {_fmt(r['dist_k'])} vs "
                    f"{_fmt(b['dist_k'])}."
                )
        for v in ("gt", "baseline", "full"):
            r = rows.get(v)
            if r and r["beat_align"] is not None and r["beat_align_shifted"] is not None:
                gap = r["beat_align"] - r["beat_align_shifted"]
                out.append(
                    f"- [{e['protocol']}] {v}: BeatAlign {r['beat_align']:.3f} vs {r['beat_align_shifted']:.3f} "
                    f"with the beats shifted ({'above' if gap > 0.01 else 'not above'} the control)."
                )
        for t in e.get("targets") or []:
            if t["pass"] is False:
                out.append(f'- [{e["protocol"]}] {TARGET_VARIANT} misses the bar "{t["target"]}": {_fmt(t["value"])}.')
        for v, pm in (e.get("freeze_per_minute") or {}).items():
            if v != "gt" and len(pm) >= 2:
                out.append(
                    f"- [{e['protocol']}] {v}: frozen {_fmt(pm[0])} in the first minute, {_fmt(pm[-1])} in the "
                    f"last ({len(pm)} minutes; later minutes hold fewer songs)."
                )
    out += [
        f"- Scale: the FID reference holds {n_ref} ground-truth 20-s segments for 72 kinetic and 32 geometric "
        "dimensions, so the covariances are rank-deficient and FID differences of a few units are within noise; "
        "compare rows with each other, not with the paper's AIST++ numbers.",
        f"- Generation: {gen.calls} CLI calls ({gen.seconds:.0f} s) this run; cached outputs were reused for the rest.",
    ]
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description="Score the shipped models like the paper (eval.json, EVAL.md, figure).")
    ap.add_argument("--models", default="../models")
    ap.add_argument("--data", default="../data")
    ap.add_argument("--out", default="../models")
    ap.add_argument("--variants", default=",".join(VARIANTS))
    ap.add_argument("--protocols", default="paper,song")
    ap.add_argument("--max-segments", type=int, default=None, help="cap the paper protocol's segment count")
    ap.add_argument("--max-songs", type=int, default=None, help="cap the number of test songs")
    ap.add_argument("--songs", default=None, help="comma-separated test motions for the song protocol (default all)")
    ap.add_argument("--song-variants", default=None, help="variants for the song protocol (default --variants)")
    ap.add_argument(
        "--cache", default=None, help="where generated motions are cached (default <data>/eval_cache/<version>)"
    )
    ap.add_argument(
        "--no-music-swap",
        action="store_true",
        help="paper protocol: skip the second generation per segment on another song's music "
        "(music sensitivity is then not measured there)",
    )
    a = ap.parse_args(argv)
    evaluate(
        a.models,
        a.data,
        a.out,
        variants=tuple(a.variants.split(",")),
        protocols=tuple(a.protocols.split(",")),
        max_segments=a.max_segments,
        max_songs=a.max_songs,
        cache=a.cache,
        songs=set(a.songs.split(",")) if a.songs else None,
        song_variants=tuple(a.song_variants.split(",")) if a.song_variants else None,
        music_swap=not a.no_music_swap,
        log=lambda s: print(s, flush=True),
    )


if __name__ == "__main__":
    main()
