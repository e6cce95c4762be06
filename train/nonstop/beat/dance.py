"""The beat-time dance: a chooser picks the next unit on the song's beat grid, the unit is warped onto the beats,
attached to the plan, and RefineBank refines every FUTURE frames (the same step as src/model/beat-time.ts).

    grid = FrameGrid(beats, meter, downbeat)                      # beat frames at 60 fps (the song's beat tracker)
    music = beat_music(feat35, grid, b)                      # (240, MUSIC_DIM): the music around beat b, in beat time
    clip = dance(graphs, library, feat35, grid, frames, genre, take)

1. Level: the beat level (every beat, every other beat, or half beats) nearest the genre's own tempo, counted in
   the genre's meter (count_in); the first boundary is the seed's last beat where a unit can start (join_count).
2. Plan: from the seed, at each unit boundary (a beat b) the chooser scores every unit from the plan's last 120
   frames, the music around b in beat time, and TransitBank's prior, plus the bar echo (how well a unit's first beats
   keep the rhythm of the plan's last bar, bar_echo) times the manifest's weight times how much the music's next bar
   repeats its last (music_repeat); units of other genres, units whose
   first beat is not the bar position of b, and the unit drawn last are masked; the take's next normal draws one
   (inverse CDF, as the anchors' draw); the unit is warped onto beats b .. b + L and attached (units.attach). b += L.
3. Refine: every FUTURE frames, the plan's next FUTURE from the clip's last pose; within FUTURE frames of a seam blended with RB
   over [clip's last 100 ++ plan's next FUTURE] (recentred); orthonormalised, grounded, appended (the 0.7.0 loop's steps
   3-4 with the plan in the predictor's place).
"""

from dataclasses import dataclass

import numpy as np
import torch

from nonstop.beat.units import METER, Unit, attach, blend_curve, echo_profile, step_speeds, unit_echo, warp
from nonstop.data.windows import recentre
from nonstop.model.networks import ground
from nonstop.rotations import orthonormalize
from nonstop.skeleton import NUM_JOINTS
from nonstop.spec import ECHO_BINS, ECHO_FLOOR, FEAT, FPS, FUTURE, IN_THREE, MUSIC, MUSIC_DIM, PAST, ROT

BEFORE = 4  # beats of music before the boundary in the chooser's music input
PER_BEAT = MUSIC // 16  # 15 music frames per beat: the input covers beats [b - 4, b + 12)
PHRASE_BARS = 4
JOINT = ROT // NUM_JOINTS  # one joint's rotation channels (its 3x3): the root's are the first JOINT


@dataclass
class FrameGrid:
    """A beat grid in frames, what the beat-time dance is planned on (the twin of src/audio/grid.ts FrameGrid)."""

    beats: np.ndarray  # (n,) float frames at 60 fps, ascending
    meter: int
    downbeat: int  # index of the first downbeat

    def frame(self, beta: np.ndarray) -> np.ndarray:
        """beat coordinates (any real) -> frames: piecewise linear, extended by the first/last interval."""
        b = self.beats
        n = len(b)
        i = np.clip(np.floor(beta).astype(int), 0, n - 2)
        return b[i] + (beta - i) * (b[i + 1] - b[i])

    def bar_position(self, b: int) -> int:
        return int((b - self.downbeat) % self.meter)


def level_grid(grid: FrameGrid, bpm_target: float) -> FrameGrid:
    """grid + the genre's tempo -> the grid at the beat level nearest it: every other beat (the song twice as fast),
    half beats (twice as slow), or as it is."""
    bpm = 60.0 * FPS / float(np.median(np.diff(grid.beats)))
    r = bpm / bpm_target
    if r > np.sqrt(2) and len(grid.beats) >= 4:
        start = grid.downbeat % 2
        meter = grid.meter // 2 if grid.meter % 2 == 0 else grid.meter
        return FrameGrid(grid.beats[start::2].copy(), meter, (grid.downbeat - start) // 2)
    if r < 1 / np.sqrt(2):
        b = grid.beats
        mid = (b[:-1] + b[1:]) / 2
        out = np.empty(2 * len(b) - 1)
        out[0::2], out[1::2] = b, mid
        return FrameGrid(out, grid.meter * 2, grid.downbeat * 2)
    return grid


def count_in(grid: FrameGrid, meter: int | None) -> FrameGrid:
    """levelled grid + the genre's meter (None: the grid's) -> the grid counted in the genre's bars from its
    downbeat: a cha-cha is counted in 4 where the tracker heard 3, a halved 4/4 grid (2 beats a bar) in 4."""
    return grid if meter is None or meter == grid.meter else FrameGrid(grid.beats, int(meter), grid.downbeat)


def join_count(library: list[Unit], genre: str, grid: FrameGrid, b: int) -> tuple[int, int]:
    """the seed's last beat b -> (the latest beat b' <= b, at most a bar back, where one of the genre's units starts
    at its place in the bar; b - b'). The seed's place in the bar is chance; without this step a 4/4 dance whose seed
    ends on beat 2 or 4 would find no unit there, draw from every place in the bar, and stay off the count."""
    starts = {u.bar % cycle_of(u) for u in library if genre == "all" or u.genre == genre}
    for back in range(min(grid.meter, b + 1)):
        if grid.bar_position(b - back) % METER.get(genre, grid.meter) in starts:
            return b - back, back
    return b, 0


def beat_music(feat: np.ndarray, grid: FrameGrid, b: int) -> np.ndarray:
    """song features (T,35) + grid + boundary beat b -> (240, MUSIC_DIM) float32: the features at beats
    [b - 4, b + 12) in steps of 1/15 beat (linear interpolation, clamped to the song), followed by sin/cos of the beat
    phase, the bar phase and the 4-bar phrase phase, and the meter (1 for 3, 0 for 4... as two flags)."""
    beta = b - BEFORE + np.arange(MUSIC) / PER_BEAT
    pos = np.clip(grid.frame(beta), 0, len(feat) - 1)
    i0 = np.floor(pos).astype(int)
    i1 = np.minimum(i0 + 1, len(feat) - 1)
    a = (pos - i0)[:, None]
    out = np.zeros((MUSIC, MUSIC_DIM), np.float64)
    out[:, :FEAT] = feat[i0] * (1 - a) + feat[i1] * a
    rel = beta - grid.downbeat
    for j, cycle in enumerate((1, grid.meter, PHRASE_BARS * grid.meter)):
        c = 2 * np.pi * np.mod(rel, cycle) / cycle
        out[:, FEAT + 2 * j], out[:, FEAT + 2 * j + 1] = np.sin(c), np.cos(c)
    out[:, FEAT + 6] = 1.0 if grid.meter == 3 else 0.0
    out[:, FEAT + 7] = 1.0 if grid.meter != 3 else 0.0
    return out.astype(np.float32)


def draw(logits: np.ndarray, allowed: np.ndarray, noise: float, temperature: float) -> tuple[int, np.ndarray]:
    """logits (U,), allowed (U,) bool, the step's normal -> (pick, probabilities (U,)): softmax(logits / T) over the
    allowed units, the pick the inverse CDF at Phi(noise)."""
    z = np.where(allowed, logits.astype(np.float64) / temperature, -np.inf)
    z = z - z.max()
    p = np.exp(z)
    p /= p.sum()
    u = 0.5 * (1 + _erf(noise / np.sqrt(2.0)))
    pick = int(min((np.cumsum(p) < u).sum(), len(p) - 1))
    while not allowed[pick]:  # u at the very top of the CDF lands past the last allowed unit
        pick -= 1
    return pick, p


def _erf(x: float) -> float:
    """erf by Abramowitz & Stegun 7.1.26 (|error| < 1.5e-7), written out so src/model/beat-time.ts draws alike."""
    sign = -1.0 if x < 0 else 1.0
    x = abs(x)
    t = 1.0 / (1.0 + 0.3275911 * x)
    y = 1.0 - (
        ((((1.061405429 * t - 1.453152027) * t) + 1.421413741) * t - 0.284496736) * t + 0.254829592
    ) * t * np.exp(-x * x)
    return sign * float(y)


def pick_genre(grid: FrameGrid, bpm: dict) -> str:
    """grid + each genre's tempo -> the genre for "all": waltz in 3/4, else the 4/4 genre whose tempo is nearest the
    song's at any beat level (x 1/2, 1, 2). The waltz rule's genre: spec/genres.json "in_three"."""
    if grid.meter == 3 and IN_THREE in bpm:
        return IN_THREE
    song = 60.0 * FPS / float(np.median(np.diff(grid.beats)))
    four = [g for g in sorted(bpm) if g != "all" and METER.get(g, 4) == 4] or [g for g in sorted(bpm) if g != "all"]
    return min(four, key=lambda g: min(abs(np.log2(song * 2.0**k / bpm[g])) for k in (-1, 0, 1)))


def allowed_units(library: list[Unit], genre: str, bar: int | None) -> np.ndarray:
    """units, genre ('all': any), bar position (None: any) -> (U,) bool: the genre's units whose first beat has
    that position in the bar (units.bar_labels set it from the motion in 4/4), or all the genre's units if none
    does."""
    g = np.array([genre == "all" or u.genre == genre for u in library])
    if not g.any():
        g[:] = True
    if bar is None:
        return g
    m = g & np.array([u.bar % cycle_of(u) == bar % cycle_of(u) for u in library])
    return m if m.any() else g


def cycle_of(u: Unit) -> int:
    """-> the count a unit's first beat keeps: its genre's bar (3 or 4 beats)."""
    return METER.get(u.genre, 4)


def genre_bpm(library: list[Unit], genre: str) -> float:
    """-> the median tempo (BPM) of the genre's units (all units for 'all')."""
    per = [u.period for u in library if genre == "all" or u.genre == genre] or [u.period for u in library]
    return 60.0 * FPS / float(np.median(per))


def bar_echo(motion: np.ndarray, start: float, end: float, meter: int, profiles: list) -> np.ndarray:
    """world frames, the (float) frames in them of the last bar's first beat and of the boundary that ends it, its
    beats, each unit's echo profile (units.unit_echo) -> (U,) the cosine of each unit's profile with the same first beats of that bar (spec/motion.json
    "echo"); zeros where the bar does not lie inside the frames."""
    f0, f1 = int(np.floor(start + 0.5)), int(np.floor(end + 0.5))
    out = np.zeros(len(profiles))
    if f0 < 1 or f1 > len(motion) or f1 - f0 < meter:
        return out
    per = (end - start) / meter
    sp = step_speeds(motion[f0 - 1 : f1])
    last = {}
    for i, prof in enumerate(profiles):
        n = len(prof) // ECHO_BINS
        if n not in last:
            last[n] = echo_profile(sp[: int(np.floor(n * per + 0.5))], per, n)
        out[i] = float(last[n] @ prof)
    return out


def music_repeat(music: np.ndarray, meter: int) -> float:
    """the chooser's music input at a boundary (beat_music) + the bar's beats -> how much the music's next bar repeats
    its last: the correlation c of the onset envelope over the min(meter, BEFORE) beats before the boundary with the
    same beats after it, read above spec "echo".repeat_floor: max(c - floor, 0) / (1 - floor), 0 where flat (the bar
    echo's weight follows it: where the music clearly repeats its bar the dance repeats its rhythm)."""
    n = min(meter, BEFORE) * PER_BEAT
    a = music[BEFORE * PER_BEAT - n : BEFORE * PER_BEAT, 0].astype(np.float64)
    b = music[BEFORE * PER_BEAT : BEFORE * PER_BEAT + n, 0].astype(np.float64)
    a, b = a - a.mean(), b - b.mean()
    den = float(np.sqrt((a * a).sum() * (b * b).sum()))
    return max(float((a * b).sum()) / den - ECHO_FLOOR, 0.0) / (1.0 - ECHO_FLOOR) if den > 1e-12 else 0.0


def echo_profiles(library: list[Unit]) -> list[np.ndarray]:
    """units -> each one's echo profile over its first bar (or all of it, if shorter)."""
    return [unit_echo(u, cycle_of(u)) for u in library]


def plan_dance(
    choose,
    library: list[Unit],
    feat: np.ndarray,
    grid: FrameGrid,
    seed: np.ndarray,
    frames: int,
    genre: str,
    noise: np.ndarray,
    temperature: float = 1.0,
    echo: float = 0.0,
):
    """choose(past (120,219) recentred, music (240,MUSIC_DIM)) -> logits (U,); seed (120,219) world frames ->
    (plan (>= frames + FUTURE, 219) world frames, the units drawn as (unit, first beat, first frame in the plan), each
    choice's probabilities). `echo` weighs the bar echo (bar_echo, times music_repeat) into the logits; the unit drawn last is not drawn
    at the next boundary when another is allowed."""
    if genre == "all":
        genre = pick_genre(grid, {g: genre_bpm(library, g) for g in {u.genre for u in library}})
    grid = count_in(level_grid(grid, genre_bpm(library, genre)), METER.get(genre))
    plan = seed.astype(np.float32)
    b = int(np.searchsorted(grid.beats, len(plan), side="right") - 1)
    if b < grid.meter:  # the grid starts after the seed or just before its end: extend it back by its first interval
        step = grid.beats[1] - grid.beats[0]
        # and a bar of beats before the seed's end, for join_count
        k = max(int(np.ceil((grid.beats[0] - len(plan)) / step)), 0) + grid.meter
        grid = FrameGrid(
            np.concatenate([grid.beats[0] - step * np.arange(k, 0, -1), grid.beats]), grid.meter, grid.downbeat + k
        )
        b = int(np.searchsorted(grid.beats, len(plan), side="right") - 1)
    need_beats = int(np.ceil((frames + FUTURE + 1 - grid.beats[-1]) / (grid.beats[-1] - grid.beats[-2]))) + 20
    if need_beats > 0:  # extend the grid past the song's end by its last interval
        step = grid.beats[-1] - grid.beats[-2]
        grid = FrameGrid(
            np.concatenate([grid.beats, grid.beats[-1] + step * np.arange(1, need_beats + 1)]),
            grid.meter,
            grid.downbeat,
        )
    b, back = join_count(library, genre, grid, b)
    profiles = echo_profiles(library) if echo else None
    drawn, probs, step_i = [], [], 0
    while len(plan) < frames + FUTURE:
        music = beat_music(feat, grid, b)
        logits = choose(recentre(plan[-PAST:]), music)
        w = echo * music_repeat(music, grid.meter) if echo else 0.0
        if w > 0:  # the echo's FK over the last bar only where the music repeats it (under the floor w is 0)
            start, end = grid.frame(np.array([b - grid.meter, b], np.float64))
            logits = logits + w * bar_echo(plan, start, end, grid.meter, profiles)
        allowed = allowed_units(library, genre, grid.bar_position(b))
        if back:  # the first unit starts `back` beats inside the seed: it must reach past the seed's end
            allowed &= np.array([u.beats > back for u in library])
            back = 0
        if drawn and allowed.sum() > 1:  # no unit twice in a row (the Tang dances: 0.8% of their boundaries)
            allowed[drawn[-1][0]] = False
        u, p = draw(logits, allowed, float(noise[step_i]), temperature)
        step_i += 1
        unit = library[u]
        g = grid.frame(np.arange(b, b + unit.beats + 1, dtype=np.float64))
        w, first = warp(unit, g)
        r = len(plan) - first
        plan = np.concatenate([plan, attach(plan, w[r:], w[r - 2 : r])])
        drawn.append((u, b, len(plan) - (len(w) - r)))
        probs.append(p)
        b += unit.beats
    return plan, drawn, probs


def seam_weight(f: np.ndarray, seams: np.ndarray, reach: float = FUTURE) -> np.ndarray:
    """frames, seam frames, reach -> (len(f),) RefineBank's share of each frame: 1 on a seam (a unit's first frame),
    falling as a raised cosine to 0 at `reach` frames from the nearest seam; 0 beyond (the unit's own motion)."""
    f = np.asarray(f, np.float64)
    seams = np.asarray(seams, np.float64)
    if not len(seams):
        return np.zeros(len(f))
    d = np.min(np.abs(f[:, None] - seams[None, :]), axis=1)
    return np.where(d < reach, 0.5 * (1 + np.cos(np.pi * np.minimum(d / reach, 1.0))), 0.0)


def refine(plan: np.ndarray, frames: int, rb=None, seams=(), blend: float = 8.0, reach: float = FUTURE) -> np.ndarray:
    """plan (>= frames + FUTURE, 219) world frames, its first 120 the seed, seam frames (each unit's first) -> the clip
    (frames, 219), FUTURE frames a step. Each step plays the plan (a unit's own motion, already on the manifold) plus a
    critically damped offset from the clip's last pose and velocity to the plan's, gone within about `blend` frames.
    Where a step's frames lie within `reach` frames of a seam, RefineBank refines [clip's last 100 ++ plan's next FUTURE]
    (recentred on its first frame; rb's own seam blend starts its last FUTURE at the clip's last pose and velocity), and
    each frame's body (the joints' rotations below the root) is seam_weight parts RefineBank's and the rest the plan's:
    RefineBank shapes the third of a second around each seam and leaves the units' bodies (and their timing) as they
    are. The root's rotation and translation stay the plan's: RefineBank's heading can sit far from the unit's (129
    degrees on one rumba seam), and mixing the two rotation matrices turned the body round at up to 20 m/s. Then
    orthonormalised, the recentring undone, grounded (the 0.7.0 loop's steps 3-4 with the plan in the predictor's
    place)."""
    clip = np.zeros((frames, plan.shape[1]), np.float32)
    clip[:PAST] = plan[:PAST]
    for t in range(PAST, frames, FUTURE):
        n = min(FUTURE, frames - t)
        fresh = plan[t : t + n].astype(np.float64)
        x0 = clip[t - 1, :ROT].astype(np.float64) - plan[t - 1, :ROT]
        v0 = (clip[t - 1, :ROT].astype(np.float64) - clip[t - 2, :ROT]) - (plan[t - 1, :ROT] - plan[t - 2, :ROT])
        c = blend_curve(n, blend)
        fresh[:, :ROT] += c[:, :1] * x0 + c[:, 1:] * v0
        w = seam_weight(t + np.arange(n), seams, reach)
        if rb is not None and w.max() > 0:
            win = recentre(np.concatenate([clip[t - (PAST - FUTURE) : t], plan[t : t + FUTURE]]).astype(np.float32))
            ref = rb(win)[PAST - FUTURE : PAST - FUTURE + n].astype(np.float64)
            body = slice(JOINT, ROT)  # the joints below the root; the root's rotation and translation stay the plan's
            fresh[:, body] = w[:, None] * ref[:, body] + (1 - w[:, None]) * fresh[:, body]
        R = orthonormalize(fresh[:, :ROT].reshape(n, NUM_JOINTS, 3, 3))
        fresh[:, :ROT] = R.reshape(n, ROT)
        clip[t : t + n] = ground(torch.as_tensor(fresh.astype(np.float32))).numpy()
    return clip
