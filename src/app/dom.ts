// The page's elements: pageElements() -> every element of index.html the app drives, by id or class (throws naming a
// missing one).

// id -> element (throws if the page lacks it)
function byId<T extends HTMLElement>(id: string): T {
  const el = document.getElementById(id);
  if (!el) throw new Error(`page: #${id} is missing`);
  return el as T;
}

// class -> every element of it (throws if the page has none)
function byClass(name: string): HTMLElement[] {
  const els = [...document.getElementsByClassName(name)] as HTMLElement[];
  if (!els.length) throw new Error(`page: no .${name}`);
  return els;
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
    compare: byId<HTMLSelectElement>('compare'),
    /** every place that names the comparison (the switch, the meter's rates) */
    compareNames: byClass('compare-name'),
    showNonstop: byId<HTMLButtonElement>('show-nonstop'),
    showCompare: byId<HTMLButtonElement>('show-compare'),
    rateNonstop: byId('rate-nonstop'),
    rateCompare: byId('rate-compare'),
    meter: byId<HTMLCanvasElement>('meter'),
    jitterNonstop: byId('jitter-nonstop'),
    jitterCompare: byId('jitter-compare'),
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
