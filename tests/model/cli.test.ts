// The real CLI (`npm run generate` = tsx src/model/cli.ts) on a synthetic song made here, with the real exported models:
// a BVH of 60 x duration frames (+-1) that three's BVHLoader reads, no NaN, a JSON summary; bad input exits non-zero.

import { execFile } from 'node:child_process';
import { cpSync, mkdtempSync, readFileSync, writeFileSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join, resolve } from 'node:path';
import { BVHLoader } from 'three/examples/jsm/loaders/BVHLoader.js';
import { beforeAll, describe, expect, it } from 'vitest';
import { decodeAudioFile } from '../../src/audio/decode-node.ts';
import { computeFeatures } from '../../src/audio/features.ts';
import { encodeNpy } from '../../src/audio/npy.ts';
import { encodeWav } from '../../src/audio/wav.ts';
import { framesForSong } from '../../src/model/generate.ts';

const REPO = resolve(__dirname, '../..');
const MODELS = process.env.NONSTOP_MODELS_DIR ?? join(REPO, 'models');
const dir = mkdtempSync(join(tmpdir(), 'nonstop-cli-'));
const manifestJson = JSON.parse(readFileSync(join(MODELS, 'manifest.json'), 'utf8'));
const APP_VARIANT: string = manifestJson.app_variant ?? 'full'; // what the CLI runs without --variant
// the graph the app variant chooses with: the beat-time chooser where the manifest has one, else its predictor
const APP_PREDICTOR: string = manifestJson.beat_time?.chooser ?? manifestJson.variants[APP_VARIANT].predictor;

// (seconds, amplitude) -> 16-bit mono 44.1 kHz WAV bytes: a 2 Hz kick plus an A-major chord
function wav(seconds: number, amp = 0.4, rate = 44100): Buffer {
  const n = Math.round(seconds * rate),
    x = new Float32Array(n);
  for (let i = 0; i < n; i++) {
    const t = i / rate,
      beat = t % 0.5;
    x[i] =
      amp *
      (0.5 * Math.exp(-beat * 30) * Math.sin(2 * Math.PI * 60 * beat) + 0.15 * [220, 277.18, 329.63].reduce((s, f) => s + Math.sin(2 * Math.PI * f * t), 0));
  }
  return Buffer.from(encodeWav([x], rate));
}

// args -> { code, stdout, stderr } of the real CLI
function cli(args: string[]): Promise<{ code: number; stdout: string; stderr: string }> {
  return new Promise((done) => {
    execFile(join(REPO, 'node_modules/.bin/tsx'), [join(REPO, 'src/model/cli.ts'), ...args], { cwd: REPO, maxBuffer: 64 << 20 }, (err, stdout, stderr) =>
      done({ code: err ? (typeof err.code === 'number' ? err.code : 1) : 0, stdout, stderr }),
    );
  });
}

// frames -> (frames, 219) world-space motion standing still: identity rotations, pelvis 0.9 m up
function stillSeed(frames = 120): Float32Array {
  const d = new Float32Array(frames * 219);
  for (let f = 0; f < frames; f++) {
    for (let j = 0; j < 24; j++) for (const k of [0, 4, 8]) d[f * 219 + j * 9 + k] = 1;
    d[f * 219 + 217] = 0.9;
  }
  return d;
}

// frames -> (frames, 35) synthetic features that change over time (so a shifted start changes the dance)
function synthFeatures(frames: number): Float32Array {
  const d = new Float32Array(frames * 35);
  for (let i = 0; i < frames; i++) for (let k = 0; k < 35; k++) d[i * 35 + k] = k === 34 ? +(i % 30 === 0) : Math.sin(i / 13 + 2 * k) * (1 + k / 10);
  return d;
}

// BVH text -> its MOTION lines (the header names the output file)
function motionLines(path: string): string[] {
  return readFileSync(path, 'utf8').split('MOTION')[1].trim().split('\n').slice(2);
}

beforeAll(async () => {
  writeFileSync(join(dir, 'song.wav'), wav(6.45));
  writeFileSync(join(dir, 'short.wav'), wav(1.5));
  writeFileSync(join(dir, 'silent.wav'), wav(4, 0));
  writeFileSync(join(dir, 'empty.mp3'), Buffer.alloc(0));
  const junk = Buffer.alloc(20000);
  for (let i = 0; i < junk.length; i++) junk[i] = (i * 7919) % 251;
  writeFileSync(join(dir, 'corrupt.mp3'), junk);
  writeFileSync(join(dir, 'still.npy'), encodeNpy(stillSeed(), [120, 219]));
  writeFileSync(join(dir, 'seed-short.npy'), encodeNpy(stillSeed(100), [100, 219]));
  const nan = stillSeed();
  nan[7 * 219 + 3] = NaN;
  const nanNpy = encodeNpy(new Float32Array(nan.length), [120, 219]); // encodeNpy refuses NaN: patch the bytes
  new DataView(nanNpy.buffer).setFloat32(nanNpy.length - nan.length * 4 + (7 * 219 + 3) * 4, NaN, true);
  writeFileSync(join(dir, 'seed-nan.npy'), nanNpy);
  const audio = await decodeAudioFile(join(dir, 'song.wav'));
  const f = computeFeatures(audio.samples, audio.sampleRate);
  writeFileSync(join(dir, 'song.npy'), encodeNpy(f.data, [f.frames, 35]));
  const syn = synthFeatures(400);
  writeFileSync(join(dir, 'f0.npy'), encodeNpy(syn, [400, 35]));
  writeFileSync(join(dir, 'f60.npy'), encodeNpy(syn.slice(60 * 35), [340, 35]));
  writeFileSync(join(dir, 'f-bad.npy'), encodeNpy(syn.slice(0, 40 * 35), [40, 7, 5]));
  cpSync(MODELS, join(dir, 'broken-models'), { recursive: true });
  writeFileSync(join(dir, 'broken-models', APP_PREDICTOR), junk);
});

describe('npm run generate', () => {
  it('song.wav -> BVH with 60 x duration frames, GLB, JSON summary', async () => {
    const out = join(dir, 'dance.bvh'),
      glb = join(dir, 'dance.glb');
    const r = await cli([join(dir, 'song.wav'), '--out', out, '--glb', glb, '--json', '--models', MODELS]);
    expect(r.code, r.stderr).toBe(0);
    const s = JSON.parse(r.stdout);
    expect(Math.abs(s.frames - 60 * 6.45)).toBeLessThanOrEqual(1);
    expect(s.variant).toBe(APP_VARIANT);
    expect(s.windows.length).toBe(Math.floor(s.frames / 60));
    expect(s.freeze_rate).toBeGreaterThanOrEqual(0);
    expect(s.freeze_rate).toBeLessThanOrEqual(1);
    expect(r.stderr).toMatch(/freezing rate \d+\.\d%/);
    const text = readFileSync(out, 'utf8');
    expect(text).not.toMatch(/nan|infinity/i);
    const bvh = new BVHLoader().parse(text);
    const frames = bvh.clip.tracks[0].times.length;
    expect(Math.abs(frames - 60 * 6.45)).toBeLessThanOrEqual(1);
    expect(bvh.skeleton.bones.length).toBeGreaterThanOrEqual(24);
    for (const t of bvh.clip.tracks) expect(Array.from(t.values).every(Number.isFinite)).toBe(true);
    expect(readFileSync(glb).subarray(0, 4).toString()).toBe('glTF');
  });

  it('--no-banks is the baseline; --variant picks rb/tb', async () => {
    const [a, b] = await Promise.all([
      cli([join(dir, 'song.wav'), '--out', join(dir, 'b.bvh'), '--no-banks', '--json', '--quiet', '--models', MODELS]),
      cli([join(dir, 'song.wav'), '--out', join(dir, 't.bvh'), '--variant', 'tb', '--json', '--quiet', '--models', MODELS]),
    ]);
    expect(a.code, a.stderr).toBe(0);
    expect(JSON.parse(a.stdout).variant).toBe('baseline');
    expect(b.code, b.stderr).toBe(0);
    expect(JSON.parse(b.stdout).variant).toBe('tb');
  });

  it('--take N is in the JSON summary (default 0); with a noise input in the models another take is another dance', async () => {
    const run = (out: string, extra: string[]) =>
      cli([
        '--features',
        join(dir, 'f0.npy'),
        '--frames',
        '200',
        '--variant',
        'baseline',
        '--out',
        join(dir, out),
        '--json',
        '--quiet',
        '--models',
        MODELS,
        ...extra,
      ]);
    const [a, b, c] = await Promise.all([run('take0.bvh', []), run('take3.bvh', ['--take', '3']), run('take3b.bvh', ['--take', '3'])]);
    for (const r of [a, b, c]) expect(r.code, r.stderr).toBe(0);
    const [sa, sb] = [JSON.parse(a.stdout), JSON.parse(b.stdout)];
    expect([sa.take, sb.take]).toEqual([0, 3]);
    expect(sb.noise).toBe(manifestJson.noise ?? 0);
    expect(motionLines(join(dir, 'take3b.bvh'))).toEqual(motionLines(join(dir, 'take3.bvh'))); // same take: same dance
    const same = motionLines(join(dir, 'take0.bvh')).join() === motionLines(join(dir, 'take3.bvh')).join();
    expect(same).toBe(!(manifestJson.noise > 0));
  });

  it.each([
    ['short.wav', [], /short.wav: the song is 1.50 s long; Nonstop needs at least 2 s/],
    ['silent.wav', [], /silent.wav: the song is silent/],
    ['empty.mp3', [], /empty.mp3.*empty/],
    ['corrupt.mp3', [], /corrupt.mp3/],
    ['song.wav', ['--genre', 'polka-xyz'], /unknown genre "polka-xyz": choose one of/],
    ['song.wav', ['--models', join(dir, 'nowhere')], /nowhere\/manifest.json: missing/],
    ['song.wav', ['--models', join(dir, 'broken-models')], new RegExp(`models/${APP_PREDICTOR}: not a loadable ONNX model`)],
  ])('%s %j fails with a clear message', async (file, extra, message) => {
    const args = [join(dir, file), '--out', join(dir, 'x.bvh'), '--quiet', '--models', MODELS, ...(extra as string[])];
    const r = await cli(args);
    expect(r.code).not.toBe(0);
    expect(r.stderr).toMatch(message as RegExp);
    expect(r.stderr).not.toMatch(/at .*\.ts:\d+/); // a message, not a stack trace
  });

  it('usage errors exit 2', async () => {
    const r = await cli(['--variant', 'nope', 'x.wav']);
    expect(r.code).toBe(2);
    expect(r.stderr).toMatch(/unknown variant "nope"/);
    const [a, b, c] = await Promise.all([
      cli(['--features', join(dir, 'f0.npy'), '--out', join(dir, 'x.bvh')]),
      cli([join(dir, 'song.wav'), '--start', '-1']),
      cli([join(dir, 'song.wav'), '--frames', '2.5']),
    ]);
    expect([a.code, b.code, c.code]).toEqual([2, 2, 2]);
    expect(a.stderr).toMatch(/--features without a song needs --frames/);
    expect(b.stderr).toMatch(/--start "-1"/);
    expect(c.stderr).toMatch(/--frames "2.5"/);
    const takes = await Promise.all(['-1', '1.5', 'two', '4294967296'].map((v) => cli([join(dir, 'song.wav'), '--take', v])));
    takes.forEach((r, i) => {
      expect(r.code).toBe(2);
      expect(r.stderr).toContain(`--take "${['-1', '1.5', 'two', '4294967296'][i]}": give a take number, a whole number from 0 to 4294967295`);
    });
  });
});

describe('npm run generate: evaluation options (--seed, --start, --frames, --features)', () => {
  it('--seed starts the dance with those frames; --start cuts the song; --features gives the same dance', async () => {
    const a = join(dir, 'seeded.bvh'),
      b = join(dir, 'seeded-features.bvh');
    const expected = framesForSong(Math.round(6.45 * 44100), 44100, 60) - 90;
    // the song decoded here, and the same song's features from a file with no song: run side by side
    const [ra, rb] = await Promise.all([
      cli([join(dir, 'song.wav'), '--seed', join(dir, 'still.npy'), '--start', '1.5', '--out', a, '--json', '--quiet', '--models', MODELS]),
      cli([
        '--features',
        join(dir, 'song.npy'),
        '--seed',
        join(dir, 'still.npy'),
        '--start',
        '1.5',
        '--frames',
        String(expected),
        '--out',
        b,
        '--json',
        '--quiet',
        '--models',
        MODELS,
      ]),
    ]);
    expect(ra.code, ra.stderr).toBe(0);
    const s = JSON.parse(ra.stdout);
    expect(s.frames).toBe(expected); // to the song's end from 1.5 s
    expect(s.start).toBe(1.5);
    // the still seed is frames 0-119: two windows with no change at all, and the BVH repeats one line 120 times
    expect(s.windows.slice(0, 2).map((w: { delta_pose: number; delta_trans: number }) => [w.delta_pose, w.delta_trans])).toEqual([
      [0, 0],
      [0, 0],
    ]);
    const lines = motionLines(a);
    expect(lines.length).toBe(expected);
    expect(new Set(lines.slice(0, 120)).size).toBe(1);
    expect(lines[120]).not.toBe(lines[0]);
    // the features file gives the same dance, line for line
    expect(rb.code, rb.stderr).toBe(0);
    expect(JSON.parse(rb.stdout).frames).toBe(expected);
    expect(motionLines(b)).toEqual(lines);
  });

  it('--start 1 on features is the same dance as the features from frame 60; --start 0 is another', async () => {
    const run = (f: string, out: string, extra: string[]) =>
      cli(['--features', join(dir, f), '--frames', '320', '--variant', 'baseline', '--out', join(dir, out), '--quiet', '--models', MODELS, ...extra]);
    const [c, d, e] = await Promise.all([run('f0.npy', 'c.bvh', ['--start', '1']), run('f60.npy', 'd.bvh', []), run('f0.npy', 'e.bvh', [])]);
    for (const r of [c, d, e]) expect(r.code, r.stderr).toBe(0);
    const lc = motionLines(join(dir, 'c.bvh'));
    expect(lc.length).toBe(320);
    expect(motionLines(join(dir, 'd.bvh'))).toEqual(lc);
    expect(motionLines(join(dir, 'e.bvh')).slice(120)).not.toEqual(lc.slice(120));
  });

  it('bad --seed, --features, --start or --frames fail with a clear message', async () => {
    const cases: [string[], RegExp][] = [
      [['--seed', 'seed-short.npy'], /seed-short.npy: a seed must be float32 \(120, 219\).*holds \(100, 219\)/],
      [['--seed', 'seed-nan.npy'], /seed-nan.npy: the seed holds a non-finite value at frame 7, column 3/],
      [['--seed', 'nothing.npy'], /nothing.npy: seed file not found/],
      [['--features', 'f-bad.npy'], /f-bad.npy: features must be float32 \(T, 35\).*holds \(40, 7, 5\)/],
      [['--features', 'f0.npy'], /f0.npy: 400 feature frames, but .*song.wav is 387 frames .*features of another song/],
      [['--start', '7'], /song.wav: --start 7 s is past the song's end \(6.45 s\)/],
      [['--start', '5'], /song.wav: from --start 5 s the song has 1.45 s left; Nonstop needs at least 2 s/],
      [['--frames', '50'], /--frames 50: the seed alone is 120 frames/],
    ];
    const runs = await Promise.all(
      cases.map(([extra]) =>
        cli([join(dir, 'song.wav'), '--out', join(dir, 'x.bvh'), '--quiet', '--models', MODELS, ...extra.map((x) => (x.endsWith('.npy') ? join(dir, x) : x))]),
      ),
    );
    runs.forEach((r, i) => {
      expect(r.code, cases[i][0].join(' ')).toBe(1);
      expect(r.stderr).toMatch(cases[i][1]);
      expect(r.stderr).not.toMatch(/at .*\.ts:\d+/);
    });
  });
});
