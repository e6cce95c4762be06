"""nonstop.eval.film_score: a film's motion energy against its song's beats, on the film's clock."""

import numpy as np

from nonstop.eval.film_score import score


def test_still_on_the_beat_locks_and_off_the_tempo_does_not():
    fps, beat = 30, 0.6
    t = np.arange(int(60 * fps)) / fps
    beats = np.arange(0.3, 60, beat)
    on = 1 - np.cos(2 * np.pi * (t - 0.3) / beat)  # still (minimum) on every beat
    off = 1 - np.cos(2 * np.pi * t / (beat * 1.3))  # still at another tempo
    a, b = score(fps, on, beats, from_s=3), score(fps, off, beats, from_s=3)
    assert a["plv"] > 0.9 and a["lock_ratio"] > 3
    assert b["lock_ratio"] < 1.5
    assert score(fps, on, beats + beat / 2, from_s=3)["plv"] > 0.9  # locked at half a beat is still locked
    assert a["beats"] == 94  # one still moment a beat from 3 s to the last beat (3.3 .. 59.1 s)
