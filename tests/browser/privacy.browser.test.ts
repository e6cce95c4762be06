// Privacy: a whole session (load, drop a song, dance to the end, download) makes requests to the page's own origin
// only, GET only (nothing uploads the audio), and the page carries the strict Content-Security-Policy.
import { spawn, type ChildProcess } from 'node:child_process';
import { existsSync, mkdtempSync, writeFileSync } from 'node:fs';
import { createServer } from 'node:net';
import { tmpdir } from 'node:os';
import { join, resolve } from 'node:path';
import { chromium } from 'playwright-core';
import { afterAll, beforeAll, describe, expect, it } from 'vitest';
import { encodeWav } from '../../src/audio/wav.ts';

const ROOT = resolve(__dirname, '../..');
const HAS_BUILD = existsSync(join(ROOT, 'dist/index.html'));
const HAS_MODELS = existsSync(join(ROOT, 'models/manifest.json'));
const tmp = mkdtempSync(join(tmpdir(), 'nonstop-privacy-'));
if (!HAS_BUILD || !HAS_MODELS) console.warn('privacy.browser.test: skipped, needs dist/ (npm run test:browser builds it) and models/manifest.json');

// seconds -> a beat + chord WAV, 44.1 kHz mono
function songWav(seconds: number): Uint8Array {
  const sr = 44100, x = new Float32Array(Math.round(seconds * sr));
  for (let i = 0; i < x.length; i++) {
    const t = i / sr, b = t % 0.5;
    x[i] = 0.5 * Math.sin(2 * Math.PI * 60 * b) * Math.exp(-b * 20) + 0.2 * Math.sin(2 * Math.PI * (Math.floor(t) % 2 ? 262 : 220) * t);
  }
  return encodeWav([x], sr, 'pcm16');
}

// (nothing) -> a free localhost port
const freePort = () => new Promise<number>((ok, bad) => {
  const s = createServer();
  s.once('error', bad);
  s.listen(0, '127.0.0.1', () => { const p = (s.address() as { port: number }).port; s.close(() => ok(p)); });
});

describe.skipIf(!HAS_BUILD || !HAS_MODELS)('privacy (production build, headless chromium)', () => {
  let server: ChildProcess;
  let port: number;

  beforeAll(async () => {
    port = await freePort();
    server = spawn(join(ROOT, 'node_modules/.bin/vite'), ['preview', '--port', String(port), '--strictPort', '--host', '127.0.0.1'], { cwd: ROOT, stdio: 'ignore', detached: true });
    for (let i = 0; i < 100; i++) {
      try { if ((await fetch(`http://127.0.0.1:${port}/`)).ok) return; } catch { /* not yet */ }
      await new Promise((r) => setTimeout(r, 100));
    }
    throw new Error('vite preview did not start');
  }, 60_000);

  afterAll(() => { if (server?.pid) process.kill(-server.pid); });

  it('a full session talks to its own origin only and never sends the song anywhere', async () => {
    const origin = `http://127.0.0.1:${port}`;
    const ctx = await chromium.launchPersistentContext(mkdtempSync(join(tmp, 'profile-')), {
      executablePath: process.env.CHROMIUM_PATH ?? '/usr/bin/chromium', headless: true, acceptDownloads: true,
      args: ['--headless', '--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run', '--disable-background-networking', '--disable-component-update', '--disable-sync'],
    });
    const requests: { url: string; method: string; body: number }[] = [];
    ctx.on('request', (r) => requests.push({ url: r.url(), method: r.method(), body: r.postDataBuffer()?.length ?? 0 }));
    const violations: string[] = [];
    try {
      const page = ctx.pages()[0] ?? (await ctx.newPage());
      page.on('console', (m) => { if (/Content.Security.Policy/i.test(m.text())) violations.push(m.text()); });
      await page.goto(`${origin}/`);
      await page.waitForFunction(() => window.__nonstop && window.__nonstop.phase !== 'loading', null, { polling: 100, timeout: 30_000 });
      const csp = await page.locator('meta[http-equiv="Content-Security-Policy"]').getAttribute('content');
      for (const d of ["default-src 'self'", "script-src 'self' 'wasm-unsafe-eval'", "connect-src 'self'", "style-src 'self'"]) expect(csp).toContain(d);
      const wav = join(tmp, 'private-song.wav');
      writeFileSync(wav, songWav(8));
      await page.setInputFiles('#file', wav);
      await page.waitForFunction(() => !(document.getElementById('dance') as HTMLButtonElement).disabled, null, { polling: 100, timeout: 20_000 });
      await page.click('#dance');
      await page.waitForFunction(() => (window.__nonstop.done.nonstop && window.__nonstop.done.baseline) || window.__nonstop.error, null, { polling: 100, timeout: 180_000 });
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
