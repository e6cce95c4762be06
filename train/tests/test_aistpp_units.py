"""AIST++ units: 8-counts cut on the fitted downbeats, and a composed dance that keeps the beat (and one that does not)."""

import numpy as np
import pytest

from nonstop.data.datasets import aistpp_units as U
from nonstop.rotations import axis_angle_to_matrix
from nonstop.spec import FPS


def stepping(bpm: float, beats: int, beat0: float) -> np.ndarray:
    """(T, 219): arms and legs that swing each beat and stop dead on it (speed ~ 1 - cos), from frame beat0."""
    per = 60.0 * FPS / bpm
    t = np.arange(int(beat0 + beats * per + 4))
    b = (t - beat0) / per
    ang = 0.6 * (2 * np.pi * b - np.sin(2 * np.pi * b)) / (2 * np.pi)  # rises 0.6 rad a beat, still on each beat
    aa = np.zeros((len(t), 24, 3))
    for j, axis in ((16, 0), (17, 0), (1, 0), (2, 0), (18, 2), (19, 2)):
        aa[:, j, axis] = np.sin(ang * np.pi) * (1 if j % 2 else -1)
    R = axis_angle_to_matrix(aa).reshape(len(t), -1)
    trans = np.zeros((len(t), 3))
    trans[:, 1] = 0.9
    return np.concatenate([R, trans], 1).astype(np.float32)


def test_cut_gives_8_counts_from_each_downbeat_without_overlap():
    per = 60.0 * FPS / 120
    m = stepping(120, 40, 7.0)
    grid = {"period_s": 0.5, "beat0_s": 7.0 / FPS, "bar0_s": (7.0 + 2 * per) / FPS}
    us = U.cut(m, grid, "seq", "pop", settle=0)
    settled = U.cut(m, grid, "seq", "pop")  # the stops are on the beats: settling moves a unit by a frame at most
    assert max(abs(a.start - b.start) for a, b in zip(us, settled, strict=True)) <= 1
    starts = [u.start for u in us]
    assert starts[0] == round(7 + 2 * per) and [u.beats for u in us] == [8, 8, 8, 8, 4]
    assert all(b - a == round(8 * per) for a, b in zip(starts, starts[1:-1], strict=False))
    assert all(u.genre == "pop" and u.bar == 0 and abs(u.period - per) < 0.01 for u in us)
    assert all(len(u.frames) == round(u.beats * u.period) + 3 for u in us)
    assert len({u.tag for u in us}) == len(us)


def test_composed_dance_locks_on_the_fitted_phase_and_not_at_random_ones():
    rng = np.random.default_rng(0)
    units, control = [], []
    for i, bpm in enumerate([110, 115, 120, 125, 130] * 3):
        b0 = float(rng.uniform(2, 20))
        m = stepping(bpm, 34, b0)
        g = {"period_s": 60.0 / bpm, "beat0_s": b0 / FPS, "bar0_s": b0 / FPS}
        units += U.cut(m, g, f"s{i}", "pop")
        control += U.cut(m, g, f"s{i}", "pop", jitter=float(rng.uniform(0.25, 0.75)), settle=0, agree=0)
    r = U.compose_check(units, control, 120, rng, songs=3, beats=64)
    assert r["fitted"]["beat"] > 2.0 and r["random"]["beat"] < 1.2


def test_a_unit_plays_at_the_beat_level_its_tempo_fits_and_nowhere_else():
    assert U.beat_level(120, 120) == 1.0 and U.beat_level(130, 115) == 1.0
    assert U.beat_level(62, 120) == 2.0  # a slow song danced on its half beats
    assert U.beat_level(240, 125) == 0.5
    assert U.beat_level(150, 100) is None  # 1.5x: at no level within the warp range
    rng = np.random.default_rng(3)
    m = stepping(120, 34, 5.0)
    units = U.cut(m, {"period_s": 0.5, "beat0_s": 5.0 / FPS, "bar0_s": 5.0 / FPS}, "s", "pop")
    grid = U.song_grid(62, 32)
    dance, seams, tags = U.compose(units, grid, rng, 62)
    assert len(tags) == len(seams) + 1 and all(a != b for a, b in zip(tags, tags[1:], strict=False))
    per_unit = np.diff([0, *seams])
    assert len(seams) >= 6 and np.all(np.abs(per_unit[1:] - 4 * 60 * FPS / 62) < 2)  # an 8-count in 4 song beats
    with pytest.raises(ValueError, match="no unit plays at 170"):
        U.compose(units, U.song_grid(170, 32), rng, 170)


def test_distinct_drops_a_move_danced_again_at_another_tempo():
    g = {"period_s": 0.5, "beat0_s": 5.0 / FPS, "bar0_s": 5.0 / FPS}
    a = U.cut(stepping(120, 10, 5.0), g, "a", "pop", settle=0)[:1]
    b = U.cut(stepping(100, 10, 5.0), {**g, "period_s": 0.6}, "b", "pop", settle=0)[:1]  # the same, slower
    other = stepping(120, 10, 5.0)
    other[:, 16 * 9 : 17 * 9] = stepping(120, 10, 5.0)[:, 18 * 9 : 19 * 9]  # the left shoulder moves as the elbow
    c = U.cut(other, g, "c", "pop", settle=0)[:1]
    assert [u.source for u in U.distinct(a + b + c)] == ["a", "c"]


def test_units_only_inside_the_kept_ranges():
    per = 60.0 * FPS / 120
    m = stepping(120, 40, 7.0)
    grid = {"period_s": 0.5, "beat0_s": 7.0 / FPS, "bar0_s": 7.0 / FPS}
    every = U.cut(m, grid, "seq", "pop", settle=0)
    keep = [(0, int(7 + 8 * per) + 2), (int(7 + 16 * per) - 1, len(m))]  # the second 8-count cut out
    some = U.cut(m, grid, "seq", "pop", settle=0, ranges=keep)
    assert [u.tag for u in some] == [u.tag for i, u in enumerate(every) if i != 1]
    assert [u.tag for u in every][:3] == ["seq@0", "seq@8", "seq@16"]


def test_a_unit_whose_stops_do_not_read_on_the_beat_is_left_out():
    rng = np.random.default_rng(4)
    g = {"period_s": 0.5, "beat0_s": 5.0 / FPS, "bar0_s": 5.0 / FPS}
    on = stepping(120, 18, 5.0)
    off = on.copy()
    n = len(off)
    aa = np.cumsum(rng.normal(scale=0.05, size=(n, 24, 3)), 0)  # a wander with no beat, over the second 8-count
    wander = axis_angle_to_matrix(np.apply_along_axis(lambda x: np.convolve(x, np.ones(9) / 9, "same"), 0, aa))
    half = int(5 + 8 * 30)
    off[half:, :216] = wander.reshape(n, -1)[half:]
    tags = [u.tag for u in U.cut(off, g, "s", "pop")]
    assert "s@0" in tags and "s@8" not in tags
    assert "s@8" in [u.tag for u in U.cut(off, g, "s", "pop", agree=0)]
