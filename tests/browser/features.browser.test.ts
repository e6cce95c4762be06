// Node vs browser: the same WAV gives the same 35 features in Node and in headless chromium (max abs diff <= 1e-4);
// wav, mp3, ogg and flac decode in the browser; time for 3 minutes of audio in the page.
import { readFileSync } from 'node:fs';
import { basename } from 'node:path';
import type { BrowserContext, Page } from 'playwright-core';
import { afterAll, beforeAll, describe, expect, it } from 'vitest';
import { decodeAudioFile } from '../../src/audio/decode-node.ts';
import { computeFeatures } from '../../src/audio/features.ts';
import { encodeFixtures, hasFfmpeg, tempDir } from '../audio/fixtures.ts';
import { chord, clickTrack } from '../audio/synth.ts';
import { blankPage, hasChromium, importModules, launchChromium, type Server, startVite } from './harness.ts';

if (!hasChromium) console.warn('features.browser.test: skipped, no chromium at CHROMIUM_PATH or /usr/bin/chromium');
if (!hasFfmpeg) console.warn('features.browser.test: skipped, ffmpeg is needed to make the mp3/ogg/flac fixtures');

interface PageResult {
  frames: number;
  data: number[];
  sampleRate: number;
  channels: number;
  length: number;
  error?: string;
}

const MODULES = { decode: '/src/audio/decode-browser.ts', features: '/src/audio/features.ts' };

// page, fixture URL -> decode in the page (decode-browser.ts) and features (features.ts), as plain data
function featuresInPage(page: Page, url: string): Promise<PageResult> {
  return page.evaluate(async (u) => {
    try {
      const { decode: dec, features: feat } = (globalThis as any).modules;
      const bytes = await (await fetch(u)).arrayBuffer();
      const audio = await dec.decodeAudioBytes(bytes, u);
      const f = feat.computeFeatures(audio.samples, audio.sampleRate);
      return {
        frames: f.frames,
        data: Array.from(f.data as Float32Array),
        sampleRate: audio.sampleRate,
        channels: audio.channels,
        length: audio.samples.length,
      };
    } catch (e) {
      return { frames: 0, data: [], sampleRate: 0, channels: 0, length: 0, error: String(e) };
    }
  }, url);
}

describe.skipIf(!hasChromium || !hasFfmpeg)('features: Node vs headless chromium', () => {
  let server: Server;
  let browser: BrowserContext;
  let page: Page;
  const dir = tempDir('nonstop-browser-');
  // 8 s of music-like stereo: clicks at 110 BPM over a chord, different in each channel
  const clicks = clickTrack({ bpm: 110, seconds: 8, noise: 0.02, offset: 0.33 }).samples;
  const tone = chord([220, 277.18, 329.63], 8);
  const left = clicks.map((v, i) => 0.6 * v + 0.3 * tone[i]);
  const right = clicks.map((v, i) => 0.4 * v + 0.2 * tone[i]);
  const files = encodeFixtures(dir, [left, right], 'song');

  beforeAll(async () => {
    server = await startVite('dev');
    browser = await launchChromium();
    page = await blankPage(browser, server);
    await importModules(page, MODULES);
    // fixtures are served to the page from the temp dir (never from the repo)
    await page.route('**/fixture/*', (route) => route.fulfill({ body: readFileSync(`${dir}/${basename(new URL(route.request().url()).pathname)}`) }));
  });

  afterAll(async () => {
    await browser?.close();
    await server?.stop();
  });

  it('the same WAV gives the same features (max abs difference <= 1e-4)', async () => {
    const web = await featuresInPage(page, '/fixture/song.wav');
    expect(web.error).toBeUndefined();
    const audio = await decodeAudioFile(files.wav);
    const node = computeFeatures(audio.samples, audio.sampleRate);
    expect(web.sampleRate).toBe(44100);
    expect(web.channels).toBe(2);
    expect(web.length).toBe(audio.samples.length);
    expect(web.frames).toBe(node.frames);
    let worst = 0;
    for (let i = 0; i < node.data.length; i++) worst = Math.max(worst, Math.abs(node.data[i] - web.data[i]));
    console.log(`node vs chromium, ${node.frames} frames x 35: max abs difference ${worst}`);
    expect(worst).toBeLessThanOrEqual(1e-4);
  });

  for (const ext of ['mp3', 'ogg', 'flac']) {
    it(`${ext} decodes in the browser to 44100 Hz and gives features`, async () => {
      const web = await featuresInPage(page, `/fixture/song.${ext}`);
      expect(web.error).toBeUndefined();
      expect(web.sampleRate).toBe(44100);
      expect(Math.abs(web.length / 44100 - 8)).toBeLessThan(0.1);
      expect(web.frames).toBeGreaterThanOrEqual(475);
      expect(web.data.every(Number.isFinite)).toBe(true);
      const audio = await decodeAudioFile(files[ext]);
      console.log(`${ext}: chromium decodes ${web.length} samples, node ${audio.samples.length}`);
    });
  }

  it('a file that is not audio is rejected with its name', async () => {
    await page.route('**/bad/notes.mp3', (route) => route.fulfill({ body: 'not audio at all' }));
    const web = await featuresInPage(page, '/bad/notes.mp3');
    expect(web.error).toMatch(/notes\.mp3.*cannot decode/);
  });

  it('3 minutes of audio: features in the page (time printed)', async () => {
    const ms = await page.evaluate(async () => {
      const feat = (globalThis as any).modules.features;
      const n = 44100 * 180;
      const x = new Float32Array(n);
      let seed = 7;
      for (let i = 0; i < n; i++) {
        seed = (seed * 1103515245 + 12345) & 0x7fffffff;
        const t = i / 44100;
        x[i] = 0.3 * Math.sin(2 * Math.PI * 220 * t) + (t % 0.5 < 0.02 ? 0.5 : 0.02) * ((seed / 0x7fffffff) * 2 - 1);
      }
      feat.computeFeatures(x.subarray(0, 44100 * 5), 44100); // warm-up
      const t0 = performance.now();
      const f = feat.computeFeatures(x, 44100);
      if (f.frames !== 10800) throw new Error(`frames ${f.frames}`);
      return performance.now() - t0;
    });
    console.log(`chromium: computeFeatures on 180 s of 44.1 kHz audio took ${ms.toFixed(0)} ms`);
    expect(ms).toBeLessThan(15_000); // the target is well under 3 s; this only catches a gross regression on a busy CI box
  });
});
