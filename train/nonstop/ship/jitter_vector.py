"""spec/vectors/jitter.json: the jitter measure pinned across languages (checked by tests/motion/jitter.test.ts).

A short synthetic clip (axis-angle rotations + root translation per frame: smooth swings, a stretch where some
joints vibrate, a stretch standing still so every chord is skipped), its FK joints, and what quality.jitter gives:
over the whole clip, and over the last `window_frames` frames after every frame (what the live meter's sliding
window shows). step and min_chord are spec/motion.json "jitter"'s, which quality.py's defaults read (nonstop.spec).

Run from train/:
    ../.venv/bin/python -m nonstop.ship.jitter_vector
"""

import json

import numpy as np

from nonstop.eval import quality
from nonstop.fk import fk
from nonstop.rotations import axis_angle_to_matrix
from nonstop.skeleton import NUM_JOINTS, SPEC_DIR
from nonstop.spec import FPS, read

SEED = 20240
FRAMES = 200
WINDOW = 90  # frames of the sliding window in the vector (the app's is spec window_s * fps; the rule is the same)
VIBRATE = (60, 110)  # frames where a third of the joints tremble frame to frame
STILL = (130, 170)  # frames that repeat one pose: every chord inside is 0
DECIMALS = 7  # inputs are written rounded, and the rounded values are the ones used


def spec_jitter() -> dict:
    """-> spec/motion.json "jitter"."""
    return read("motion.json")["jitter"]


def make_clip(seed: int = SEED) -> tuple[np.ndarray, np.ndarray]:
    """-> (axis-angle (T, 24, 3), trans (T, 3)), float64, rounded to DECIMALS."""
    rng = np.random.default_rng(seed)
    t = np.arange(FRAMES)[:, None, None] / FPS
    amp, freq, phase = (
        rng.uniform(0.05, 0.6, (1, NUM_JOINTS, 3)),
        rng.uniform(0.2, 1.2, (1, NUM_JOINTS, 3)),
        rng.uniform(0, 6.3, (1, NUM_JOINTS, 3)),
    )
    aa = rng.normal(0, 0.2, (1, NUM_JOINTS, 3)) + amp * np.sin(2 * np.pi * freq * t + phase)
    trembling = rng.uniform(size=NUM_JOINTS) < 1 / 3
    sign = np.where(np.arange(FRAMES) % 2 == 0, 1.0, -1.0)[:, None, None]
    tremble = 0.03 * sign * rng.normal(size=(1, NUM_JOINTS, 3)) * trembling[None, :, None]
    aa[VIBRATE[0] : VIBRATE[1]] += tremble[VIBRATE[0] : VIBRATE[1]]
    tt = t[:, 0]
    trans = np.concatenate(
        [0.4 * np.sin(2 * np.pi * 0.3 * tt), 0.95 + 0.03 * np.sin(2 * np.pi * 2 * tt), 0.3 * tt], axis=1
    )
    aa[STILL[0] : STILL[1]] = aa[STILL[0]]
    trans[STILL[0] : STILL[1]] = trans[STILL[0]]
    return np.round(aa, DECIMALS), np.round(trans, DECIMALS)


def make_vector(seed: int = SEED) -> dict:
    """-> the vector as a dict ready for JSON."""
    rule = spec_jitter()
    step, min_chord = rule["step"], rule["min_chord_m"]
    aa, trans = make_clip(seed)
    pos = fk(axis_angle_to_matrix(aa), trans)
    n = lambda p: int(quality.jitter_ratios(p, step, min_chord).size) if len(p) >= 3 else 0
    j = lambda p: quality.jitter(p, step, min_chord) if len(p) >= 3 else None
    windows = [
        {"frames": f, "jitter": j(pos[max(0, f - WINDOW) : f]), "pairs": n(pos[max(0, f - WINDOW) : f])}
        for f in range(1, FRAMES + 1)
    ]
    return {
        "description": "Jitter test vector (train/nonstop/ship/jitter_vector.py, seed %d): a %d-frame clip (axis_angle (T,24,3) "
        "and trans (T,3), float64; rotations by Rodrigues, joints by FK as spec/README.md), quality.jitter "
        "over the whole clip and, after each frame f (1-based count), over the last window_frames frames "
        "[max(0, f - window_frames), f); null where no pair is kept. Frames %d-%d tremble, %d-%d stand still."
        % (seed, FRAMES, VIBRATE[0], VIBRATE[1], STILL[0], STILL[1]),
        "seed": seed,
        "step": step,
        "min_chord_m": min_chord,
        "window_frames": WINDOW,
        "axis_angle": aa.tolist(),
        "trans": trans.tolist(),
        "clip": {"jitter": j(pos), "pairs": n(pos)},
        "windows": windows,
    }


def main() -> None:
    out = SPEC_DIR / "vectors" / "jitter.json"
    v = make_vector()
    with open(out, "w") as f:
        json.dump(v, f, separators=(",", ":"))
    w = [x["jitter"] for x in v["windows"] if x["jitter"] is not None]
    print(
        f"wrote {out} ({out.stat().st_size} bytes): clip jitter {v['clip']['jitter']:.4f} over {v['clip']['pairs']} "
        f"pairs, windows {min(w):.3f}..{max(w):.3f}"
    )


if __name__ == "__main__":
    main()
