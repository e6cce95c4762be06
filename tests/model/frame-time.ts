// The shipped models as frame-time models, for the tests of the predictor loop (spec/README.md "One generation step"):
// frameTimeJson(manifest json) -> the manifest without "beat_time", where every variant steps its predictor. The app
// variant's own predictor is not shipped where it dances in beat time (train/nonstop/ship/store.py); full then steps
// predictor_tb's graph (the same inputs: motion, music, prior) between tb and rb.

export function frameTimeJson(json: any): any {
  const j = structuredClone(json);
  delete j.beat_time;
  j.variants.full ??= { predictor: j.variants.tb.predictor, rb: true, tb: true };
  return j;
}
