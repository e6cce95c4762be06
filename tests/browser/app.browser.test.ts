// The app on the production build in headless Debian chromium: drop a synthetic 40 s song, the avatar dances (pixels
// move, the body covers a plausible share of the stage), the meter shows a rate and a jitter figure, A/B switches,
// BVH/GLB download and parse; bad input (empty, corrupt, not audio, too short, silent, corrupt model, no WebGL) gives
// a clear message.
import { existsSync, mkdtempSync, readFileSync, writeFileSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join } from 'node:path';
import type { BrowserContext, Page, Route } from 'playwright-core';
import { afterAll, beforeAll, describe, expect, it } from 'vitest';
import motionSpec from '../../spec/motion.json';
import { avatarScene, toGlb } from '../../src/export/glb.ts';
import { danceGenres } from '../../src/model/genres.ts';
import { parseManifest } from '../../src/model/manifest.ts';
import { createClip } from '../../src/motion/motion.ts';
import { qualityFor } from '../../src/render/stage.ts';
import { musicWav } from '../fixtures/music.ts';
import { hasChromium, launchChromium, ROOT, type Server, startVite } from './harness.ts';

const HAS_MODELS = existsSync(join(ROOT, 'models/manifest.json'));
const HAS_BUILD = existsSync(join(ROOT, 'dist/index.html')) && hasChromium;
const tmp = mkdtempSync(join(tmpdir(), 'nonstop-app-'));
const manifestOf = () => parseManifest(JSON.parse(readFileSync(join(ROOT, 'models/manifest.json'), 'utf8')));

if (!HAS_BUILD) console.warn('app.browser.test: skipped, needs /usr/bin/chromium and a dist/ build (`npm run test:browser` builds first)');
if (!HAS_MODELS) console.warn('app.browser.test: dance tests skipped, models/manifest.json is missing (export the models first)');

// page -> the stage canvas downsampled to 160 x 100 RGB (the renderer keeps its drawing buffer)
const stagePixels = (page: Page) =>
  page.evaluate(() => {
    const src = document.getElementById('stage') as HTMLCanvasElement;
    const c = document.createElement('canvas');
    c.width = 160;
    c.height = 100;
    const g = c.getContext('2d')!;
    g.drawImage(src, 0, 0, 160, 100);
    return Array.from(g.getImageData(0, 0, 160, 100).data);
  });

// two RGBA arrays -> share of pixels whose RGB differs by more than `tol` in sum
function differing(a: number[], b: number[], tol = 40): number {
  let n = 0;
  for (let i = 0; i < a.length; i += 4) if (Math.abs(a[i] - b[i]) + Math.abs(a[i + 1] - b[i + 1]) + Math.abs(a[i + 2] - b[i + 2]) > tol) n++;
  return n / (a.length / 4);
}

// page, file path -> the song dropped on the drop zone as a real DataTransfer drop
async function dropFile(page: Page, path: string, name: string): Promise<void> {
  const b64 = readFileSync(path).toString('base64');
  const dt = await page.evaluateHandle(
    ([data, fileName]) => {
      const bytes = Uint8Array.from(atob(data), (c) => c.charCodeAt(0));
      const t = new DataTransfer();
      t.items.add(new File([bytes], fileName, { type: 'audio/wav' }));
      return t;
    },
    [b64, name] as const,
  );
  await page.dispatchEvent('#drop', 'dragenter', { dataTransfer: dt });
  await page.dispatchEvent('#drop', 'drop', { dataTransfer: dt });
}

const messageOf = async (page: Page) => (await page.locator('#message').textContent()) ?? '';

describe.skipIf(!HAS_BUILD)('Nonstop page (production build, headless chromium)', () => {
  let server: Server;
  let url: string;
  let ctx: BrowserContext;

  beforeAll(async () => {
    server = await startVite('preview');
    url = `${server.url}/`;
    ctx = await launchChromium();
  }, 60_000);

  afterAll(async () => {
    await ctx?.close();
    await server?.stop();
  });

  // fresh page of the app, ready for a song
  async function openPage(): Promise<Page> {
    const page = await ctx.newPage();
    page.on('pageerror', (e) => console.error('pageerror:', e.message));
    await page.goto(url);
    await page.waitForFunction(() => window.__nonstop && window.__nonstop.phase !== 'loading', null, { polling: 100, timeout: 30_000 });
    return page;
  }

  it.skipIf(!HAS_MODELS)(
    'dances a dropped 40 s song: moving avatar, live meter, A/B, BVH of 60 x duration frames, GLB',
    async () => {
      const wav = join(tmp, 'song.wav');
      writeFileSync(wav, musicWav(40));
      const page = await openPage();
      expect(await page.evaluate(() => window.__nonstop.dancer)).toBe('avatar');
      // headless chromium draws WebGL in software (SwiftShader): the page picks the cheap drawing set
      expect(await page.evaluate(() => window.__nonstop.quality)).toEqual(qualityFor('SwiftShader', 1));
      expect(qualityFor('SwiftShader', 1).software).toBe(true);
      const [cssWidth, bufferWidth] = await page.evaluate(() => {
        const c = document.getElementById('stage') as HTMLCanvasElement;
        return [c.clientWidth, c.width];
      });
      expect(Math.abs(bufferWidth - 0.75 * cssWidth)).toBeLessThanOrEqual(1);
      // the models load while the page waits for a song
      await page.waitForFunction(() => window.__nonstop.warm.nonstop, null, { polling: 100, timeout: 60_000 });
      await dropFile(page, wav, 'song.wav');
      await page.waitForFunction(() => !(document.getElementById('dance') as HTMLButtonElement).disabled || window.__nonstop.error, null, {
        polling: 100,
        timeout: 30_000,
      });
      expect(await page.evaluate(() => window.__nonstop.error)).toBeNull();
      await page.click('#dance');
      await page.waitForFunction(() => window.__nonstop.firstMovingFrameAt !== null || window.__nonstop.error, null, { polling: 100, timeout: 90_000 });
      expect(await page.evaluate(() => window.__nonstop.error)).toBeNull();
      // the picker: Auto, then exactly the genres with units; Auto names the genre it picked, and why
      const options = await page.$$eval('#genre option', (os) =>
        os.map((o) => [(o as HTMLOptionElement).value, o.textContent ?? '', (o as HTMLOptionElement).title]),
      );
      expect(options.map((o) => o[0])).toEqual(['auto', ...danceGenres(manifestOf())]);
      expect(options).toHaveLength(15);
      const picked = await page.evaluate(() => window.__nonstop.genre);
      expect(picked?.asked).toBe('auto');
      expect(options[0][1]).toBe(`Auto (${picked!.genre})`);
      expect(options[0][2]).toBe(`Auto picked ${picked!.genre}: ${picked!.why}`);
      // warm models: the seed is on the stage well within a second of Dance (about 0.1 s measured under load)
      const seedMs = await page.evaluate(() => window.__nonstop.firstFramesAt! - window.__nonstop.danceAt!);
      expect(seedMs).toBeLessThan(1500);
      // while playing, the clock, seek bar and meter redraw at most ~10 times a second, and they do redraw
      await page.evaluate(() => window.__nonstop.frameCost);
      await page.waitForTimeout(2000);
      const cost = await page.evaluate(() => window.__nonstop.frameCost);
      expect(cost.panelDraws).toBeGreaterThan(0);
      expect(cost.panelDraws / cost.seconds).toBeLessThanOrEqual(11);

      // body share: the stage with the dancer against the same stage with the dancer hidden
      await page.evaluate(() => window.__nonstop.pause());
      const withBody = await stagePixels(page);
      await page.evaluate(() => window.__nonstop.showDancer(false));
      const floorOnly = await stagePixels(page);
      await page.evaluate(() => window.__nonstop.showDancer(true));
      const share = differing(withBody, floorOnly);
      expect(share).toBeGreaterThan(0.02);
      expect(share).toBeLessThan(0.5);

      // movement: two moments of the dance look different
      await page.evaluate(() => window.__nonstop.play());
      await page.waitForFunction(() => window.__nonstop.generated.nonstop >= 600 || window.__nonstop.done.nonstop, null, { polling: 100, timeout: 90_000 });
      await page.evaluate(() => {
        window.__nonstop.seek(1);
        window.__nonstop.pause();
      });
      await page.waitForTimeout(300);
      const a = await stagePixels(page);
      await page.evaluate(() => window.__nonstop.seek(7));
      await page.waitForTimeout(300);
      const b = await stagePixels(page);
      expect(differing(a, b, 24)).toBeGreaterThan(0.002);

      // live meter and A/B
      await page.evaluate(() => window.__nonstop.play());
      await page.waitForFunction(() => /\d%$/.test(document.getElementById('rate-nonstop')!.textContent ?? ''), null, { polling: 100, timeout: 60_000 });
      // jitter beside the rate: a figure at the playhead, red exactly when above the ground truth's band
      await page.waitForFunction(() => /^\d+\.\d\d$/.test(document.getElementById('jitter-nonstop')!.textContent ?? ''), null, {
        polling: 100,
        timeout: 30_000,
      });
      const shown = await page.evaluate(() => {
        const el = document.getElementById('jitter-nonstop')!;
        return { value: Number(el.textContent), rough: el.classList.contains('rough') };
      });
      expect(shown.value).toBeGreaterThan(0.5);
      expect(shown.value).toBeLessThan(5);
      expect(shown.rough).toBe(shown.value > motionSpec.jitter.truth_band[1]);
      await page.click('#show-compare');
      expect(await page.evaluate(() => window.__nonstop.shown)).toBe('compare');
      await page.waitForFunction(() => /\d%$/.test(document.getElementById('rate-compare')!.textContent ?? ''), null, { polling: 100, timeout: 90_000 });
      await page.click('#show-nonstop');

      // BVH: 60 x 40 s frames (+-1), finite numbers, 3 + 24 x 3 channels per frame
      await page.waitForFunction(() => window.__nonstop.phase === 'ready' || window.__nonstop.error, null, { polling: 100, timeout: 240_000 });
      expect(await page.evaluate(() => window.__nonstop.error)).toBeNull();
      const [bvhDl] = await Promise.all([page.waitForEvent('download'), page.click('#dl-bvh')]);
      expect(bvhDl.suggestedFilename()).toBe('song-nonstop.bvh');
      const bvh = readFileSync((await bvhDl.path())!, 'utf8');
      const frames = Number(/Frames:\s*(\d+)/.exec(bvh)?.[1]);
      expect(Math.abs(frames - 60 * 40)).toBeLessThanOrEqual(1);
      expect(Number(/Frame Time:\s*([\d.]+)/.exec(bvh)?.[1])).toBeCloseTo(1 / 60, 5);
      const motion = bvh.slice(bvh.indexOf('Frame Time:')).trim().split('\n').slice(1);
      expect(motion).toHaveLength(frames);
      for (const line of [motion[0], motion[frames >> 1], motion[frames - 1]]) {
        const v = line.trim().split(/\s+/).map(Number);
        expect(v).toHaveLength(75);
        expect(v.every(Number.isFinite)).toBe(true);
      }

      // GLB: binary glTF with one animation
      const [glbDl] = await Promise.all([page.waitForEvent('download', { timeout: 60_000 }), page.click('#dl-glb')]);
      const glb = readFileSync((await glbDl.path())!);
      expect(glb.readUInt32LE(0)).toBe(0x46546c67);
      const json = JSON.parse(glb.subarray(20, 20 + glb.readUInt32LE(12)).toString('utf8'));
      expect(json.animations).toHaveLength(1);
      expect(json.skins).toHaveLength(1);
      await page.close();
    },
    420_000,
  );

  it('says clearly what is wrong with an empty, corrupt, non-audio, too short or silent file', async () => {
    const page = await openPage();
    const cases: [string, Uint8Array, RegExp][] = [
      ['empty.mp3', new Uint8Array(0), /empty\.mp3: the file is empty/],
      ['corrupt.mp3', Uint8Array.from({ length: 5000 }, (_, i) => (i * 7919) % 251), /corrupt\.mp3: .*(decode|corrupt)/],
      ['notes.wav', new TextEncoder().encode('these are my notes, not a song\n'.repeat(50)), /notes\.wav: .*(decode|corrupt)/],
      ['short.wav', musicWav(1.2), /short\.wav: the song is 1\.20 s long; Nonstop needs at least 2 s/],
      ['quiet.wav', musicWav(3, true), /quiet\.wav: the song is silent/],
    ];
    for (const [name, bytes, want] of cases) {
      const path = join(tmp, name);
      writeFileSync(path, bytes);
      await page.setInputFiles('#file', path);
      await page.waitForFunction((n) => (document.getElementById('message')!.textContent ?? '').includes(n), name, { polling: 100, timeout: 15_000 });
      expect(await messageOf(page)).toMatch(want);
      expect(await page.locator('#dance').isDisabled()).toBe(true);
    }
    // the page still works: a good song is accepted after the bad ones
    const ok = join(tmp, 'ok.wav');
    writeFileSync(ok, musicWav(3));
    await page.setInputFiles('#file', ok);
    await page.waitForFunction(() => document.getElementById('drop-sub')!.textContent!.startsWith('0:03'), null, { polling: 100, timeout: 15_000 });
    expect(await page.locator('#message').isHidden()).toBe(true);
    await page.close();
  }, 120_000);

  // (what every request of `files` gets, a name, the genre picked) -> the page's message after Dance on a 5-s song
  async function danceWithModels(reply: (r: Route) => Promise<void>, name: string, files = /\.onnx$/, genre = 'waltz'): Promise<string> {
    const page = await ctx.newPage();
    await page.route(files, reply);
    await page.goto(url);
    await page.waitForFunction(() => window.__nonstop && window.__nonstop.phase !== 'loading', null, { polling: 100, timeout: 30_000 });
    const wav = join(tmp, `${name}.wav`);
    writeFileSync(wav, musicWav(5));
    await page.setInputFiles('#file', wav);
    await page.waitForFunction(() => !(document.getElementById('dance') as HTMLButtonElement).disabled, null, { polling: 100, timeout: 15_000 });
    await page.selectOption('#genre', genre);
    await page.click('#dance');
    await page.waitForFunction(() => window.__nonstop.error, null, { polling: 100, timeout: 60_000 });
    const message = await messageOf(page);
    await page.close();
    return message;
  }

  it.skipIf(!HAS_MODELS)(
    'names the model file when a model is corrupt',
    async () => {
      const corrupt = (r: Route) => r.fulfill({ status: 200, contentType: 'application/octet-stream', body: Buffer.from('not an onnx model') });
      expect(await danceWithModels(corrupt, 'five')).toMatch(/\.onnx/);
    },
    90_000,
  );

  it.skipIf(!HAS_MODELS)(
    'names the model file when a model file is missing',
    async () => {
      expect(await danceWithModels((r: Route) => r.fulfill({ status: 404, body: 'not found' }), 'five-missing')).toMatch(/\.onnx/);
    },
    90_000,
  );

  it.skipIf(!HAS_MODELS)(
    "names the genre's unit pack when it is corrupt (a pack genre runs no graph)",
    async () => {
      // the build names it assets/house-<hash>.bin (its seed house.seed-<hash>.bin)
      const corrupt = (r: Route) => r.fulfill({ status: 200, contentType: 'application/octet-stream', body: Buffer.from('not a pack') });
      expect(await danceWithModels(corrupt, 'five-pack', /\/house-[\w-]+\.bin$/, 'house')).toMatch(
        /models\/packs\/house\.bin: the house units must be \d+ bytes/,
      );
    },
    90_000,
  );

  it("takes the user's own SMPL-named GLB avatar and rejects a GLB without a body", async () => {
    const bytes = readFileSync(join(ROOT, 'public/avatar.glb'));
    const mine = join(tmp, 'my-avatar.glb'),
      bare = join(tmp, 'skeleton-only.glb');
    writeFileSync(mine, Buffer.from(await toGlb(createClip(2), await avatarScene(bytes.buffer.slice(bytes.byteOffset, bytes.byteOffset + bytes.byteLength)))));
    writeFileSync(bare, Buffer.from(await toGlb(createClip(2))));
    const page = await openPage();
    await page.setInputFiles('#avatar-file', bare);
    await page.waitForFunction(() => /skeleton-only\.glb/.test(document.getElementById('message')!.textContent ?? ''), null, { polling: 100, timeout: 15_000 });
    expect(await messageOf(page)).toMatch(/skeleton-only\.glb: no skinned mesh/);
    await page.setInputFiles('#avatar-file', mine);
    await page.waitForFunction(() => /my-avatar\.glb: your avatar is dancing/.test(document.getElementById('message')!.textContent ?? ''), null, {
      polling: 100,
      timeout: 15_000,
    });
    expect(await page.evaluate(() => window.__nonstop.dancer)).toBe('avatar');
    await page.close();
  }, 60_000);

  it('shows a clear message, not a blank page, when WebGL is unavailable', async () => {
    const noGl = await launchChromium(['--disable-3d-apis', '--disable-webgl']);
    try {
      const page = noGl.pages()[0] ?? (await noGl.newPage());
      await page.goto(url);
      await page.waitForFunction(() => window.__nonstop && window.__nonstop.phase !== 'loading', null, { polling: 100, timeout: 30_000 });
      expect(await page.evaluate(() => window.__nonstop.webgl)).toBe(false);
      expect(await page.locator('#stage-note').textContent()).toMatch(/WebGL is not available/);
      expect(await page.locator('#drop').isVisible()).toBe(true);
    } finally {
      await noGl.close();
    }
  }, 60_000);
});
