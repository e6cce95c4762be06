// The bench's report: bench/results.json -> the rows printed beside their targets, and README.md's generated section
// between <!-- bench:begin --> and <!-- bench:end -->. Parse (rows) and write (section, file) are separate steps.
//   npm run bench -- --report-only   (rewrites README.md's section from the bench/results.json already there)

import { readFileSync, writeFileSync } from 'node:fs';
import { FPS } from '../src/motion/motion.ts';

// the bench's songs in seconds: the worker's song, the long song (peak memory), the song the app page films
export const songSeconds = (quick: boolean) => ({ song: quick ? 60 : 180, long: quick ? 60 : 600, app: 40 });

type Timing = { frames: number; seedMs: number; featuresMs: number | null; firstGeneratedMs: number; generateMs: number; totalMs: number };
type PerFrame = { poseMs: number; panelMs: number; stageMs: number; panelDrawsPerS: number };
export type BenchResults = {
  date: string;
  machine: string;
  models: string;
  quick: boolean;
  loadavgAtStart: number[];
  worker: {
    dec: { decodeMs: number; seconds: number };
    first: Timing;
    full: Timing;
    baseline: Timing;
    warm: Timing;
    long: Timing;
    peakBytes: number | null;
    /** the same song danced in a pack genre (models 0.9.0 on): its own files, no graph */
    pack?: Timing & { genre: string };
  };
  app:
    | { error: string }
    | {
        firstFramesMs: number;
        firstMovingMs: number;
        dropToReadyMs: number;
        genreWarmMs?: number; // drop -> the genre the song dances (Auto's pick) warm in the worker
        renderFps: number;
        renderFpsQuiet: number;
        loadavg: number[];
        video: { seconds: number; madeInS: number; size: number[]; file: string } | { error: string };
        busyPerFrame: PerFrame;
        quietPerFrame: PerFrame;
      };
  node_ms_per_step: { full: number; baseline: number };
  native_ms_per_step: { full?: number; baseline?: number; error?: string };
  web_ms_per_step: { full: number; baseline: number };
  draw: { gpuMs: number; planeMs: number; cpuMs: number; size: number[]; software: boolean; cpuSkin: boolean; triangles: number; floor: string };
  /** models: every model file the build ships; firstFrame: what the page fetches of them before its first moving frame
   * (bench/bytes.ts; absent in results of models before 0.8.2); goal: the most each should be */
  bytes: { models: number; ortWasm: number; firstFrame?: number; goal?: number; largest?: { genre: string; bytes: number } };
};

// one printed row: what was measured, the figure, its target ('' for none), and whether the figure meets it
export type Row = { what: string; value: string; target: string; met?: boolean };

// results -> the rows, in the order the bench measures them
export function benchRows(r: BenchResults): Row[] {
  const { song, long, app: appSong } = songSeconds(r.quick);
  const w = r.worker,
    n = r.native_ms_per_step,
    web = r.web_ms_per_step,
    d = r.draw;
  const app = 'error' in r.app ? null : r.app;
  const filmed = app && !('error' in app.video) ? app.video : null;
  const s = (ms: number) => `${(ms / 1000).toFixed(2)} s`;
  const speed = (t: Timing) => t.frames / FPS / (t.generateMs / 1000);
  const ratio = n.error || n.full === undefined ? null : web.full / n.full;
  return [
    { what: `decode ${song} s WAV (page)`, value: s(w.dec.decodeMs), target: '' },
    song === 180
      ? { what: `features ${song} s (worker)`, value: s(w.first.featuresMs!), target: '<= 2 s', met: w.first.featuresMs! <= 2000 }
      : { what: `features ${song} s (worker)`, value: s(w.first.featuresMs!), target: '(180 s in <= 2 s)' },
    { what: 'start -> seed frames (worker)', value: s(w.first.seedMs), target: '' },
    { what: 'start -> first predicted frames (worker, cold)', value: s(w.first.firstGeneratedMs), target: '' },
    { what: '  same after prepare() 5 s before', value: s(w.warm.firstGeneratedMs), target: '' },
    { what: 'speed full (s of dance / s of compute)', value: `${speed(w.full).toFixed(1)}x`, target: '>= 20x', met: speed(w.full) >= 20 },
    ...(w.pack
      ? [
          {
            what: `speed full, ${w.pack.genre} (a pack genre) / its first moving frames (cold)`,
            value: `${speed(w.pack).toFixed(1)}x / ${s(w.pack.firstGeneratedMs)}`,
            target: '>= 40x',
            met: speed(w.pack) >= 40,
          },
        ]
      : []),
    { what: 'speed baseline', value: `${speed(w.baseline).toFixed(1)}x`, target: '' },
    { what: 'ms per step full / baseline (page)', value: `${web.full.toFixed(1)} / ${web.baseline.toFixed(1)}`, target: '' },
    {
      what: 'ms per step full / baseline (Node ort-web)',
      value: `${r.node_ms_per_step.full.toFixed(1)} / ${r.node_ms_per_step.baseline.toFixed(1)}`,
      target: '',
    },
    {
      what: 'ms per step full / baseline (native ort, 1 thr)',
      value: n.error ?? `${n.full!.toFixed(1)} / ${n.baseline!.toFixed(1)}`,
      target: '',
    },
    { what: 'page ms / native ms (full)', value: ratio === null ? '-' : ratio.toFixed(2), target: '<= 2.5', met: ratio === null ? undefined : ratio <= 2.5 },
    { what: 'app: Dance -> first frames (models warm)', value: app ? s(app.firstFramesMs) : (r.app as { error: string }).error, target: '' },
    {
      what: 'app: Dance -> first moving frame (models warm)',
      value: app ? s(app.firstMovingMs) : '-',
      target: '<= 0.3 s',
      met: app ? app.firstMovingMs <= 300 : undefined,
    },
    { what: 'app: drop -> song decoded, Dance enabled', value: app ? s(app.dropToReadyMs) : '-', target: '' },
    ...(app?.genreWarmMs === undefined ? [] : [{ what: "app: drop -> the song's genre warm (Auto's pick)", value: s(app.genreWarmMs), target: '' }]),
    { what: 'app: fps while Nonstop generates', value: app ? `${app.renderFps.toFixed(1)} fps` : '-', target: '' },
    {
      what: 'app: fps after generation',
      value: app ? `${app.renderFpsQuiet.toFixed(1)} fps` : '-',
      target: '>= 24 fps',
      met: app ? app.renderFpsQuiet >= 24 : undefined,
    },
    {
      what: `ms per drawn frame: GPU-skinned, floor plane / CPU-skinned, plane / the page (${d.size.join(' x ')}${d.software ? ', software WebGL' : ''})`,
      value: `${d.gpuMs.toFixed(1)} / ${d.planeMs.toFixed(1)} / ${d.cpuMs.toFixed(1)}`,
      target: `(the page: ${d.cpuSkin ? `skinned on the CPU, ${Math.round(d.triangles * 100)}% of the triangles` : 'skinned on the GPU'}, floor as ${d.floor === 'rows' ? 'row clears' : 'a plane'})`,
    },
    {
      what: `app: Download video, the ${appSong} s dance${filmed ? ` (the ${filmed.size.join(' x ')} view, ${filmed.file.split('.').pop()})` : ''}`,
      value: filmed ? `${(filmed.seconds / filmed.madeInS).toFixed(2)}x real time` : app ? String((app.video as { error: string }).error) : '-',
      target: '> 1x',
      met: filmed ? filmed.seconds > filmed.madeInS : undefined,
    },
    { what: 'app: load average (1 min) then: generating / after / video', value: app ? app.loadavg.map((x) => x.toFixed(1)).join(' / ') : '-', target: '' },
    { what: `peak memory, ${long} s song (page+worker)`, value: w.peakBytes ? `${(w.peakBytes / 2 ** 20).toFixed(0)} MiB` : 'n/a', target: '' },
    { what: `  ${long} s song: generation total`, value: `${(w.long.totalMs / 1000).toFixed(1)} s`, target: '' },
    {
      what: 'model files fetched before the first moving frame (app variant, the Tang genres / the largest genre)',
      value:
        r.bytes.firstFrame === undefined
          ? '-'
          : `${mb(r.bytes.firstFrame)} / ${r.bytes.largest ? `${mb(r.bytes.largest.bytes)} (${r.bytes.largest.genre})` : '-'}`,
      target: r.bytes.goal === undefined ? '' : `<= ${mb(r.bytes.goal)}`,
      met:
        r.bytes.firstFrame === undefined || r.bytes.goal === undefined ? undefined : Math.max(r.bytes.firstFrame, r.bytes.largest?.bytes ?? 0) <= r.bytes.goal,
    },
    {
      what: 'model files the build ships (all genres and variants, each fetched when picked) / ort wasm',
      value: `${mb(r.bytes.models)} / ${(r.bytes.ortWasm / 1e6).toFixed(1)} MB`,
      target: '',
    },
  ];
}

// bytes -> "12.34 MB"
const mb = (n: number) => `${(n / 1e6).toFixed(2)} MB`;

const targetCell = (row: Row) => (row.target ? `${row.target}${row.met === undefined ? '' : row.met ? ': met' : ': **not met**'}` : '');

// rows -> the table the bench prints (fixed-width columns)
export function printedTable(rows: Row[]): string {
  const wdt = Math.max(...rows.map((r) => r.what.length));
  return rows.map((r) => `| ${r.what.padEnd(wdt)} | ${r.value.padEnd(16)} | ${targetCell(r).padEnd(13)} |`).join('\n');
}

// results -> README.md's generated section (markdown, without the markers)
export function benchSection(r: BenchResults): string {
  const rows = benchRows(r);
  const { song, long } = songSeconds(r.quick);
  const targets = rows.filter((x) => x.met !== undefined);
  const missed = targets.filter((x) => !x.met);
  const run = r.quick ? `\`npm run bench -- --quick\` (${song}-s songs)` : `\`npm run bench\` (${song}-s and ${long}-s songs)`;
  const load = r.loadavgAtStart.map((x) => x.toFixed(1)).join(' / ');
  return [
    `Models ${r.models}, ${run} on ${r.machine}, ${r.date.slice(0, 16).replace('T', ' ')} UTC, load average ${load} (1 / 5 / 15 min) at the start: ` +
      'the production build in headless Chromium (the page and its worker), beside onnxruntime-web in Node and native onnxruntime on the same graphs. ' +
      `${missed.length === 0 ? `All ${targets.length} targets this run measured were met` : `Targets met: ${targets.length - missed.length} of ${targets.length}`}. ` +
      'Every figure of the run: [bench/results.json](bench/results.json).',
    '',
    '| measured | figure | target |',
    '|---|---|---|',
    ...rows.map((x) => `| ${x.what.trim()} | ${x.value} | ${targetCell(x)} |`),
  ].join('\n');
}

// (markdown text, section name, body) -> the text with the body between <!-- name:begin ... --> and <!-- name:end -->
export function replaceSection(text: string, name: string, body: string, file = 'README.md'): string {
  const begin = new RegExp(`<!-- ${name}:begin[^>]*-->\\n`),
    end = `<!-- ${name}:end -->`;
  const b = begin.exec(text),
    e = text.indexOf(end);
  if (!b || e < b.index) throw new Error(`${file}: no <!-- ${name}:begin --> ... ${end} markers to write the ${name} section between`);
  return `${text.slice(0, b.index + b[0].length)}${body}\n${text.slice(e)}`;
}

// (README path, results) -> rewrites the bench section of that file in place
export function writeBenchSection(readme: string, r: BenchResults): void {
  writeFileSync(readme, replaceSection(readFileSync(readme, 'utf8'), 'bench', benchSection(r), readme));
}
