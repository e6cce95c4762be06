// What the page is doing, and saying so: the phase (window.__nonstop.phase), the last error, the message box, and the
// progress bar with its label. createStatus(elements) -> Status.
import type { Phase } from '../model/client.ts';
import type { PageElements } from './dom.ts';

export type PagePhase = 'idle' | 'loading' | 'decoding' | Phase | 'ready' | 'error';

export interface Status {
  phase: PagePhase;
  readonly error: string | null;
  /** text, kind -> the message box shown (hidden for null) */
  say(text: string | null, kind?: 'error' | 'info'): void;
  /** (nothing) -> no message and no error (a new song or a new dance) */
  clear(): void;
  /** label, fraction -> the progress bar at that fraction with that label */
  progress(label: string, fraction: number): void;
  /** text -> the label under the progress bar alone */
  caption(text: string): void;
  /** error -> its message on the page, phase 'error' */
  fail(err: unknown): void;
}

/** The status shown in `els`; starts 'idle' with no error. */
export function createStatus(els: Pick<PageElements, 'message' | 'bar' | 'phase'>): Status {
  let phase: PagePhase = 'idle';
  let error: string | null = null;

  const say = (text: string | null, kind: 'error' | 'info' = 'error') => {
    els.message.hidden = !text;
    els.message.textContent = text ?? '';
    els.message.classList.toggle('info', kind === 'info');
  };

  return {
    get phase() {
      return phase;
    },
    set phase(p) {
      phase = p;
    },
    get error() {
      return error;
    },
    say,
    clear() {
      error = null;
      say(null);
    },
    progress(label, fraction) {
      els.bar.style.width = `${Math.round(Math.min(1, Math.max(0, fraction)) * 100)}%`;
      els.phase.textContent = label;
    },
    caption(text) {
      els.phase.textContent = text;
    },
    fail(err) {
      const text = err instanceof Error ? err.message : String(err);
      phase = 'error';
      error = text;
      say(text);
      els.phase.textContent = 'Stopped.';
      console.error('[nonstop]', text);
    },
  };
}
