// Nonstop page: drop a song -> decode here -> features + generation in a worker (Nonstop and the dance its A/B compares
// it with) -> the avatar dances in sync with the audio, the freezing meter runs live -> download BVH / GLB / video. Each
// job is a module of src/app/ that owns its state; this file builds them in order, each given the ones it uses. Test
// hook: window.__nonstop.
import { pageElements } from './app/dom.ts';
import { createDownloads } from './app/downloads.ts';
import { installHook } from './app/hook.ts';
import { createPlayback } from './app/playback.ts';
import { createSession } from './app/session.ts';
import { createSongIntake } from './app/song.ts';
import { createStageView } from './app/stage.ts';
import { createStatus } from './app/status.ts';

const ui = pageElements();
const status = createStatus(ui);
const stageView = createStageView(ui, status.say);
const playback = createPlayback(ui, status, stageView);
// the download buttons follow the dance: off when one starts, on once Nonstop's is whole
const session = createSession(ui, status, playback, (done) => downloads.ready(done));
const downloads = createDownloads(ui, status, stageView, playback, session);
const song = createSongIntake(ui, status, { dance: session.offer, play: playback.load, avatar: downloads.takeAvatar });
installHook({ status, stageView, playback, session, song });

playback.follow(session);
status.phase = 'loading';
Promise.all([stageView.setUp(), session.setUp()]).then(() => {
  if (status.phase === 'loading') status.phase = 'idle';
});
