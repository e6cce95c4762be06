// Seek bar: a range input over a canvas strip showing how far each variant is generated and its frozen windows.
import { type FreezingWindow, WINDOW } from '../motion/freezing.ts';

export interface Timeline {
  /** redraw: generated share of the song [0,1] and the frozen windows of the shown variant */
  draw(generated: number, windows: readonly FreezingWindow[], frames: number): void;
  /** move the thumb (unless the user is dragging it) */
  setTime(seconds: number, duration: number): void;
}

/** Wires `input` (type=range) and `strip` (canvas); `onSeek` gets seconds. */
export function createTimeline(input: HTMLInputElement, strip: HTMLCanvasElement, onSeek: (seconds: number) => void): Timeline {
  let dragging = false;
  input.min = '0';
  input.step = '0.01';
  input.addEventListener('pointerdown', () => (dragging = true));
  input.addEventListener('pointerup', () => (dragging = false));
  input.addEventListener('change', () => {
    dragging = false;
    onSeek(Number(input.value));
  });
  input.addEventListener('input', () => {
    if (!dragging) onSeek(Number(input.value));
  });
  return {
    setTime(seconds, d) {
      input.max = String(d);
      if (!dragging) input.value = String(seconds);
    },
    draw(generated, windows, frames) {
      const dpr = Math.min(window.devicePixelRatio || 1, 2);
      const w = strip.clientWidth || 600,
        h = strip.clientHeight || 8;
      if (strip.width !== Math.round(w * dpr)) {
        strip.width = Math.round(w * dpr);
        strip.height = Math.round(h * dpr);
      }
      const g = strip.getContext('2d')!;
      g.setTransform(dpr, 0, 0, dpr, 0, 0);
      g.clearRect(0, 0, w, h);
      g.fillStyle = '#dee2e6';
      g.fillRect(0, 0, w, h);
      g.fillStyle = '#a5b4fc';
      g.fillRect(0, 0, w * Math.min(1, generated), h);
      g.fillStyle = '#e03131';
      const per = frames > 0 ? w / frames : 0;
      windows.forEach((win, i) => {
        if (win.frozen) g.fillRect(i * WINDOW * per, 0, Math.max(2, WINDOW * per), h);
      });
    },
  };
}
