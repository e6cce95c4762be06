// Downloads of the shown dance: BVH, GLB on the shipped avatar, GLB on the user's own avatar (a file chosen or
// dropped; it also dances on the stage), and a video with the song (src/ui/share.ts; Cancel stops it). Each exporter
// loads on first use. createDownloads(elements, status, stageView, playback, dance) -> Downloads.
import { toBvh } from '../export/bvh.ts';
import type { MotionClip } from '../motion/motion.ts';
import { loadAvatar } from '../render/avatar.ts';
import { type Filming, wireVideoButton } from '../ui/share.ts';
import type { Song } from '../ui/song.ts';
import type { PageElements } from './dom.ts';
import type { Playback } from './playback.ts';
import type { StageView } from './stage.ts';
import type { Status } from './status.ts';

/** What the downloads take from the session: the shown dance and its song. */
export interface DanceSource {
  readonly song: Song | null;
  /** the shown track's whole clip; throws when it is not finished */
  clip(): MotionClip;
  /** file name without extension */
  stem(): string;
  run(track: 'nonstop'): { done: boolean } | undefined;
}

export interface Downloads {
  /** done -> the download buttons usable (Nonstop's whole dance is there) or not (a dance started) */
  ready(done: boolean): void;
  /** file -> the user's avatar on the stage, and GLB of my avatar offered */
  takeAvatar(file: File): Promise<void>;
}

type Elements = Pick<PageElements, 'stage' | 'dlBvh' | 'dlGlb' | 'avatarFile' | 'dlMine' | 'dlVideo' | 'videoCancel' | 'videoStatus'>;

// blob, name -> a download of it
function save(blob: Blob, name: string): void {
  const a = document.createElement('a');
  a.href = URL.createObjectURL(blob);
  a.download = name;
  document.body.append(a);
  a.click();
  a.remove();
  setTimeout(() => URL.revokeObjectURL(a.href), 10_000);
}

/** The download buttons in `els`, writing what `dance` shows. */
export function createDownloads(els: Elements, status: Status, stageView: StageView, playback: Playback, dance: DanceSource): Downloads {
  let ownAvatar: { bytes: ArrayBuffer; name: string } | null = null; // the user's avatar file, for GLB of my avatar

  // shown dance -> a download of it as BVH
  async function downloadBvh(): Promise<void> {
    try {
      save(new Blob([toBvh(dance.clip(), { source: dance.stem() })], { type: 'text/plain' }), `${dance.stem()}.bvh`);
    } catch (e) {
      status.say((e as Error).message);
    }
  }

  // shown dance -> a download of the shipped avatar (the SMPL skeleton alone when it could not load) dancing it
  async function downloadGlb(): Promise<void> {
    els.dlGlb.disabled = true;
    try {
      const { avatarScene, toGlb } = await import('../export/glb.ts'); // the exporter loads on first use
      const bytes = stageView.avatarBytes;
      const scene = bytes ? await avatarScene(bytes.slice(0)) : undefined;
      save(new Blob([await toGlb(dance.clip(), scene, dance.stem())], { type: 'model/gltf-binary' }), `${dance.stem()}.glb`);
    } catch (e) {
      status.say((e as Error).message);
    }
    els.dlGlb.disabled = false;
  }

  // shown dance + the user's avatar file -> a download of that avatar (loaded afresh) dancing it
  async function downloadMine(): Promise<void> {
    if (!ownAvatar) return;
    els.dlMine.disabled = true;
    try {
      const { toAvatarGlb } = await import('../export/glb.ts');
      const avatar = await loadAvatar(ownAvatar.bytes.slice(0), ownAvatar.name);
      const name = `${dance.stem()}-${ownAvatar.name.replace(/\.[^.]+$/, '')}`;
      save(new Blob([await toAvatarGlb(dance.clip(), avatar, name)], { type: 'model/gltf-binary' }), `${name}.glb`);
    } catch (e) {
      status.say((e as Error).message);
    }
    els.dlMine.disabled = false;
  }

  // shown track -> its finished dance filmed on the stage at the page's camera, with the song (playback paused)
  function filmShown(): Filming {
    const clip = dance.clip();
    const song = dance.song,
      st = stageView.stage,
      d = stageView.dancer;
    if (!song || !st || !d) throw new Error('There is no dance on the stage to film (WebGL is not available).');
    const giveBack = playback.takeStage();
    const buffer = song.buffer;
    return {
      audio: { channels: Array.from({ length: buffer.numberOfChannels }, (_, c) => buffer.getChannelData(c)), sampleRate: buffer.sampleRate },
      duration: buffer.duration,
      name: dance.stem(),
      render(t) {
        d.pose(clip.data, Math.min(Math.floor(t * clip.fps + 1e-6), clip.frames - 1));
        st.invalidate();
        st.render();
        return els.stage;
      },
      end() {
        giveBack();
        els.dlVideo.disabled = !dance.run('nonstop')?.done;
      },
    };
  }

  // avatar file -> dancing on the stage and offered as GLB of my avatar, or a message naming the file
  async function takeAvatar(file: File): Promise<void> {
    try {
      const bytes = await file.arrayBuffer();
      if (bytes.byteLength === 0) throw new Error(`${file.name}: the file is empty`);
      const d = await loadAvatar(bytes.slice(0), file.name);
      ownAvatar = { bytes, name: file.name };
      els.dlMine.hidden = false;
      els.dlMine.disabled = els.dlGlb.disabled; // ready when the dance is
      stageView.setDancer(d);
      status.say(`${file.name}: your avatar is dancing.`, 'info');
    } catch (e) {
      status.say((e as Error).message);
    }
  }

  els.dlBvh.addEventListener('click', () => void downloadBvh());
  els.dlGlb.addEventListener('click', () => void downloadGlb());
  els.dlMine.addEventListener('click', () => void downloadMine());
  wireVideoButton({ button: els.dlVideo, cancel: els.videoCancel, status: els.videoStatus }, filmShown, status.say, save);
  els.avatarFile.addEventListener('change', () => {
    const f = els.avatarFile.files?.[0];
    if (f) void takeAvatar(f);
    els.avatarFile.value = '';
  });

  return {
    ready(done) {
      els.dlBvh.disabled = els.dlGlb.disabled = els.dlMine.disabled = els.dlVideo.disabled = !done;
    },
    takeAvatar,
  };
}
