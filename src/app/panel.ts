// The panel beside the stage: the clock text, the seek bar (src/ui/timeline.ts) with the generated share and the
// meter's windows, the meter plot and each track's freezing rate and jitter; redrawn only when what it shows changed.
// createPanel(elements, onSeek) -> Panel.
import { JITTER } from '../motion/jitter.ts';
import { TRACKS } from '../ui/meter.ts';
import { createTimeline } from '../ui/timeline.ts';
import type { DanceView } from './dance-view.ts';
import type { PageElements } from './dom.ts';

export interface Panel {
  /** dance, song position (s) -> the panel redrawn if what it shows changed; true when it was */
  draw(dance: DanceView, t: number): boolean;
}

type Elements = Pick<PageElements, 'seek' | 'marks' | 'clock' | 'rateNonstop' | 'rateCompare' | 'jitterNonstop' | 'jitterCompare'>;

// seconds -> m:ss
export const mmss = (s: number) => `${Math.floor(s / 60)}:${String(Math.floor(s % 60)).padStart(2, '0')}`;

// element, text -> textContent set only when it differs (no needless relayout)
function setText(el: HTMLElement, text: string): void {
  if (el.textContent !== text) el.textContent = text;
}

/** The panel on `els`; the seek bar calls `onSeek(seconds)`. */
export function createPanel(els: Elements, onSeek: (seconds: number) => void): Panel {
  const timeline = createTimeline(els.seek, els.marks, onSeek);
  let key = '';
  return {
    draw(dance, t) {
      const run = dance.run(dance.shown);
      const meter = dance.meter;
      const duration = dance.duration;
      const nw = meter ? `${meter.windows('nonstop').length},${meter.windows('compare').length}` : '';
      const now = `${Math.round(t * 10)}|${duration}|${run?.generated ?? -1}|${dance.shown}|${!!dance.run('compare')}|${nw}|${dance.frames}`;
      if (now === key) return false;
      key = now;
      setText(els.clock, `${mmss(t)} / ${mmss(duration)}`);
      timeline.setTime(t, duration || 1);
      if (run) timeline.draw(run.generated / Math.max(1, dance.frames), meter?.windows(dance.shown) ?? [], dance.frames);
      if (!meter) return true;
      meter.draw(t, dance.shown, !!dance.run('compare'));
      for (const tr of TRACKS) {
        const el = tr === 'nonstop' ? els.rateNonstop : els.rateCompare;
        setText(el, meter.windows(tr).length ? `${(meter.rate(tr) * 100).toFixed(1)}%` : '–');
        // jitter over the last seconds up to the playhead; red above the ground truth's band
        const jel = tr === 'nonstop' ? els.jitterNonstop : els.jitterCompare,
          j = meter.jitter(tr, t);
        setText(jel, j === null ? '–' : j.toFixed(2));
        jel.classList.toggle('rough', j !== null && j > JITTER.truthBand[1]);
      }
      return true;
    },
  };
}
