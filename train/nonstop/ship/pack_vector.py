"""spec/vectors/pack.json: a unit pack written by ship.unit_pack and read back, pinned across languages (checked by
tests/model/unit-pack.test.ts against src/model/unit-pack.ts readPack).

Two short synthetic units (smooth joint swings and a drifting root, 60 fps), one starting on a source frame and one
off it (phase 0 and 1), packed as ship.aist_units packs a genre: the float16 bytes (as their uint16 bits), the table
rows, and the frames ship.unit_pack.unpack decodes from them.

Run from train/:
    ../.venv/bin/python -m nonstop.ship.pack_vector
"""

import json

import numpy as np

from nonstop.beat.units import Unit
from nonstop.rotations import axis_angle_to_matrix
from nonstop.ship import unit_pack
from nonstop.ship.aist_units import COLUMNS
from nonstop.skeleton import NUM_JOINTS, SPEC_DIR
from nonstop.spec import FPS, ROT

SEED = 20260
LENGTHS = (23, 18)  # frames of each unit (odd and even: the last frame is stored either way)
STARTS = (1, 2)  # their first beat's source frame: odd and even, so one has phase 0 and one phase 1


def make_unit(rng, n: int, start: int, name: str) -> Unit:
    """-> a Unit of n frames: every joint swinging smoothly about its own axis, the root drifting and bobbing."""
    t = np.arange(n)[:, None, None] / FPS
    amp, freq, ph = (
        rng.uniform(0.1, 1.2, (1, NUM_JOINTS, 3)),
        rng.uniform(0.5, 3.0, (1, NUM_JOINTS, 3)),
        rng.uniform(0, 6, (1, NUM_JOINTS, 3)),
    )
    aa = amp * np.sin(2 * np.pi * freq * t + ph)
    R = axis_angle_to_matrix(aa).reshape(n, ROT)
    tr = np.stack([0.3 * t[:, 0, 0], 0.9 + 0.05 * np.sin(6 * t[:, 0, 0]), -0.2 * t[:, 0, 0]], 1)
    frames = np.concatenate([R, tr], 1).astype(np.float32)
    return Unit(tag=name, genre="test", source=name, beats=2, bar=0, period=(n - 3) / 2, frames=frames, start=start)


def make_vector(seed: int = SEED) -> dict:
    """-> the vector: step, frame, columns, rows (as ship.aist_units writes them, energy 0), bits, frames."""
    rng = np.random.default_rng(seed)
    units = [make_unit(rng, n, s, f"u{i}") for i, (n, s) in enumerate(zip(LENGTHS, STARTS, strict=True))]
    blob, rows = unit_pack.pack(units)
    table = [[r[c] for c in COLUMNS[:-1]] + [0.0] for r in rows]
    decoded = [unit_pack.unpack(blob, r) for r in rows]
    return {
        "description": __doc__.splitlines()[0],
        "step": unit_pack.STEP,
        "frame": unit_pack.FRAME,
        "columns": COLUMNS,
        "table": table,
        "bits": np.frombuffer(blob, "<u2").tolist(),
        "frames": [np.round(d.astype(np.float64), 7).tolist() for d in decoded],
    }


def main() -> None:
    path = SPEC_DIR / "vectors" / "pack.json"
    path.write_text(json.dumps(make_vector(), separators=(",", ":")))
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
