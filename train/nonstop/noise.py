"""The predictor's per-step random input ("takes", spec/README.md "Takes (noise input)"): the Python twin of
src/model/noise.ts, bit for bit. mulberry32 uniforms seeded with the take (32-bit integer arithmetic), Box-Muller
standard normals in float64 consumed as one stream n0, n1, n0', n1', ..., rounded to float32 when fed.

take_noise(take, steps, dim) -> (steps, dim) float32: row r is what the loop's step r (the first after the seed) feeds.
"""

import math

import numpy as np

MAX_TAKE = 0xFFFFFFFF
_M = 0xFFFFFFFF


def check_take(take) -> int:
    """-> take, or a ValueError unless it is an integer in [0, 2^32 - 1] (noise.ts checkTake's message)."""
    if isinstance(take, bool) or not isinstance(take, (int, np.integer)) or not 0 <= int(take) <= MAX_TAKE:
        raise ValueError(f"take {take}: a take is a whole number from 0 to {MAX_TAKE}")
    return int(take)


class Mulberry32:
    """32-bit state seeded with an unsigned 32-bit integer; next_u32() -> the next output, next() -> it / 2^32."""

    def __init__(self, seed: int):
        self.state = int(seed) & _M

    def next_u32(self) -> int:
        self.state = (self.state + 0x6D2B79F5) & _M
        z = self.state
        z = ((z ^ (z >> 15)) * (z | 1)) & _M  # Math.imul
        z ^= (z + (((z ^ (z >> 7)) * (z | 61)) & _M)) & _M
        return (z ^ (z >> 14)) & _M

    def next(self) -> float:
        return self.next_u32() / 4294967296.0


class TakeNoise:
    """Standard normals of one take, in noise.ts's order: each pair of uniforms u, u2 gives u1 = 1 - u,
    n0 = sqrt(-2 ln u1) cos(2 pi u2), n1 = sqrt(-2 ln u1) sin(2 pi u2) (float64); a pair may span two fills."""

    def __init__(self, take: int):
        self.u = Mulberry32(check_take(take))
        self.spare = None

    def next(self) -> float:
        if self.spare is not None:
            s, self.spare = self.spare, None
            return s
        u1 = 1.0 - self.u.next()
        u2 = self.u.next()
        r, a = math.sqrt(-2.0 * math.log(u1)), 2.0 * math.pi * u2
        self.spare = r * math.sin(a)
        return r * math.cos(a)

    def fill(self, n: int) -> np.ndarray:
        """-> the next n normals, float32."""
        return np.array([self.next() for _ in range(n)], dtype=np.float64).astype(np.float32)


def take_noise(take: int, steps: int, dim: int) -> np.ndarray:
    """take, number of generation steps, D_n -> (steps, dim) float32: the noise the app feeds step by step."""
    return TakeNoise(take).fill(steps * dim).reshape(steps, dim)
