"""AIST++ beat grids: the period from the BPM, the phase from the motion, aligned across a genre."""

import numpy as np

from nonstop.data.datasets import aistpp_grid as G
from nonstop.spec import FPS


def dancer(rng, bpm: float, beat0: float, beats: int = 32, noise: float = 0.3) -> np.ndarray:
    """a speed signal at `bpm` whose slowest moment each beat is at frame beat0 + k period (and a weaker dip between),
    with noise."""
    per = G.period_frames(bpm)
    t = np.arange(int(beats * per)) + 0.5
    ph = (t - beat0) / per
    return -np.cos(2 * np.pi * ph) - 0.4 * np.cos(4 * np.pi * ph + 1.0) + noise * rng.normal(size=len(t))


def test_fit_finds_each_sequences_phase_and_the_check_beats_its_controls():
    rng = np.random.default_rng(0)
    bpms = rng.choice([80, 90, 100, 110, 120, 130], 24)
    truth = [rng.uniform(0, G.period_frames(b)) for b in bpms]
    sigs = [dancer(rng, b, b0) for b, b0 in zip(bpms, truth, strict=True)]
    pers = [G.period_frames(b) for b in bpms]
    f = G.fit_genre(sigs, pers, [True] * 16 + [False] * 8)
    err = [((b - t + p / 2) % p - p / 2) / p for b, t, p in zip(f["beat0"], truth, pers, strict=True)]
    assert np.abs(err).max() < 1.5 / G.BINS  # within a bin and a half of the truth, held-out sequences too
    assert min(f["fit"]) > 0.8
    assert all(0 <= b < p for b, p in zip(f["beat0"], pers, strict=True))
    P = np.array([G.profile(s, p) for s, p in zip(sigs, pers, strict=True)])
    T, _ = G.template(P)
    c = G.check_halves(sigs, pers, T, G.mean_shift(T, P))
    assert c["fitted"] > 0.6 and c["frame0"] < 0.35 and c["random"] < 0.2 and c["beats"] > 24 * 12


def test_a_dance_deaf_to_the_beat_fails_the_check():
    rng = np.random.default_rng(1)
    pers = [G.period_frames(b) for b in rng.choice([80, 100, 120], 20)]
    sigs = [np.convolve(rng.normal(size=int(32 * p)), np.ones(9) / 9, "same") for p in pers]
    P = np.array([G.profile(s, p) for s, p in zip(sigs, pers, strict=True)])
    T, _ = G.template(P)
    c = G.check_halves(sigs, pers, T, G.mean_shift(T, P))
    assert c["fitted"] < 0.15  # fitted on one half, the other half's kinematic beats do not follow


def test_beat_frames_and_the_bar():
    g = {"period_s": 0.5, "beat0_s": 0.1}
    b = G.beat_frames(g, 2 * FPS)
    assert np.allclose(b, (0.1 + 0.5 * np.arange(4)) * FPS)
    rng = np.random.default_rng(2)
    # a bar whose first beat is the strongest stop: the fitted downbeat lands on it, whatever the capture's start
    sigs, pers, starts = [], [], []
    for _ in range(12):
        bpm = rng.choice([90, 110, 130])
        per = G.period_frames(bpm)
        d = int(rng.integers(4))
        t = np.arange(int(32 * per)) + 0.5
        beat = t / per
        s = -np.cos(2 * np.pi * beat) * (1 + 1.5 * (np.floor(beat - d) % 4 == 0)) + 0.2 * rng.normal(size=len(t))
        sigs.append(s)
        pers.append(per)
        starts.append(d * per)
    f = G.fit_genre(sigs, pers, [True] * 12)
    bars = [round(b0 / p) % 4 for b0, p in zip(f["bar0"], pers, strict=True)]
    truth = [round(s / p) % 4 for s, p in zip(starts, pers, strict=True)]
    shift = (bars[0] - truth[0]) % 4  # one bar template for all: the same beat is "one" in every sequence
    assert all((b - t) % 4 == shift for b, t in zip(bars, truth, strict=True))
