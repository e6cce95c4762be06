"""nonstop.noise against the known answers pinned in spec/README.md "Takes (noise input)" and tests/model/noise.test.ts."""

import math

import numpy as np
import pytest

from nonstop.noise import MAX_TAKE, Mulberry32, TakeNoise, check_take, take_noise

# the first four mulberry32 outputs as 32-bit integers (tests/model/noise.test.ts KNOWN)
KNOWN = {
    0: [1144304738, 1416247, 958946056, 627933444],
    1: [2693262067, 11749833, 2265367787, 4213581821],
    7: [50271532, 266108690, 4195786334, 3002305430],
    MAX_TAKE: [3850105811, 813802916, 3073704848, 4054706436],
}
# take 0's first normals (noise.test.ts, from the known uniforms)
TAKE0 = [0.7871846599200555, 0.0016309335012816644, 0.43143961704601397, 0.5649690575787788]


@pytest.mark.parametrize("seed", list(KNOWN))
def test_mulberry32_known_outputs(seed):
    g = Mulberry32(seed)
    assert [g.next_u32() for _ in KNOWN[seed]] == KNOWN[seed]
    g = Mulberry32(seed)
    assert [g.next() for _ in KNOWN[seed]] == [x / 2**32 for x in KNOWN[seed]]


def test_uniforms_in_range():
    for seed in (0, 2, 0x80000000, MAX_TAKE):
        g = Mulberry32(seed)
        u = [g.next() for _ in range(2000)]
        assert all(0 <= x < 1 for x in u)


def test_box_muller_take0():
    n = TakeNoise(0)
    got = [n.next() for _ in TAKE0]
    assert np.allclose(got, TAKE0, rtol=0, atol=1e-13)
    u = [x / 2**32 for x in KNOWN[0]]
    r = math.sqrt(-2 * math.log(1 - u[0]))
    assert got[0] == pytest.approx(r * math.cos(2 * math.pi * u[1]), abs=1e-15)
    assert got[1] == pytest.approx(r * math.sin(2 * math.pi * u[1]), abs=1e-15)
    # fed as float32: the same rounding as Float32Array.from(want)
    assert np.array_equal(TakeNoise(0).fill(4), np.array(TAKE0, dtype=np.float32))


def test_take_noise_rows_are_one_stream():
    # odd D_n: a pair's second normal opens the next step's row
    a = take_noise(5, 3, 7)
    assert a.shape == (3, 7) and a.dtype == np.float32
    assert np.array_equal(a.reshape(-1), TakeNoise(5).fill(21))
    assert np.array_equal(take_noise(5, 2, 7), a[:2])
    assert not np.array_equal(take_noise(6, 3, 7), a)
    assert np.array_equal(take_noise(0, 1, 4)[0], np.array(TAKE0, dtype=np.float32))


def test_statistics():
    x = take_noise(3, 1, 100_000)[0].astype(np.float64)
    assert np.isfinite(x).all()
    assert abs(x.mean()) < 0.015 and abs(x.var() - 1) < 0.025
    assert abs((np.abs(x) < 1).mean() - 0.6827) < 0.006


def test_take_checked():
    for t in (0, 1, MAX_TAKE, np.uint32(7)):
        assert check_take(t) == int(t)
    for t in (-1, 1.5, 2**32, float("nan"), True):
        with pytest.raises(ValueError, match="a take is a whole number from 0 to 4294967295"):
            TakeNoise(t)
