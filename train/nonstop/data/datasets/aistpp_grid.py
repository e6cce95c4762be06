"""Beat grids for AIST++ motion: the period from the music's BPM, the phase from the motion, aligned across a genre.

AIST++ has no music. Each sequence's beat period is known (60 / bpm s); its phase is not, and the captures start at
their own points in the music. The phase is fitted per sequence, with the sequences of a genre held to one shape:
1. profile: the speed signal (nonstop.eval.quality.speed_signal) folded onto the beat from frame 0, BINS bins,
   z-scored;
2. template: every training profile aligned by a circular shift to the template (at first the profile that fits the
   others best), their mean the next template, ITERS times;
3. each sequence's shift: the one that best fits the template, with a weak pull (PRIOR) towards the shift of the
   genre's mean profile (the captures start near a beat more often than not);
4. the beat: where the template's one-a-beat component is slowest (a kinematic beat is a speed minimum), moved by
   the sequence's shift.
The bar: the same, folded onto 4 beats from the fitted beat (spec/aistpp.json meter), less the shape every beat
shares, shifted by whole beats only; "one" is the template's beat with the deepest stop.

check_halves scores it honestly: the shifts fitted on the even 4-beat blocks, the kinematic beats of the odd ones
scored against them, pooled over a genre's sequences (the composed dance sees the pooled phases), against the grid
from frame 0 and against random phases.

Run from train/ (build.py runs it after the AIST++ motions): ../.venv/bin/python -m nonstop.data.datasets.aistpp_grid
--data DIR; writes DIR/aistpp_grids.json.
"""

import argparse
import json
from pathlib import Path

import numpy as np

from nonstop.data.motion_io import load_motion
from nonstop.eval.quality import kinematic_beats, phase_locking, speed_signal
from nonstop.fk import fk
from nonstop.spec import AISTPP_METER, FPS

BINS = 24  # phase bins a beat
ITERS = 5  # template alignment rounds
PRIOR = 0.3  # pull towards the genre's mean shift, in template-correlation units (0: none)
HALF_BLOCK = 4  # beats a block of the split-half check
GRIDS = "aistpp_grids.json"


def period_frames(bpm: float, fps: int = FPS) -> float:
    """music BPM -> beat period in frames."""
    return 60.0 * fps / float(bpm)


def profile(sig: np.ndarray, period: float, bins: int = BINS, start: float = 0.0, mask=None) -> np.ndarray:
    """speed signal (entry i: step i -> i+1), period in frames -> (bins,) z-scored mean speed per phase bin, phase 0 at
    frame `start`; `mask` keeps some steps."""
    s = np.asarray(sig, np.float64)
    ph = ((np.arange(len(s)) + 0.5 - start) / period) % 1.0
    b = np.minimum((ph * bins).astype(int), bins - 1)
    if mask is not None:
        b, s = b[mask], s[mask]
    n = np.bincount(b, None, bins)
    p = np.bincount(b, s, bins) / np.maximum(n, 1)
    p = np.where(n > 0, p, p[n > 0].mean() if (n > 0).any() else 0.0)
    sd = p.std()
    return (p - p.mean()) / sd if sd > 1e-12 else np.zeros(bins)


def bar_profile(sig: np.ndarray, period: float, beat0: float, meter: int = AISTPP_METER) -> np.ndarray:
    """speed signal, beat period, first beat -> (meter x BINS,) profile over a bar from that beat, less what every
    beat of it shares (the beat's own shape), z-scored: what tells the bar's beats apart."""
    p = profile(sig, meter * period, meter * BINS, beat0).reshape(meter, BINS)
    return zscore((p - p.mean(0)).reshape(-1))


def fits(p: np.ndarray, T: np.ndarray, step: int = 1) -> np.ndarray:
    """profile, template -> correlation of the profile shifted by k bins (k = 0, step, 2 step, ..) with the template."""
    n = len(T)
    return np.array([float(np.dot(np.roll(p, -k), T)) / n for k in range(0, n, step)])


def best_shift(p: np.ndarray, T: np.ndarray, prior_shift: int = 0, prior: float = 0.0, step: int = 1) -> int:
    """-> the shift (bins, a multiple of step) that fits the template best, pulled towards prior_shift."""
    n = len(T)
    ks = np.arange(0, n, step)
    score = fits(p, T, step) + prior * np.cos(2 * np.pi * (ks - prior_shift) / n)
    return int(ks[np.argmax(score)])


def zscore(x: np.ndarray) -> np.ndarray:
    sd = x.std()
    return (x - x.mean()) / sd if sd > 1e-12 else np.zeros_like(x)


def medoid(profiles: np.ndarray, step: int = 1) -> np.ndarray:
    """(S, bins) profiles -> the one that fits the others best, each at its best shift (the start of the alignment:
    the plain mean of profiles at random phases is flat)."""
    score = [sum(fits(q, p, step).max() for q in profiles) for p in profiles]
    return profiles[int(np.argmax(score))]


def template(profiles: np.ndarray, iters: int = ITERS, step: int = 1) -> tuple[np.ndarray, np.ndarray]:
    """(S, bins) profiles -> (template, shifts): each profile shifted to fit the template, their mean the next
    template, from the medoid, `iters` times."""
    T = zscore(medoid(profiles, step))
    shifts = np.zeros(len(profiles), int)
    for _ in range(iters):
        shifts = np.array([best_shift(p, T, step=step) for p in profiles])
        T = zscore(np.mean([np.roll(p, -k) for p, k in zip(profiles, shifts, strict=True)], 0))
    return T, shifts


def slowest_phase(T: np.ndarray, cycles: int = 1) -> float:
    """template -> phase in [0, 1) where its component at `cycles` a period is at its minimum (bin centres)."""
    c = np.fft.rfft(T)[cycles]
    peak = (-np.angle(c) / (2 * np.pi)) / cycles
    return float((peak + 0.5 / cycles + 0.5 / len(T)) % (1.0 / cycles))


def mean_shift(T: np.ndarray, profiles: np.ndarray, step: int = 1) -> int:
    """-> the shift that fits the genre's mean profile (the unshifted one) to its template."""
    return best_shift(zscore(profiles.mean(0)), T, step=step)


def fit_genre(sigs: list, periods: list, train: list) -> dict:
    """one genre's speed signals, periods (frames), which are training -> {beat0: first beat frame per sequence in
    [0, period), bar0: first downbeat frame in [0, meter x period), fit and bar_fit: each sequence's correlation
    with the beat and the bar template, template: the beat template (the training profiles'), mean_shift: the shift
    that fits their mean profile to it}."""
    P = np.array([profile(s, p) for s, p in zip(sigs, periods, strict=True)])
    tr = np.asarray(train, bool)
    T, _ = template(P[tr] if tr.any() else P)
    k0 = mean_shift(T, P[tr] if tr.any() else P)
    beat_at = slowest_phase(T)
    shifts = np.array([best_shift(p, T, k0, PRIOR) for p in P])
    beat0 = [((k / BINS + beat_at) % 1.0) * per for k, per in zip(shifts, periods, strict=True)]
    fit = [float(fits(p, T)[k]) for p, k in zip(P, shifts, strict=True)]
    # the bar: fold on meter beats from each fitted beat, whole-beat shifts against the genre's bar template
    m = AISTPP_METER
    B = np.array([bar_profile(s, p, b) for s, p, b in zip(sigs, periods, beat0, strict=True)])
    TB, _ = template(B[tr] if tr.any() else B, step=BINS)
    kb0 = mean_shift(TB, B[tr] if tr.any() else B, step=BINS)
    one = int(np.argmin(TB[::BINS]))  # the template's downbeat: its beat with the deepest stop
    bshift = [best_shift(b, TB, kb0, PRIOR, step=BINS) // BINS for b in B]
    bar0 = [(b0 + (j + one) * per) % (m * per) for b0, j, per in zip(beat0, bshift, periods, strict=True)]
    bar_fit = [float(fits(b, TB, BINS)[j]) for b, j in zip(B, bshift, strict=True)]
    return {"beat0": beat0, "bar0": bar0, "fit": fit, "bar_fit": bar_fit, "template": T, "mean_shift": k0}


def check_halves(sigs: list, periods: list, T: np.ndarray, k0: int, seed: int = 0) -> dict:
    """speed signals, periods, a genre's template (from training sequences) and mean shift -> pooled phase locking of
    the kinematic beats in each sequence's odd HALF_BLOCK-beat blocks to the grid fitted on its even blocks, to the
    grid from frame 0, and at random phases; with the kinematic beats counted."""
    rng = np.random.default_rng(seed)
    beat_at = slowest_phase(T)
    fitted, frame0, rand = [], [], []
    for s, per in zip(sigs, periods, strict=True):
        block = (((np.arange(len(s)) + 0.5) / (HALF_BLOCK * per)).astype(int) % 2).astype(bool)
        p = profile(s, per, mask=~block)
        k = best_shift(p, T, k0, PRIOR)
        kb = kinematic_beats(s)
        kb = kb[block[np.minimum(kb, len(block) - 1)]]
        ph0 = (kb / per) % 1.0
        fitted.append((ph0 - (k / BINS + beat_at)) % 1.0)
        frame0.append(ph0)
        rand.append((ph0 - rng.random()) % 1.0)
    cat = np.concatenate
    return {
        "fitted": phase_locking(cat(fitted)),
        "frame0": phase_locking(cat(frame0)),
        "random": phase_locking(cat(rand)),
        "beats": int(sum(len(f) for f in fitted)),
    }


def signal(path: Path) -> tuple[np.ndarray, float]:
    """motion file -> its speed signal and its music's BPM."""
    m = load_motion(path)
    return speed_signal(fk(m.rotmat, m.trans)), float(m.extra["bpm"])


def fit_release(data: Path) -> dict:
    """built motion folder (index.json + <name>.npz) -> {"sequences": {name: {bpm, period_s, beat0_s, bar0_s, fit,
    bar_fit}} for every AIST++ motion, "check": {genre: {split: check_halves}}}; written to data/GRIDS."""
    rows = [e for e in json.loads((data / "index.json").read_text()) if e["source"] == "aistpp"]
    grids, check = {}, {}
    for g in dict.fromkeys(e["genre"] for e in rows):
        es = [e for e in rows if e["genre"] == g]
        sigs, bpms = zip(*[signal(data / f"{e['name']}.npz") for e in es], strict=True)
        pers = [period_frames(b) for b in bpms]
        train = [e["split"] == "train" for e in es]
        f = fit_genre(sigs, pers, train)
        for e, b, b0, r0, q, qb in zip(es, bpms, f["beat0"], f["bar0"], f["fit"], f["bar_fit"], strict=True):
            grids[e["name"]] = {
                "bpm": b,
                "period_s": 60.0 / b,
                "beat0_s": b0 / FPS,
                "bar0_s": r0 / FPS,
                "fit": round(q, 4),
                "bar_fit": round(qb, 4),
            }
        T, k0 = f["template"], f["mean_shift"]
        check[g] = {}
        for split in ("train", "test"):
            pick = [i for i, e in enumerate(es) if e["split"] == split]
            check[g][split] = check_halves([sigs[i] for i in pick], [pers[i] for i in pick], T, k0)
        print(f"  grids {g}: {len(es)} sequences, check {check[g]}", flush=True)
    out = {"sequences": grids, "check": check}
    (data / GRIDS).write_text(json.dumps(out, indent=1))
    return out


def beat_frames(grid: dict, frames: int, fps: int = FPS) -> np.ndarray:
    """one sequence's grid entry + its length -> the frames (float) of its beats inside [0, frames)."""
    per, b0 = grid["period_s"] * fps, grid["beat0_s"] * fps
    return b0 + per * np.arange(int(np.floor((frames - 1 - b0) / per)) + 1)


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--data", type=Path, required=True, help="built motion dir (index.json + <name>.npz)")
    a = ap.parse_args(argv)
    fit_release(a.data)
    print(f"wrote {a.data / GRIDS}")


if __name__ == "__main__":
    main()
