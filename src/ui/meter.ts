// Live meter: per 60-frame window delta_pose and delta_trans (src/motion/freezing.ts) against the manifest's
// thresholds, and the jitter over the last seconds (src/motion/jitter.ts, sampled once a window) against the ground
// truth's band (spec/motion.json "jitter"), plotted over song time for Nonstop and the dance it is compared with (the
// A/B's other track), with the running frozen rate. Both tracks are judged by the same thresholds. Vibration keeps
// delta_pose above its threshold, so the freezing rate alone can be fooled; the jitter figure cannot.

import { FreezingMeter, type FreezingThresholds, type FreezingWindow, WINDOW } from '../motion/freezing.ts';
import { JITTER, JitterMeter } from '../motion/jitter.ts';
import { DIM, FPS } from '../motion/motion.ts';

/** The A/B's two tracks: Nonstop, and the dance it is compared with (src/app/comparisons.ts). */
export type Track = 'nonstop' | 'compare';
export const TRACKS: readonly Track[] = ['nonstop', 'compare'];
export const TRACK_COLOR: Record<Track, string> = { nonstop: '#3b5bdb', compare: '#e8590c' };

export interface Meter {
  /** forget everything (new song); `duration` sets the time axis */
  reset(duration: number): void;
  /** forget one track's frames (it is danced anew) */
  forget(track: Track): void;
  /** feed frames [from, to) of a track's flat 219-vector array */
  add(track: Track, data: Float32Array, from: number, to: number): void;
  windows(track: Track): readonly FreezingWindow[];
  /** running frozen rate in [0, 1] (0 before the first full window) */
  rate(track: Track): number;
  /** jitter over the last JITTER.window frames before song time `time`, sampled at the end of every 60-frame window
   * (the latest sample when the track is not generated that far); null before the first window ends or when nothing
   * moves */
  jitter(track: Track, time: number): number | null;
  /** redraw with the playback cursor at `time`; `shown` is drawn on top, the other faint when `both` */
  draw(time: number, shown: Track, both: boolean): void;
}

/** A meter drawing into `canvas`. */
export function createMeter(canvas: HTMLCanvasElement, thresholds: FreezingThresholds): Meter {
  const meters: Record<Track, FreezingMeter> = { nonstop: new FreezingMeter(thresholds), compare: new FreezingMeter(thresholds) };
  const jitters: Record<Track, JitterMeter> = { nonstop: new JitterMeter(), compare: new JitterMeter() };
  const smooth: Record<Track, (number | null)[]> = { nonstop: [], compare: [] }; // jitter after each window, in order
  const fed: Record<Track, number> = { nonstop: 0, compare: 0 };
  let duration = 1;
  // track -> its windows, jitter samples and frames fed forgotten
  const forget = (t: Track) => {
    meters[t].reset();
    jitters[t].reset();
    smooth[t].length = 0;
    fed[t] = 0;
  };
  return {
    reset(d) {
      duration = Math.max(d, 1);
      for (const t of TRACKS) forget(t);
    },
    forget,
    add(track, data, from, to) {
      // frames arrive in order; only frames not yet fed count
      for (let f = Math.max(from, fed[track]); f < to; f++) {
        meters[track].push(data, f * DIM);
        jitters[track].push(data, f * DIM);
        if ((f + 1) % WINDOW === 0) smooth[track].push(jitters[track].value);
      }
      fed[track] = Math.max(fed[track], to);
    },
    windows: (t) => meters[t].windows,
    rate: (t) => meters[t].rate,
    jitter(track, time) {
      // sample k covers the frames up to the end of window k: the last one that ends at or before `time`
      const s = smooth[track],
        k = Math.floor((time * FPS) / WINDOW + 1e-9) - 1;
      return k < 0 || !s.length ? null : s[Math.min(k, s.length - 1)];
    },
    draw(time, shown, both) {
      drawPlot(canvas, meters, smooth, thresholds, duration, time, shown, both);
    },
  };
}

// canvas -> 2D context sized to its CSS box at device pixel ratio, plus that box's width and height
function fitCanvas(canvas: HTMLCanvasElement): { g: CanvasRenderingContext2D; w: number; h: number } {
  const dpr = Math.min(window.devicePixelRatio || 1, 2);
  const w = canvas.clientWidth || 600,
    h = canvas.clientHeight || 160;
  if (canvas.width !== Math.round(w * dpr) || canvas.height !== Math.round(h * dpr)) {
    canvas.width = Math.round(w * dpr);
    canvas.height = Math.round(h * dpr);
  }
  const g = canvas.getContext('2d')!;
  g.setTransform(dpr, 0, 0, dpr, 0, 0);
  return { g, w, h };
}

// meters + view -> three stacked panels (delta_pose, delta_trans, jitter), threshold lines, frozen windows, the truth's
// jitter band, cursor
function drawPlot(
  canvas: HTMLCanvasElement,
  meters: Record<Track, FreezingMeter>,
  smooth: Record<Track, (number | null)[]>,
  th: FreezingThresholds,
  duration: number,
  time: number,
  shown: Track,
  both: boolean,
): void {
  const { g, w, h } = fitCanvas(canvas);
  g.clearRect(0, 0, w, h);
  const left = 58,
    right = 8,
    gap = 14,
    top = 6,
    bottom = 16;
  const ph = (h - top - bottom - 2 * gap) / 3;
  const xOf = (s: number) => left + (s / duration) * (w - left - right);
  const order: Track[] = both ? [shown === 'nonstop' ? 'compare' : 'nonstop', shown] : [shown];
  const panels = [
    { label: 'Δpose', unit: 'rad', key: 'deltaPose' as const, thr: th.poseThreshold, y0: top },
    { label: 'Δtrans', unit: 'm', key: 'deltaTrans' as const, thr: th.transThreshold, y0: top + ph + gap },
  ];
  for (const p of panels) {
    let max = p.thr * 3;
    for (const t of order) for (const win of meters[t].windows) max = Math.max(max, win[p.key]);
    const yOf = (v: number) => p.y0 + ph - (Math.min(v, max) / max) * ph;
    g.fillStyle = '#f4f6fa';
    g.fillRect(left, p.y0, w - left - right, ph);
    // frozen windows of the shown track
    g.fillStyle = 'rgba(224, 49, 49, 0.18)';
    meters[shown].windows.forEach((win, i) => {
      if (win.frozen) g.fillRect(xOf((i * WINDOW) / FPS), p.y0, xOf(WINDOW / FPS) - xOf(0), ph);
    });
    // threshold
    guide(g, '#e03131', left, w - right, yOf(p.thr));
    for (const t of order) {
      trackPen(g, t, shown);
      g.beginPath();
      meters[t].windows.forEach((win, i) => {
        const x = xOf(((i + 0.5) * WINDOW) / FPS),
          y = yOf(win[p.key]);
        if (i === 0) g.moveTo(x, y);
        else g.lineTo(x, y);
      });
      g.stroke();
      g.globalAlpha = 1;
    }
    g.fillStyle = '#495057';
    g.font = '11px system-ui, sans-serif';
    g.textBaseline = 'middle';
    g.fillText(p.label, 4, p.y0 + ph / 2 - 7);
    g.fillStyle = '#868e96';
    g.fillText(`${p.unit}/frame`, 4, p.y0 + ph / 2 + 7);
  }
  drawJitter(g, smooth, { x0: left, x1: w - right, y0: top + 2 * (ph + gap), h: ph }, xOf, order, shown);
  // playback cursor and time axis
  g.strokeStyle = '#212529';
  g.lineWidth = 1;
  g.beginPath();
  g.moveTo(xOf(time), top);
  g.lineTo(xOf(time), h - bottom);
  g.stroke();
  g.fillStyle = '#868e96';
  g.textBaseline = 'alphabetic';
  g.fillText('0 s', left, h - 3);
  const end = `${duration.toFixed(0)} s`;
  g.fillText(end, w - right - g.measureText(end).width, h - 3);
}

// jitter samples + panel box -> the truth's band shaded, its value dashed, one line per track (gaps where null)
function drawJitter(
  g: CanvasRenderingContext2D,
  smooth: Record<Track, (number | null)[]>,
  box: { x0: number; x1: number; y0: number; h: number },
  xOf: (s: number) => number,
  order: Track[],
  shown: Track,
): void {
  const [lo, hi] = JITTER.truthBand;
  const min = Math.min(lo, 0.9);
  let max = Math.max(hi * 1.25, 1.6);
  for (const t of order) for (const v of smooth[t]) if (v !== null) max = Math.max(max, Math.min(v, 3));
  const yOf = (v: number) => box.y0 + box.h - ((Math.min(Math.max(v, min), max) - min) / (max - min)) * box.h;
  g.fillStyle = '#f4f6fa';
  g.fillRect(box.x0, box.y0, box.x1 - box.x0, box.h);
  g.fillStyle = 'rgba(47, 158, 68, 0.16)';
  g.fillRect(box.x0, yOf(hi), box.x1 - box.x0, yOf(lo) - yOf(hi));
  guide(g, '#2f9e44', box.x0, box.x1, yOf(JITTER.truth));
  for (const t of order) {
    trackPen(g, t, shown);
    g.beginPath();
    let pen = false;
    smooth[t].forEach((v, k) => {
      if (v === null) {
        pen = false;
        return;
      }
      const x = xOf(((k + 1) * WINDOW) / FPS),
        y = yOf(v);
      if (pen) g.lineTo(x, y);
      else g.moveTo(x, y);
      pen = true;
    });
    g.stroke();
    g.globalAlpha = 1;
  }
  g.fillStyle = '#495057';
  g.font = '11px system-ui, sans-serif';
  g.textBaseline = 'middle';
  g.fillText('jitter', 4, box.y0 + box.h / 2 - 7);
  g.fillStyle = '#868e96';
  g.fillText(`last ${Math.round(JITTER.window / FPS)} s`, 4, box.y0 + box.h / 2 + 7);
  g.fillStyle = '#2f9e44';
  g.textBaseline = 'top';
  const label = `truth ${lo.toFixed(2)}–${hi.toFixed(2)}`;
  g.fillText(label, box.x1 - g.measureText(label).width - 4, box.y0 + 2);
}

// context, colour, x range, y -> a dashed horizontal guide line (a threshold or the truth's value)
function guide(g: CanvasRenderingContext2D, color: string, x0: number, x1: number, y: number): void {
  g.strokeStyle = color;
  g.setLineDash([4, 3]);
  g.lineWidth = 1;
  g.beginPath();
  g.moveTo(x0, y);
  g.lineTo(x1, y);
  g.stroke();
  g.setLineDash([]);
}

// context, track, the track shown -> the pen for that track's line (the shown one bold and opaque)
function trackPen(g: CanvasRenderingContext2D, t: Track, shown: Track): void {
  g.strokeStyle = TRACK_COLOR[t];
  g.globalAlpha = t === shown ? 1 : 0.45;
  g.lineWidth = t === shown ? 2 : 1.5;
}
