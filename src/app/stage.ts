// The stage: the canvas with the shipped avatar (a stick figure when it cannot load, a note when WebGL is missing),
// posed at a frame of a dance. createStageView(elements, say) -> StageView; setUp() fetches and shows the avatar.
import { restFrame } from '../motion/rest.ts';
import { type Dancer, loadAvatar } from '../render/avatar.ts';
import { createStage, type Stage } from '../render/stage.ts';
import { createStickFigure } from '../render/stick.ts';
import type { PageElements } from './dom.ts';
import type { Status } from './status.ts';

export interface StageView {
  /** null where WebGL is missing */
  readonly stage: Stage | null;
  readonly dancer: Dancer | null;
  /** the shipped avatar's file (SMPL skeleton): what Download GLB writes; null when it could not be loaded */
  readonly avatarBytes: ArrayBuffer | null;
  /** (nothing) -> the stage with the avatar (or the stick figure) in its rest pose */
  setUp(): Promise<void>;
  /** dancer -> on the stage in the rest pose */
  setDancer(d: Dancer): void;
  /** frames, frame -> the dancer in that pose and the stage marked for redraw (only when it is not the pose shown) */
  pose(data: Float32Array, frame: number): void;
  /** (nothing) -> the next pose() poses again (someone else posed the dancer) */
  forget(): void;
}

/** The stage on `els.stage`; messages go through `say`. */
export function createStageView(els: Pick<PageElements, 'stage' | 'stageNote'>, say: Status['say']): StageView {
  const rest = restFrame(); // the pose before a dance: identity rotations, feet on the floor
  let stage: Stage | null = null;
  let dancer: Dancer | null = null;
  let avatarBytes: ArrayBuffer | null = null;
  let shownData: Float32Array | null = null; // the frames and the frame the dancer holds
  let shownFrame = -1;

  const setDancer = (d: Dancer) => {
    dancer = d;
    stage?.setDancer(d);
    d.pose(rest, 0);
    shownData = null;
    stage?.invalidate();
  };

  return {
    get stage() {
      return stage;
    },
    get dancer() {
      return dancer;
    },
    get avatarBytes() {
      return avatarBytes;
    },
    async setUp() {
      try {
        stage = createStage(els.stage);
      } catch (e) {
        els.stageNote.hidden = false;
        els.stageNote.textContent = (e as Error).message;
        return;
      }
      try {
        const res = await fetch(`${import.meta.env.BASE_URL}avatar.glb`);
        if (!res.ok) throw new Error(`avatar.glb: HTTP ${res.status}`);
        avatarBytes = await res.arrayBuffer();
        setDancer(await loadAvatar(avatarBytes.slice(0), 'avatar.glb'));
      } catch (e) {
        avatarBytes = null;
        setDancer(createStickFigure());
        say(`The avatar could not be loaded (${(e as Error).message}); showing a stick figure.`, 'info');
      }
    },
    setDancer,
    pose(data, frame) {
      if (!dancer || (data === shownData && frame === shownFrame)) return;
      dancer.pose(data, frame);
      stage?.invalidate();
      shownData = data;
      shownFrame = frame;
    },
    forget() {
      shownData = null;
    },
  };
}
