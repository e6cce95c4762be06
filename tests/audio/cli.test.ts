// The .npy codec and the features CLI on a folder of synthetic files (one of them broken).
import { spawnSync } from 'node:child_process';
import { readFileSync, statSync, utimesSync, writeFileSync } from 'node:fs';
import { join } from 'node:path';
import { describe, expect, it } from 'vitest';
import { decodeNpy, encodeNpy } from '../../src/audio/npy.ts';
import { encodeWav } from '../../src/audio/wav.ts';
import { tempDir } from './fixtures.ts';
import { clickTrack } from './synth.ts';

const repo = new URL('../..', import.meta.url).pathname;

function runCli(args: string[]) {
  const r = spawnSync(process.execPath, ['--import', 'tsx', 'src/audio/cli.ts', ...args], { cwd: repo, encoding: 'utf8' });
  return { status: r.status, out: r.stdout + r.stderr };
}

describe('npy', () => {
  it('round-trips float32 with a 64-byte aligned v1.0 header', () => {
    const data = Float32Array.from({ length: 35 * 3 }, (_, i) => i * 0.5 - 7);
    const bytes = encodeNpy(data, [3, 35]);
    const headerLen = new DataView(bytes.buffer).getUint16(8, true);
    expect((10 + headerLen) % 64).toBe(0);
    expect(new TextDecoder().decode(bytes.subarray(10, 10 + headerLen))).toContain("'shape': (3, 35)");
    const back = decodeNpy(bytes);
    expect(back.shape).toEqual([3, 35]);
    expect(Array.from(back.data)).toEqual(Array.from(data));
  });

  it('refuses NaN, a wrong shape and non-npy bytes', () => {
    expect(() => encodeNpy(Float32Array.of(1, NaN), [2])).toThrow(/not finite/);
    expect(() => encodeNpy(new Float32Array(6), [4, 2])).toThrow(/shape/);
    expect(() => decodeNpy(new Uint8Array(20), 'x.npy')).toThrow(/x.npy: not a .npy/);
  });
});

describe('features CLI', () => {
  it('--music writes one (T, 35) npy per file, skips fresh caches, names the broken file', () => {
    const music = tempDir();
    const out = join(tempDir(), 'features');
    const a = clickTrack({ bpm: 120, seconds: 4 });
    writeFileSync(join(music, 'one.wav'), encodeWav([a.samples], 44100));
    writeFileSync(join(music, 'two.wav'), encodeWav([a.samples.subarray(0, 44100)], 44100));
    writeFileSync(join(music, 'broken.mp3'), 'not audio at all');
    writeFileSync(join(music, 'readme.txt'), 'ignored');
    const first = runCli(['--music', music, '--out', out]);
    expect(first.status, first.out).toBe(1);
    expect(first.out).toMatch(/broken\.mp3.*cannot decode/);
    const one = decodeNpy(new Uint8Array(readFileSync(join(out, 'one.npy'))));
    expect(one.shape).toEqual([240, 35]);
    expect(one.data.every(Number.isFinite)).toBe(true);
    expect(decodeNpy(new Uint8Array(readFileSync(join(out, 'two.npy')))).shape).toEqual([60, 35]);

    const before = statSync(join(out, 'one.npy')).mtimeMs;
    const second = runCli(['--music', music, '--out', out]);
    expect(second.out).toMatch(/one\.npy: up to date/);
    expect(statSync(join(out, 'one.npy')).mtimeMs).toBe(before);
    // audio newer than its cache -> recomputed
    const later = new Date(Date.now() + 5000);
    utimesSync(join(music, 'one.wav'), later, later);
    expect(runCli(['--music', music, '--out', out]).out).toMatch(/one\.npy: 240 frames/);
  });

  it('one file to one .npy path; usage errors exit 2', () => {
    const dir = tempDir();
    writeFileSync(join(dir, 'x.wav'), encodeWav([clickTrack({ bpm: 100, seconds: 2 }).samples], 44100));
    const r = runCli([join(dir, 'x.wav'), '--out', join(dir, 'x.npy')]);
    expect(r.status, r.out).toBe(0);
    expect(decodeNpy(new Uint8Array(readFileSync(join(dir, 'x.npy')))).shape).toEqual([120, 35]);
    expect(runCli([join(dir, 'x.wav')]).status).toBe(2);
  });
});
