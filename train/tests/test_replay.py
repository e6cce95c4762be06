"""Replays: a looping dance replays, a dance that never comes back does not."""

import numpy as np

from nonstop.eval.viewer.replay import replays
from nonstop.rotations import axis_angle_to_matrix
from nonstop.spec import FPS


def wander(rng, seconds: float) -> tuple[np.ndarray, np.ndarray]:
    """smooth joint angles that drift without returning (a random walk, smoothed), and a drifting, turning root."""
    T = int(seconds * FPS)
    aa = np.cumsum(rng.normal(scale=0.02, size=(T, 24, 3)), 0)
    k = np.ones(15) / 15
    aa = np.apply_along_axis(lambda x: np.convolve(x, k, "same"), 0, aa)
    trans = np.cumsum(rng.normal(scale=0.005, size=(T, 3)), 0)
    return axis_angle_to_matrix(aa), trans


def test_a_loop_replays_and_a_wandering_dance_does_not():
    rng = np.random.default_rng(0)
    R, t = wander(rng, 40)
    r = replays(R, t)
    assert r["share"] == 0.0 and r["longest_s"] == 0.0 and r["windows"] > 100
    # 6 s of it played five times, each copy turned and moved elsewhere on the floor
    n = 6 * FPS
    turn = axis_angle_to_matrix(np.array([0, 1.3, 0]))
    Rl = np.concatenate([R[:n]] * 5)
    Rl[n : 2 * n, 0] = turn @ Rl[n : 2 * n, 0]
    tl = np.concatenate([t[:n] + [i * 2.0, 0, 0] for i in range(5)])
    r = replays(Rl, tl)
    assert r["share"] > 0.6 and r["longest_s"] >= 10  # the turned copy breaks the run at its seams
    # a loop shorter than the gap is still a replay from its second loop on, at twice the gap
    short = replays(np.concatenate([R[: 3 * FPS]] * 8), np.concatenate([t[: 3 * FPS]] * 8))
    assert short["share"] > 0.5
