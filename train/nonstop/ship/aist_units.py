"""The AIST++ genres' beat-time units as the page fetches them: one pack per genre, fetched when the genre is picked.

    units = library(data, genre)        # the genre's training sequences cut on their grids, replays of others dropped
    python -m nonstop.ship.aist_units --data ../data --models ../models

writes, for each of the ten genres (spec/aistpp.json):
- models/packs/<genre>.bin: its units packed by ship.unit_pack (30 fps on the source frames, quaternions and the root
  in float16);
- models/packs/<genre>.seed.bin: the 2 s of its first advanced training sequence before one of its units, float32
  [past, 219], facing +z from the floor's origin (the dance's first two seconds, as every genre's seed);
- the manifest's "packs" entry: the stored frame's layout and, per genre, its files, tempo (the units' median), meter
  and unit table. Each table row is [tag, beats, bar, period, offset, stored, phase, frames, energy]: offset and
  stored in stored frames, phase the first stored frame (unit_pack.source_phase), frames at 60 fps, energy the
  unit's mean joint speed in m/s at its own tempo (the energy rule, spec/motion.json "packs").

Only the training split is cut (data/datasets/aistpp.py: whole choreographies of the test music held out), inside
the ranges aistpp_cut keeps (no held-out window within 2 cm).
"""

import argparse
import json
from pathlib import Path

import numpy as np

from nonstop.beat.units import Unit, normalise_facing, unit_speed
from nonstop.data import windows
from nonstop.data.datasets import aistpp_cut, aistpp_grid, aistpp_units
from nonstop.ship import manifest, unit_pack
from nonstop.spec import AISTPP_GENRES, AISTPP_METER, FPS, PAST

FOLDER = "packs"  # the packs' folder in models/ (models/seeds holds the frame-time variants' seeds)
COLUMNS = manifest.PACK_COLUMNS


def slug(genre: str) -> str:
    """genre name -> its file name stem ("middle hip-hop" -> "middle-hip-hop")."""
    return genre.replace(" ", "-")


def training_rows(data: Path, genre: str) -> list[dict]:
    """data/aistpp -> the genre's training sequences (index.json rows), by name."""
    rows = json.loads((data / "index.json").read_text())
    return sorted((e for e in rows if e["genre"] == genre and e["split"] == "train"), key=lambda e: e["name"])


def library(data: Path, genre: str) -> tuple[list[Unit], dict]:
    """data/aistpp, genre -> (its units: every training sequence cut on its fitted grid inside the kept ranges,
    replays of a unit kept before dropped (aistpp_units.distinct); {name: (T, 219) motion} of the sequences cut)."""
    grids = json.loads((data / aistpp_grid.GRIDS).read_text())["sequences"]
    cut_path = data / aistpp_cut.CUT
    kept = json.loads(cut_path.read_text()) if cut_path.exists() else {}
    units, motions = [], {}
    for e in training_rows(data, genre):
        m, _ = windows.load_motion(data / f"{e['name']}.npz")
        motions[e["name"]] = m
        units += aistpp_units.cut(m, grids[e["name"]], e["name"], genre, ranges=kept.get(e["name"]))
    return aistpp_units.distinct(units), motions


def energy(u: Unit) -> float:
    """-> the unit's mean joint speed (m/s) at its own tempo."""
    return float(unit_speed(u).mean() * FPS)


def seed(units: list[Unit], motions: dict) -> np.ndarray:
    """-> (PAST, 219) float32: the PAST frames before the first beat of the first unit (advanced sequences first, by
    tag) that has that many before it, facing +z with its first frame's root over the origin."""
    order = sorted(units, key=lambda u: ("_sFM_" not in u.source, u.tag))
    for u in order:
        if u.start >= PAST:
            return normalise_facing(motions[u.source][u.start - PAST : u.start], ref=0)
    raise ValueError(f"no unit of {units[0].genre if units else '?'} has {PAST} frames before it for a seed")


def pack_genre(units: list[Unit]) -> tuple[bytes, list[list]]:
    """-> (the pack's bytes, its table rows in COLUMNS order)."""
    blob, rows = unit_pack.pack(units)
    table = [[r[c] for c in COLUMNS[:-1]] + [round(energy(u), 5)] for r, u in zip(rows, units, strict=True)]
    return blob, table


def genre_entry(genre: str, units: list[Unit], table: list[list]) -> dict:
    """-> the genre's "packs.genres" entry."""
    bpm = float(np.median([aistpp_units.unit_bpm(u) for u in units]))
    return {
        "units": f"{FOLDER}/{slug(genre)}.bin",
        "seed": f"{FOLDER}/{slug(genre)}.seed.bin",
        "bpm": round(bpm, 3),
        "meter": AISTPP_METER,
        "source": "AIST++ (CC BY 4.0, Google LLC)",
        "table": table,
    }


def export(data: Path, models: Path, genres: list[str]) -> dict:
    """-> the manifest's "packs" entry, the files written under models/."""
    (models / FOLDER).mkdir(exist_ok=True)
    entry = {"step": unit_pack.STEP, "frame": unit_pack.FRAME, "dtype": "float16", "columns": COLUMNS, "genres": {}}
    for genre in genres:
        units, motions = library(data, genre)
        blob, table = pack_genre(units)
        e = entry["genres"][genre] = genre_entry(genre, units, table)
        (models / e["units"]).write_bytes(blob)
        (models / e["seed"]).write_bytes(seed(units, motions).astype("<f4").tobytes())
        print(f"{genre}: {len(units)} units, {len(blob) / 1e6:.2f} MB", flush=True)
    return entry


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--data", default="../data/aistpp", help="the built release (data/build.py --release-out)")
    p.add_argument("--models", default="../models")
    p.add_argument("--genres", default=",".join(AISTPP_GENRES.values()), help="comma-separated genre names")
    a = p.parse_args(argv)
    models = Path(a.models)
    man = manifest.read(models)
    man["packs"] = export(Path(a.data), models, [g for g in a.genres.split(",") if g])
    manifest.write(models, manifest.parse(man, manifest.path_of(models)))


if __name__ == "__main__":
    main()
