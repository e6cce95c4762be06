// npm run bench: the runtime in real headless Chromium on the production build, plus Node and native references.
// Prints a table, writes bench/results.json and README.md's bench section (bench/report.ts). A script, not a test:
// run it on a quiet machine.
//   npm run bench [-- --quick]      (--quick: 60 s songs instead of 3 and 10 minutes)
//   npm run bench -- --report-only  (no run: the table and README.md's section from the bench/results.json there)

import { mkdtempSync, readFileSync, rmSync, statSync, writeFileSync } from 'node:fs';
import { cpus, loadavg, tmpdir } from 'node:os';
import { dirname, join, resolve } from 'node:path';
import { fileURLToPath } from 'node:url';
import * as ort from 'onnxruntime-web';
import { chromium, type Page } from 'playwright-core';
import { build, preview } from 'vite';
import { featuresFrom } from '../src/audio/features.ts';
import { generateClip, preload } from '../src/model/generate.ts';
import { parseManifest } from '../src/model/manifest.ts';
import { type GraphKind, type Ort, openModels, type Session } from '../src/model/sessions.ts';
import { CHROMIUM_FLAGS } from '../tests/browser/chromium.ts';
import { musicWav } from '../tests/fixtures/music.ts';
import { GOAL_BYTES, modelBytes } from './bytes.ts';
import { nativeMsPerStep } from './native.ts';
import { freePort } from './net.ts';
import { type BenchResults, benchRows, printedTable, songSeconds, writeBenchSection } from './report.ts';

const REPO = resolve(dirname(fileURLToPath(import.meta.url)), '..');
const QUICK = process.argv.includes('--quick');
const { song: SONG, long: LONG, app: APP_SONG } = songSeconds(QUICK);
const RESULTS = join(REPO, 'bench/results.json'),
  README = join(REPO, 'README.md');
const CHROMIUM_ARGS = [...CHROMIUM_FLAGS, '--autoplay-policy=no-user-gesture-required', '--enable-precise-memory-info'];

// (page, fn, ms) -> polls fn in the page until it returns truthy (a function, not a string: the app's CSP forbids eval)
async function until(page: Page, fn: () => unknown, ms: number): Promise<void> {
  await page.waitForFunction(fn, undefined, { timeout: ms, polling: 100 });
}

// the bench page -> features, generation speed, seed/first-frame latency, memory of a long song
/** the pack genre the worker bench dances as well: the largest pack (bench/bytes.ts) */
const PACK = 'middle hip-hop';

async function benchWorker(page: Page, base: string, genre: string) {
  await page.goto(`${base}/bench/index.html`);
  await until(page, () => (window as any).bench?.ready, 30000);
  const dec = await page.evaluate((u) => (window as any).bench.decode(u), `${base}/song-${SONG}.wav`);
  const first = await page.evaluate((g) => (window as any).bench.generate('full', g, false), genre); // cold: features + models
  const full = await page.evaluate((g) => (window as any).bench.generate('full', g, true), genre);
  const baseline = await page.evaluate((g) => (window as any).bench.generate('baseline', g, true), genre);
  // warm: prepare() a few seconds before the song arrives (as the page can on load)
  await page.evaluate((g) => (window as any).bench.prepare(g, 'full'), genre);
  await new Promise((r) => setTimeout(r, 5000));
  const warm = await page.evaluate((g) => (window as any).bench.generate('full', g, false), genre);
  // long song: peak memory of page + worker while it generates
  await page.evaluate((u) => (window as any).bench.decode(u), `${base}/song-${LONG}.wav`);
  let peak = 0,
    running = true;
  const run = page.evaluate((g) => (window as any).bench.generate('full', g, false), genre).finally(() => (running = false));
  while (running) {
    const b = await page.evaluate(() => (window as any).bench.memory()).catch(() => null);
    if (b) peak = Math.max(peak, b);
    await new Promise((r) => setTimeout(r, 1500));
  }
  const long = await run;
  const heap = await page.evaluate(() => (performance as any).memory?.usedJSHeapSize ?? null);
  // the first song again in the largest pack genre, cold: its pack fetched and decoded, then danced by its rules
  await page.evaluate((u) => (window as any).bench.decode(u), `${base}/song-${SONG}.wav`);
  const pack = { ...(await page.evaluate((g) => (window as any).bench.generate('full', g, true), PACK)), genre: PACK };
  return { dec, first, full, baseline, warm, long, pack, peakBytes: peak || null, pageHeapAfter: heap };
}

// (page, ms) -> requestAnimationFrame callbacks per second over that long (a string, so tsx adds no __name() helpers
// to code that runs in the page)
const rafRate = (page: Page, ms: number): Promise<number> =>
  page.evaluate(`new Promise((done) => {
  let n = 0; const t = performance.now();
  const tick = () => { n++; if (performance.now() - t < ${ms}) requestAnimationFrame(tick); else done((1000 * n) / (performance.now() - t)); };
  requestAnimationFrame(tick);
})`);

// the app page, models warm (as after a few seconds on the page) -> drop / Dance click to first frames and first
// moving frame, render fps while Nonstop generates and after it and its comparison are done, main-thread cost per
// frame
async function benchApp(page: Page, base: string, wavPath: string) {
  await page.goto(`${base}/`);
  await until(page, () => (window as any).__nonstop && (window as any).__nonstop.phase !== 'loading', 30000);
  const tw = Date.now();
  await until(page, () => (window as any).__nonstop.warm.nonstop, 60000);
  const warmMs = Date.now() - tw;
  const t0 = Date.now();
  await page.setInputFiles('#file', wavPath);
  await until(page, () => !(document.querySelector('#dance') as HTMLButtonElement).disabled, 30000);
  const decodeMs = Date.now() - t0;
  // models warm for this song: under Auto the page warms the genre the song picks once its features are in
  await until(page, () => (window as any).__nonstop.warm.nonstop, 60000);
  const genreWarmMs = Date.now() - t0;
  await page.click('#dance');
  await until(page, () => (window as any).__nonstop.firstMovingFrameAt !== null || (window as any).__nonstop.error, 60000);
  const h = await page.evaluate(() => {
    const n = (window as any).__nonstop;
    return { drop: n.droppedAt, ready: n.songReadyAt, dance: n.danceAt, frames: n.firstFramesAt, moving: n.firstMovingFrameAt, error: n.error };
  });
  if (h.error) throw new Error(`app: ${h.error}`);
  await page.evaluate(() => (window as any).__nonstop.frameCost);
  const load1 = loadavg()[0];
  const fps = await rafRate(page, 5000);
  const busyCost = await page.evaluate(() => (window as any).__nonstop.frameCost);
  const shown = await page.evaluate(() => (window as any).__nonstop.shownFrame);
  await until(
    page,
    () => {
      const n = (window as any).__nonstop;
      return (n.done.nonstop && n.done.compare) || n.error;
    },
    120000,
  );
  await page.evaluate(() => {
    const n = (window as any).__nonstop;
    n.seek(1);
    n.play();
  });
  await page.evaluate(() => (window as any).__nonstop.frameCost);
  const load2 = loadavg()[0];
  const quietFps = await rafRate(page, 5000);
  const quietCost = await page.evaluate(() => (window as any).__nonstop.frameCost);
  const perFrame = (c: { frames: number; poseMs: number; uiMs: number; stageMs: number; panelDraws: number; seconds: number }) => ({
    poseMs: c.poseMs / c.frames,
    panelMs: c.uiMs / c.frames,
    stageMs: c.stageMs / c.frames,
    panelDrawsPerS: c.panelDraws / c.seconds,
  });
  const quality = await page.evaluate(() => (window as any).__nonstop.quality);
  // Download video: the whole dance filmed at the page's view, with Nonstop and its comparison done and playback paused
  await page.evaluate(() => (window as any).__nonstop.pause());
  const load3 = loadavg()[0];
  await page.click('#dl-video');
  const ended = () => /^(Saved|No video)/.test(document.getElementById('video-status')?.textContent ?? '');
  await until(page, ended, 10 * APP_SONG * 1000);
  const status = await page.evaluate(() => document.getElementById('video-status')?.textContent ?? '');
  const made = /: ([\d.]+) s of video made in ([\d.]+) s/.exec(status);
  const size = await page.evaluate(() => {
    const c = document.getElementById('stage') as HTMLCanvasElement;
    return [c.width, c.height]; // the view filmed (cropped to even sizes in the file)
  });
  const video = made ? { seconds: Number(made[1]), madeInS: Number(made[2]), size, file: status.split(':')[0].replace('Saved ', '') } : { error: status };
  return {
    warmMs,
    decodeMs,
    dropToReadyMs: h.ready - h.drop,
    genreWarmMs,
    dropToMovingMs: h.moving - h.drop,
    firstFramesMs: h.frames - h.dance,
    firstMovingMs: h.moving - h.dance,
    renderFps: fps,
    renderFpsQuiet: quietFps,
    loadavg: [load1, load2, load3],
    video,
    busyPerFrame: perFrame(busyCost),
    quietPerFrame: perFrame(quietCost),
    quality,
    shownFrame: shown,
  };
}

// (models dir, manifest) -> Node onnxruntime-web ms per step for baseline and full (60 s of dance), and how often a
// step ran each graph (bench/native.py weighs its graphs so: in beat time a choice is made once a unit and RefineBank
// runs only by a seam)
async function benchNode(models: string) {
  ort.env.wasm.numThreads = 1; // as the page gets on 2 cores (onnxruntime-web: half the cores)
  const m = parseManifest(JSON.parse(readFileSync(join(models, 'manifest.json'), 'utf8')));
  const store = openModels(ort as unknown as Ort, m, async (f) => new Uint8Array(readFileSync(join(models, f))));
  const F = m.featureDim,
    steps = 150,
    frames = 120 + 20 * steps,
    data = new Float32Array(frames * F);
  for (let i = 0; i < frames; i++) data.set(m.featureMean.subarray(0, F), i * F); // the features' mean (the beat phase follows)
  const features = featuresFrom(data, frames); // its grid tracked once, before the timing, as the page's features come
  const ms: Record<string, number> = {},
    calls: Record<string, Record<string, number>> = {};
  for (const variant of ['baseline', 'full'] as const) {
    await preload(store, 'all', variant);
    const runs: Record<string, number> = {};
    const counted = {
      ...store,
      session: async (file: string, kind: GraphKind) => {
        const s = await store.session(file, kind);
        return {
          inputNames: s.inputNames,
          outputNames: s.outputNames,
          run: (f: Parameters<Session['run']>[0]) => {
            runs[file] = (runs[file] ?? 0) + 1;
            return s.run(f);
          },
        } as Session;
      },
    };
    const t = performance.now();
    await generateClip(counted, { features, frames, genre: 'all', variant });
    ms[variant] = (performance.now() - t) / steps;
    calls[variant] = Object.fromEntries(Object.entries(runs).map(([f, n]) => [f, n / steps]));
  }
  return { ms, calls };
}

// models dir -> bytes the page fetches before its first moving frame, of every model file the build ships, and of
// onnxruntime-web's wasm
function bytes(models: string) {
  const b = modelBytes(models);
  return { ...b, ortWasm: statSync(join(REPO, 'node_modules/onnxruntime-web/dist/ort-wasm-simd-threaded.wasm')).size };
}

async function main() {
  const models = join(REPO, 'models');
  const manifest = parseManifest(JSON.parse(readFileSync(join(models, 'manifest.json'), 'utf8')));
  const genre = 'all';
  const b = bytes(models);
  process.stdout.write(
    `models ${manifest.version}: the page fetches ${(b.firstFrame / 1e6).toFixed(2)} MB of models/ before its first moving frame ` +
      `(${b.firstFrameFiles.join(', ')}); the build ships ${(b.models / 1e6).toFixed(2)} MB of model files; the largest genre's first moving frame needs ${(b.largest.bytes / 1e6).toFixed(2)} MB (${b.largest.genre}); goal <= ${GOAL_BYTES / 1e6} MB before it\n`,
  );
  const out = mkdtempSync(join(tmpdir(), 'nonstop-bench-'));
  const dist = join(out, 'dist');
  const configFile = join(REPO, 'vite.config.ts');
  process.stderr.write(`building ${dist} ...\n`);
  await build({
    configFile,
    root: REPO,
    logLevel: 'warn',
    build: { outDir: dist, emptyOutDir: true, rollupOptions: { input: { index: join(REPO, 'index.html'), bench: join(REPO, 'bench/index.html') } } },
  });
  for (const s of new Set([SONG, LONG])) writeFileSync(join(dist, `song-${s}.wav`), musicWav(s));
  writeFileSync(join(out, 'app.wav'), musicWav(APP_SONG));
  const port = await freePort();
  const server = await preview({ configFile, root: REPO, logLevel: 'warn', build: { outDir: dist }, preview: { port, strictPort: true, host: '127.0.0.1' } });
  const base = `http://127.0.0.1:${port}`;
  const ctx = await chromium.launchPersistentContext(mkdtempSync(join(out, 'profile-')), {
    executablePath: '/usr/bin/chromium',
    headless: true,
    args: CHROMIUM_ARGS,
  });
  const results: Record<string, unknown> = {
    date: new Date().toISOString(),
    machine: `${cpus().length} cores, ${cpus()[0]?.model}`,
    models: manifest.version,
    quick: QUICK,
    loadavgAtStart: loadavg(),
  };
  try {
    const page = await ctx.newPage();
    const errors: string[] = [];
    page.on('pageerror', (e) => errors.push(e.message));
    process.stderr.write(`worker bench (${SONG} s and ${LONG} s songs) ...\n`);
    const w = await benchWorker(page, base, genre);
    process.stderr.write('draw bench ...\n');
    const drawn: { gpuMs: number; planeMs: number; cpuMs: number; size: number[]; software: boolean; cpuSkin: boolean; triangles: number; floor: string } =
      await page.evaluate(() => (window as any).bench.draw('/avatar.glb', 15));
    process.stderr.write('app bench ...\n');
    const appPage = await ctx.newPage();
    let app: Awaited<ReturnType<typeof benchApp>> | { error: string };
    try {
      app = await benchApp(appPage, base, join(out, 'app.wav'));
    } catch (e) {
      app = { error: (e as Error).message };
    }
    process.stderr.write('node + native ...\n');
    const node = await benchNode(models);
    const native = nativeMsPerStep(models, 100, 1, undefined, node.calls);
    const steps = (frames: number) => Math.ceil((frames - manifest.past) / manifest.future);
    const webMs = { full: w.full.generateMs / steps(w.full.frames), baseline: w.baseline.generateMs / steps(w.baseline.frames) };
    Object.assign(results, {
      worker: w,
      app,
      node_ms_per_step: node.ms,
      graph_calls_per_step: node.calls,
      native_ms_per_step: native,
      web_ms_per_step: webMs,
      draw: drawn,
      bytes: b,
      pageErrors: errors,
    });
    const table = printedTable(benchRows(results as BenchResults));
    process.stdout.write(`models ${manifest.version}; ${results.machine}\n${table}\n`);
    results.table = table;
    writeFileSync(RESULTS, JSON.stringify(results, null, 1));
    writeBenchSection(README, results as BenchResults);
  } finally {
    await ctx.close();
    await new Promise<void>((r) => server.httpServer.close(() => r()));
    rmSync(out, { recursive: true, force: true });
  }
}

// bench/results.json -> the printed table and README.md's bench section, without running anything
function reportOnly() {
  const results: BenchResults = JSON.parse(readFileSync(RESULTS, 'utf8'));
  process.stdout.write(`models ${results.models}; ${results.machine}; ${results.date}\n${printedTable(benchRows(results))}\n`);
  writeBenchSection(README, results);
  process.stderr.write(`wrote the bench section of ${README} from ${RESULTS}\n`);
}

(process.argv.includes('--report-only') ? Promise.resolve().then(reportOnly) : main()).then(
  () => process.exit(0),
  (e) => {
    process.stderr.write(`bench failed: ${(e as Error).stack ?? e}\n`);
    process.exit(1);
  },
);
