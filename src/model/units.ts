// The unit library of the beat-time dance (manifest "beat_time": units.bin and its table; the Python twin is
// train/nonstop/beat/units.py): the units the plan is made of (beat-time.ts) and what the bar echo reads (bar-echo.ts).
// Types only, so that both import it and neither imports the other.

export interface Unit {
  tag: string;
  genre: string;
  beats: number; // length in beats
  bar: number; // bar position of its first beat
  period: number; // its own frames per beat
  offset: number; // first frame in the library's data
  frames: number; // stored frames: entry, the unit, one after
}

export interface UnitLibrary {
  units: Unit[];
  data: Float32Array; // all units' frames * 219
  genreBpm: Record<string, number>; // each genre's tempo (and 'all')
  meter: Record<string, number>;
  temperature: number;
  echo: number; // the bar echo's weight in the logits (manifest beat_time.echo; a pack's: spec/motion.json packs)
  /** a pack's units (unit-pack.ts): each one's mean joint speed; set, the plan chooses by the pack's rules
   * (pack-rules.ts) rather than a chooser graph */
  energy?: Float64Array;
}
