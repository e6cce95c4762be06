// "Download video": the shown dance with its song as a video file, filmed at the page's current view. The encoder
// (src/export/video.ts with mediabunny) loads on first use; the button shows progress and how much faster than real
// time it goes, Cancel stops it with a plain message, and any failure becomes a message, never a broken page.
import type { RenderAt, VideoAudio } from '../export/video.ts';

/** What the page hands over to film; take() throws an Error with a message when there is nothing to film. */
export interface Filming {
  render: RenderAt;
  audio: VideoAudio;
  duration: number;
  /** file name without extension */
  name: string;
  /** called once, when the video is saved, cancelled or failed: the page takes its stage back */
  end(): void;
}

export interface VideoControls {
  button: HTMLButtonElement;
  cancel: HTMLButtonElement;
  status: HTMLElement;
}

/** Wires the button: take() -> a video saved with save(), progress in `status`, messages through say(). */
export function wireVideoButton(
  els: VideoControls,
  take: () => Filming,
  say: (text: string | null, kind?: 'error' | 'info') => void,
  save: (blob: Blob, name: string) => void,
): { readonly busy: boolean } {
  let busy = false;
  let abort: AbortController | null = null;

  // text -> the status line under the button
  const status = (text: string) => {
    els.status.hidden = false;
    els.status.textContent = text;
  };

  // click -> one video made and saved, or a message saying why not
  async function film(): Promise<void> {
    if (busy) return;
    let job: Filming;
    try {
      job = take();
    } catch (e) {
      say((e as Error).message);
      return;
    }
    busy = true;
    abort = new AbortController();
    const { signal } = abort;
    els.button.disabled = true;
    els.cancel.hidden = false;
    say(null);
    const realTime = typeof VideoEncoder !== 'function' || typeof AudioEncoder !== 'function';
    status(realTime ? 'Recording the video in real time (this browser has no WebCodecs)…' : 'Preparing the video…');
    const t0 = performance.now();
    try {
      const { renderVideo } = await import('../export/video.ts');
      const blob = await renderVideo(job.render, job.audio, job.duration, {
        signal,
        onProgress(done) {
          const speed = (done * job.duration) / Math.max(1e-3, (performance.now() - t0) / 1000);
          status(`${realTime ? 'Recording' : 'Rendering'} the video: ${Math.floor(done * 100)}% (${speed.toFixed(1)}x real time)`);
        },
      });
      const seconds = (performance.now() - t0) / 1000;
      const name = `${job.name}.${blob.type === 'video/mp4' ? 'mp4' : 'webm'}`;
      save(blob, name);
      status(`Saved ${name}: ${job.duration.toFixed(1)} s of video made in ${seconds.toFixed(1)} s (${(job.duration / seconds).toFixed(1)}x real time).`);
    } catch (e) {
      if (signal.aborted) {
        status('Video cancelled.');
        say('The video was cancelled; nothing was saved.', 'info');
      } else {
        status('No video.');
        say(`The video could not be made: ${e instanceof Error ? e.message : String(e)}`);
        console.error('[nonstop] video:', e);
      }
    } finally {
      busy = false;
      abort = null;
      els.cancel.hidden = true;
      els.button.disabled = false;
      job.end(); // last: the page takes its stage back and may disable the button again (a new dance started meanwhile)
    }
  }

  els.button.addEventListener('click', () => void film());
  els.cancel.addEventListener('click', () => abort?.abort());
  return {
    get busy() {
      return busy;
    },
  };
}
