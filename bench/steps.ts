// Per-graph and whole-step timing of the shipped ONNX graphs in onnxruntime-web (wasm, Node, 1 thread, batch 1), the
// graphs each step of the app runs (src/model/generate.ts): the app variant in beat time (manifest "beat_time") takes a
// choice (its tb, then the chooser) and RefineBank (its rb) at a step by a seam, the most a step of it runs (the others
// run RefineBank alone or no graph); baseline runs its predictor. The step's budget is 33 ms.
//   npx tsx bench/steps.ts [models-dir] [calls]      prints one line per graph and for each whole step

import { readFileSync } from 'node:fs';
import * as ort from 'onnxruntime-web';
import { parseManifest, stepGraph, usesBeatTime } from '../src/model/manifest.ts';

const dir = process.argv[2] ?? 'models',
  calls = Number(process.argv[3] ?? 40);
ort.env.wasm.numThreads = 1;
const m = parseManifest(JSON.parse(readFileSync(`${dir}/manifest.json`, 'utf8')));

// (shape) -> float32 tensor of small random values
function tensor(shape: number[]): ort.Tensor {
  const n = shape.reduce((a, b) => a * b, 1);
  return new ort.Tensor(
    'float32',
    new Float32Array(n).map(() => Math.random() * 0.1),
    shape,
  );
}

// (sorted ms) -> "min x median y"
const summary = (ts: number[]) => `min ${ts[0].toFixed(1)} ms, median ${ts[ts.length >> 1].toFixed(1)} ms`;

// (run once) -> sorted ms over `calls` calls after 5 warm-up calls
async function time(run: () => Promise<unknown>): Promise<number[]> {
  for (let i = 0; i < 5; i++) await run();
  const ts: number[] = [];
  for (let i = 0; i < calls; i++) {
    const t = performance.now();
    await run();
    ts.push(performance.now() - t);
  }
  return ts.sort((a, b) => a - b);
}

const feeds: Record<string, ort.Tensor> = {
  motion: tensor([1, 120, 219]),
  past: tensor([1, 120, 219]),
  music: tensor([1, 240, m.musicDim]),
  noise: tensor([1, m.noise || 1]),
  prior: tensor([1, m.priorTokens, m.priorD]),
  bank: tensor([m.codes, m.latentWidth]),
  keys: tensor([m.codes, m.latentWidth]),
  values: tensor([m.codes, m.latentWidth]),
};
// (graph file) -> its session, with the initializers it reads from the predictors' shared file (manifest "anchors")
const open = (f: string) =>
  ort.InferenceSession.create(readFileSync(`${dir}/${f}`), {
    executionProviders: ['wasm'],
    externalData: m.anchors?.graphs.includes(f) ? [{ path: m.anchors.file, data: new Uint8Array(readFileSync(`${dir}/${m.anchors.file}`)) }] : undefined,
  });
const sessions: Record<string, ort.InferenceSession> = {};
// (graph file) -> its session, timed alone once
async function graph(f: string): Promise<ort.InferenceSession> {
  if (sessions[f]) return sessions[f];
  const s = (sessions[f] = await open(f));
  const fd = Object.fromEntries(s.inputNames.map((k) => [k, feeds[k]]));
  console.log(`${f.padEnd(24)} ${summary(await time(() => s.run(fd)))}`);
  return s;
}

// whole steps, chained: the prior feeds the chooser or predictor, the future fills the RB window's last 20 frames
const window = new Float32Array(120 * 219);
const app = m.appVariant,
  beat = usesBeatTime(m, app);
const tb = await graph(beat ? m.beatTime!.tb : m.tb),
  rb = await graph(beat ? m.beatTime!.rb : m.rb),
  chooser = await graph(stepGraph(m, app)),
  baseline = await graph(stepGraph(m, 'baseline'));
const withNoise = (fd: Record<string, ort.Tensor>) => (m.noise && !beat ? { ...fd, noise: feeds.noise } : fd);
const appStep = async () => {
  const { prior } = await tb.run({ past: feeds.past, keys: feeds.keys, values: feeds.values });
  const out = await chooser.run(withNoise({ motion: feeds.past, music: feeds.music, prior }));
  if (!beat) window.set(out.future.data as Float32Array, 100 * 219);
  return rb.run({ motion: new ort.Tensor('float32', window, [1, 120, 219]), bank: feeds.bank });
};
const what = beat ? `step ${app} (tb+chooser+rb)` : `step ${app} (tb+predictor+rb)`;
console.log(`${what.padEnd(24)} ${summary(await time(appStep))}`);
const baseFeeds: Record<string, ort.Tensor> = m.noise
  ? { motion: feeds.past, music: feeds.music, noise: feeds.noise }
  : { motion: feeds.past, music: feeds.music };
console.log(`${'step baseline'.padEnd(24)} ${summary(await time(() => baseline.run(baseFeeds)))}`);
