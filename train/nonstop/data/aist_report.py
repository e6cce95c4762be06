"""AIST++ data report: the counts, the split and the quality of the converted motion, written whole to a markdown file.

Run from train/ after the motion build (npm run data; python -m nonstop.data.build --only release for this alone):
    ../.venv/bin/python -m nonstop.data.aist_report [--data DIR] [--out AIST_REPORT.md] [--aist RELEASE] [--pkl DIR]
DIR (default <repo>/data/aistpp) holds index.json and <name>.npz; RELEASE is the shared aistpp_motion (index.tsv, g??.npz at 30 fps); --pkl the
official 60-fps .pkl files of a few of its sequences (the truth for the upsampling check), skipped where absent.

Measures (positions by nonstop.fk on the spec skeleton, joints by name from nonstop.skeleton):
- a foot is planted as nonstop.eval.viewer.feet says (its lowest joint within CONTACT_M of the floor, moving up or down
  under CONTACT_VSPEED); its horizontal speed is that joint's;
- floor penetration: frames whose lowest foot joint is below PENETRATION_M (and, apart, any joint);
- joint flips: a joint's local rotation turning more than FLIP_DEG between consecutive 60-fps frames (and between
  consecutive source frames, which the slerp halves);
- upsampling: the source frames kept (every other 60-fps frame against the release), the 60-fps frames made against
  the official 60-fps .pkl, and the same slerp from 15 to 30 fps against the release's own odd frames (a gap twice
  as long: an upper bound for 30 -> 60).
"""

import argparse
import json
import os
import platform
import shlex
import sys
import time
from pathlib import Path

import numpy as np

from nonstop.data import audit, windows
from nonstop.data.datasets import aistpp, aistpp_cut, aistpp_grid, aistpp_units
from nonstop.data.motion_io import load_motion
from nonstop.eval.viewer.feet import CONTACT_M, CONTACT_VSPEED, SEAM_REACH, feet
from nonstop.eval.viewer.replay import GAP_S, RADIUS_CM, WINDOW_S, replays
from nonstop.fk import fk
from nonstop.ship import unit_pack
from nonstop.spec import AISTPP_GENRES, AISTPP_TEST_MUSIC, FPS, WARP_FASTEST, WARP_SLOWEST

REPO = Path(__file__).resolve().parents[3]
SHARED = Path(os.environ.get("NONSTOP_SHARED_DATA", REPO / ".." / "shared" / "data"))
PENETRATION_M = -0.01
FLIP_DEG = 90.0
SECONDS_A_MINUTE = 60.0


def angle_deg(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """(..., 3, 3) pairs -> (...) geodesic angle of A^T B in degrees (atan2 form, accurate near 0)."""
    M = np.swapaxes(A, -1, -2) @ B
    v = np.stack([M[..., 2, 1] - M[..., 1, 2], M[..., 0, 2] - M[..., 2, 0], M[..., 1, 0] - M[..., 0, 1]], -1)
    tr = M[..., 0, 0] + M[..., 1, 1] + M[..., 2, 2]
    return np.degrees(np.arctan2(np.linalg.norm(v, axis=-1) / 2, (tr - 1) / 2))


def steps_over(R: np.ndarray, deg: float) -> int:
    """(T, J, 3, 3) -> how many consecutive frame pairs have some joint turning more than `deg`."""
    tr = (R[1:] * R[:-1]).sum((-1, -2))  # trace(R_t^T R_t+1)
    return int((tr < 1 + 2 * np.cos(np.radians(deg))).any(-1).sum())


def quality(m) -> dict:
    """one converted Motion -> its quality figures (counts and pooled arrays)."""
    R = np.asarray(m.rotmat, np.float64)
    pos = fk(R, m.trans)
    f = feet(pos)
    return {
        "frames": m.frames,
        "planted": int(f["planted"].sum()),
        "either": int(f["planted"].any(-1).sum()),
        "speeds": f["speed"][f["planted"]],
        "lowest": f["lowest"],
        "pen": int((f["lowest"] < PENETRATION_M).sum()),
        "any_pen": int((pos[..., 1].min(-1) < PENETRATION_M).sum()),
        "any_deep": float(pos[..., 1].min()),
        "flips": steps_over(R, FLIP_DEG),
        "src_flips": steps_over(R[:: FPS // aistpp.SRC_FPS], FLIP_DEG),
    }


def kept_frames_error(m, arr: np.ndarray) -> tuple[float, float]:
    """converted Motion + its release array -> (max degrees, max mm) between the kept 60-fps frames and the source
    (translation less the constant floor shift)."""
    R, t = aistpp.decode(arr, m.name)
    step = FPS // aistpp.SRC_FPS
    a = angle_deg(np.asarray(m.rotmat[::step], np.float64), R).max()
    d = np.asarray(m.trans[::step], np.float64) - t
    return float(a), float(np.abs(d - d.mean(0)).max() * 1000)


def interpolation_error(R: np.ndarray, t: np.ndarray, Rt: np.ndarray, tt: np.ndarray) -> dict:
    """made frames (R, t) against the truth (Rt, tt) -> per-joint angle errors (deg) and joint position errors (cm)."""
    ang = angle_deg(R, Rt).reshape(-1)
    pos = np.linalg.norm(fk(R, t) - fk(Rt, tt), axis=-1).reshape(-1) * 100
    return {"deg": ang.astype(np.float32), "cm": pos.astype(np.float32)}


def halfrate_error(arr: np.ndarray, name: str) -> dict:
    """release array -> interpolation_error of the odd 30-fps frames made by slerp from the even ones (15 -> 30 fps)."""
    R, t = aistpp.decode(arr, name)
    Rh, th = aistpp.upsample(R[::2], t[::2])
    n = len(Rh)
    return interpolation_error(Rh[1::2], th[1::2], R[1:n:2], t[1:n:2])


def truth_error(pkl_dir: Path, release: Path, rows: list) -> list[dict]:
    """official 60-fps .pkl files -> per sequence: the made frames' and the kept frames' errors against them."""
    by_name = {r.name: r for r in rows}
    want = [by_name[p.stem] for p in sorted(Path(pkl_dir).glob("*.pkl")) if p.stem in by_name]
    out = []
    for r, arr in aistpp.read_sequences(release, want):
        R, t = aistpp.upsample(*aistpp.decode(arr, r.name))
        Rt, tt = aistpp.read_pkl(Path(pkl_dir) / f"{r.name}.pkl")
        n = min(len(R), len(Rt))
        made = interpolation_error(R[1:n:2], t[1:n:2], Rt[1:n:2], tt[1:n:2])
        kept = interpolation_error(R[0:n:2], t[0:n:2], Rt[0:n:2], tt[0:n:2])
        worst = int(np.argmax(angle_deg(R[1:n:2], Rt[1:n:2]).max(-1))) * 2 + 1
        own = float(angle_deg(Rt[worst - 1], Rt[worst]).max())  # the truth's own step into that frame
        out.append({"name": r.name, "made": made, "kept": kept, "worst": worst, "own": own})
    return out


def collect(data: Path, release: Path, rows: list) -> tuple[dict, dict, list]:
    """built motions -> ({genre: [quality + split + situation]}, {"kept": [(deg, mm)], "half": {genre: [errors]}},
    the aistpp rows of index.json)."""
    entries = [e for e in json.loads((data / "index.json").read_text()) if e["source"] == "aistpp"]
    built = {e["name"] for e in entries}
    per, kept, half = {g: [] for g in AISTPP_GENRES.values()}, [], {g: [] for g in AISTPP_GENRES.values()}
    for r, arr in aistpp.read_sequences(release, [r for r in rows if r.name in built]):
        m = load_motion(data / f"{r.name}.npz")
        q = quality(m)
        q.update(split=m.split, situation=r.situation, extra=m.extra)
        per[r.genre].append(q)
        kept.append(kept_frames_error(m, arr))
        half[r.genre].append(halfrate_error(arr, r.name))
    return per, {"kept": kept, "half": half}, entries


def fmt(x: float, nd: int = 1) -> str:
    """number -> fixed-point text ("-" for nan)."""
    return "-" if not np.isfinite(x) else f"{x:.{nd}f}"


def counts_section(rows: list, splits: dict, entries: list) -> list[str]:
    """the split rule, the counts per genre and the check of the built index against them."""
    c = aistpp.count_splits(rows, splits)
    T, H, L = aistpp.TRAIN, aistpp.TEST, aistpp.LEFT_OUT
    held = {r.choreo for r in rows if splits[r.name] == H}
    at_test = {r.choreo for r in rows if r.music in AISTPP_TEST_MUSIC}
    out = [
        "## Split (by motion)",
        f"- Test music IDs (spec/aistpp.json): {' '.join(AISTPP_TEST_MUSIC)}.",
        "- Every sequence at a test music ID is held out (`test`), and so is every other sequence of its choreography "
        "(genre, situation, dancer, chNN): a basic choreography is danced at several music IDs, so tempos, and the "
        "same motion at another tempo is the same motion. Advanced (sFM) choreographies are keyed the same way.",
        "- Known bad fits (`known_bad_fit` in index.tsv) are left out wherever they fall: not converted, counted.",
        f"- Choreographies: {len({r.choreo for r in rows})}; danced at a test music ID: {len(at_test)}; with a "
        f"held-out sequence: {len(held)} (the others' sequences are all known bad fits).",
        "",
        "| genre | training | held out (test) | left out (bad fit) | total |",
        "|---|---|---|---|---|",
    ]
    for g, v in c.items():
        out.append(f"| {g} | {v[T]} | {v[H]} | {v[L]} | {v['total']} |")
    tot = {k: sum(v[k] for v in c.values()) for k in (T, H, L, "total")}
    out.append(f"| **all** | {tot[T]} | {tot[H]} | {tot[L]} | {tot['total']} |")
    for s in ("sBM", "sFM"):
        sub = [r for r in rows if r.situation == s]
        n = {k: sum(splits[r.name] == k for r in sub) for k in (T, H, L)}
        ch = {r.choreo for r in sub}
        out.append(
            f"\n{s}: {len(sub)} sequences: {n[T]} training, {n[H]} held out, {n[L]} left out; "
            f"{len(ch & at_test)} of its {len(ch)} choreographies are danced at a test music ID."
        )
    want = {r.name: splits[r.name] for r in rows if splits[r.name] != L}
    got = {e["name"]: e["split"] for e in entries}
    leak = sorted({r.choreo for r in rows if got.get(r.name) == T} & at_test)
    out.append(
        f"\nBuilt index.json: {len(got)} AIST++ motions; {sum(got.get(n) == s for n, s in want.items())} of the "
        f"{len(want)} to convert are there with the rule's split; {len(set(got) - set(want))} others; "
        f"held-out choreographies with a training motion: {len(leak)}."
    )
    return out


def minutes_section(per: dict) -> list[str]:
    """minutes of converted motion per genre and split."""
    out = ["## Minutes (converted, 60 fps)", "", "| genre | training | held out | all |", "|---|---|---|---|"]
    tot = [0.0, 0.0]
    for g, qs in per.items():
        mins = [sum(q["frames"] for q in qs if q["split"] == s) / FPS / SECONDS_A_MINUTE for s in ("train", "test")]
        tot = [a + b for a, b in zip(tot, mins, strict=True)]
        out.append(f"| {g} | {mins[0]:.1f} | {mins[1]:.1f} | {sum(mins):.1f} |")
    out.append(f"| **all** | {tot[0]:.1f} | {tot[1]:.1f} | {sum(tot):.1f} |")
    return out


def quality_section(per: dict) -> list[str]:
    """per genre: contacts, planted-foot speed, floor, flips."""
    out = [
        "## Quality of the converted motion (training and held out, 60 fps)",
        f"- Planted: a foot's lowest joint (ankle or foot) within {CONTACT_M * 100:.0f} cm of the floor, moving up or "
        f"down under {CONTACT_VSPEED * 100:.0f} cm/s; contact share = planted foot-frames / (2 x frames). Speeds: the "
        "horizontal speed of that joint (central differences), median over planted foot-frames; sFM: the advanced "
        "sequences alone (the ones ../shared/notes/aist.md measures).",
        f"- Floor: the lowest foot joint over each sequence is at y = 0 (motion_io.put_on_floor), so no foot goes below "
        f"{PENETRATION_M * 100:.0f} cm by construction; 'any joint' counts frames where some joint (hands, knees, head "
        "on the floor) is below it.",
        f"- Flips: consecutive 60-fps frames where some joint's local rotation turns more than {FLIP_DEG:.0f} deg, per "
        "minute. The slerp halves every source step, so this can only count source steps over 180 deg (none can be); "
        f"'source steps' counts consecutive 30-fps source frames over {FLIP_DEG:.0f} deg (60-fps steps over "
        f"{FLIP_DEG / 2:.0f} deg).",
        "",
        "| genre | sequences | contact share | either foot | planted speed, median cm/s | sFM planted speed | "
        "lowest foot, median cm | frames lowest foot < -1 cm | deepest foot cm | frames any joint < -1 cm | "
        "deepest joint cm | flips /min | source steps > 90 deg /min |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for g, qs in per.items():
        if not qs:
            out.append(f"| {g} | 0 |" + " - |" * 11)
            continue
        n = sum(q["frames"] for q in qs)
        mins = n / FPS / SECONDS_A_MINUTE
        sp = np.concatenate([q["speeds"] for q in qs])
        sfm = [q["speeds"] for q in qs if q["situation"] == "sFM"]
        sfm = np.concatenate(sfm) if sfm else np.zeros(0)
        low = np.concatenate([q["lowest"] for q in qs])
        cells = [
            str(len(qs)),
            fmt(sum(q["planted"] for q in qs) / (2 * n), 3),
            fmt(sum(q["either"] for q in qs) / n, 3),
            fmt(np.median(sp) * 100 if len(sp) else np.nan),
            fmt(np.median(sfm) * 100 if len(sfm) else np.nan),
            fmt(np.median(low) * 100),
            fmt(sum(q["pen"] for q in qs) / n, 4),
            fmt(low.min() * 100, 2),
            fmt(sum(q["any_pen"] for q in qs) / n, 4),
            fmt(min(q["any_deep"] for q in qs) * 100),
            fmt(sum(q["flips"] for q in qs) / mins, 2),
            fmt(sum(q["src_flips"] for q in qs) / mins, 2),
        ]
        out.append(f"| {g} | " + " | ".join(cells) + " |")
    return out


def stats(x: np.ndarray) -> str:
    """values -> "median / 99th / max" text."""
    if not len(x):
        return "-"
    return f"{np.median(x):.3f} / {np.percentile(x, 99):.2f} / {x.max():.1f}"


def upsampling_section(err: dict, truth: list) -> list[str]:
    """the three upsampling checks."""
    kept = np.array(err["kept"]).reshape(-1, 2)
    out = [
        "## 30 -> 60 fps upsampling error",
        "- Method: rotations by slerp between neighbouring source frames (quaternions, the short way; "
        "rotations.resample_rotations), root translation linearly; 2N - 1 frames from N (the last frame is the last source frame).",
        f"- Source frames kept: the even 60-fps frames against the release's frames (float32 storage): at most "
        f"{fmt(kept[:, 0].max() if len(kept) else np.nan, 5)} deg per joint and "
        f"{fmt(kept[:, 1].max() if len(kept) else np.nan, 4)} mm of translation (less the floor shift), over "
        f"{len(kept)} sequences.",
    ]
    if truth:
        out += [
            "- Made frames against the truth: the odd 60-fps frames against the official 60-fps .pkl of the sequences "
            "the shared aistpp/motions holds (the release is every other frame of them, float16). Per joint angle "
            "(deg) and joint position (cm), median / 99th percentile / max; 'kept' is the even frames (the float16 "
            "rounding alone).",
            "",
            "| sequence | made: angle deg | made: position cm | kept: angle deg | kept: position cm | worst made "
            "frame: the truth's own step into it, deg |",
            "|---|---|---|---|---|---|",
        ]
        for t in truth:
            out.append(
                f"| {t['name']} | {stats(t['made']['deg'])} | {stats(t['made']['cm'])} | {stats(t['kept']['deg'])} | "
                f"{stats(t['kept']['cm'])} | frame {t['worst']}: {t['own']:.1f} |"
            )
        made = np.concatenate([t["made"]["cm"] for t in truth])
        out.append(
            f"\nAll {len(truth)}: made-frame joint positions {stats(made)} cm (median / 99th / max). A max far above "
            "the 99th is a single-frame glitch of the 60-fps fit (the truth's own step into the frame is as large), "
            "not interpolation."
        )
    out += [
        "",
        "- Every sequence, a gap twice as long: slerp from the even 30-fps frames (15 fps) to the odd ones, against "
        "the release's odd frames. Smooth motion's interpolation error grows with the square of the gap, so this "
        "bounds the 30 -> 60 error from above.",
        "",
        "| genre | angle deg (median / 99th / max) | position cm (median / 99th / max) |",
        "|---|---|---|",
    ]
    for g, es in err["half"].items():
        deg = np.concatenate([e["deg"] for e in es]) if es else np.zeros(0)
        cm = np.concatenate([e["cm"] for e in es]) if es else np.zeros(0)
        out.append(f"| {g} | {stats(deg)} | {stats(cm)} |")
    return out


def grid_section(data: Path, per: dict) -> list[str]:
    """the fitted beat grids (data/aistpp_grids.json) and their split-half check, per genre."""
    path = data / aistpp_grid.GRIDS
    if not path.exists():
        return ["## Beat grids", f"- {path} is not there: run `python -m nonstop.data.datasets.aistpp_grid`."]
    g = json.loads(path.read_text())
    seqs, check = g["sequences"], g["check"]
    out = [
        "## Beat grids (nonstop.data.datasets.aistpp_grid)",
        "- Period: 60 / BPM of the sequence's music ID (index.tsv). Phase: the speed signal folded onto the beat, "
        f"{aistpp_grid.BINS} bins; every training profile of a genre aligned to one template by circular shifts "
        f"({aistpp_grid.ITERS} rounds, from the profile that fits the others best); each sequence shifted to fit the "
        f"template (pulled towards the genre's mean shift by {aistpp_grid.PRIOR}); the beat where the template's "
        "one-a-beat component is slowest (a kinematic beat is a speed minimum). The bar: the same on 4 beats less "
        "the beat's own shape, whole-beat shifts, 'one' the template's deepest stop.",
        f"- Check (split-half, per sequence: the phase fitted on its even {aistpp_grid.HALF_BLOCK}-beat blocks, its "
        "odd blocks' kinematic beats scored): the phase locking of all of a genre's kinematic beats pooled, which is "
        "what a dance composed from its units shows at the song's beats. Controls: the grid from frame 0 (no fit) and "
        "random phases (a dance deaf to the beat). The template is fitted on training sequences and applied to the "
        "held-out ones.",
        "- sBM bar at start: the share of basic (16-beat) sequences whose fitted downbeat is their first beat.",
        "",
        "| genre | sequences | beat fit, median | bar fit, median | training: fitted / frame 0 / random | held out: "
        "fitted / frame 0 / random | kinematic beats scored | sBM bar at start |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for genre in per:
        c = check.get(genre)
        names = [q["extra"] for q in per[genre]]
        mine = {n: v for n, v in seqs.items() if aistpp.parse_name(n)[0] == genre}
        if not c or not mine:
            out.append(f"| {genre} | 0 |" + " - |" * 6)
            continue
        fit = np.median([v["fit"] for v in mine.values()])
        bfit = np.median([v["bar_fit"] for v in mine.values()])
        sbm = [v for n, v in mine.items() if "_sBM_" in n]
        at0 = np.mean(
            [round((v["bar0_s"] - v["beat0_s"]) / v["period_s"]) % aistpp_grid.AISTPP_METER == 0 for v in sbm]
        )

        def row(k, c=c):
            return " / ".join(fmt(c[k][x], 3) for x in ("fitted", "frame0", "random"))

        out.append(
            f"| {genre} | {len(names)} | {fit:.2f} | {bfit:.2f} | {row('train')} | {row('test')} | "
            f"{c['train']['beats'] + c['test']['beats']} | {fmt(at0, 2)} |"
        )
    return out


def inside(ranges: list | None, windows: int) -> np.ndarray:
    """a sequence's kept frame ranges (None: all) and its window count -> which window starts lie wholly inside one."""
    ok = np.zeros(windows, bool) if ranges is not None else np.ones(windows, bool)
    for a, b in ranges or []:
        ok[a : max(b - audit.WIN + 1, a)] = True
    return ok


def split_check(data: Path, stride: int = audit.QSTRIDE) -> dict:
    """every held-out window (1 s, every `stride` frames) against every training window (every start inside the
    frames aistpp_cut keeps), by the clip
    audit's distance (nonstop.data.audit: root-relative, facing-normalised joints, mean over 16 joints and 12 frames)
    -> {genre: {windows, within_radius, min_cm, median_nearest_cm}} and "all"."""
    rows = [e for e in json.loads((data / "index.json").read_text()) if e["source"] == "aistpp"]
    kept = json.loads((data / aistpp_cut.CUT).read_text()) if (data / aistpp_cut.CUT).exists() else {}
    feats = {e["name"]: aistpp_cut.window_features(data / f"{e['name']}.npz") for e in rows}
    train = [e["name"] for e in rows if e["split"] == "train"]
    test = [e for e in rows if e["split"] == "test"]
    db = audit.Db([feats[n] for n in train], [inside(kept.get(n), len(feats[n])) for n in train])
    Q = [feats[e["name"]][::stride] for e in test]
    genre = np.concatenate([[e["genre"]] * len(q) for e, q in zip(test, Q, strict=True)]) if test else np.zeros(0)
    near = db.search(np.concatenate(Q))["near"].min(1) if test else np.zeros(0)
    lost = {}  # genre -> training frames cut
    for e in rows:
        if e["split"] == "train" and e["name"] in kept:
            frames = len(feats[e["name"]]) + audit.WIN - 1
            lost[e["genre"]] = lost.get(e["genre"], 0) + frames - sum(b - a for a, b in kept[e["name"]])
    lost["all"] = sum(lost.values())
    out = {}
    for g in [*AISTPP_GENRES.values(), "all"]:
        x = near[(genre == g) | (g == "all")]
        out[g] = {
            "cut_min": lost.get(g, 0) / FPS / SECONDS_A_MINUTE,
            "windows": int(len(x)),
            "within_radius": int((x < audit.RADIUS).sum()),
            "min_cm": float(x.min()) if len(x) else float("inf"),
            "median_nearest_cm": float(np.median(np.minimum(x, audit.CAND))) if len(x) else audit.CAND,
        }
    return out


def split_check_section(r: dict) -> list[str]:
    """the held-out windows' nearest training windows, per genre."""
    out = [
        "## Held out means held out (the clip audit's distance)",
        f"- Every held-out 1-s window (every {audit.QSTRIDE} frames) against every training window (every start in "
        "the frames the training sequences keep: nonstop.data.datasets.aistpp_cut cuts every training window within "
        f"{audit.RADIUS:.0f} cm of a held-out one, held-out windows every {aistpp_cut.STRIDE} frames; the cut is "
        "counted below): "
        "joints relative to the pelvis, turned to face +z at the window's first frame, the mean joint-to-joint "
        f"distance over 16 joints and 12 frames (nonstop.data.audit). Within {audit.RADIUS:.0f} cm is the same "
        f"motion; nearest distances over {audit.CAND:.0f} cm read as {audit.CAND:.0f}.",
        "",
        f"| genre | held-out windows | within {audit.RADIUS:.0f} cm of a training window | nearest, cm | "
        "median nearest, cm | training minutes cut |",
        "|---|---|---|---|---|---|",
    ]
    for g, v in r.items():
        name = "**all**" if g == "all" else g
        out.append(
            f"| {name} | {v['windows']} | {v['within_radius']} | {fmt(min(v['min_cm'], audit.CAND), 2)} | "
            f"{fmt(v['median_nearest_cm'], 2)} | {v['cut_min']:.2f} |"
        )
    return out


def truth_replays(path: Path) -> float:
    """motion file -> its replay share (eval.viewer.replay)."""
    m = load_motion(path)
    return replays(m.rotmat, m.trans)["share"]


def test_bpm(grids: dict, genre: str) -> float:
    """-> the tempo of the genre's held-out music ID (spec/aistpp.json test_music)."""
    for name, g in grids.items():
        g_name, music = aistpp.parse_name(name)
        if g_name == genre and music in AISTPP_TEST_MUSIC:
            return float(g["bpm"])
    raise ValueError(f"{genre}: no sequence at its test music ID")


def levels(d: dict) -> str:
    """{beat, half} lock ratios -> "beat / half" text."""
    return f"{fmt(d['beat'], 2)} / {fmt(d['half'], 2)}"


def units_section(data: Path, per: dict, songs: int = 6, seed: int = 0) -> list[str]:
    """per genre: the training sequences cut into units on their grids, and dances composed of them on a steady
    grid, locked to its beats and half beats, against the same units cut at random phases."""
    path = data / aistpp_grid.GRIDS
    if not path.exists():
        return []
    grids = json.loads(path.read_text())["sequences"]
    cut_path = data / aistpp_cut.CUT
    kept_ranges = json.loads(cut_path.read_text()) if cut_path.exists() else {}
    all_rows = [e for e in json.loads((data / "index.json").read_text()) if e["source"] == "aistpp"]
    rows = [e for e in all_rows if e["split"] == "train"]
    rng = np.random.default_rng(seed)
    out = [
        "## Units and a dance composed of them (nonstop.data.datasets.aistpp_units)",
        f"- Units: each training sequence cut into {aistpp_units.COUNT}-counts from its fitted downbeats (a bar where "
        f"less is left), each moved onto its own stops' mean phase where they agree at least {aistpp_units.SETTLE} "
        "(at the half beat where they agree better there); a unit that replays one kept before it is dropped "
        "(aistpp_units.distinct: over half its windows within the replay radius, both at one tempo).",
        f"- Composed: {songs} dances of 256 beats per genre on a steady grid at the tempo of the genre's held-out "
        "music ID (spec/aistpp.json test_music), random units end to end (beat.units warp and attach), each at the "
        f"song's beat level its own tempo fits within {WARP_SLOWEST}-{WARP_FASTEST}x (spec/motion.json warp), scored by eval.quality.beat_locking: lock ratio = "
        "phase locking over the larger of its 1.15x-spacing control and chance (p 0.01), at the song's beats and at "
        "its half beats (a bounce stops twice a beat). Control: the same units cut at a random phase each.",
        f"- Replays (eval.viewer.replay): the share of {WINDOW_S:.0f}-s windows within {RADIUS_CM:.0f} cm (RMS over joints and "
        f"frames, pelvis-relative, facing-normalised) of a window at least {GAP_S:.0f} s earlier, median over the "
        "composed dances, and the longest run over all of them; the truth: the genre's advanced (sFM) training and "
        "held-out sequences, each scored alone.",
        "- Foot skating (eval.viewer.feet): the median horizontal speed of a planted foot in the composed dances, over all "
        f"frames and within {SEAM_REACH} frames of a seam, against the genre's advanced truth (the quality table's "
        "sFM column).",
        f"- Stored (ship.unit_pack): at {FPS // unit_pack.STEP} fps, quaternions and the root in float16, blended "
        f"back to {FPS} fps; the error is the round trip's FK joint position error over every frame of every unit.",
        "",
        "| genre | units | minutes | their BPM | song BPM | composed: beat / half beat | control (random phases): beat / half beat | "
        "composed replay share / longest s | distinct units a minute | truth (sFM) replay share, median / max | planted foot cm/s: composed / "
        "at seams / truth (sFM) | stored MB (float32 at 60 fps) | stored error cm, 99th / max |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for genre in AISTPP_GENRES.values():
        es = [e for e in rows if e["genre"] == genre]
        units, control = [], []
        for e in es:
            m, _ = windows.load_motion(data / f"{e['name']}.npz")
            r = kept_ranges.get(e["name"])
            units += aistpp_units.cut(m, grids[e["name"]], e["name"], genre, ranges=r)
            control += aistpp_units.cut(
                m, grids[e["name"]], e["name"], genre, jitter=float(rng.random()), settle=0, agree=0, ranges=r
            )
        units = aistpp_units.distinct(units)
        if not units:
            out.append(f"| {genre} | 0 |" + " - |" * 11)
            continue
        bpms = [grids[e["name"]]["bpm"] for e in es]
        song = test_bpm(grids, genre)
        r = aistpp_units.compose_check(units, control, song, rng, songs=songs)
        mins = sum(len(u.frames) - 3 for u in units) / FPS / SECONDS_A_MINUTE
        truth = [
            truth_replays(data / f"{e['name']}.npz") for e in all_rows if e["genre"] == genre and "_sFM_" in e["name"]
        ]
        truth = truth or [np.nan]
        sfm = [q["speeds"] for q in per.get(genre, []) if q["situation"] == "sFM"]
        skate = np.median(np.concatenate(sfm)) if sfm else np.nan
        f = r["fitted"]
        st = unit_pack.error(units)
        store = f"{st['bytes'] / 1e6:.2f} ({st['bytes_full'] / 1e6:.1f}) | {st['cm'][1]:.2f} / {st['cm'][2]:.2f}"
        cm = [fmt(x * 100 if x is not None else np.nan) for x in (f["skate"], f["seam_skate"], skate)]
        out.append(
            f"| {genre} | {len(units)} | {mins:.1f} | {min(bpms):.0f}-{max(bpms):.0f} | {song:.0f} "
            f"| {levels(r['fitted'])} | {levels(r['random'])} | {r['fitted']['share']:.3f} / "
            f"{r['fitted']['longest_s']:.1f} | {r['fitted']['units_per_min']:.1f} | {fmt(np.median(truth), 3)} / {fmt(np.max(truth), 3)} | {' / '.join(cm)} | {store} |"
        )
    return out


def machine() -> str:
    """-> "N-core CPU (arch), OS, Python x.y"."""
    os_name = platform.system()
    rel = Path("/etc/os-release")
    if rel.exists():
        for line in rel.read_text().splitlines():
            if line.startswith("PRETTY_NAME="):
                os_name = line.split("=", 1)[1].strip('"')
    return f"{os.cpu_count()}-core CPU ({platform.machine()}), {os_name}, Python {platform.python_version()}"


def write_report(a: argparse.Namespace) -> str:
    """arguments -> the whole report text."""
    t0 = time.time()
    rows = aistpp.read_index(a.aist)
    splits = aistpp.assign_splits(rows)
    per, err, entries = collect(a.data, a.aist, rows)
    truth = truth_error(a.pkl, a.aist, rows) if a.pkl.is_dir() else []
    body = counts_section(rows, splits, entries) + [""] + split_check_section(split_check(a.data)) + [""]
    body += minutes_section(per) + [""]
    body += quality_section(per) + [""] + grid_section(a.data, per) + [""] + units_section(a.data, per) + [""]
    body += upsampling_section(err, truth)
    cmd = " ".join(["cd train && ../.venv/bin/python -m nonstop.data.aist_report", *map(shlex.quote, a.argv)])
    head = [
        "# AIST++ data report",
        "",
        "Written whole by its command; nothing here is edited by hand.",
        "",
        f"- Command: `{cmd}`",
        f"- Machine: {machine()}; the report took {time.time() - t0:.0f} s.",
        f"- Data: the release {a.aist.resolve()} (index.tsv, 30 fps) converted to canonical motion in {a.data.resolve()} "
        "(`npm run data`, or `python -m nonstop.data.build --only release` for the release alone).",
        "- Attribution: AIST++ (Li, Yang, Ross and Kanazawa, ICCV 2021), Google LLC, CC BY 4.0; dances from the AIST "
        "Dance Video Database (Tsuchida et al., ISMIR 2019).",
        "",
    ]
    return "\n".join(head + body) + "\n"


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument(
        "--data", type=Path, default=REPO / "data" / "aistpp", help="built release (index.json, <name>.npz)"
    )
    ap.add_argument("--out", type=Path, default=Path("AIST_REPORT.md"))
    ap.add_argument("--aist", type=Path, default=SHARED / "aistpp_motion", help="the release (index.tsv, g??.npz)")
    ap.add_argument("--pkl", type=Path, default=SHARED / "aistpp" / "motions", help="official 60-fps .pkl files")
    a = ap.parse_args(argv)
    a.argv = list(sys.argv[1:] if argv is None else argv)
    text = write_report(a)
    a.out.write_text(text)
    print(f"wrote {a.out}")


if __name__ == "__main__":
    main()
