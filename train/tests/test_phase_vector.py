"""spec/vectors/phase.json: the beat phase that the predictors read, pinned for both languages (the TypeScript side
is tests/audio/phase.test.ts); plus the known answers the vector is built from."""

import json

import numpy as np
import pytest

from nonstop.phase import beat_phase, beat_positions, music_input
from nonstop.skeleton import SPEC_DIR
from nonstop.spec import BEAT_COLUMN, FEAT, MUSIC_DIM, PHASE_CYCLES

VEC = json.loads((SPEC_DIR / "vectors" / "phase.json").read_text())


def features(frames: int, beats: list[int]) -> np.ndarray:
    f = np.zeros((frames, FEAT), np.float32)
    f[beats, BEAT_COLUMN] = 1.0
    return f


def test_vector_cases_reproduce():
    assert VEC["cycles"] == list(PHASE_CYCLES)
    assert {c["name"] for c in VEC["cases"]} == {"regular", "uneven", "first_frame", "one_beat", "none"}
    for c in VEC["cases"]:
        got = beat_phase(features(c["frames"], c["beats"])).reshape(-1)
        assert np.allclose(got, c["phase"], atol=1e-6), c["name"]


def test_phase_runs_from_beat_to_beat_and_the_grid_continues_outside():
    idx, ph = beat_positions(features(100, [10, 30, 70])[:, BEAT_COLUMN])
    assert (idx[10], ph[10]) == (0, 0.0) and ph[20] == pytest.approx(0.5) and (idx[30], ph[30]) == (1, 0.0)
    assert ph[50] == pytest.approx(0.5)  # 20 of the 40 frames from beat 1 to beat 2
    # median interval 30: before the first beat and after the last the grid goes on at 30 frames a beat
    assert (idx[0], ph[0]) == (-1, pytest.approx(2 / 3)) and (idx[85], ph[85]) == (2, pytest.approx(0.5))
    assert (idx[99], ph[99]) == (2, pytest.approx(29 / 30))


def test_cycle_channels_and_music_input():
    f = features(121, list(range(0, 121, 20)))
    ph = beat_phase(f)
    one, four = ph[:, 0:2], ph[:, 6:8]
    assert np.allclose(one[[0, 20, 40]], [0, 1], atol=1e-6)  # every beat starts the 1-beat cycle again
    assert np.allclose(four[80], [0, 1], atol=1e-6) and np.allclose(
        four[40], [0, -1], atol=1e-6
    )  # beat 2 of 4: half way
    m = music_input(f)
    assert m.shape == (121, MUSIC_DIM) and np.array_equal(m[:, :FEAT], f) and np.array_equal(m[:, FEAT:], ph)
    assert not beat_phase(features(50, [7])).any()
