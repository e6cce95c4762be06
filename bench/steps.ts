// Per-graph and whole-step timing of the shipped ONNX graphs in onnxruntime-web (wasm, Node, 1 thread, batch 1).
// A step = tb + predictor_full + rb (the full variant, spec/README.md "One generation step"); its budget is 33 ms.
//   npx tsx bench/steps.ts [models-dir] [calls]      prints one line per graph and for the whole step

import { readFileSync } from 'node:fs';
import * as ort from 'onnxruntime-web';
import { parseManifest } from '../src/model/manifest.ts';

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
  prior: tensor([1, m.P, m.D]),
  bank: tensor([m.N, m.Z]),
  keys: tensor([m.N, m.Z]),
  values: tensor([m.N, m.Z]),
};
const open = (f: string) => ort.InferenceSession.create(readFileSync(`${dir}/${f}`), { executionProviders: ['wasm'] });
const sessions: Record<string, ort.InferenceSession> = {};
for (const f of ['tb.onnx', 'predictor_baseline.onnx', 'predictor_full.onnx', 'rb.onnx']) {
  const s = (sessions[f] = await open(f));
  const fd = Object.fromEntries(s.inputNames.map((k) => [k, feeds[k]]));
  console.log(`${f.padEnd(24)} ${summary(await time(() => s.run(fd)))}`);
}
// whole step, chained: the prior feeds the predictor, the future fills the RB window's last 20 frames
const window = new Float32Array(120 * 219);
const step = async () => {
  const { prior } = await sessions['tb.onnx'].run({ past: feeds.past, keys: feeds.keys, values: feeds.values });
  const fd: Record<string, ort.Tensor> = { motion: feeds.past, music: feeds.music, prior };
  if (m.noise) fd.noise = feeds.noise;
  const { future } = await sessions['predictor_full.onnx'].run(fd);
  window.set(future.data as Float32Array, 100 * 219);
  return sessions['rb.onnx'].run({ motion: new ort.Tensor('float32', window, [1, 120, 219]), bank: feeds.bank });
};
console.log(`${'step (tb+full+rb)'.padEnd(24)} ${summary(await time(step))}`);
