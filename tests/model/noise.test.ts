// noise.ts (spec/README.md "Takes (noise input)"): mulberry32 known answers, Box-Muller normals in order n0, n1, ...,
// their statistics, and fill() being deterministic per take.
import { describe, expect, it } from 'vitest';
import { checkTake, MAX_TAKE, Mulberry32, TakeNoise } from '../../src/model/noise.ts';

// Known answers: the first four outputs as 32-bit integers (uniform = value / 2^32). Computed once and checked by a
// second method: Python's arbitrary-precision integers, (a * b) & 0xFFFFFFFF for Math.imul and & 0xFFFFFFFF after the
// addition (seed 0: 1144304738 / 2^32 = 0.26642920868471265, the widely quoted first value of mulberry32(0)).
const KNOWN: Record<number, number[]> = {
  0: [1144304738, 1416247, 958946056, 627933444],
  1: [2693262067, 11749833, 2265367787, 4213581821],
  7: [50271532, 266108690, 4195786334, 3002305430],
  [MAX_TAKE]: [3850105811, 813802916, 3073704848, 4054706436], // the state wraps past 2^32 on the first step
};

// A second method for more outputs: the same recurrence in BigInt, modulo 2^32 spelled out (no int32 coercions).
function bigMulberry(seed: number, n: number): number[] {
  const M = 0xffffffffn,
    mul = (a: bigint, b: bigint) => (a * b) & M,
    out: number[] = [];
  let s = BigInt(seed);
  for (let i = 0; i < n; i++) {
    s = (s + 0x6d2b79f5n) & M;
    let z = s;
    z = mul(z ^ (z >> 15n), z | 1n);
    z ^= (z + mul(z ^ (z >> 7n), z | 61n)) & M;
    out.push(Number((z ^ (z >> 14n)) & M));
  }
  return out;
}

describe('mulberry32', () => {
  it.each(Object.keys(KNOWN).map(Number))('seed %d: the known first outputs', (seed) => {
    const g = new Mulberry32(seed);
    expect(KNOWN[seed].map(() => g.next())).toEqual(KNOWN[seed].map((x) => x / 4294967296));
  });

  it('matches the BigInt recurrence over 2000 outputs for several seeds, always in [0, 1)', () => {
    for (const seed of [0, 1, 2, 12345, 0x7fffffff, 0x80000000, MAX_TAKE]) {
      const g = new Mulberry32(seed),
        want = bigMulberry(seed, 2000);
      const got = want.map(() => g.next());
      expect(got.map((u) => u * 4294967296)).toEqual(want);
      expect(got.every((u) => u >= 0 && u < 1)).toBe(true);
    }
  });
});

describe('TakeNoise (Box-Muller normals)', () => {
  it('take 0: n0, n1 from the first pair of uniforms, then the next pair (u1 = 1 - u)', () => {
    // from the known uniforms of seed 0: u1 = 1 - 1144304738/2^32, u2 = 1416247/2^32, ...
    const want = [0.7871846599200555, 0.0016309335012816644, 0.43143961704601397, 0.5649690575787788];
    const n = new TakeNoise(0);
    const got = want.map(() => n.next());
    got.forEach((x, i) => expect(x).toBeCloseTo(want[i], 12));
    // and from the formula on the pinned uniforms
    const u = KNOWN[0].map((x) => x / 4294967296),
      r = Math.sqrt(-2 * Math.log(1 - u[0]));
    expect(got[0]).toBeCloseTo(r * Math.cos(2 * Math.PI * u[1]), 14);
    expect(got[1]).toBeCloseTo(r * Math.sin(2 * Math.PI * u[1]), 14);
    // fill() rounds the same values to float32
    expect(Array.from(new TakeNoise(0).fill(new Float32Array(4)))).toEqual(Array.from(Float32Array.from(want)));
  });

  it('100k draws: mean 0, variance 1, about 68.3% within one standard deviation, all finite', () => {
    const x = new TakeNoise(3).fill(new Float32Array(100_000));
    let s = 0,
      s2 = 0,
      in1 = 0;
    for (const v of x) {
      s += v;
      s2 += v * v;
      if (Math.abs(v) < 1) in1++;
    }
    const mean = s / x.length,
      variance = s2 / x.length - mean * mean;
    expect(x.every(Number.isFinite)).toBe(true);
    expect(Math.abs(mean)).toBeLessThan(0.015); // std error 0.0032
    expect(Math.abs(variance - 1)).toBeLessThan(0.025); // std error 0.0045
    expect(Math.abs(in1 / x.length - 0.6827)).toBeLessThan(0.006); // std error 0.0015
  });

  it('fill() is deterministic per take, differs between takes, and continues one stream across fills (odd sizes too)', () => {
    const a = new TakeNoise(5),
      b = new TakeNoise(5),
      c = new TakeNoise(6);
    const fa = Array.from(a.fill(new Float32Array(7))),
      fb = Array.from(b.fill(new Float32Array(7)));
    expect(fa).toEqual(fb);
    expect(Array.from(c.fill(new Float32Array(7)))).not.toEqual(fa);
    // 7 + 7 = the first 14 of one stream: the pair's second normal carries over into the next fill
    const whole = Array.from(new TakeNoise(5).fill(new Float32Array(14)));
    expect([...fa, ...Array.from(a.fill(new Float32Array(7)))]).toEqual(whole);
    // the same buffer is refilled in place (no allocation), and gets new values
    const buf = new Float32Array(4),
      first = Array.from(new TakeNoise(9).fill(buf));
    const n = new TakeNoise(9);
    expect(n.fill(buf)).toBe(buf);
    expect(Array.from(buf)).toEqual(first);
    expect(Array.from(n.fill(buf))).not.toEqual(first);
  });

  it('takes are unsigned 32-bit integers: anything else is a clear error', () => {
    for (const t of [0, 1, MAX_TAKE]) expect(checkTake(t)).toBe(t);
    for (const t of [-1, 1.5, 2 ** 32, NaN, Infinity]) {
      expect(() => new TakeNoise(t)).toThrow(`take ${t}: a take is a whole number from 0 to 4294967295`);
    }
  });
});
