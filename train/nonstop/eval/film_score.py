"""A film's motion energy scored against its song's beats by quality.beat_locking (npm run film calls it).

    python -m nonstop.eval.film_score energy.json    # {"fps", "energy": per-step change, "beats": s, "from_s"} -> JSON

energy[i] is the change from video frame i to i+1 (a speed signal on the film's clock); its local minima over
+-1/6 s from `from_s` on are the film's still moments (quality.kinematic_beats), locked to the beats and to the same
beats at 1.15x spacing, with the 1% chance level of that many moments."""

import json
import sys

import numpy as np

from nonstop.eval import quality


def score(fps: float, energy, beats_s, from_s: float = 0.0) -> dict:
    """-> quality.beat_locking of the energy from `from_s` on against the beats (in its frames), and lock_ratio."""
    start = int(round(from_s * fps))
    sig = np.asarray(energy, np.float64)[start:]
    beats = np.asarray(beats_s, np.float64) * fps - start
    lock = quality.beat_locking(sig, beats[beats >= 0], order=max(int(round(fps / 6)), 1))
    return {**lock, "lock_ratio": quality.lock_ratio(lock["plv"], lock["plv_control"], lock["plv_chance"])}


def main(argv=None) -> None:
    args = argv if argv is not None else sys.argv[1:]
    if len(args) != 1:
        sys.exit("usage: python -m nonstop.eval.film_score energy.json")
    d = json.loads(open(args[0]).read())
    print(json.dumps(score(d["fps"], d["energy"], d["beats"], d.get("from_s", 0.0))))


if __name__ == "__main__":
    main()
