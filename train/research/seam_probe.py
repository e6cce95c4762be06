"""Where a composed AIST++ dance slides its feet: planted share and planted-foot speed at frames around the seams.

    ../.venv/bin/python -m research.seam_probe --genre house --genre "LA hip-hop" --bpm 120 [--data ../data/aistpp]

One dance of 128 beats per genre from its training units (nonstop.data.datasets.aistpp_units.compose, each unit at
its beat level of --bpm), then, at frames seam + d for d in -10..20 step 5: the share of feet planted and the median
horizontal speed of the planted ones (nonstop.eval.viewer.feet), and the planted-foot speed over all frames and within
10 of a seam. One line per genre. --blend and --trans-blend set the seam's two blends (beat.units.attach).
"""

import argparse
import json
from pathlib import Path

import numpy as np

from nonstop.data import windows
from nonstop.data.datasets import aistpp_units
from nonstop.eval.viewer.feet import feet, skating

REPO = Path(__file__).resolve().parents[2]


def profile(data: Path, genre: str, bpm: float, rng, **blends) -> str:
    grids = json.loads((data / "aistpp_grids.json").read_text())["sequences"]
    kept = json.loads((data / "aistpp_cut.json").read_text())
    rows = [e for e in json.loads((data / "index.json").read_text()) if e["split"] == "train" and e["genre"] == genre]
    units = []
    for e in rows:
        m, _ = windows.load_motion(data / f"{e['name']}.npz")
        units += aistpp_units.cut(m, grids[e["name"]], e["name"], genre, ranges=kept.get(e["name"]))
    m, seams, _ = aistpp_units.compose(units, aistpp_units.song_grid(bpm, 128), rng, bpm, **blends)
    f = feet(aistpp_units.positions(m))
    out = []
    for d in range(-10, 25, 5):
        idx = [s + d for s in seams if 0 <= s + d < len(m)]
        p, v = f["planted"][idx], f["speed"][idx]
        speed = f"{np.median(v[p]) * 100:.0f} cm/s" if p.any() else "-"
        out.append(f"{d:+d}: {p.mean() * 100:.0f}% planted, {speed}")
    s = skating(aistpp_units.positions(m), seams)
    out.append(f"all frames {s['speed'] * 100:.0f} cm/s, within 10 of a seam {s['seam_speed'] * 100:.0f} cm/s")
    return f"{genre} ({len(seams)} seams, blends {blends or 'as shipped'}): " + " | ".join(out)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--data", type=Path, default=REPO / "data" / "aistpp")
    ap.add_argument("--genre", action="append", required=True)
    ap.add_argument("--bpm", type=float, default=120.0)
    ap.add_argument("--blend", type=float, default=None, help="the pose blend (frames; attach's own when not given)")
    ap.add_argument("--trans-blend", type=float, default=None, help="the root's floor blend (frames)")
    a = ap.parse_args()
    blends = {k: v for k, v in (("blend", a.blend), ("trans_blend", a.trans_blend)) if v is not None}
    for g in a.genre:
        print(profile(a.data, g, a.bpm, np.random.default_rng(0), **blends), flush=True)


if __name__ == "__main__":
    main()
