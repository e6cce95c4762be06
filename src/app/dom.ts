// The page's elements: pageElements() -> every element of index.html the app drives, by id (throws naming a missing id).

// id -> element (throws if the page lacks it)
function byId<T extends HTMLElement>(id: string): T {
  const el = document.getElementById(id);
  if (!el) throw new Error(`page: #${id} is missing`);
  return el as T;
}

/** Every element the app uses, looked up once. */
export function pageElements() {
  return {
    stage: byId<HTMLCanvasElement>('stage'),
    stageNote: byId('stage-note'),
    play: byId<HTMLButtonElement>('play'),
    seek: byId<HTMLInputElement>('seek'),
    marks: byId<HTMLCanvasElement>('marks'),
    clock: byId('clock'),
    message: byId('message'),
    drop: byId('drop'),
    file: byId<HTMLInputElement>('file'),
    dropTitle: byId('drop-title'),
    dropSub: byId('drop-sub'),
    limits: byId('limits'),
    genre: byId<HTMLSelectElement>('genre'),
    dance: byId<HTMLButtonElement>('dance'),
    bar: byId('bar'),
    phase: byId('phase'),
    showNonstop: byId<HTMLButtonElement>('show-nonstop'),
    showBaseline: byId<HTMLButtonElement>('show-baseline'),
    rateNonstop: byId('rate-nonstop'),
    rateBaseline: byId('rate-baseline'),
    meter: byId<HTMLCanvasElement>('meter'),
    jitterNonstop: byId('jitter-nonstop'),
    jitterBaseline: byId('jitter-baseline'),
    dlBvh: byId<HTMLButtonElement>('dl-bvh'),
    dlGlb: byId<HTMLButtonElement>('dl-glb'),
    avatarFile: byId<HTMLInputElement>('avatar-file'),
    dlMine: byId<HTMLButtonElement>('dl-mine'),
    dlVideo: byId<HTMLButtonElement>('dl-video'),
    videoCancel: byId<HTMLButtonElement>('video-cancel'),
    videoStatus: byId('video-status'),
  };
}

export type PageElements = ReturnType<typeof pageElements>;
