// Bench page: the app's own decode + worker (src/audio/decode-browser.ts, src/model/client.ts), timed, driven by bench/run.ts.
// window.bench.decode(url) -> ms; window.bench.generate(variant, genre, reuse) -> timings; window.bench.memory() -> bytes.

import { decodeAudioBytes } from '../src/audio/decode-browser.ts';
import { type Phase, prepare, startGeneration } from '../src/model/client.ts';
import type { Variant } from '../src/model/manifest.ts';

let song: { samples: Float32Array; sampleRate: number } | null = null;
let features: { data: Float32Array; frames: number } | undefined;

export interface GenTimings {
  frames: number;
  seedMs: number; // start -> first frames (the seed)
  featuresMs: number | null; // start -> features posted
  firstGeneratedMs: number; // start -> first predicted frames
  generateMs: number; // first 'generate' progress -> done: model compute only
  totalMs: number;
}

// url -> decoded in the page, kept for generate(); returns fetch and decode times
async function decode(url: string) {
  const t0 = performance.now();
  const bytes = await (await fetch(url)).arrayBuffer();
  const t1 = performance.now();
  const a = await decodeAudioBytes(bytes, url);
  song = { samples: a.samples, sampleRate: a.sampleRate };
  features = undefined;
  return { fetchMs: t1 - t0, decodeMs: performance.now() - t1, seconds: a.duration };
}

// (variant, genre, reuse features?) -> timings of one worker run
function generate(variant: Variant, genre: string, reuse: boolean): Promise<GenTimings> {
  if (!song) throw new Error('decode first');
  const s = song;
  return new Promise((resolve, reject) => {
    const t0 = performance.now();
    let seedAt = 0,
      featAt: number | null = null,
      firstGen = 0,
      genStart = 0;
    startGeneration(
      { ...s, genre, variant, name: 'bench.wav', features: reuse ? features : undefined },
      {
        onProgress(phase: Phase) {
          if (phase === 'generate' && !genStart) genStart = performance.now();
        },
        onFeatures(data, frames) {
          featAt = performance.now();
          features = { data, frames };
        },
        onFrames(start) {
          if (!seedAt) seedAt = performance.now();
          if (start > 0 && !firstGen) firstGen = performance.now();
        },
        onDone(frames) {
          const t = performance.now();
          resolve({
            frames,
            seedMs: seedAt - t0,
            featuresMs: featAt && featAt - t0,
            firstGeneratedMs: firstGen - t0,
            generateMs: t - genStart,
            totalMs: t - t0,
          });
        },
        onError: reject,
      },
    );
  });
}

// (nothing) -> bytes of memory of this page and its workers (measureUserAgentSpecificMemory, cross-origin isolated)
async function memory(): Promise<number | null> {
  const p = performance as unknown as { measureUserAgentSpecificMemory?: () => Promise<{ bytes: number }> };
  if (!p.measureUserAgentSpecificMemory) return null;
  return (await p.measureUserAgentSpecificMemory()).bytes;
}

(window as unknown as { bench: unknown }).bench = { decode, generate, memory, prepare, ready: true };
