"""Converts every dataset present to canonical motion files plus index.json (spec/README.md).

Run from train/: ../.venv/bin/python -m nonstop.data.build [--shared DIR] [--out DIR] [--release-out DIR] [--aistpp DIR]
    [--aistpp-music DIR] [--only tang2018,aistpp,cmu,bandai,release] [--limit N]
Defaults: --shared $NONSTOP_SHARED_DATA or <repo>/../shared/data, --out <repo>/data/motion, --release-out
<repo>/data/aistpp. --aistpp points at an official AIST++ release (a motions/ folder of .pkl, optional splits/) to
use instead of the shared copy's four .pkl files.
The whole AIST++ motion release (<shared>/aistpp_motion, 1408 sequences; split and left-out rule in
nonstop.data.datasets.aistpp) is built apart, into --release-out with its own index.json and beat grids
(aistpp_grids.json, nonstop.data.datasets.aistpp_grid), so data/motion and what reads it stay as they are.
--only builds some sources (tang2018, aistpp, cmu, bandai into --out, whose index.json then lists those alone;
release into --release-out, leaving --out as it is).
"""

import argparse
import json
import os
import time
from pathlib import Path

import torch

from nonstop.data import windows
from nonstop.data.datasets import aistpp, aistpp_cut, aistpp_grid, bvh, ik_report, tang2018
from nonstop.data.motion_io import Motion, load_motion, save_motion

REPO = Path(__file__).resolve().parents[3]
RELEASE = "release"  # the whole AIST++ motion release (shared aistpp_motion), built into its own folder
BUILT = ("tang2018", "aistpp", "cmu", "bandai", RELEASE)  # what --only names


def _entry(m: Motion) -> dict:
    # Motion -> its index.json row
    return {
        "name": m.name,
        "genre": m.genre,
        "source": m.source,
        "split": m.split,
        "frames": m.frames,
        "audio": m.audio,
        "audio_offset": m.audio_offset,
    }


def _cached_tang(path: Path, split: str, out: Path):
    """source npz -> (Motion, IK row) from an earlier build newer than the source and made by this converter version
    (ik_report.VERSION), else (None, None): the build resumes. A cached motion with another split is relabelled and
    saved again (the split does not change the conversion)."""
    npz, row = out / f"{path.stem}.npz", out / f"{path.stem}.ik.json"
    if not (npz.exists() and row.exists()) or min(npz.stat().st_mtime, row.stat().st_mtime) < path.stat().st_mtime:
        return None, None
    r = json.loads(row.read_text())
    if r.get("version") != ik_report.VERSION:
        return None, None
    m = load_motion(npz)
    if m.split != split:
        m.split = split
        save_motion(npz, m)
    return m, r


def build_tang(root: Path, out: Path, limit: int) -> tuple[list, list]:
    """tang2018/ -> saved motions and IK report rows. A song's split is train/split.json's (nonstop.data.audit: test songs
    whole, training files as frame ranges that load_dataset cuts) where it lists the song, else tang2018/split.json's."""
    files = tang2018.list_files(root)[: limit or None]
    entries, rows = [], []
    for path, split, audio in files:
        split = windows.split_of(path.stem) or split  # train/split.json (nonstop.data.audit) decides test or train
        m, row = _cached_tang(path, split, out)
        if m is None:
            m, fit, tf = tang2018.convert_file(path, split, audio)
            row = ik_report.metrics(m, fit, tf)
            save_motion(out / f"{m.name}.npz", m)
            (out / f"{m.name}.ik.json").write_text(json.dumps(row))
        entries.append(_entry(m))
        rows.append(row)
        print(f"  tang2018 {m.name}: {m.frames} frames, IK {rows[-1]['mean_err_cm']:.2f} cm", flush=True)
    return entries, rows


def build_aistpp(root: Path, music: Path | None, out: Path, limit: int) -> list:
    """official AIST++ folder (motions/*.pkl) -> saved motions."""
    entries = []
    for path, split in aistpp.list_files(root)[: limit or None]:
        m = aistpp.convert(path, split, music)
        save_motion(out / f"{m.name}.npz", m)
        entries.append(_entry(m))
        print(f"  aistpp {m.name}: {m.frames} frames, {m.genre}, {split}", flush=True)
    return entries


def build_aistpp_release(root: Path, music: Path | None, out: Path, limit: int) -> list:
    """aistpp_motion/ (the whole release) -> saved motions of every sequence not left out (known bad fits)."""
    rows = aistpp.read_index(root)
    counts = aistpp.count_splits(rows, aistpp.assign_splits(rows))
    entries = []
    for m in aistpp.release(root, limit, music):
        save_motion(out / f"{m.name}.npz", m)
        entries.append(_entry(m))
        print(f"  aistpp {m.name}: {m.frames} frames, {m.genre}, {m.split}", flush=True)
    total = {k: sum(c[k] for c in counts.values()) for k in (aistpp.TRAIN, aistpp.TEST, aistpp.LEFT_OUT, "total")}
    print(f"  aistpp: {total} of index.tsv; built {len(entries)}", flush=True)
    return entries


def build_release(a: argparse.Namespace) -> int:
    """<shared>/aistpp_motion -> --release-out: its motions, index.json, beat grids (aistpp_grid) and the training
    frames kept (aistpp_cut); -> how many."""
    root = a.shared / "aistpp_motion"
    if not (root / "index.tsv").exists():
        return 0
    a.release_out.mkdir(parents=True, exist_ok=True)
    entries = build_aistpp_release(root, a.aistpp_music, a.release_out, a.limit)
    (a.release_out / "index.json").write_text(json.dumps(entries, indent=1))
    aistpp_grid.fit_release(a.release_out)
    aistpp_cut.main(["--data", str(a.release_out)])
    return len(entries)


def build_bvh(shared: Path, out: Path, limit: int, only: set) -> list:
    """CMU and Bandai BVH -> saved motion-only motions."""
    jobs = []
    if "cmu" in only:
        jobs += [(p, bvh.CMU_MAP, f"cmu_{p.stem}", "cmu", 2, False) for p in sorted((shared / "cmu_bvh").glob("*.bvh"))]
    if "bandai" in only:
        jobs += [
            (p, bvh.BANDAI_MAP, f"bandai_{p.stem}", "bandai", 1, True)
            for p in sorted((shared / "bandai_dance").glob("*.bvh"))
        ]
    entries = []
    for path, mp, name, src, step, rep in jobs[: limit or None]:
        m = bvh.convert_bvh(path, mp, name, src, step, rep)
        save_motion(out / f"{name}.npz", m)
        entries.append(_entry(m))
        print(f"  {src} {name}: {m.frames} frames", flush=True)
    return entries


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument(
        "--shared", type=Path, default=Path(os.environ.get("NONSTOP_SHARED_DATA", REPO / ".." / "shared" / "data"))
    )
    ap.add_argument("--out", type=Path, default=REPO / "data" / "motion")
    ap.add_argument("--release-out", type=Path, default=REPO / "data" / "aistpp", help="the AIST++ release's motions")
    ap.add_argument("--aistpp", type=Path, default=None, help="official AIST++ .pkl folder (default: <shared>/aistpp)")
    ap.add_argument("--aistpp-music", type=Path, default=None, help="folder of AIST music files named <music id>.wav")
    ap.add_argument("--only", default=",".join(BUILT), help="comma-separated sources to build")
    ap.add_argument("--limit", type=int, default=0, help="at most N files per source (0 = all)")
    ap.add_argument("--threads", type=int, default=1)
    a = ap.parse_args(argv)
    torch.set_num_threads(a.threads)
    only = set(a.only.split(","))
    if not only <= set(BUILT):
        raise SystemExit(f"--only {a.only}: sources are {','.join(BUILT)}")
    if not a.shared.exists() and a.aistpp is None:
        raise SystemExit(f"{a.shared}: shared data folder not found (set --shared or NONSTOP_SHARED_DATA)")
    a.out.mkdir(parents=True, exist_ok=True)
    t0 = time.time()
    entries, rows = [], []
    if "tang2018" in only and (a.shared / "tang2018").is_dir():
        e, rows = build_tang(a.shared / "tang2018", a.out, a.limit)
        entries += e
    aroot = a.aistpp or a.shared / "aistpp"
    if "aistpp" in only and aroot.is_dir():
        entries += build_aistpp(aroot, a.aistpp_music, a.out, a.limit)
    entries += build_bvh(a.shared, a.out, a.limit, only)
    released = build_release(a) if RELEASE in only else 0
    if not entries and not released:
        raise SystemExit(f"{a.shared}: no dataset found (tang2018/, aistpp/, cmu_bvh/, bandai_dance/, aistpp_motion/)")
    if entries:
        with open(a.out / "index.json", "w") as f:
            json.dump(entries, f, indent=1)
    if rows:
        with open(a.out / "tang2018_ik.json", "w") as f:
            json.dump(rows, f, indent=1)
        spreads = [
            ik_report.point_spread(tang2018.read_tang(p).points)
            for p, _, _ in tang2018.list_files(a.shared / "tang2018")[: a.limit or None]
        ]
        ik_report.print_report(rows, time.time() - t0, spreads)
    if entries:
        print(f"wrote {len(entries)} motions and {a.out / 'index.json'}", flush=True)
    if released:
        print(f"wrote {released} AIST++ release motions, {a.release_out / 'index.json'} and its beat grids", flush=True)
    print(f"built in {time.time() - t0:.0f} s")


if __name__ == "__main__":
    main()
