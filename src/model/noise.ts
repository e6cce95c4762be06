// The predictor's per-step random input ("takes", spec/README.md "Takes (noise input)"), defined bit for bit so Python
// can reproduce it: mulberry32 uniforms seeded with the take number, Box-Muller standard normals in order n0, n1, ...
// new TakeNoise(take).fill(out) -> out holds the next out.length normals (no allocation).

/** Largest take number: takes are unsigned 32-bit integers (the PRNG's seed). */
export const MAX_TAKE = 0xffffffff;

/** Throws a clear error unless `take` is an integer in [0, 2^32 - 1]; returns it. */
export function checkTake(take: number): number {
  if (typeof take !== 'number' || !Number.isInteger(take) || take < 0 || take > MAX_TAKE) {
    throw new Error(`take ${String(take)}: a take is a whole number from 0 to ${MAX_TAKE}`);
  }
  return take;
}

/** mulberry32: 32-bit state, seeded with an unsigned 32-bit integer; next() -> a uniform in [0, 1) (multiple of 2^-32). */
export class Mulberry32 {
  private state: number;
  constructor(seed: number) {
    this.state = seed >>> 0;
  }
  next(): number {
    this.state = (this.state + 0x6d2b79f5) >>> 0;
    let z = this.state;
    z = Math.imul(z ^ (z >>> 15), z | 1);
    z ^= z + Math.imul(z ^ (z >>> 7), z | 61);
    return ((z ^ (z >>> 14)) >>> 0) / 4294967296;
  }
}

/** Standard normals by Box-Muller from mulberry32(take): each pair of uniforms u, u2 gives u1 = 1 - u in (0, 1],
 * n0 = sqrt(-2 ln u1) cos(2 pi u2), n1 = sqrt(-2 ln u1) sin(2 pi u2), consumed in order n0, n1, n0', n1', ...
 * (so with an odd fill length the pair's second normal opens the next fill). Computed in float64. */
export class TakeNoise {
  private readonly u: Mulberry32;
  private spare = 0;
  private hasSpare = false;
  constructor(take: number) {
    this.u = new Mulberry32(checkTake(take));
  }
  /** The next standard normal. */
  next(): number {
    if (this.hasSpare) {
      this.hasSpare = false;
      return this.spare;
    }
    const u1 = 1 - this.u.next(),
      u2 = this.u.next();
    const r = Math.sqrt(-2 * Math.log(u1)),
      a = 2 * Math.PI * u2;
    this.spare = r * Math.sin(a);
    this.hasSpare = true;
    return r * Math.cos(a);
  }
  /** Fills `out` with the next out.length normals (rounded to float32) and returns it. */
  fill(out: Float32Array): Float32Array {
    for (let i = 0; i < out.length; i++) out[i] = this.next();
    return out;
  }
}
