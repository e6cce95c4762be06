// The live meter's numbers (src/ui/meter.ts; drawing is left to the browser): a dance that trembles in place is not
// frozen, so the freezing rate alone calls it lively, but its jitter lies far above the ground truth's band; a smooth
// dance's jitter lies inside it. The jitter shown at a song time is the sample of the last window ending by then; a
// track forgotten (another comparison chosen) starts again from nothing.
import { readFileSync } from 'node:fs';
import { describe, expect, it } from 'vitest';
import { JITTER, jitter } from '../../src/motion/jitter.ts';
import { createClip, DIM, ROT_DIMS } from '../../src/motion/motion.ts';
import { createMeter } from '../../src/ui/meter.ts';
import { axisAngleToMatrix } from '../motion/conversions.ts';
import { randomMotion } from '../motion/helpers.ts';

const manifest = JSON.parse(readFileSync(new URL('../../models/manifest.json', import.meta.url), 'utf8'));
const thresholds = { poseThreshold: manifest.freezing.pose_threshold, transThreshold: manifest.freezing.trans_threshold };
const canvas = {} as HTMLCanvasElement; // only draw() touches it

// frames -> every joint rocking +-0.05 rad about x from frame to frame, the body walking 0.2 m/s: vibration, not a freeze
function trembling(frames: number): Float32Array {
  const clip = createClip(frames),
    data = new Float32Array(frames * DIM);
  for (let f = 0; f < frames; f++) {
    for (let j = 0; j < 24; j++) axisAngleToMatrix([f % 2 ? 0.05 : -0.05, 0.1 * j, 0], clip.data, 0, f * DIM + j * 9);
    clip.data.set([0, 0.95, (0.2 * f) / 60], f * DIM + ROT_DIMS);
  }
  data.set(clip.data);
  return data;
}

describe('live meter', () => {
  it("is not fooled by vibration: a trembling dance is never frozen, yet its jitter is far above the truth's band", () => {
    const meter = createMeter(canvas, thresholds);
    meter.reset(10);
    const shaky = trembling(600);
    meter.add('compare', shaky, 0, 600);
    expect(meter.windows('compare')).toHaveLength(10);
    expect(meter.rate('compare')).toBe(0);
    const j = meter.jitter('compare', 10)!;
    expect(j).toBeGreaterThan(3 * JITTER.truthBand[1]);

    const smooth = randomMotion(600, 4, 0.6);
    meter.add('nonstop', new Float32Array(smooth.data), 0, 600);
    const s = meter.jitter('nonstop', 10)!;
    expect(s).toBeGreaterThanOrEqual(JITTER.truthBand[0] - 0.05);
    expect(s).toBeLessThanOrEqual(JITTER.truthBand[1]);
    // the figure at 10 s is the jitter of the last window_s seconds, seconds 6-10
    const last = { frames: JITTER.window, data: smooth.data.subarray((600 - JITTER.window) * DIM) };
    expect(s).toBeCloseTo(jitter(last)!, 5);

    // another comparison: its track is forgotten, Nonstop's kept
    meter.forget('compare');
    expect(meter.windows('compare')).toHaveLength(0);
    expect(meter.jitter('compare', 10)).toBeNull();
    expect(meter.windows('nonstop')).toHaveLength(10);
    meter.add('compare', shaky, 0, 600);
    expect(meter.windows('compare')).toHaveLength(10);
  });

  it('shows the sample of the last window ending by the playhead, the latest past the generated end, and resets', () => {
    const meter = createMeter(canvas, thresholds);
    meter.reset(20);
    const clip = randomMotion(600, 7, 0.8),
      data = new Float32Array(clip.data);
    meter.add('nonstop', data, 0, 300); // 5 s generated
    expect(meter.jitter('nonstop', 0.99)).toBeNull(); // no window has ended yet
    expect(meter.jitter('compare', 3)).toBeNull(); // nothing generated
    // at 3.5 s: the window ending at 3 s, over frames [0, 180) (under window_s seconds so far)
    expect(meter.jitter('nonstop', 3.5)).toBeCloseTo(jitter({ frames: 180, data: clip.data.subarray(0, 180 * DIM) })!, 5);
    const at5 = meter.jitter('nonstop', 5)!;
    expect(meter.jitter('nonstop', 12)).toBe(at5); // past what is generated: the latest sample
    meter.add('nonstop', data, 0, 600); // frames already fed are not fed twice
    expect(meter.jitter('nonstop', 5)).toBe(at5);
    expect(meter.jitter('nonstop', 10)).not.toBe(at5);
    meter.reset(20);
    expect(meter.jitter('nonstop', 5)).toBeNull();
  });
});
