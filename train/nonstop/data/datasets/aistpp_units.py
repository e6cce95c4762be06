"""AIST++ motion cut into beat-time units on its fitted grids, and the check that matters: a dance composed of them.

    units = cut(motion, grid, name, genre)            # 8-counts from each fitted downbeat (aistpp_grid)
    r = compose_check(units, control, bpm, rng)      # units on a steady song grid: do the dance's stops hit its beats?

A unit starts on a fitted downbeat and lasts COUNT beats (an 8-count), or a bar where less is left. It is moved onto
its own stops where they agree (SETTLE) and kept only where they then agree at AGREE; consecutive units share at
most half a beat. Each unit keeps one frame of context before its first beat and one after its last
(beat.units.Unit), faces +z, and knows its genre, its beats, its bar position (0: it starts on "one") and its own
tempo (period: frames a beat). It plays only within spec/motion.json "warp" of its own tempo, at the song's beat
level that fits (beat_level).

compose_check lays units of one genre end to end on a steady grid at the song's BPM (beat.units.warp and attach),
scores the composed dance's kinematic beats against the grid and its half beats (eval.quality.beat_locking: phase
locking, its 1.15x-spacing control and chance), and does the same with units cut at a random phase (a cut deaf to
the dance's phase). The first must beat the second for the phase fit to mean anything. It also scores the dance's
replays, foot skating and distinct units a minute.
"""

import numpy as np

from nonstop.beat.units import Unit, attach, normalise_facing, warp
from nonstop.data.datasets.aistpp_grid import period_frames
from nonstop.eval.quality import beat_locking, kinematic_beats, lock_ratio, speed_signal
from nonstop.eval.viewer.feet import skating
from nonstop.eval.viewer.replay import RADIUS_CM, replays
from nonstop.eval.viewer.replay import windows as replay_windows
from nonstop.fk import fk
from nonstop.skeleton import NUM_JOINTS
from nonstop.spec import AISTPP_METER, FPS, ROT, WARP_FASTEST, WARP_SLOWEST  # spec/motion.json "warp"

COUNT = 8  # beats a unit: an 8-count
SETTLE = 0.3  # a unit moves onto its own kinematic beats' mean phase where they agree at least this much
AGREE = 0.4  # and is kept where they agree at least this much there (its stops read on the beat)


def own_phase(kb: np.ndarray, lo: float, per: float, beats: int) -> tuple[float, float, int]:
    """a sequence's kinematic beats (eval.quality.kinematic_beats of its speed signal), a unit's first beat frame,
    period, beats -> (circular mean phase of the unit's kinematic beats relative to its beats, in beats, their
    resultant length, how many). Where they agree better at the half beat (a bounce that stops twice a beat) the phase
    is the half-beat one, in (-0.25, 0.25]."""
    kb = kb[(kb >= lo - per / 2) & (kb < lo + (beats - 0.5) * per)]
    if len(kb) < 2:
        return 0.0, 0.0, len(kb)
    z1, z2 = (np.exp(2j * np.pi * k * (kb - lo) / per).mean() for k in (1, 2))
    if abs(z2) > abs(z1):
        return float(np.angle(z2) / (4 * np.pi)), float(abs(z2)), len(kb)
    return float(np.angle(z1) / (2 * np.pi)), float(abs(z1)), len(kb)


def cut(
    motion: np.ndarray,
    grid: dict,
    name: str,
    genre: str,
    jitter: float = 0.0,
    settle: float = SETTLE,
    ranges: list | None = None,
    agree: float = AGREE,
) -> list[Unit]:
    """(T, 219) world motion + its grid (aistpp_grid: period_s, bar0_s) -> its units, in order; `jitter` moves the
    downbeat by that many beats (the control); settle > 0 moves each unit by its own kinematic beats' mean phase
    (own_phase) where they agree at least that much (resultant length): the genre's template places the beat, the
    unit's own stops refine it; consecutive units then overlap or part by at most half a beat. With `ranges` (the
    frames aistpp_cut keeps) only units whose frames lie wholly inside one range are kept; with agree > 0 only units
    whose own kinematic beats agree at least that much once settled (own_phase's resultant): a unit whose stops do
    not read on the beat makes a dance that does not either."""
    per = grid["period_s"] * FPS
    kb = kinematic_beats(speed_signal(positions(motion))) if settle or agree else None
    d = grid["bar0_s"] * FPS + jitter * per
    bar = AISTPP_METER * per
    d -= np.floor(d / bar) * bar  # the first downbeat at or after frame 0
    while d < 1:
        d += bar
    units, beat = [], 0
    while True:
        left = (len(motion) - 3 - d) / per  # beats that fit with a frame of context after
        beats = COUNT if left >= COUNT else AISTPP_METER if left >= AISTPP_METER else 0
        if not beats:
            return units
        at = d
        if settle:
            mu, R, _ = own_phase(kb, d, per, beats)
            if R >= settle and 1 <= d + mu * per and d + (mu + beats) * per < len(motion) - 2:
                at = d + mu * per
        lo, hi = int(round(at)), int(round(at + beats * per))
        inside = ranges is None or any(a <= lo - 1 and hi + 2 <= b for a, b in ranges)
        if not inside or (agree and own_phase(kb, lo, (hi - lo) / beats, beats)[1] < agree):
            d, beat = d + beats * per, beat + beats
            continue
        units.append(
            Unit(
                tag=f"{name}@{beat}",
                genre=genre,
                source=name,
                beats=beats,
                bar=0,
                period=float((hi - lo) / beats),
                frames=normalise_facing(motion[lo - 1 : hi + 2], ref=0),
                start=lo,
            )
        )
        d, beat = d + beats * per, beat + beats


def unit_bpm(u: Unit) -> float:
    """-> the unit's own tempo (BPM)."""
    return 60.0 * FPS / u.period


def beat_level(song_bpm: float, bpm: float) -> float | None:
    """song tempo, a unit's own tempo -> the song's beat level k in (1/2, 1, 2) the unit dances at (spec/motion.json
    "warp": song_bpm k / bpm within [slowest, fastest], the nearest 1 in log), None where no level fits."""
    fits = [k for k in (0.5, 1.0, 2.0) if WARP_SLOWEST <= song_bpm * k / bpm <= WARP_FASTEST]
    return min(fits, key=lambda k: abs(np.log(song_bpm * k / bpm))) if fits else None


def level_grid(grid: np.ndarray, k: float) -> np.ndarray:
    """song beat frames -> the beats at level k: every other beat (1/2), the beats (1), the beats and half beats (2)."""
    if k == 1.0:
        return grid
    if k == 0.5:
        return grid[::2]
    return np.sort(np.concatenate([grid, (grid[1:] + grid[:-1]) / 2]))


def at_tempo(u: Unit, bpm: float = 120.0) -> np.ndarray:
    """-> (T, 219) the unit's frames from its first beat to its last, warped to `bpm` (for comparing moves danced at
    different tempos)."""
    w, _ = warp(u, 2 + np.arange(u.beats + 1) * period_frames(bpm))
    return w[2:]


def distinct(units: list[Unit], radius_cm: float = RADIUS_CM) -> list[Unit]:
    """units -> those that are not a replay of one kept before them: a unit is dropped where over half of its
    windows (eval.viewer.replay.windows, every unit at one tempo) lie within radius_cm of a kept unit's. A basic
    dance repeats its 8-count, and a choreography is danced at several tempos and by several dancers."""
    kept, bank = [], []
    for u in units:
        m = at_tempo(u)
        X, _ = replay_windows(m[:, :ROT].reshape(-1, NUM_JOINTS, 3, 3), m[:, ROT:])
        if not len(X):
            continue
        if bank:
            B = np.concatenate(bank)
            d2 = (X**2).sum(1)[:, None] + (B**2).sum(1)[None] - 2.0 * X @ B.T
            near = d2.min(1) / (X.shape[1] // 3) < radius_cm**2
            if near.mean() > 0.5:
                continue
        kept.append(u)
        bank.append(X.astype(np.float64))
    return kept


def song_grid(bpm: float, beats: int, start: float = 30.0) -> np.ndarray:
    """-> the frames of `beats` + 1 steady beats at bpm from frame `start`."""
    return start + np.arange(beats + 1) * period_frames(bpm)


def compose(
    units: list[Unit], grid: np.ndarray, rng: np.random.Generator, song_bpm: float | None = None, **blends
) -> tuple[np.ndarray, list[int], list[str]]:
    """units, song beat frames (and its tempo: then each unit dances at its beat_level, and those that fit no level
    are left out) -> ((T, 219) world motion: random units (never the same twice running) laid on the grid end to end,
    from the first unit's entry; the frames where a unit joins; the units' tags in order). A unit is not drawn again before every unit that fits
    has been (nor twice running). blends: beat.units.attach's blend and trans_blend (frames), where not its own."""
    levels = {id(u): 1.0 if song_bpm is None else beat_level(song_bpm, unit_bpm(u)) for u in units}
    units = [u for u in units if levels[id(u)] is not None]
    if not units:
        raise ValueError(f"no unit plays at {song_bpm} BPM (spec/motion.json warp)")

    def span(u, b):  # song beats the unit takes from song beat b, and its beats' frames (None: not whole)
        k = levels[id(u)]
        n = u.beats / k
        if n != int(n) or b + n > len(grid) - 1:
            return None, None
        g = level_grid(grid[b : b + int(n) + 1], k)
        return int(n), g

    plan, seams, b, last, used, tags = None, [], 0, None, set(), []
    while True:
        fit = [u for u in units if u is not last and span(u, b)[0] is not None]
        if not fit:
            break
        pick = [u for u in fit if id(u) not in used]  # each unit once before any again
        if not pick:
            used.clear()
            pick = fit
        u = pick[int(rng.integers(len(pick)))]
        n, g = span(u, b)
        w, g0 = warp(u, g)
        if plan is None:
            plan, f0 = w, g0
        else:
            r = len(plan) + f0 - g0  # the warped frame that continues the plan
            seams.append(len(plan))
            plan = np.concatenate([plan, attach(plan, w[r:], w[r - 2 : r], **blends)])
        b, last = b + n, u
        used.add(id(u))
        tags.append(u.tag)
    if plan is None:
        raise ValueError("no unit fits the song's grid")
    return plan, seams, tags


def positions(motion: np.ndarray) -> np.ndarray:
    """(T, 219) -> (T, 24, 3) world joints."""
    return fk(motion[:, :ROT].reshape(-1, NUM_JOINTS, 3, 3), motion[:, ROT:])


def locking(pos: np.ndarray, grid: np.ndarray, f0: int) -> dict:
    """composed dance's joints (first frame at song frame f0), the song's beats -> {beat, half}: lock_ratio of its
    speed to the beats and to the half beats (the grid with a beat between each two)."""
    sig = speed_signal(pos)
    out = {}
    for key, g in (("beat", grid), ("half", level_grid(grid, 2.0))):
        r = beat_locking(sig, g - f0)
        out[key] = lock_ratio(r["plv"], r["plv_control"], r["plv_chance"])
    return out


def median_of(rows: list[dict], key: str) -> float | None:
    """-> the median of rows[i][key] over the rows where it is not None."""
    x = [r[key] for r in rows if r[key] is not None]
    return float(np.median(x)) if x else None


def compose_check(units: list[Unit], control: list[Unit], bpm: float, rng, songs: int = 8, beats: int = 256) -> dict:
    """one genre's units (cut on the fitted grids) and the same cut at random phases, each unit at its beat_level of
    `bpm` (those that fit none left out) -> {fitted: {beat, half, share,
    longest_s, skate, seam_skate, units_per_min}, random: {beat, half}}: median lock ratios over `songs` composed dances
    of `beats` beats at `bpm`; the fitted dances' replays (eval.viewer.replay: median share, longest over all),
    planted-foot speeds (eval.viewer.feet.skating, m/s: all frames and at the seams) and distinct units a minute."""
    grid = song_grid(bpm, beats)
    f0 = int(np.ceil(grid[0])) - 2
    out = {}
    for key, lib in (("fitted", units), ("random", control)):
        dances = [compose(lib, grid, rng, bpm) for _ in range(songs)]
        pos = [positions(m) for m, _, _ in dances]
        r = [locking(p, grid, f0) for p in pos]
        out[key] = {level: median_of(r, level) for level in ("beat", "half")}
        if key == "fitted":
            rep = [replays(m[:, :ROT].reshape(-1, NUM_JOINTS, 3, 3), m[:, ROT:]) for m, _, _ in dances]
            sk = [skating(p, seams) for p, (_, seams, _) in zip(pos, dances, strict=True)]
            per_min = [len(set(tags)) / (len(m) / FPS / 60.0) for m, _, tags in dances]
            out[key] |= {
                "share": median_of(rep, "share"),
                "longest_s": float(max(x["longest_s"] for x in rep)),
                "skate": median_of(sk, "speed"),
                "seam_skate": median_of(sk, "seam_speed"),
                "units_per_min": float(np.median(per_min)),
            }
    return out
