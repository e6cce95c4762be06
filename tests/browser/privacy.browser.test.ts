// Privacy: a whole session (load, drop a song, dance to the end, download) makes requests to the page's own origin
// only, GET only (nothing uploads the audio), and the page carries the strict Content-Security-Policy.
import { existsSync, mkdtempSync, writeFileSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join } from 'node:path';
import { afterAll, beforeAll, describe, expect, it } from 'vitest';
import { encodeWav } from '../../src/audio/wav.ts';
import { hasChromium, launchChromium, ROOT, type Server, startVite } from './harness.ts';

const HAS_BUILD = existsSync(join(ROOT, 'dist/index.html')) && hasChromium;
const HAS_MODELS = existsSync(join(ROOT, 'models/manifest.json'));
const tmp = mkdtempSync(join(tmpdir(), 'nonstop-privacy-'));
if (!HAS_BUILD || !HAS_MODELS)
  console.warn('privacy.browser.test: skipped, needs /usr/bin/chromium, dist/ (npm run test:browser builds it) and models/manifest.json');

// seconds -> a beat + chord WAV, 44.1 kHz mono
function songWav(seconds: number): Uint8Array {
  const sr = 44100,
    x = new Float32Array(Math.round(seconds * sr));
  for (let i = 0; i < x.length; i++) {
    const t = i / sr,
      b = t % 0.5;
    x[i] = 0.5 * Math.sin(2 * Math.PI * 60 * b) * Math.exp(-b * 20) + 0.2 * Math.sin(2 * Math.PI * (Math.floor(t) % 2 ? 262 : 220) * t);
  }
  return encodeWav([x], sr, 'pcm16');
}

describe.skipIf(!HAS_BUILD || !HAS_MODELS)('privacy (production build, headless chromium)', () => {
  let server: Server;

  beforeAll(async () => {
    server = await startVite('preview');
  }, 60_000);
  afterAll(async () => {
    await server?.stop();
  });

  it('a full session talks to its own origin only and never sends the song anywhere', async () => {
    const origin = server.url;
    const ctx = await launchChromium();
    const requests: { url: string; method: string; body: number }[] = [];
    ctx.on('request', (r) => requests.push({ url: r.url(), method: r.method(), body: r.postDataBuffer()?.length ?? 0 }));
    const violations: string[] = [];
    try {
      const page = ctx.pages()[0] ?? (await ctx.newPage());
      page.on('console', (m) => {
        if (/Content.Security.Policy/i.test(m.text())) violations.push(m.text());
      });
      await page.goto(`${origin}/`);
      await page.waitForFunction(() => window.__nonstop && window.__nonstop.phase !== 'loading', null, { polling: 100, timeout: 30_000 });
      const csp = await page.locator('meta[http-equiv="Content-Security-Policy"]').getAttribute('content');
      for (const d of ["default-src 'self'", "script-src 'self' 'wasm-unsafe-eval'", "connect-src 'self'", "style-src 'self'"]) expect(csp).toContain(d);
      const wav = join(tmp, 'private-song.wav');
      writeFileSync(wav, songWav(8));
      await page.setInputFiles('#file', wav);
      await page.waitForFunction(() => !(document.getElementById('dance') as HTMLButtonElement).disabled, null, { polling: 100, timeout: 20_000 });
      await page.click('#dance');
      await page.waitForFunction(() => (window.__nonstop.done.nonstop && window.__nonstop.done.compare) || window.__nonstop.error, null, {
        polling: 100,
        timeout: 180_000,
      });
      expect(await page.evaluate(() => window.__nonstop.error)).toBeNull();
      await Promise.all([page.waitForEvent('download'), page.click('#dl-bvh')]);
      await Promise.all([page.waitForEvent('download', { timeout: 60_000 }), page.click('#dl-glb')]);
      await page.waitForTimeout(500);
    } finally {
      await ctx.close();
    }
    expect(requests.length).toBeGreaterThan(3);
    const foreign = requests.filter((r) => !r.url.startsWith(`${origin}/`) && !/^(blob|data):/.test(r.url));
    expect(foreign, `requests to other origins: ${foreign.map((r) => r.url).join(', ')}`).toEqual([]);
    expect(requests.filter((r) => r.method !== 'GET' || r.body > 0)).toEqual([]);
    // the song itself was never fetched or posted by URL name
    expect(requests.filter((r) => r.url.includes('private-song'))).toEqual([]);
    expect(violations).toEqual([]);
  }, 300_000);
});
