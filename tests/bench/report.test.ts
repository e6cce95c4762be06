// bench/report.ts: the README section holds the figures of the results it is given, beside their targets, and is
// written only between its markers.
import { describe, expect, it } from 'vitest';
import { type BenchResults, benchRows, benchSection, replaceSection } from '../../bench/report.ts';

const timing = (generateMs: number) => ({ frames: 3600, seedMs: 90, featuresMs: 1100, firstGeneratedMs: 1000, generateMs, totalMs: generateMs + 400 });
const perFrame = { poseMs: 1, panelMs: 0.2, stageMs: 2, panelDrawsPerS: 8 };
const results: BenchResults = {
  date: '2026-12-21T11:43:41.824Z',
  machine: '2 cores, AMD EPYC',
  models: '0.8.0',
  quick: true,
  loadavgAtStart: [1.08, 1.77, 2.53],
  worker: {
    dec: { decodeMs: 68.9, seconds: 60 },
    first: timing(810),
    full: timing(600), // 60 s of dance in 0.6 s: 100x
    baseline: timing(1500),
    warm: timing(540),
    long: timing(800),
    peakBytes: 13870629,
  },
  app: {
    firstFramesMs: 27.6,
    firstMovingMs: 282.9,
    dropToReadyMs: 212.9,
    renderFps: 9.8,
    renderFpsQuiet: 20.5, // under the 24 fps target
    loadavg: [1.78, 2.43, 2.56],
    video: { seconds: 40, madeInS: 25.3, size: [631, 367], file: 'app-nonstop.webm' },
    busyPerFrame: perFrame,
    quietPerFrame: perFrame,
  },
  node_ms_per_step: { full: 13.7, baseline: 17.4 },
  native_ms_per_step: { full: 10, baseline: 2.8 },
  web_ms_per_step: { full: 3.2, baseline: 8.3 },
  draw: { gpuMs: 43.1, planeMs: 20.3, cpuMs: 15.9, size: [631, 367], software: true, cpuSkin: true, triangles: 0.3, floor: 'rows' },
  bytes: { models: 33908972, ortWasm: 14848852 },
};

describe('bench report', () => {
  it('puts each figure beside its target and says which targets are met', () => {
    const rows = benchRows(results);
    const row = (what: string) => rows.find((r) => r.what.startsWith(what))!;
    expect(row('speed full')).toMatchObject({ value: '100.0x', target: '>= 20x', met: true });
    expect(row('app: fps after generation')).toMatchObject({ value: '20.5 fps', met: false });
    expect(row('app: Download video')).toMatchObject({ value: '1.58x real time', met: true });
    expect(row('features 60 s').met).toBeUndefined(); // a 60-s song is not the 180-s target's song
    const section = benchSection(results);
    expect(section).toContain('Models 0.8.0, `npm run bench -- --quick` (60-s songs) on 2 cores, AMD EPYC, 2026-12-21 11:43 UTC');
    expect(section).toContain('Targets met: 4 of 5');
    expect(section).toContain('| app: fps after generation | 20.5 fps | >= 24 fps: **not met** |');
    expect(section).toContain(
      '| ms per drawn frame: GPU-skinned, floor plane / CPU-skinned, plane / the page (631 x 367, software WebGL) | 43.1 / 20.3 / 15.9 |',
    );
  });

  it('the model bytes: fetched before the first moving frame and shipped, beside the goal (none in older results)', () => {
    const row = (r: BenchResults, what: string) => benchRows(r).find((x) => x.what.startsWith(what))!;
    const largest = { genre: 'house', bytes: 3.05e6 };
    const withBytes = { ...results, bytes: { models: 64e6, ortWasm: 14848852, firstFrame: 9.66e6, goal: 10e6, largest } };
    expect(row(withBytes, 'model files fetched before the first moving frame')).toMatchObject({
      value: '9.66 MB / 3.05 MB (house)',
      target: '<= 10.00 MB',
      met: true,
    });
    const over = { ...withBytes, bytes: { ...withBytes.bytes, largest: { genre: 'pop', bytes: 12e6 } } };
    expect(row(over, 'model files fetched before the first moving frame').met).toBe(false);
    // what the build ships is fetched a genre at a time: a figure, not a target
    expect(row(withBytes, 'model files the build ships')).toMatchObject({ value: '64.00 MB / 14.8 MB', target: '' });
    expect(row(results, 'model files fetched before the first moving frame')).toMatchObject({ value: '-', target: '', met: undefined });
  });

  it('writes only between its markers, and names the file when they are missing', () => {
    const text = 'intro\n<!-- bench:begin (generated) -->\nold figures\n<!-- bench:end -->\nafter\n';
    expect(replaceSection(text, 'bench', 'new figures')).toBe('intro\n<!-- bench:begin (generated) -->\nnew figures\n<!-- bench:end -->\nafter\n');
    expect(() => replaceSection('no markers', 'bench', 'x', 'README.md')).toThrow(/README.md: no <!-- bench:begin -->/);
  });
});
