"""Dance in beat time: motion cut into units that start and end on beats, laid on a song's beat grid.

    units = cut_units(seqs, annotations)          # one unit per choreographic action unit (CAU) of the training dances
    w, f0 = warp(unit, grid_frames[b : b + unit.beats + 1])   # the unit at the song's beats, from frame f0
    new = attach(plan, w[r:], w[r - 2 : r])                    # r = len(plan) - f0: continues the plan

A Tang 2018 dance is CAUs laid end to end along its song's beats (../shared/data/choreonet_annotations): dance d
tiles its annotated span with CAUs of `durations[i]` beats, so with the span's mean beat period p (seconds) CAU i
starts at motion frame round(60 p B_i), B_i = sum(durations[:i]). Each unit keeps one frame of context before its
first beat (its entry pose and velocity) and one after its last. A unit is stored facing +z with its root's floor
position at 0 on its context frame.

Warping is piecewise linear in beat time: an output frame at song-beat coordinate b + beta (beta in [0, L)) plays the
unit's frame 1 + beta * period (the unit's own frames per beat), interpolated between its two neighbours (rotations
re-orthonormalised by the loop). A unit on a song at 128 BPM is danced at 128 BPM whatever its training tempo.
"""

import json
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from nonstop.fk import fk
from nonstop.skeleton import NUM_JOINTS
from nonstop.spec import DIM, ECHO_BINS, FPS, GENRES, METER, ROT  # GENRES, METER: spec/genres.json

MUSIC_FPS = 25  # the annotations' start_pos / end_pos are 25-fps music frames


@dataclass
class Unit:
    tag: str  # CAU tag, e.g. "W-3-1" (the mocap clip it was cut from)
    genre: str
    source: str  # sequence name it was cut from
    beats: int  # length in beats
    bar: int  # bar position of its first beat (0 = downbeat)
    period: float  # its own frames per beat
    frames: np.ndarray  # (n + 2, 219): context frame, the unit's n frames, one frame after; facing +z, floor xz 0
    start: int = 0  # the source frame of its first beat


# ---------------------------------------------------------------------------------------------------------------
# 1. the annotated beat grid of a dance


def load_annotations(shared: str | Path) -> dict:
    """../shared/data -> {dance name: {tags, beats (per CAU), start_s, period_s, genre, meter}}."""
    out = {}
    for g in "CRTW":
        path = Path(shared) / "choreonet_annotations" / "choreography" / f"{g}.json"
        for d in json.loads(path.read_text()):
            total = float(sum(d["durations"]))
            span = (d["end_pos"] - d["start_pos"]) / MUSIC_FPS
            genre = GENRES[d["dance_type"]]
            out[d["name"]] = {
                "tags": list(d["movements"]),
                "beats": [int(b) for b in d["durations"]],
                "start_s": d["start_pos"] / MUSIC_FPS,
                "period_s": span / total,
                "genre": genre,
                "meter": METER[genre],
            }
    return out


def cau_frames(ann: dict) -> np.ndarray:
    """annotation -> (n_cau + 1,) motion frames (float, 60 fps from motion frame 0) of the CAU boundaries."""
    b = np.concatenate([[0], np.cumsum(ann["beats"])])
    return b * ann["period_s"] * FPS


# ---------------------------------------------------------------------------------------------------------------
# 2. cutting units


def yaw_turn(R0: np.ndarray) -> np.ndarray:
    """root rotation (3,3) -> the turn about y (3,3) that takes +z to the root's facing (model.facing in numpy)."""
    f = R0[[0, 2], 2]
    s, c = f / max(np.linalg.norm(f), 1e-6)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]], dtype=np.float64)


def normalise_facing(x: np.ndarray, ref: int = 0) -> np.ndarray:
    """(n,219) world frames -> the same turned about y so frame `ref` faces +z, its root floor position at 0."""
    Y = yaw_turn(x[ref, :9].reshape(3, 3)).T
    out = x.astype(np.float64).copy()
    R = out[:, :9].reshape(-1, 3, 3)
    out[:, :9] = (Y @ R).reshape(-1, 9)
    t = out[:, ROT:].copy()
    t[:, [0, 2]] -= t[ref, [0, 2]]
    out[:, ROT:] = t @ Y.T
    return out.astype(np.float32)


def dancing(tag: str) -> bool:
    """CAU tag -> False for START, HOLD and the opening and closing poses of a dance (tags <G>-0-<n>: standing)."""
    return tag not in ("START", "HOLD") and "-0-" not in tag


def cut_units(motion: np.ndarray, ann: dict, name: str, ranges=None, min_beats: int = 2, offset=None) -> list[Unit]:
    """(T,219) world motion of an annotated dance -> its units; with `ranges` [(start, end)] only units that lie
    wholly inside one range (a training range of train/split.json); `offset` (frame -> frames, boundary_offsets)
    moves each boundary onto the motion. Tags that are not dancing (START, HOLD, the opening and closing poses) and
    units under min_beats are dropped."""
    cut = cau_frames(ann)
    if offset is not None:
        cut = cut + offset(cut)
    B = np.concatenate([[0], np.cumsum(ann["beats"])])
    units = []
    for i, tag in enumerate(ann["tags"]):
        a, b = int(np.floor(cut[i])), int(np.ceil(cut[i + 1]))
        if not dancing(tag) or ann["beats"][i] < min_beats or a < 1 or b + 1 >= len(motion):
            continue
        if ranges is not None and not any(s <= a - 1 and b + 1 < e for s, e in ranges):
            continue
        lo = int(round(cut[i]))
        hi = int(round(cut[i + 1]))
        x = normalise_facing(motion[lo - 1 : hi + 2], ref=0)
        units.append(
            Unit(
                tag,
                ann["genre"],
                name,
                int(ann["beats"][i]),
                int(B[i] % ann["meter"]),
                float((hi - lo) / ann["beats"][i]),
                x,
                lo,
            )
        )
    return units


# ---------------------------------------------------------------------------------------------------------------
# 3. warping a unit onto the song's beats


def warp(unit: Unit, grid: np.ndarray) -> tuple[np.ndarray, int]:
    """unit + the song's frames of its beats (L + 1 floats, g_0 < ... < g_L) -> (the unit at every integer song
    frame f in [ceil(g_0) - 2, ceil(g_L)), that first frame f0). Frame f at beat coordinate beta (piecewise linear
    in the grid; before g_0 extended by the first interval) plays the unit's frame 1 + beta * period, interpolated
    linearly between its neighbours and clamped to the stored frames (the loop orthonormalises the rotations); the
    two frames before g_0 are the unit's entry."""
    f0, f1 = int(np.ceil(grid[0] - 1e-9)) - 2, int(np.ceil(grid[-1] - 1e-9))
    f = np.arange(f0, f1, dtype=np.float64)
    beta = np.interp(f, grid, np.arange(len(grid), dtype=np.float64))
    early = f < grid[0]
    beta[early] = (f[early] - grid[0]) / (grid[1] - grid[0])
    s = np.clip(1.0 + beta * unit.period, 0.0, len(unit.frames) - 1.000001)
    i = np.floor(s).astype(int)
    a = (s - i)[:, None]
    x = unit.frames.astype(np.float64)
    return ((1 - a) * x[i] + a * x[i + 1]).astype(np.float32), f0


# ---------------------------------------------------------------------------------------------------------------
# 4. attaching a warped unit to the plan


def blend_curve(n: int, frames: float) -> np.ndarray:
    """-> (n,2): weights of a pose offset and a velocity offset over n frames k = 1..n in a critically damped blend
    at rate 1/frames: x(k) = (x0 (1 + k/f) + v0 k) exp(-k/f), so x(0) = x0, x'(0) = v0 (model.blend_weights is its
    first FUTURE rows)."""
    k = np.arange(1, n + 1, dtype=np.float64)
    e = np.exp(-k / frames)
    return np.stack([(1 + k / frames) * e, k * e], axis=1)


def attach(plan: np.ndarray, warped: np.ndarray, entry: np.ndarray, blend: float = 8.0, trans_blend: float = 16.0):
    """plan (T,219) world frames (at least 2) + a warped unit's frames (m,219) and the two frames before them
    (entry (2,219), the unit's own) -> (m,219) world frames that continue the plan: the unit turned about y so its
    entry faces as the plan's last frame, its floor travel from the entry added to the plan's last root position,
    and a critically damped offset from the plan's last pose and velocity to the entry's, gone within about `blend`
    frames (the root's floor step within about `trans_blend`)."""
    last, prev = plan[-1].astype(np.float64), plan[-2].astype(np.float64)
    Y = yaw_turn(last[:9].reshape(3, 3)) @ yaw_turn(entry[1, :9].reshape(3, 3)).T

    def turned(x):  # (n,219) -> root rotation turned by Y, floor position relative to the entry's, turned by Y
        y = x.astype(np.float64).copy()
        y[:, :9] = (Y @ y[:, :9].reshape(-1, 3, 3)).reshape(-1, 9)
        t = y[:, ROT:].copy()
        t[:, [0, 2]] -= entry[1, [ROT, ROT + 2]]
        y[:, ROT:] = t @ Y.T
        y[:, ROT + 1] = x[:, ROT + 1]
        return y

    w, e = turned(warped), turned(entry)
    x0 = last[:ROT] - e[1, :ROT]
    v0 = (last[:ROT] - prev[:ROT]) - (e[1, :ROT] - e[0, :ROT])
    c = blend_curve(len(w), blend)
    w[:, :ROT] += c[:, :1] * x0 + c[:, 1:] * v0
    tv0 = (last[[ROT, ROT + 2]] - prev[[ROT, ROT + 2]]) - w[0, [ROT, ROT + 2]]
    ct = blend_curve(len(w), trans_blend)[:, 1:]
    w[:, [ROT, ROT + 2]] += last[[ROT, ROT + 2]] + ct * tv0
    return w.astype(np.float32)


# ---------------------------------------------------------------------------------------------------------------
# 5. the unit library file (models/units.bin + its manifest entry)


def table_row(u: Unit, offset: int) -> dict:
    """unit, where its frames start in the packed file -> its row of the unit table."""
    return {
        "tag": u.tag,
        "genre": u.genre,
        "source": u.source,
        "beats": u.beats,
        "bar": u.bar,
        "period": round(u.period, 6),
        "offset": offset,
        "frames": len(u.frames),
    }


def pack(units: list[Unit]) -> tuple[np.ndarray, list[dict]]:
    """units -> (all frames (sum n_i + 2, 219) float32, one entry each: tag, genre, beats, bar, period, offset, frames)."""
    rows, table, off = [], [], 0
    for u in units:
        rows.append(u.frames)
        table.append(table_row(u, off))
        off += len(u.frames)
    return np.concatenate(rows).astype(np.float32).reshape(-1, DIM), table


# ---------------------------------------------------------------------------------------------------------------
# 6. the annotated boundaries, checked against the motion


def body_frames(motion: np.ndarray) -> np.ndarray:
    """(T,219) -> (T,24,3) FK joints relative to the pelvis, each frame turned about y to face +z (the pose alone)."""
    p = fk(motion[:, :ROT].reshape(-1, NUM_JOINTS, 3, 3), motion[:, ROT:])
    p = p - p[:, :1]
    R0 = motion[:, :9].reshape(-1, 3, 3)
    a = np.arctan2(R0[:, 0, 2], R0[:, 2, 2])
    c, s = np.cos(a)[:, None], np.sin(a)[:, None]
    x, z = p[..., 0] * c - p[..., 2] * s, p[..., 0] * s + p[..., 2] * c
    return np.stack([x, p[..., 1], z], -1)


def boundary_offsets(
    motions: dict, anns: dict, knot: int = 600, reach: int = 45, length: int = 60, match_cm: float = 3.0
) -> tuple[dict, dict]:
    """{name: (T,219) motion}, annotations -> ({name: function frame -> offset in frames}, report).

    The annotated grid is uniform per dance, but the dancers' timing drifts against it. Every CAU tag is one mocap
    clip, so its occurrences are the same motion: each occurrence's first `length` frames are matched against the
    tag's first occurrence over shifts of up to `reach` frames (kept where the best match is within `match_cm`).
    Each dance's offset is piecewise linear in time (knots every `knot` frames); least squares fits every matched
    shift (offset of the occurrence minus offset of the reference = the shift), with a light smoothness term and the
    mean offset held at 0. Cutting at frame + offset(frame) puts every occurrence of a clip at the same motion."""
    names = sorted(n for n in motions if n in anns)
    body = {n: body_frames(motions[n]) for n in names}
    occ = {}
    for n in names:
        cut = cau_frames(anns[n])
        for i, tag in enumerate(anns[n]["tags"]):
            if tag not in ("START", "HOLD"):
                occ.setdefault(tag, []).append((n, float(cut[i])))
    pairs = []
    for lst in occ.values():
        n0, a0 = lst[0]
        ref = body[n0][int(round(a0)) : int(round(a0)) + length]
        if len(ref) < length:
            continue
        for n, a in lst[1:]:
            best = (np.inf, 0)
            for s in range(-reach, reach + 1):
                st = int(round(a)) + s
                if st < 0 or st + length > len(body[n]):
                    continue
                d = float(np.linalg.norm(body[n][st : st + length] - ref, axis=-1).mean() * 100)
                if d < best[0]:
                    best = (d, s)
            if best[0] < match_cm:
                pairs.append((n, a, n0, a0, best[1], best[0]))
    knots = {n: np.arange(0, len(motions[n]) + knot, knot, dtype=np.float64) for n in names}
    col, c = {}, 0
    for n in names:
        col[n] = c
        c += len(knots[n])

    def row(n, t):
        r = np.zeros(c)
        k = knots[n]
        j = min(int(t // knot), len(k) - 2)
        w = (t - k[j]) / knot
        r[col[n] + j], r[col[n] + j + 1] = 1 - w, w
        return r

    A, y = [], []
    for n, a, n0, a0, s, _ in pairs:
        A.append(row(n, a) - row(n0, a0))
        y.append(s)
    for n in names:  # smoothness
        for j in range(len(knots[n]) - 1):
            r = np.zeros(c)
            r[col[n] + j], r[col[n] + j + 1] = 0.3, -0.3
            A.append(r)
            y.append(0.0)
    A.append(np.ones(c) / c * 10)
    y.append(0.0)
    sol = np.linalg.lstsq(np.array(A), np.array(y), rcond=None)[0] if pairs else np.zeros(c)
    resid = [abs(float((row(n, a) - row(n0, a0)) @ sol) - s) for n, a, n0, a0, s, _ in pairs]
    offsets = {n: (lambda t, n=n: np.interp(t, knots[n], sol[col[n] : col[n] + len(knots[n])])) for n in names}
    report = {
        "pairs": len(pairs),
        "median_shift_frames": float(np.median([abs(p[4]) for p in pairs])) if pairs else 0,
        "median_residual_frames": float(np.median(resid)) if resid else 0,
        "median_match_cm": float(np.median([p[5] for p in pairs])) if pairs else 0,
    }
    return offsets, report


# ---------------------------------------------------------------------------------------------------------------
# 7. every unit's beats at one phase of its motion


def step_speeds(x: np.ndarray) -> np.ndarray:
    """(m, 219) world frames -> (m - 1,) the mean joint speed of each frame step (FK world joints, m per frame)."""
    x = np.asarray(x, np.float64)
    p = fk(x[:, :ROT].reshape(-1, NUM_JOINTS, 3, 3), x[:, ROT:DIM])
    return np.linalg.norm(np.diff(p, axis=0), axis=-1).mean(-1)


def unit_speed(u: Unit) -> np.ndarray:
    """unit -> (n - 1,) its mean joint speed per frame step (FK world joints) over its own frames."""
    return step_speeds(u.frames[1:-1])


def echo_profile(speed: np.ndarray, per_beat: float, beats: int) -> np.ndarray:
    """(m,) speeds of the frame steps into frames 0..m-1 of a span that starts on a beat, its frames per beat, its
    beats n -> (n * ECHO_BINS,) the mean speed in each bin of 1 / ECHO_BINS beat (0 where a bin holds no step),
    zero-mean and unit-norm (zeros for a flat profile): the rhythm the bar echo compares (spec/motion.json "echo")."""
    n = beats * ECHO_BINS
    k = np.minimum(np.floor(np.arange(len(speed)) / per_beat * ECHO_BINS).astype(int), n)
    sums = np.bincount(k, weights=speed, minlength=n + 1)[:n]
    counts = np.bincount(k, minlength=n + 1)[:n]
    prof = np.where(counts > 0, sums / np.maximum(counts, 1), 0.0)
    prof = prof - prof.mean()
    norm = float(np.linalg.norm(prof))
    return prof / norm if norm > 1e-12 else np.zeros(n)


def unit_echo(u: Unit, meter: int) -> np.ndarray:
    """unit + its genre's bar -> its echo profile over its first min(beats, meter) beats (the steps into its frames
    from its first beat on: its context frame, then its own frames)."""
    n = min(u.beats, meter)
    m = int(np.floor(n * u.period + 0.5))
    return echo_profile(step_speeds(u.frames[: m + 1]), u.period, n)


def speed_pulse(u: Unit, cycle: int = 1) -> complex:
    """unit -> the component of its mean joint speed at one cycle per `cycle` beats (1: the beat, the meter: the
    bar), in the song's count as the unit would sit there (its first beat at bar position u.bar). Minus its angle
    over 2 pi is where in the cycle the speed peaks; its magnitude how strongly it pulses, over its mean change."""
    sp = unit_speed(u)
    sp = sp - sp.mean()
    t = (np.arange(len(sp)) + 0.5) / u.period + u.bar
    return complex((sp * np.exp(-2j * np.pi * t / cycle)).mean() / (np.abs(sp).mean() + 1e-9))


def bar_labels(units: list[Unit], meter: int) -> tuple[list[Unit], dict]:
    """one genre's units -> (the same with each 4/4 unit's bar position set to 0 or 2, whichever puts its bar-rate
    speed pulse nearer the genre's (the annotation's counting of half bars is ambiguous; lengths are whole half bars,
    so a unit keeps starting where it can), report of the bar pulse's consistency before and after). Waltz units keep
    the annotation's."""
    if meter != 4:
        return units, {}
    z0 = np.array([speed_pulse(replace(u, bar=0), 4) for u in units])
    unit = z0 / np.maximum(np.abs(z0), 1e-9)
    flip = np.zeros(len(units), bool)
    for _ in range(5):  # shifting a unit by 2 beats turns its 4-beat pulse by pi
        ref = np.where(flip, -unit, unit).sum()
        flip = np.real(unit * np.conj(ref)) < 0
    out = [replace(u, bar=2 if f else 0) for u, f in zip(units, flip, strict=True)]
    before = float(np.abs(np.mean([z / max(abs(z), 1e-9) for z in [speed_pulse(u, 4) for u in units]])))
    after = float(np.abs(np.mean(np.where(flip, -unit, unit))))
    return out, {
        "bar_consistency_before": round(before, 3),
        "bar_consistency_after": round(after, 3),
        "bar_2": int(flip.sum()),
    }


def align_phases(units: list[Unit], motions: dict) -> tuple[list[Unit], dict]:
    """units + {source name: (T,219) motion} -> (the units re-cut so that each one's beat-rate speed pulse has its
    genre's mean phase: the cut moves by under half a beat, the length in beats stays; report of each genre's phase
    consistency (mean resultant length of the unit phases) before and after)."""
    out, report = [], {}
    for g in sorted({u.genre for u in units}):
        us = [u for u in units if u.genre == g]
        z = np.array([speed_pulse(u) for u in us])
        ref = np.angle((z).sum())
        before = float(np.abs(np.mean(z / np.maximum(np.abs(z), 1e-9))))
        new = []
        for u, zu in zip(us, z, strict=True):
            # the pulse peaks at -angle / 2 pi of a beat: a peak late by d (radians) against the genre's moves the cut
            # d / 2 pi beats later
            d = (ref - np.angle(zu) + np.pi) % (2 * np.pi) - np.pi
            m = motions[u.source]
            n = int(round(u.period * u.beats))
            lo = int(round(u.start + d / (2 * np.pi) * u.period))
            if lo < 1 or lo + n + 2 > len(m):
                new.append(u)
                continue
            new.append(replace(u, period=n / u.beats, frames=normalise_facing(m[lo - 1 : lo + n + 2], ref=0), start=lo))
        new, bars = bar_labels(new, METER.get(g, 4))
        z2 = np.array([speed_pulse(u) for u in new])
        report[g] = {
            **bars,
            "units": len(us),
            "consistency_before": round(before, 3),
            "consistency_after": round(float(np.abs(np.mean(z2 / np.maximum(np.abs(z2), 1e-9)))), 3),
        }
        out += new
    return out, report
