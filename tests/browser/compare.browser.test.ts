// The A/B's comparison on the production build in headless Debian chromium: the paper's FACT (models/fact/, variant
// baseline) is the default; none of its files is fetched before Nonstop's first moving frame (what is fetched before
// it is the app variant's files for one genre, bench/bytes.ts's figure); it then dances the whole song from
// models/fact/ and freezes where Nonstop does not; FACT+RB+TB, chosen in the list, dances afresh and freezes far less;
// the shown comparison downloads as <song>-<comparison>.bvh. Files are told apart by their bytes (the build's names
// are hashed): a file "of FACT" is one whose bytes are in models/fact/ and nowhere else in models/.
import { createHash } from 'node:crypto';
import { existsSync, mkdtempSync, readdirSync, readFileSync, writeFileSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join, relative } from 'node:path';
import type { Response } from 'playwright-core';
import { describe, expect, it } from 'vitest';
import { firstFrameFiles, modelBytes } from '../../bench/bytes.ts';
import { filesFor, parseManifest } from '../../src/model/manifest.ts';
import { musicWav } from '../fixtures/music.ts';
import { hasChromium, previewApp, ROOT } from './harness.ts';

const MODELS = join(ROOT, 'models'),
  FACT = join(MODELS, 'fact');
const HAS_BUILD = existsSync(join(ROOT, 'dist/index.html')) && hasChromium;
const HAS_MODELS = existsSync(join(MODELS, 'manifest.json')) && existsSync(join(FACT, 'manifest.json'));
if (!HAS_BUILD || !HAS_MODELS)
  console.warn('compare.browser.test: skipped, needs /usr/bin/chromium, dist/ (npm run test:browser builds it), models/ and models/fact/');
const SECONDS = 20;

const sha = (bytes: Uint8Array) => createHash('sha256').update(bytes).digest('hex');
const manifestOf = (dir: string) => parseManifest(JSON.parse(readFileSync(join(dir, 'manifest.json'), 'utf8')), join(dir, 'manifest.json'));

// dir -> { sha256: path inside dir } of its *.onnx and *.bin files (parity/ left out, as the build leaves it out)
function hashes(dir: string, skip: string | null = null): Map<string, string> {
  const out = new Map<string, string>();
  const walk = (d: string) => {
    for (const e of readdirSync(d, { withFileTypes: true })) {
      const p = join(d, e.name);
      if (e.isDirectory()) {
        if (e.name !== 'parity' && p !== skip) walk(p);
      } else if (/\.(onnx|bin)$/.test(e.name)) out.set(sha(readFileSync(p)), relative(dir, p));
    }
  };
  walk(dir);
  return out;
}

describe.skipIf(!HAS_BUILD || !HAS_MODELS)("the A/B's comparison (production build, headless chromium)", () => {
  const app = previewApp();

  it("dances the paper's FACT by default, after Nonstop's first moving frame, and it freezes where Nonstop does not", async () => {
    const ours = hashes(MODELS, FACT),
      fact = hashes(FACT);
    const factOnly = (h: string) => fact.has(h) && !ours.has(h);
    // every model file fetched: when it was asked for (ms since 1970), its bytes' hash and length
    // (a body that cannot be read, its worker gone, is no file of either set: it fails the checks it falls in)
    const fetched: Promise<{ at: number; hash: string; bytes: number }>[] = [];
    const onResponse = (r: Response) => {
      if (!/\.(onnx|bin)$/.test(new URL(r.url()).pathname)) return;
      const at = r.request().timing().startTime;
      fetched.push(
        r.body().then(
          (b) => ({ at, hash: sha(b), bytes: b.length }),
          () => ({ at, hash: 'unreadable', bytes: 0 }),
        ),
      );
    };
    app.ctx.on('response', onResponse);
    const wav = join(mkdtempSync(join(tmpdir(), 'nonstop-compare-')), 'song.wav');
    writeFileSync(wav, musicWav(SECONDS));
    const page = await app.ctx.newPage();
    page.on('pageerror', (e) => console.error('pageerror:', e.message));
    await page.goto(`${app.server.url}/`);
    await page.waitForFunction(() => window.__nonstop?.warm.nonstop, null, { polling: 100, timeout: 60_000 });
    // the default pair: Nonstop against the paper's FACT, named so on the page
    expect(await page.evaluate(() => window.__nonstop.comparison)).toBe('fact');
    expect(await page.locator('#compare').inputValue()).toBe('fact');
    expect(await page.locator('#show-compare').textContent()).toBe("Paper's FACT");

    await page.setInputFiles('#file', wav);
    await page.waitForFunction(() => !(document.getElementById('dance') as HTMLButtonElement).disabled, null, { polling: 100, timeout: 30_000 });
    await page.click('#dance');
    await page.waitForFunction(() => window.__nonstop.firstMovingFrameAt !== null || window.__nonstop.error, null, { polling: 50, timeout: 60_000 });
    const movingAt = await page.evaluate(() => performance.timeOrigin + window.__nonstop.firstMovingFrameAt!);
    await page.waitForFunction(() => (window.__nonstop.done.nonstop && window.__nonstop.done.compare) || window.__nonstop.error, null, {
      polling: 100,
      timeout: 120_000,
    });
    expect(await page.evaluate(() => window.__nonstop.error)).toBeNull();

    // before Nonstop's first moving frame: the app variant's files for the genre Auto picked, each once, and nothing
    // of FACT
    const files = await Promise.all(fetched);
    app.ctx.off('response', onResponse);
    const before = files.filter((f) => f.at < movingAt),
      after = files.filter((f) => f.at >= movingAt);
    const picked = await page.evaluate(() => window.__nonstop.genre);
    expect(picked?.asked).toBe('auto');
    const want = modelBytes(MODELS, picked!.genre);
    expect(new Set(before.map((f) => ours.get(f.hash) ?? fact.get(f.hash)))).toEqual(new Set(firstFrameFiles(manifestOf(MODELS), picked!.genre)));
    const beforeBytes = before.reduce((n, f) => n + f.bytes, 0);
    console.log(`model bytes fetched before Nonstop's first moving frame: ${(beforeBytes / 1e6).toFixed(2)} MB in ${before.length} files`);
    expect(beforeBytes).toBe(want.firstFrame);
    expect(before.filter((f) => factOnly(f.hash))).toEqual([]);
    // after it: FACT's own files, from models/fact/
    const factFiles = filesFor(manifestOf(FACT), 'all', 'baseline').filter((f) => factOnly(sha(readFileSync(join(FACT, f)))));
    expect(factFiles.length).toBeGreaterThan(0);
    expect(new Set(after.filter((f) => factOnly(f.hash)).map((f) => fact.get(f.hash)))).toEqual(new Set(factFiles));

    // FACT's frames for the whole song; on this song it freezes in most windows, Nonstop in few
    const h = await page.evaluate(() => ({ frames: window.__nonstop.frames, generated: window.__nonstop.generated, freezing: window.__nonstop.freezing! }));
    expect(h.generated.compare).toBe(h.frames);
    expect(h.freezing.windows.compare).toBe(SECONDS);
    console.log(`frozen share on the ${SECONDS}-s song: Nonstop ${h.freezing.nonstop}, the paper's FACT ${h.freezing.compare}`);
    expect(h.freezing.compare).toBeGreaterThan(0.6);
    expect(h.freezing.nonstop).toBeLessThan(0.3);
    await page.click('#show-compare');
    await page.waitForFunction(() => /\d%$/.test(document.getElementById('rate-compare')!.textContent ?? ''), null, { polling: 100, timeout: 10_000 });
    const [bvh] = await Promise.all([page.waitForEvent('download'), page.click('#dl-bvh')]);
    expect(bvh.suggestedFilename()).toBe('song-fact.bvh');

    // FACT+RB+TB: named on the page, danced afresh from models/fact/, the banks keep it from freezing so
    await page.selectOption('#compare', 'fact-rb-tb');
    expect(await page.evaluate(() => window.__nonstop.comparison)).toBe('fact-rb-tb');
    expect(await page.locator('.rate.compare .compare-name').first().textContent()).toBe('FACT+RB+TB');
    await page.waitForFunction(() => window.__nonstop.done.compare || window.__nonstop.error, null, { polling: 100, timeout: 120_000 });
    expect(await page.evaluate(() => window.__nonstop.error)).toBeNull();
    const banked = await page.evaluate(() => window.__nonstop.freezing!);
    console.log(`FACT+RB+TB on the same song: ${banked.compare}`);
    expect(banked.windows.compare).toBe(SECONDS);
    expect(banked.compare).toBeLessThan(h.freezing.compare - 0.3);
    await page.close();
  }, 300_000);
});
