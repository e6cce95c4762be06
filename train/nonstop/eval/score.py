"""Scoring for the evaluation: the paper's 20-s segments, the per-set metric rows (FID, Dist, BeatAlign, delta pose
and translation, freezing), what a viewer sees (quality.py), and the bar targets for full."""

import math

import numpy as np

from nonstop.data.windows import recentre
from nonstop.eval import freezing as metrics
from nonstop.eval import quality
from nonstop.fk import fk
from nonstop.skeleton import NUM_JOINTS
from nonstop.spec import DIM, FPS, FREEZING_WINDOW, PAST, ROT

VARIANTS = ("baseline", "rb", "tb", "full")
# the rows of the paper's FACT (models/fact, the same variants of a regressing predictor): variant -> row name
FACT_ROWS = {"baseline": "fact", "rb": "fact_rb", "tb": "fact_tb", "full": "fact_full"}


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
    "still_pose",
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


def segment_starts(n_frames: int, seg: int = SEG, seed: int = SEED) -> list[int]:
    """Motion length -> first frames s of the non-overlapping segments [s, s+seg), s = seed + k*seg, that fit."""
    return [s for s in range(seed, n_frames - seg + 1, seg)]


def split_motion(m: np.ndarray):
    """(T,219) model-space frames -> rotmat (T,24,3,3) float64, trans (T,3) float64."""
    m = np.asarray(m, np.float64)
    return m[:, :ROT].reshape(-1, NUM_JOINTS, 3, 3), m[:, ROT:DIM]


def seed_frames(m: np.ndarray, s: int, seed: int = SEED) -> np.ndarray:
    """Ground truth (T,219), segment start s -> float32 (seed,219) frames [s-seed, s), trans x,z from 0 (world)."""
    return recentre(np.asarray(m[s - seed : s], np.float32))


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


def sounding_end(beats, n: int) -> int:
    """beat frames of a motion's music (its own clock), its length -> the frame one beat interval (the median) after
    its last beat, at most n: where the music has ended (n without two beats)."""
    b = np.asarray(beats, np.float64)
    if len(b) < 2:
        return n
    return int(min(n, np.ceil(b[-1] + np.median(np.diff(b)))))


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
    name: str,
    recs: list[dict],
    ref_k: np.ndarray,
    ref_g: np.ndarray,
    freeze: float | None,
    still: float | None = None,
    shift_seed: int = 0,
) -> dict:
    """One set of motion records + its frozen and still-pose shares (frozen_shares) -> a table row (every key of
    ROW_KEYS; None where undefined, never NaN)."""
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
        "still_pose": still,
    }


def freeze_flags(m: np.ndarray, th: dict) -> np.ndarray:
    """(T,219) -> per 60-frame window frozen flags under the manifest thresholds."""
    rot, trans = split_motion(m)
    dp, dt = metrics.window_deltas(rot, trans)
    return metrics.frozen_flags(dp, dt, th["pose_threshold"], th["trans_threshold"])


def frozen_shares(motions: list[np.ndarray], th: dict) -> tuple[float | None, float | None]:
    """[(T,219)] -> (freeze, still_pose) over all their 60-frame windows: the frozen fraction (both changes at or below
    their thresholds), and the fraction whose pose change alone is, so a body that holds still while its root slides
    counts; (None, None) with no window."""
    deltas = [metrics.window_deltas(*split_motion(m)) for m in motions]
    dp = np.concatenate([d[0] for d in deltas]) if deltas else np.zeros(0)
    dt = np.concatenate([d[1] for d in deltas]) if deltas else np.zeros(0)
    if not len(dp):
        return None, None
    frozen = metrics.frozen_flags(dp, dt, th["pose_threshold"], th["trans_threshold"])
    return float(frozen.mean()), float((dp <= th["pose_threshold"]).mean())


def freeze_rate(motions: list[np.ndarray], th: dict) -> float | None:
    """[(T,219)] -> fraction of all their windows that are frozen (None with no window)."""
    return frozen_shares(motions, th)[0]


def still_pose_rate(motions: list[np.ndarray], th: dict) -> float | None:
    """[(T,219)] -> fraction of their windows whose pose change alone is still (frozen_shares; None with no window)."""
    return frozen_shares(motions, th)[1]


def freeze_per_minute(motions: list[np.ndarray], th: dict, ends=None) -> list[float]:
    """[(T,219)] [, per motion the frame where its music ends (sounding_end)] -> frozen
    fraction per song minute (the minute's freezing windows, of every song that reaches it). A window that starts
    after its music has ended is left out: a dance that holds its last pose when the song stops has not frozen."""
    flags = [freeze_flags(m, th) for m in motions]
    if ends is not None:
        flags = [f[: int(np.ceil(e / FREEZING_WINDOW))] for f, e in zip(flags, ends, strict=True)]
    n = max((len(f) for f in flags), default=0)
    per = 60 * FPS // FREEZING_WINDOW  # freezing windows per minute
    out = []
    for m in range(math.ceil(n / per)):
        sel = np.concatenate([f[per * m : per * (m + 1)] for f in flags])
        out.append(float(sel.mean()))
    return out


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
    # the gt row is the FID reference itself (held-out truth, FID 0): the floor is real dance that is not the
    # reference, the training truth (gt_train), where the entry has it
    gr = rows.get("gt_train", g)
    ref = "gt_train" if "gt_train" in rows else "gt"
    add(f"FID_k <= 3 x {ref}", f.get("fid_k"), scale(gr.get("fid_k"), 3.0), lambda: f["fid_k"] <= 3 * gr["fid_k"])
    add("FID_k below baseline", f.get("fid_k"), b.get("fid_k"), lambda: f["fid_k"] < b["fid_k"])
    return out


def protocol_entry(protocol: str, count: int, rows: list[dict], **extra) -> dict:
    """-> one eval.json object {"protocol", "count", "rows", ...extra}, checked against the schema."""
    if protocol not in ("paper", "song"):
        raise ValueError(f"protocol must be 'paper' or 'song', got {protocol!r}")
    for r in rows:
        missing = [k for k in ("name",) + ROW_KEYS if k not in r]
        if missing:
            raise ValueError(f"row {r.get('name')!r} lacks {missing}")
    return {"protocol": protocol, "count": int(count), "rows": rows, **extra}


# ---------------------------------------------------------------- in time with the music (quality.py's timing measures)


def _med(xs):
    xs = [x for x in xs if x is not None]
    return float(np.median(xs)) if xs else None


def _worst(xs):
    # the value of largest magnitude (signed), None without any
    xs = [x for x in xs if x is not None]
    return float(max(xs, key=abs)) if xs else None


PLV_KEYS = ("beat_plv", "beat_plv_control", "beat_plv_chance")  # beat locking: the dance's, its control's, chance
TIMING_POOL = {  # a timing row's columns pooled from its songs' figures, each with how it pools them
    "period_s": _med,
    "period_strength": _med,
    "period_error_pct": _worst,
    "strength_ratio": _med,
    "tempo_ratio": _mean,
    "tempo_error_pct": _worst,
    "take_agreement": _mean,
    "other_song_agreement": _mean,
    **dict.fromkeys(PLV_KEYS, _mean),
}
TIMING_KEYS = (*TIMING_POOL, "beat_lock_ratio", "music_share")  # every column of a timing row, in order


def timing_song(
    name: str,
    x1,
    beats,
    gt=None,
    slow=None,
    fast=None,
    take=None,
    other=None,
    span: int | None = None,
    bar_s: float | None = None,
) -> dict:
    """One song's dances (T,219) at 1.0x take 0 (x1; its song's beat frames on its clock) [, the truth's timing_song
    on the same song, the dance at 0.85x and 1.15x (each one motion or a list of takes, pooled), take 7, another song's dance from the same start, the song's bar
    in s (its tracked grid)] -> per-song figures (None where a piece is missing). take/other are compared with x1 over [10 s, span frames)."""
    sig = quality.speed_signal(fk(*split_motion(x1)))
    period, strength = quality.speed_period(sig)
    lock = quality.beat_locking(sig, beats)
    out = {
        "song": name,
        "period_s": period,
        "period_strength": strength,
        "beat_plv": lock["plv"],
        "beat_plv_control": lock["plv_control"],
        "beat_plv_chance": lock["plv_chance"],
        "kinematic_beats": lock["beats"],
        "song_bar_s": bar_s,
    }
    if gt is not None:
        gp, gs = gt.get("period_s"), gt.get("period_strength")
        out["gt_period_s"], out["gt_period_strength"] = gp, gs
        out["period_error_pct"] = None if period is None or not gp else 100.0 * (period / gp - 1.0)
        out["strength_ratio"] = None if strength is None or not gs or gs <= 0 else strength / gs
    if slow is not None and fast is not None:
        takes = lambda x: [quality.speed_signal(fk(*split_motion(y))) for y in (x if isinstance(x, list) else [x])]
        ps, pf = quality.tempo_periods(takes(slow), takes(fast))
        t = quality.tempo_following(ps, pf)
        out |= {"period_slow_s": ps, "period_fast_s": pf, "tempo_ratio": t["ratio"], "tempo_error_pct": t["error_pct"]}
    cut = lambda s: s[:span] if span else s
    for key, y in (("take_agreement", take), ("other_song_agreement", other)):
        if y is not None:
            out[key] = quality.timing_agreement(cut(sig), cut(quality.speed_signal(fk(*split_motion(y)))))
    return out


def timing_row(name: str, songs: list[dict], share: float | None = None) -> dict:
    """Per-song timing_song dicts of one variant (or gt) + its music share -> a timing row (every TIMING_KEYS key):
    period_s / period_strength / strength_ratio: medians over songs; period_error_pct / tempo_error_pct: the worst
    song's (signed); tempo_ratio, agreements, phase locking: means (TIMING_POOL); beat_lock_ratio = quality.lock_ratio
    of the means (plv over the larger of its control and chance level)."""
    row = {"name": name, **{k: pool([s.get(k) for s in songs]) for k, pool in TIMING_POOL.items()}}
    row["beat_lock_ratio"] = quality.lock_ratio(*(row[k] for k in PLV_KEYS))
    row["music_share"] = share
    return row


def timing_targets(rows: list[dict], songs: dict, variant: str = TARGET_VARIANT) -> list[dict]:
    """Timing rows + {name: [timing_song]} -> the music-timing bars for `variant` ({target, value, bound, pass};
    pass None where a number is missing). Per-song bars count every song with a figure; a song without one fails."""
    r = next((x for x in rows if x["name"] == variant), {})
    per = songs.get(variant, [])
    out = []

    def every(target, key, ok, bound, worst):
        vals = [s.get(key) for s in per]
        known = [v for v in vals if v is not None]
        value = worst(known) if known else None
        passed = None if not known else bool(len(known) == len(vals) and all(ok(v) for v in known))
        out.append({"target": target, "value": value, "bound": bound, "pass": passed})

    every(
        f"tempo ratio within +-8% of {quality.TEMPO_FAST / quality.TEMPO_SLOW:.3f} on every test song (worst %)",
        "tempo_error_pct",
        lambda v: abs(v) <= 8.0,
        [-8.0, 8.0],
        lambda v: max(v, key=abs),
    )
    every(
        "period at 1.0x within +-5% of the truth's on every test song (worst %)",
        "period_error_pct",
        lambda v: abs(v) <= 5.0,
        [-5.0, 5.0],
        lambda v: max(v, key=abs),
    )
    every(
        "periodicity strength >= 0.7 x the truth's on every test song (lowest)",
        "strength_ratio",
        lambda v: v >= 0.7,
        0.7,
        min,
    )
    ta = r.get("take_agreement")
    out.append(
        {
            "target": "timing agreement of takes 0 and 7 >= 0.3 (mean)",
            "value": ta,
            "bound": 0.3,
            "pass": None if ta is None else ta >= 0.3,
        }
    )
    lr = r.get("beat_lock_ratio")
    out.append(
        {
            "target": f"beat phase-locking >= 2 x its {quality.CONTROL_SPACING}x-spaced control and its chance level",
            "value": lr,
            "bound": 2.0,
            "pass": None if lr is None else lr >= 2.0,
        }
    )
    return out
