// Foot lock: where a move plants a foot, the foot stays where it landed, whatever the blend into the move or the
// root's drift does to the leg above it (spec/motion.json "foot_lock"). A two-bone IK on hip and knee; the ankle
// keeps its world orientation, so the foot stays flat as it was.
//   const planted = plantedFeet(frames, first, n, rule);   // from the move's own frames: which foot is down, when
//   lockFeet(out, first, n, planted, rule);                // the output's frames [first, first + n) held to it

import spec from '../../spec/motion.json';
import { forwardKinematics } from './fk.ts';
import { DIM as D, ROT_DIMS as ROT } from './motion.ts';
import { jointIndex, NUM_JOINTS, PARENTS } from './skeleton.ts';

const RULE = spec.foot_lock;
/** hip, knee, ankle and the lowest joints of each foot: left, right */
const LEGS = [
  { hip: jointIndex('left_hip'), knee: jointIndex('left_knee'), ankle: jointIndex('left_ankle'), low: [jointIndex('left_ankle'), jointIndex('left_foot')] },
  {
    hip: jointIndex('right_hip'),
    knee: jointIndex('right_knee'),
    ankle: jointIndex('right_ankle'),
    low: [jointIndex('right_ankle'), jointIndex('right_foot')],
  },
];

const pos = new Float64Array(NUM_JOINTS * 3),
  G = new Float64Array(NUM_JOINTS * 9);

// frames, frame f -> FK of it into pos and G
function fk(x: Float32Array, f: number): void {
  forwardKinematics(x, x, pos, f * D, f * D + ROT, 0, G);
}

/** frames [first, first + n) of a move, fps -> for each foot, whether it is planted at each of those frames: its
 * lowest joint within height_m of the floor and moving slower than speed_mps (horizontally, from the frame before) */
export function plantedFeet(x: Float32Array, first: number, n: number, fps: number): Uint8Array[] {
  const out = LEGS.map(() => new Uint8Array(n));
  const prev = LEGS.map(() => [Number.NaN, Number.NaN]);
  for (let k = -1; k < n; k++) {
    if (first + k < 0) continue;
    fk(x, first + k);
    LEGS.forEach((leg, i) => {
      const j = leg.low[pos[3 * leg.low[0] + 1] <= pos[3 * leg.low[1] + 1] ? 0 : 1];
      const px = pos[3 * j],
        pz = pos[3 * j + 2];
      if (k >= 0) {
        const v = Math.hypot(px - prev[i][0], pz - prev[i][1]) * fps;
        out[i][k] = pos[3 * j + 1] <= RULE.height_m && v <= RULE.speed_mps ? 1 : 0;
      }
      prev[i] = [px, pz];
    });
  }
  return out;
}

// 3x3 helpers on row-major arrays
function mul(a: ArrayLike<number>, ao: number, b: ArrayLike<number>, bo: number, out: Float64Array): Float64Array {
  for (let r = 0; r < 3; r++)
    for (let c = 0; c < 3; c++) out[3 * r + c] = a[ao + 3 * r] * b[bo + c] + a[ao + 3 * r + 1] * b[bo + 3 + c] + a[ao + 3 * r + 2] * b[bo + 6 + c];
  return out;
}
function transpose(a: ArrayLike<number>, ao: number): Float64Array {
  const t = new Float64Array(9);
  for (let r = 0; r < 3; r++) for (let c = 0; c < 3; c++) t[3 * c + r] = a[ao + 3 * r + c];
  return t;
}
// unit vectors a -> b: the rotation taking a to b (about a x b), as a matrix
function between(a: number[], b: number[]): Float64Array {
  const ax = a[1] * b[2] - a[2] * b[1],
    ay = a[2] * b[0] - a[0] * b[2],
    az = a[0] * b[1] - a[1] * b[0];
  const s = Math.hypot(ax, ay, az),
    c = a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
  return axisAngle(s > 1e-12 ? [ax / s, ay / s, az / s] : [1, 0, 0], Math.atan2(s, c));
}
function axisAngle(u: number[], t: number): Float64Array {
  const c = Math.cos(t),
    s = Math.sin(t),
    C = 1 - c;
  const [x, y, z] = u;
  return Float64Array.of(
    c + x * x * C,
    x * y * C - z * s,
    x * z * C + y * s,
    y * x * C + z * s,
    c + y * y * C,
    y * z * C - x * s,
    z * x * C - y * s,
    z * y * C + x * s,
    c + z * z * C,
  );
}
const sub = (j: number, k: number) => [pos[3 * j] - pos[3 * k], pos[3 * j + 1] - pos[3 * k + 1], pos[3 * j + 2] - pos[3 * k + 2]];
const norm = (v: number[]) => {
  const n = Math.hypot(v[0], v[1], v[2]) || 1;
  return [v[0] / n, v[1] / n, v[2] / n];
};

// frame o of x, a leg, its world rotation delta at a joint -> that joint's local rotation turned by it in world space
function turnJoint(x: Float32Array, o: number, j: number, delta: Float64Array): void {
  const p = PARENTS[j];
  const Gp = p >= 0 ? G.subarray(p * 9, p * 9 + 9) : Float64Array.of(1, 0, 0, 0, 1, 0, 0, 0, 1);
  // R_j' = Gp^T delta Gp R_j
  const t = mul(mul(transpose(Gp, 0), 0, delta, 0, new Float64Array(9)), 0, Gp, 0, new Float64Array(9));
  const r = mul(t, 0, x, o + 9 * j, new Float64Array(9));
  for (let i = 0; i < 9; i++) x[o + 9 * j + i] = r[i];
}

/** frame f of x, a leg, a world target for its ankle -> hip and knee turned so the ankle reaches it (as near as the
 * leg's length allows), the ankle's world rotation kept */
function reach(x: Float32Array, f: number, leg: (typeof LEGS)[number], target: number[]): void {
  const o = f * D;
  fk(x, f);
  const Ga = G.slice(leg.ankle * 9, leg.ankle * 9 + 9);
  const l1 = Math.hypot(...sub(leg.knee, leg.hip)),
    l2 = Math.hypot(...sub(leg.ankle, leg.knee));
  const h = [pos[3 * leg.hip], pos[3 * leg.hip + 1], pos[3 * leg.hip + 2]];
  const toT = [target[0] - h[0], target[1] - h[1], target[2] - h[2]];
  const d = Math.min(Math.max(Math.hypot(...toT), Math.abs(l1 - l2) + 1e-4), l1 + l2 - 1e-4);
  // 1. the knee: its interior angle to the one whose chord is d, about the leg's bend axis
  const kh = sub(leg.hip, leg.knee),
    ka = sub(leg.ankle, leg.knee);
  const now = Math.acos(Math.min(Math.max((kh[0] * ka[0] + kh[1] * ka[1] + kh[2] * ka[2]) / (l1 * l2), -1), 1));
  const want = Math.acos(Math.min(Math.max((l1 * l1 + l2 * l2 - d * d) / (2 * l1 * l2), -1), 1));
  let axis = [kh[1] * ka[2] - kh[2] * ka[1], kh[2] * ka[0] - kh[0] * ka[2], kh[0] * ka[1] - kh[1] * ka[0]];
  if (Math.hypot(...axis) < 1e-9) axis = [G[leg.hip * 9], G[leg.hip * 9 + 3], G[leg.hip * 9 + 6]]; // straight: the hip's x
  turnJoint(x, o, leg.knee, axisAngle(norm(axis), want - now));
  // 2. the hip: the chord from hip to ankle onto the target
  fk(x, f);
  turnJoint(x, o, leg.hip, between(norm(sub(leg.ankle, leg.hip)), norm(toT)));
  // 3. the ankle: its world rotation as before (its local rotation under the knee's new world rotation)
  fk(x, f);
  const r = mul(transpose(G, leg.knee * 9), 0, Ga, 0, new Float64Array(9));
  for (let i = 0; i < 9; i++) x[o + 9 * leg.ankle + i] = r[i];
}

/** frames x, [first, first + n), each foot's planted flags over them -> over each planted run the joint the foot
 * stands on (its lowest at the run's first frame: the ankle or the ball of the foot) held where it was then, the leg
 * reaching for it (the ankle moved by the same offset), and let go over release_frames after it (the offset eased
 * out) */
export function lockFeet(x: Float32Array, first: number, n: number, planted: Uint8Array[]): void {
  LEGS.forEach((leg, i) => {
    const p = planted[i];
    let hold: number[] | null = null,
      on = leg.ankle,
      offset: number[] | null = null,
      since = 0;
    for (let k = 0; k < n; k++) {
      const f = first + k;
      fk(x, f);
      const ankle = [pos[3 * leg.ankle], pos[3 * leg.ankle + 1], pos[3 * leg.ankle + 2]];
      if (p[k]) {
        if (!hold) {
          on = leg.low[pos[3 * leg.low[0] + 1] <= pos[3 * leg.low[1] + 1] ? 0 : 1];
          hold = [pos[3 * on], pos[3 * on + 1], pos[3 * on + 2]];
        }
        offset = [hold[0] - pos[3 * on], hold[1] - pos[3 * on + 1], hold[2] - pos[3 * on + 2]];
        since = 0;
        reach(x, f, leg, [ankle[0] + offset[0], ankle[1] + offset[1], ankle[2] + offset[2]]);
        continue;
      }
      hold = null;
      if (!offset) continue;
      since++;
      if (since > RULE.release_frames) {
        offset = null;
        continue;
      }
      const w = 0.5 * (1 + Math.cos((Math.PI * since) / (RULE.release_frames + 1)));
      reach(x, f, leg, [ankle[0] + w * offset[0], ankle[1] + w * offset[1], ankle[2] + w * offset[2]]);
    }
  });
}
