// Bench page: the app's own decode + worker (src/audio/decode-browser.ts, src/model/client.ts), timed, driven by bench/run.ts.
// window.bench.decode(url) -> ms; window.bench.generate(variant, genre, reuse) -> timings of a variant of models/;
// window.bench.prepare(genre, variant) -> that worker warm; window.bench.memory() -> bytes;
// window.bench.draw(url, frames) -> ms per drawn frame three ways: the avatar skinned on the GPU on a floor plane, the
// page's software avatar (skinned on the CPU, its share of triangles) on a floor plane, and the page's own settings.

import { decodeAudioBytes } from '../src/audio/decode-browser.ts';
import type { Features } from '../src/audio/features.ts';
import { type Phase, prepare, startGeneration } from '../src/model/client.ts';
import type { Variant } from '../src/model/manifest.ts';
import { loadAvatar } from '../src/render/avatar.ts';
import { createStage, type Quality } from '../src/render/stage.ts';

let song: { samples: Float32Array; sampleRate: number } | null = null;
let features: Features | undefined;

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
      { ...s, genre, set: 'models', variant, name: 'bench.wav', features: reuse ? features : undefined },
      {
        onProgress(phase: Phase) {
          if (phase === 'generate' && !genStart) genStart = performance.now();
        },
        onFeatures(f) {
          featAt = performance.now();
          features = f;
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

// avatar URL, frames -> ms per frame drawn on three 842 x 490 stages in turns: the avatar skinned on the GPU with every
// triangle on a floor plane, the page's settings with a floor plane, and the page's settings; the avatar is posed anew
// each frame and every frame is waited for (a 1-pixel read)
async function draw(url: string, frames: number) {
  const data = new Float32Array(2 * 219); // two poses: every joint at rest, and every joint turned 0.3 rad about z
  for (let f = 0; f < 2; f++) {
    for (let j = 0; j < 24; j++) data.set([Math.cos(0.3 * f), -Math.sin(0.3 * f), 0, Math.sin(0.3 * f), Math.cos(0.3 * f), 0, 0, 0, 1], f * 219 + j * 9);
    data.set([0, 0.9, 0], f * 219 + 216);
  }
  // quality override (none: the page's) -> a stage with the avatar on it, and a timer of n drawn frames
  const open = async (quality?: Quality) => {
    const canvas = document.createElement('canvas');
    Object.assign(canvas.style, { width: '842px', height: '490px' });
    document.body.append(canvas);
    const stage = createStage(canvas, quality);
    const dancer = await loadAvatar(url);
    stage.setDancer(dancer);
    if (stage.quality.cpuSkin) await dancer.skinOnCpu?.(stage.quality.triangles); // setDancer's twins, thinned
    const gl = stage.renderer.getContext(),
      px = new Uint8Array(4);
    const time = (n: number) => {
      const t0 = performance.now();
      for (let i = 0; i < n; i++) {
        dancer.pose(data, i % 2);
        stage.invalidate();
        stage.render();
        gl.readPixels(0, 0, 1, 1, gl.RGBA, gl.UNSIGNED_BYTE, px);
      }
      return (performance.now() - t0) / n;
    };
    return { stage, canvas, time };
  };
  const page = await open();
  const gpu = await open({ ...page.stage.quality, cpuSkin: false, triangles: 1, floor: 'mesh' });
  const plane = await open({ ...page.stage.quality, floor: 'mesh' });
  const sums = { gpuMs: 0, planeMs: 0, cpuMs: 0 },
    rounds = 6;
  for (let r = 0; r < rounds; r++) {
    gpu.time(3);
    sums.gpuMs += gpu.time(frames) / rounds;
    plane.time(3);
    sums.planeMs += plane.time(frames) / rounds;
    page.time(3);
    sums.cpuMs += page.time(frames) / rounds;
  }
  const q = page.stage.quality,
    size = [page.canvas.width, page.canvas.height];
  for (const s of [page, gpu, plane]) {
    s.stage.dispose();
    s.canvas.remove();
  }
  return { ...sums, size, software: q.software, cpuSkin: q.cpuSkin, triangles: q.triangles, floor: q.floor };
}

(window as unknown as { bench: unknown }).bench = {
  decode,
  generate,
  memory,
  prepare: (genre: string, variant: Variant) => prepare(genre, 'models', variant),
  draw,
  ready: true,
};
