// "Download video" on the production build in headless Debian chromium: a 4-s generated stereo song is danced, the
// video downloads, and ffprobe / ffmpeg read it: its duration and frame count match 30 fps, it has the song as a
// sound track (not silent), and two moments of it look different. Cancel gives a plain message and no file. A tab
// without WebCodecs records with MediaRecorder instead; one without that either says it cannot make videos.
import { execFileSync } from 'node:child_process';
import { existsSync, mkdtempSync, writeFileSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join } from 'node:path';
import type { BrowserContext, Page } from 'playwright-core';
import { describe, expect, it } from 'vitest';
import { encodeWav } from '../../src/audio/wav.ts';
import { hasChromium, launchChromium, previewApp, ROOT } from './harness.ts';

const HAS_BUILD = existsSync(join(ROOT, 'dist/index.html')) && hasChromium;
const HAS_MODELS = existsSync(join(ROOT, 'models/manifest.json'));
const HAS_FFMPEG = (() => {
  try {
    execFileSync('ffprobe', ['-version'], { stdio: 'ignore' });
    return true;
  } catch {
    return false;
  }
})();
const SECONDS = 4;
const FPS = 30; // the page's video frame rate
const tmp = mkdtempSync(join(tmpdir(), 'nonstop-video-'));
if (!HAS_BUILD || !HAS_MODELS || !HAS_FFMPEG)
  console.warn('video.browser.test: skipped, needs /usr/bin/chromium, dist/ (npm run test:browser builds it), models/manifest.json and ffmpeg');

// seconds -> a stereo WAV: a kick every 0.5 s in both ears, a different chord tone in each ear, 44.1 kHz
function stereoSong(seconds: number): Uint8Array {
  const sr = 44100,
    n = Math.round(seconds * sr),
    l = new Float32Array(n),
    r = new Float32Array(n);
  for (let i = 0; i < n; i++) {
    const t = i / sr,
      b = t % 0.5,
      kick = 0.5 * Math.sin(2 * Math.PI * 55 * b) * Math.exp(-b * 18);
    l[i] = kick + 0.2 * Math.sin(2 * Math.PI * (Math.floor(t) % 2 ? 262 : 220) * t);
    r[i] = kick + 0.2 * Math.sin(2 * Math.PI * (Math.floor(t) % 2 ? 330 : 294) * t);
  }
  return encodeWav([l, r], sr, 'pcm16');
}

interface Stream {
  codec_type: string;
  codec_name: string;
  width?: number;
  height?: number;
  channels?: number;
  nb_read_frames?: string;
}

// file -> ffprobe's streams (frames counted by decoding) and container duration
function probe(path: string): { streams: Stream[]; duration: number } {
  const out = JSON.parse(execFileSync('ffprobe', ['-v', 'error', '-count_frames', '-show_streams', '-show_format', '-of', 'json', path], { encoding: 'utf8' }));
  return { streams: out.streams, duration: Number(out.format.duration) };
}

// file, seconds -> the frame shown then, scaled to 160 x 90 RGB
const frameAt = (path: string, s: number) =>
  execFileSync('ffmpeg', ['-v', 'error', '-ss', String(s), '-i', path, '-frames:v', '1', '-vf', 'scale=160:90', '-f', 'rawvideo', '-pix_fmt', 'rgb24', '-'], {
    maxBuffer: 1 << 20,
  });

// file -> the sound track's RMS (mono, 8 kHz, f32)
function soundRms(path: string): number {
  const b = execFileSync('ffmpeg', ['-v', 'error', '-i', path, '-vn', '-ac', '1', '-ar', '8000', '-f', 'f32le', '-'], { maxBuffer: 1 << 24 });
  const x = new Float32Array(b.buffer, b.byteOffset, b.byteLength >> 2);
  return Math.sqrt(x.reduce((a, v) => a + v * v, 0) / Math.max(1, x.length));
}

// two RGB frames -> share of pixels whose RGB differs by more than tol in sum
function differing(a: Buffer, b: Buffer, tol = 24): number {
  let n = 0;
  for (let i = 0; i < a.length; i += 3) if (Math.abs(a[i] - b[i]) + Math.abs(a[i + 1] - b[i + 1]) + Math.abs(a[i + 2] - b[i + 2]) > tol) n++;
  return n / (a.length / 3);
}

describe.skipIf(!HAS_BUILD || !HAS_MODELS || !HAS_FFMPEG)('Download video (production build, headless chromium)', () => {
  const wav = join(tmp, 'song.wav');
  const app = previewApp(() => writeFileSync(wav, stereoSong(SECONDS)));

  // context -> a page of the app with the song danced to the end and playback paused
  async function dancedPage(context: BrowserContext): Promise<Page> {
    const page = await context.newPage();
    page.on('pageerror', (e) => console.error('pageerror:', e.message));
    await page.goto(`${app.server.url}/`);
    await page.waitForFunction(() => window.__nonstop && window.__nonstop.phase !== 'loading', null, { polling: 100, timeout: 30_000 });
    await page.setInputFiles('#file', wav);
    await page.waitForFunction(() => !(document.getElementById('dance') as HTMLButtonElement).disabled || window.__nonstop.error, null, {
      polling: 100,
      timeout: 30_000,
    });
    expect(await page.locator('#dl-video').isDisabled()).toBe(true); // nothing to film before the dance
    await page.click('#dance');
    await page.waitForFunction(() => window.__nonstop.phase === 'ready' || window.__nonstop.error, null, { polling: 100, timeout: 120_000 });
    expect(await page.evaluate(() => window.__nonstop.error)).toBeNull();
    await page.evaluate(() => window.__nonstop.pause());
    // the comparison generates once Nonstop is done; for a song of minutes that is its first seconds of filming, for this
    // 4-s song it would be the whole video, so the speed printed is the video's own
    await page.waitForFunction(() => window.__nonstop.done.compare, null, { polling: 100, timeout: 60_000 });
    return page;
  }

  const statusOf = async (page: Page) => (await page.locator('#video-status').textContent()) ?? '';

  it("downloads the dance with its song: 30 fps for the song's length, a sound track, frames that change; cancel says so", async () => {
    const page = await dancedPage(app.ctx);
    const [download] = await Promise.all([page.waitForEvent('download', { timeout: 240_000 }), page.click('#dl-video')]);
    const path = join(tmp, download.suggestedFilename());
    await download.saveAs(path);
    expect(download.suggestedFilename()).toMatch(/^song-nonstop\.(webm|mp4)$/);
    await page.waitForFunction(() => /^Saved /.test(document.getElementById('video-status')!.textContent ?? ''), null, { polling: 100, timeout: 10_000 });
    console.log(`video.browser.test: ${await statusOf(page)}`);

    const { streams, duration } = probe(path);
    const video = streams.find((s) => s.codec_type === 'video')!,
      sound = streams.find((s) => s.codec_type === 'audio');
    expect(['h264', 'vp9', 'vp8']).toContain(video.codec_name);
    expect(Number(video.nb_read_frames)).toBe(SECONDS * FPS);
    expect(Math.abs(duration - SECONDS)).toBeLessThan(0.1);
    expect((video.width! % 2) + (video.height! % 2)).toBe(0);
    const view = await page.evaluate(() => {
      const c = document.getElementById('stage') as HTMLCanvasElement;
      return [c.width, c.height];
    });
    expect(Math.abs(video.width! - view[0])).toBeLessThanOrEqual(1); // the page's view, cropped to even sizes
    expect(Math.abs(video.height! - view[1])).toBeLessThanOrEqual(1);
    expect(sound, 'the video has a sound track').toBeDefined();
    expect(['opus', 'aac']).toContain(sound!.codec_name);
    expect(sound!.channels).toBe(2);
    expect(soundRms(path)).toBeGreaterThan(0.05); // the song, not silence
    const a = frameAt(path, 0.5),
      b = frameAt(path, SECONDS - 0.5);
    expect(a.length).toBe(160 * 90 * 3);
    expect(differing(a, b)).toBeGreaterThan(0.002); // the dancer moved
    expect(differing(a, Buffer.alloc(a.length, a[0]))).toBeGreaterThan(0.02); // not one flat colour

    // cancel: a plain message, no file, and the page plays on
    let downloads = 0;
    page.on('download', () => downloads++);
    await page.click('#dl-video');
    await page.waitForFunction(() => /Rendering the video: \d+%/.test(document.getElementById('video-status')!.textContent ?? ''), null, {
      polling: 50,
      timeout: 30_000,
    });
    await page.click('#video-cancel');
    await page.waitForFunction(() => /cancelled/.test(document.getElementById('message')!.textContent ?? ''), null, { polling: 100, timeout: 30_000 });
    expect(await page.locator('#message').textContent()).toBe('The video was cancelled; nothing was saved.');
    expect(await statusOf(page)).toBe('Video cancelled.');
    expect(await page.locator('#video-cancel').isHidden()).toBe(true);
    expect(await page.locator('#dl-video').isEnabled()).toBe(true);
    expect(await page.evaluate(() => window.__nonstop.error)).toBeNull();
    await page.evaluate(() => {
      window.__nonstop.seek(1);
      window.__nonstop.play();
    });
    await page.waitForFunction(() => window.__nonstop.time > 1.3, null, { polling: 100, timeout: 10_000 });
    await page.waitForTimeout(500);
    expect(downloads).toBe(0);
    await page.close();
  }, 420_000);

  it('without WebCodecs records with MediaRecorder; without that either, says it cannot make videos', async () => {
    const bare = await launchChromium();
    try {
      await bare.addInitScript(() => {
        for (const k of ['VideoEncoder', 'AudioEncoder', 'VideoDecoder', 'AudioDecoder', 'VideoFrame', 'AudioData'])
          delete (globalThis as Record<string, unknown>)[k];
      });
      const page = await dancedPage(bare);
      expect(await page.evaluate(() => typeof VideoEncoder)).toBe('undefined');
      const [download] = await Promise.all([page.waitForEvent('download', { timeout: 120_000 }), page.click('#dl-video')]);
      const path = join(tmp, `recorded-${download.suggestedFilename()}`);
      await download.saveAs(path);
      console.log(`video.browser.test (MediaRecorder): ${await statusOf(page)}`);
      const { streams } = probe(path);
      const video = streams.find((s) => s.codec_type === 'video');
      expect(video, 'the recording has a picture').toBeDefined();
      expect(Number(video!.nb_read_frames)).toBeGreaterThan(SECONDS * 5); // real-time capture: as many frames as it drew
      expect(
        streams.some((s) => s.codec_type === 'audio'),
        'the recording has a sound track',
      ).toBe(true);

      await page.evaluate(() => {
        delete (globalThis as Record<string, unknown>).MediaRecorder;
      });
      await page.click('#dl-video');
      await page.waitForFunction(() => /cannot make videos/.test(document.getElementById('message')!.textContent ?? ''), null, {
        polling: 100,
        timeout: 10_000,
      });
      expect(await page.locator('#message').textContent()).toMatch(/^The video could not be made: This browser cannot make videos: it has neither WebCodecs/);
      expect(await page.locator('#stage').isVisible()).toBe(true);
      await page.close();
    } finally {
      await bare.close();
    }
  }, 300_000);
});
