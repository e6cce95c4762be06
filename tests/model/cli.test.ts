// The real CLI (`npm run generate` = tsx src/model/cli.ts) on a synthetic song made here, with the real exported models:
// a BVH of 60 x duration frames (+-1) that three's BVHLoader reads, no NaN, a JSON summary; bad input exits non-zero.
import { describe, expect, it, beforeAll } from 'vitest';
import { execFile } from 'node:child_process';
import { cpSync, mkdtempSync, readFileSync, writeFileSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join, resolve } from 'node:path';
import { BVHLoader } from 'three/examples/jsm/loaders/BVHLoader.js';

const REPO = resolve(__dirname, '../..');
const MODELS = process.env.NONSTOP_MODELS_DIR ?? join(REPO, 'models');
const dir = mkdtempSync(join(tmpdir(), 'nonstop-cli-'));
const manifestJson = JSON.parse(readFileSync(join(MODELS, 'manifest.json'), 'utf8'));
const FULL: string = manifestJson.variants.full.predictor;

// (seconds, amplitude) -> 16-bit mono 44.1 kHz WAV bytes: a 2 Hz kick plus an A-major chord
function wav(seconds: number, amp = 0.4, rate = 44100): Buffer {
  const n = Math.round(seconds * rate), b = Buffer.alloc(44 + 2 * n);
  b.write('RIFF', 0); b.writeUInt32LE(36 + 2 * n, 4); b.write('WAVEfmt ', 8); b.writeUInt32LE(16, 16);
  b.writeUInt16LE(1, 20); b.writeUInt16LE(1, 22); b.writeUInt32LE(rate, 24); b.writeUInt32LE(2 * rate, 28);
  b.writeUInt16LE(2, 32); b.writeUInt16LE(16, 34); b.write('data', 36); b.writeUInt32LE(2 * n, 40);
  for (let i = 0; i < n; i++) {
    const t = i / rate, beat = t % 0.5;
    const x = 0.5 * Math.exp(-beat * 30) * Math.sin(2 * Math.PI * 60 * beat) + 0.15 * [220, 277.18, 329.63].reduce((s, f) => s + Math.sin(2 * Math.PI * f * t), 0);
    b.writeInt16LE(Math.max(-32767, Math.min(32767, Math.round(amp * x * 32767))), 44 + 2 * i);
  }
  return b;
}

// args -> { code, stdout, stderr } of the real CLI
function cli(args: string[]): Promise<{ code: number; stdout: string; stderr: string }> {
  return new Promise((done) => {
    execFile(join(REPO, 'node_modules/.bin/tsx'), [join(REPO, 'src/model/cli.ts'), ...args], { cwd: REPO, maxBuffer: 64 << 20 },
      (err, stdout, stderr) => done({ code: err ? (typeof err.code === 'number' ? err.code : 1) : 0, stdout, stderr }));
  });
}

beforeAll(() => {
  writeFileSync(join(dir, 'song.wav'), wav(6.45));
  writeFileSync(join(dir, 'short.wav'), wav(1.5));
  writeFileSync(join(dir, 'silent.wav'), wav(4, 0));
  writeFileSync(join(dir, 'empty.mp3'), Buffer.alloc(0));
  const junk = Buffer.alloc(20000); for (let i = 0; i < junk.length; i++) junk[i] = (i * 7919) % 251;
  writeFileSync(join(dir, 'corrupt.mp3'), junk);
  cpSync(MODELS, join(dir, 'broken-models'), { recursive: true });
  writeFileSync(join(dir, 'broken-models', FULL), junk);
});

describe('npm run generate', () => {
  it('song.wav -> BVH with 60 x duration frames, GLB, JSON summary', async () => {
    const out = join(dir, 'dance.bvh'), glb = join(dir, 'dance.glb');
    const r = await cli([join(dir, 'song.wav'), '--out', out, '--glb', glb, '--json', '--models', MODELS]);
    expect(r.code, r.stderr).toBe(0);
    const s = JSON.parse(r.stdout);
    expect(Math.abs(s.frames - 60 * 6.45)).toBeLessThanOrEqual(1);
    expect(s.variant).toBe('full');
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

  it.each([
    ['short.wav', [], /short.wav: the song is 1.50 s long; Nonstop needs at least 2 s/],
    ['silent.wav', [], /silent.wav: the song is silent/],
    ['empty.mp3', [], /empty.mp3.*empty/],
    ['corrupt.mp3', [], /corrupt.mp3/],
    ['song.wav', ['--genre', 'polka-xyz'], /unknown genre "polka-xyz": choose one of/],
    ['song.wav', ['--models', join(dir, 'nowhere')], /nowhere\/manifest.json: missing/],
    ['song.wav', ['--models', join(dir, 'broken-models')], new RegExp(`models/${FULL}: not a loadable ONNX model`)],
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
  });
});
