"""Score the shipped models like the paper: the "paper" and "song" protocols -> models/eval.json, EVAL.md, figure.

    cd train && ../.venv/bin/python -m nonstop.eval.evaluate --models ../models --data ../data --out ../models \
        --readme ../README.md   (= npm run eval; --readme: also README.md's generated section "The dance")

Every generated motion comes from the shipped ONNX graphs through the app's own generation code, the Node CLI
(`npm run generate`, src/model/cli.ts), and is read back from its output file; nothing is generated in PyTorch.
- paper: every test song (data/motion/index.json, split test) is cut into non-overlapping 20-s segments; segment k is
  motion frames [120 + 1200 k, 120 + 1200 (k+1)), seeded with the 120 ground-truth frames right before it. The FID
  reference is the held-out ground truth only (every test song's dance cut the same way), so the gt row's FID is 0;
  the gt_train row is the training truth cut the same way and scored against it (the FID bar's floor).
- song: every test song from start to end with the app's own seed; freezing per minute per variant. The
  FID/Dist/BeatAlign columns score the generated songs cut into the same 20-s segments.
Both protocols also get the viewer measures (quality.py "what a viewer sees": jitter, speed, loop score, motion
period, music sensitivity, grounding, travel), the bar targets for `full`, and models/fig_dance.png (a contact sheet of
stick figures on one test song).
- music sensitivity, paper: each segment is generated a second time from the same ground-truth seed on the music of
  the next segment (in list order) of another test song; the two are compared 10-20 s into the segment. The gt row
  compares the two ground-truth segments themselves.
- music sensitivity, song: every pair of test songs that share the app's seed (the same genre bank) is compared
  10-60 s into the song; the gt row compares the captured dances of those pairs. One song is generated a second time
  by a separate CLI call (another cache key) to check that the same song gives 0.
- in time with the music (song protocol; quality.py "in time with the music"): the speed period and periodicity
  strength of every 1.0x take-0 song against the truth's on the same song; the first TIMING_S s of every test song
  played at 0.85x and 1.15x (ffmpeg atempo into <cache>/tempo, features by `npm run features`) and generated through
  the CLI as takes TEMPO_TAKES: the slow/fast ratio of the pooled takes' periods against 1.353; the same first
  TIMING_S s as take TAKE (CLI --take): timing
  agreement with take 0, two different songs as the control; beat locking of the kinematic beats against the song's
  beats and a 1.15x-spaced control; the music share of the chooser's probabilities at fixed ground-truth pasts (the
  hook nonstop.eval.app_cli.choice_hook: a graph's probs/logits output, or models 0.7.0's choice softmax exposed).

This module drives the run; its jobs live beside it: nonstop.eval.app_cli (generation through the app's CLI),
nonstop.eval.score (segments, metric rows, viewer measures, bar targets), nonstop.eval.report (eval.json, EVAL.md and
its figures).
"""

import argparse
import json
import math
import os
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from nonstop.data import windows
from nonstop.eval import quality
from nonstop.eval.app_cli import Generator, choice_hook, stretched
from nonstop.eval.report import discussion, plot_dance, plot_freezing, write_json, write_markdown, write_readme
from nonstop.eval.score import (
    FACT_ROWS,
    SEED,
    SEG,
    VARIANTS,
    bar_targets,
    freeze_per_minute,
    freeze_rate,
    frozen_shares,
    music_beats_in,
    music_partners,
    protocol_entry,
    record,
    same_key_pairs,
    score_row,
    seed_frames,
    segment_starts,
    sensitivity_over_pairs,
    sounding_end,
    split_motion,
    timing_row,
    timing_song,
    timing_targets,
    view_parts,
    view_row,
)
from nonstop.eval.share import beat_music_share
from nonstop.fk import fk
from nonstop.ship import manifest as manifest_file
from nonstop.spec import FPS


def load_thresholds(manifest: dict, path=manifest_file.FILE) -> dict:
    """manifest -> {pose_threshold, trans_threshold} (either key spelling of src/model/manifest.ts)."""
    fz = manifest.get("freezing") or {}
    p = fz.get("pose_threshold", fz.get("delta_pose"))
    t = fz.get("trans_threshold", fz.get("delta_trans"))
    if not (isinstance(p, (int, float)) and isinstance(t, (int, float)) and math.isfinite(p) and math.isfinite(t)):
        raise ValueError(f"{path}: freezing.pose_threshold / trans_threshold missing or not numbers")
    return {"pose_threshold": float(p), "trans_threshold": float(t)}


def feature_file(data, entry: dict) -> Path:
    """data dir + index entry -> data/features/<song stem>.npy (npm run features; the same file BeatAlign reads)."""
    return Path(data) / "features" / f"{Path(entry['audio']).stem}.npy"


def song_bar_s(npy: Path) -> float | None:
    """data/features/<stem>.npy -> the bar (s) of the grid beside it (<stem>.grid.json: meter x the median beat
    interval); None without one."""
    path = npy.with_suffix(".grid.json")
    if not path.exists():
        return None
    g = json.loads(path.read_text())
    beats = np.asarray(g["beats"], np.float64)
    return float(g["meter"] * np.median(np.diff(beats))) if len(beats) > 1 else None


def genre_for(seq, manifest: dict) -> str:
    """A motion's genre if the models have a bank for it, else 'all'."""
    return seq.genre if seq.genre in (manifest.get("genres") or {}) else "all"


@dataclass(frozen=True)
class Arm:
    """One row of the tables: `variant` of one model set, danced through the CLI by `gen` on that set's models."""

    name: str  # the row's name: the variant for models/, FACT_ROWS[variant] for the paper's FACT (models/fact)
    variant: str  # the CLI's --variant in that set
    gen: Generator
    manifest: dict

    @property
    def takes(self) -> bool:
        """Whether another take dances another way (a predictor with a noise input, or the beat-time dance)."""
        return bool(self.manifest.get("noise")) or (
            bool(self.manifest.get("beat_time")) and self.variant == self.manifest.get("app_variant")
        )


def model_set(models: Path, cache: Path | None, data: Path, prefix: str, log) -> tuple[dict, Generator]:
    """A models folder -> (its manifest, a Generator caching under `cache` or data/eval_cache/<prefix><version>_<created>)."""
    mpath = manifest_file.path_of(models)
    if not mpath.exists():
        raise FileNotFoundError(f"{mpath}: no manifest (export the models first: python -m nonstop.ship.export)")
    manifest = manifest_file.read(mpath)
    stamp = f"{prefix}{manifest.get('version', 'unknown')}_{manifest.get('created', '')}"
    stamp = stamp.replace(":", "").replace("/", "_")
    return manifest, Generator(models, Path(cache or (data / "eval_cache" / stamp)), log)


def paper_segment(gen, index: dict, data, manifest: dict, variant: str, s, a: int, music=None) -> np.ndarray:
    """Test motion s, segment start a [, (motion, start) whose music to dance to instead] -> the (SEG,219) segment
    generated from s's 120 ground-truth frames before a (s's genre bank either way)."""
    ms, mb = music or (s, a)
    tag = f"paper{a}" if music is None else f"paper{mb}_seed_{s.name}@{a}"
    x = gen(
        index[ms.name]["audio"],
        variant,
        genre=genre_for(s, manifest),
        seed=seed_frames(s.motion, a),
        start=(ms.offset + mb - SEED) / FPS,
        frames=SEED + SEG,
        tag=tag,
        features=feature_file(data, index[ms.name]),
    )
    x = x[SEED : SEED + SEG] if len(x) >= SEED + SEG else x
    if len(x) != SEG:
        raise ValueError(
            f"{ms.name}@{mb} (seed {s.name}@{a}) {variant}: the CLI returned {len(x)} frames, expected {SEG} (+{SEED})"
        )
    return x


def repeat_check(gen, index: dict, data, manifest: dict, songs: list, variants: tuple, curves: dict) -> dict:
    """The shortest test song generated again under another cache key (a second CLI call) with the app's variant ->
    {song, variant, frames, fresh_call, music_sensitivity, max_abs_diff}: 0 and 0 when the CLI is deterministic."""
    v = manifest.get("app_variant") if manifest.get("app_variant") in variants else variants[-1]
    s = min(songs, key=lambda q: len(curves[q.name][v]))
    calls = gen.calls
    again = gen(
        index[s.name]["audio"],
        v,
        genre=genre_for(s, manifest),
        features=feature_file(data, index[s.name]),
        tag="repeat",
    )
    first = np.asarray(curves[s.name][v], np.float64)
    same = len(again) == len(first)
    return {
        "song": s.name,
        "variant": v,
        "frames": len(again),
        "fresh_call": gen.calls > calls,
        "music_sensitivity": quality.music_sensitivity(fk(*split_motion(first)), fk(*split_motion(again))),
        "max_abs_diff": float(np.abs(again - first).max()) if same else None,
    }


TIMING_S = 45.0  # s: the length of each extra generation of the timing section (tempo versions, the second take)
TAKE = 7  # the second take (CLI --take) timing agreement compares with take 0
TEMPO_TAKES = (0, 1, 2)  # takes of each tempo version, their autocorrelations pooled (one 45-s take flips its peak)
SHARE_EVERY_S, SHARE_PER_SONG = 10.0, 6  # music share: a fixed past every 10 s of the captured dance, at most 6 a song


def choice_inputs(songs: list, manifest: dict, every_s: float = SHARE_EVERY_S, per_song: int = SHARE_PER_SONG):
    """Test motions -> (genres [N], past (N,120,219) ground-truth frames recentred as the app does, music (N,240,D)
    the song's own music input there, music (N,240,D) the next song's (another song) at the same song time)."""
    pad = np.asarray(manifest["feature_norm"]["mean"], np.float32)
    L = SEED + SEED  # the predictor's music window: [t - past, t + past)

    def window(feat, first):
        w = np.tile(pad, (L, 1)).astype(np.float32)
        lo, hi = max(first, 0), min(first + L, len(feat))
        if hi > lo:
            w[lo - first : hi - first] = feat[lo:hi]
        return w

    genres, pasts, same, other = [], [], [], []
    for i, s in enumerate(songs):
        o = next(
            (songs[(i + k) % len(songs)] for k in range(1, len(songs)) if songs[(i + k) % len(songs)].name != s.name),
            None,
        )
        if o is None:
            continue
        step = int(round(every_s * FPS))
        for t in list(range(SEED, len(s.motion) - SEED, step))[:per_song]:
            past = windows.recentre(np.asarray(s.motion[t - SEED : t], np.float32))
            genres.append(genre_for(s, manifest))
            pasts.append(past)
            same.append(window(s.feat, s.offset + t - SEED))
            at = min(s.offset + t, len(o.feat) - SEED) - SEED  # the other song's music at the same song time
            other.append(window(o.feat, max(at, 0)))
    return genres, np.stack(pasts), np.stack(same), np.stack(other)


def music_shares(songs: list, arms: list, hook, data=None) -> tuple[dict, dict]:
    """-> ({arm name: music share or None}, {arm name: where the probabilities came from, or why there are none}).
    The beat-time chooser (manifest "beat_time", the app variant) is read at beats of the songs' tracked grids in
    `data`/features (eval.share.beat_music_share); a regressing predictor (its config's modes 0) has no choice."""
    shares, source, pasts = {}, {}, 0
    for arm in arms:
        v, manifest, models, name = arm.variant, arm.manifest, arm.gen.models, arm.name
        if manifest.get("beat_time") and v == manifest.get("app_variant"):  # music in beat time: its own pasts
            shares[name], n = beat_music_share(models, manifest, data, songs)
            source[name] = f"{manifest['beat_time']['chooser']} (beat time, {n} pasts at beats)"
            continue
        if (manifest.get("config") or {}).get("model", {}).get("modes") == 0:
            shares[name], source[name] = (
                None,
                f"{manifest['variants'][v]['predictor']}: regresses its future, no choice",
            )
            continue
        probe, why = hook(models, manifest, v)
        if probe is None:
            shares[name], source[name] = None, why
            continue
        genres, past, same, other = choice_inputs(songs, manifest)
        pasts = len(past)
        ps, po = [], []
        for g in sorted(set(genres)):  # one batch per genre bank
            k = [i for i, x in enumerate(genres) if x == g]
            ps.append(probe(past[k], same[k], g))
            po.append(probe(past[k], other[k], g))
        shares[name] = quality.music_share(np.concatenate(ps), np.concatenate(po))
        source[name] = getattr(probe, "source", "hook")
    return shares, {"pasts": pasts, **source}


def timing_section(index: dict, data, songs: list, arms: list, wholes: dict, cache, hook, log) -> dict:
    """The song protocol's music-timing measures (quality.py "in time with the music") -> {rows, songs, targets,
    tempo, take, seconds, shares}: the gt row on the captured dances (no tempo versions, no second take); every
    arm on its 1.0x take-0 songs (already generated, wholes[arm.name]), the first TIMING_S s of each song at 0.85x and
    1.15x (ffmpeg atempo, features by npm run features, cached under `cache`) as takes TEMPO_TAKES, and again as take
    TAKE (an arm without takes, Arm.takes, dances each once: every take of it is the same dance)."""
    n = int(TIMING_S * FPS)
    other = lambda i: next(
        ((i + k) % len(songs) for k in range(1, len(songs)) if songs[(i + k) % len(songs)].name != songs[i].name), None
    )
    per = {"gt": []}
    bars = [song_bar_s(feature_file(data, index[s.name])) for s in songs]
    for i, s in enumerate(songs):
        j = other(i)
        per["gt"].append(
            timing_song(
                s.name,
                s.motion,
                music_beats_in(s.feat, s.offset, len(s.motion)),
                other=None if j is None else songs[j].motion,
                span=n,
                bar_s=bars[i],
            )
        )
    versions = {}
    for s in songs:
        audio = index[s.name]["audio"]
        versions[s.name] = [
            stretched(audio, t, TIMING_S, Path(cache) / "tempo") for t in (quality.TEMPO_SLOW, quality.TEMPO_FAST)
        ]
    for arm in arms:
        v, gen, whole = arm.variant, arm.gen, wholes[arm.name]
        takes = TEMPO_TAKES if arm.takes else TEMPO_TAKES[:1]
        per[arm.name] = []
        for i, s in enumerate(songs):
            g = genre_for(s, arm.manifest)
            feats = feature_file(data, index[s.name])
            slow, fast = (
                [gen(wav, v, genre=g, features=npy, tag="tempo", take=k) for k in takes]
                for wav, npy in versions[s.name]
            )
            take = (
                gen(index[s.name]["audio"], v, genre=g, features=feats, frames=n, tag=f"{n}f", take=TAKE)
                if arm.takes
                else None
            )
            j = other(i)
            per[arm.name].append(
                timing_song(
                    s.name,
                    whole[i],
                    music_beats_in(s.feat, 0, len(whole[i])),
                    gt=per["gt"][i],
                    slow=slow,
                    fast=fast,
                    take=take,
                    other=None if j is None else whole[j],
                    span=n,
                    bar_s=bars[i],
                )
            )
        log(f"timing {arm.name}: {len(songs)} songs, {gen.calls} CLI calls")
    for g in per["gt"]:  # the truth against itself, so its row reads 0% and 1.0
        g["period_error_pct"] = 0.0 if g["period_s"] else None
        g["strength_ratio"] = 1.0 if g["period_strength"] else None
    shares, source = music_shares(songs, arms, hook, data)
    rows = [timing_row("gt", per["gt"])] + [timing_row(a.name, per[a.name], shares.get(a.name)) for a in arms]
    return {
        "rows": rows,
        "songs": per,
        "targets": timing_targets(rows, per),
        "tempo": [quality.TEMPO_SLOW, quality.TEMPO_FAST],
        "take": TAKE,
        "tempo_takes": list(TEMPO_TAKES),
        "seconds": TIMING_S,
        "share_source": source,
    }


def evaluate(
    models,
    data,
    out,
    variants=VARIANTS,
    protocols=("paper", "song"),
    max_segments=None,
    max_songs=None,
    cache=None,
    songs=None,
    song_variants=None,
    music_swap: bool = True,
    timing: bool = True,
    hook=None,
    log=print,
    readme=None,
    fact=None,
    fact_variants=VARIANTS,
) -> list[dict]:
    """Run the protocols; write eval.json, EVAL.md, fig_freezing.png and fig_dance.png into `out` (and, given
    `readme`, that README.md's eval section: eval_report.readme_section); return the eval.json entries.
    `fact`: the paper's FACT (models/fact), its `fact_variants` scored as the rows FACT_ROWS beside `variants`."""
    t0 = time.time()
    models, data, out = Path(models), Path(data), Path(out)
    mpath = manifest_file.path_of(models)
    manifest, gen = model_set(models, cache, data, "", log)
    th = load_thresholds(manifest, mpath)
    arms = model_arms(variants, gen, manifest, th, mpath, fact, fact_variants, data, log)
    gens = list({id(a.gen): a.gen for a in arms}.values()) or [gen]
    index = {e["name"]: e for e in json.loads((data / "motion" / "index.json").read_text())}
    seqs = windows.load_dataset(data, min_frames=60)
    test = [s for s in seqs if s.split == "test" and s.feat is not None and index[s.name].get("audio")]
    if not test:
        raise ValueError(f"{data}: no test song with features (run npm run data)")
    test = test[:max_songs] if max_songs else test
    ref = Reference.of(seqs, th, data)
    log(
        f"reference: {len(ref.recs)} held-out ground-truth segments of {SEG} frames ({len(ref.train_recs)} training ones)"
    )

    entries, curves, sheet_song = [], {}, None
    ctx = Run(index, data, th, ref, arms, t0, log)
    if "paper" in protocols:
        entries.append(paper_protocol(ctx, test, max_segments, music_swap))
    if "song" in protocols:
        song_test = [s for s in test if not songs or s.name in songs]
        if not song_test:
            raise ValueError(f"--songs {sorted(songs)}: none of them is a test song with features")
        # --song-variants picks among models/' own variants; the paper's FACT rows are danced either way
        song_arms = [a for a in arms if a.gen is not gen or not song_variants or a.name in song_variants]
        entry, wholes = song_protocol(ctx, song_test, song_arms, gen, manifest, curves)
        entries.append(entry)
        sheet_song = max(song_test, key=lambda s: len(s.motion))
        if timing:
            entries[-1]["timing"] = timing_section(
                index, data, song_test, song_arms, wholes, gen.cache, hook or choice_hook, log
            )
            log(f"timing: {sum(g.calls for g in gens)} CLI calls, {time.time() - t0:.0f} s")

    out.mkdir(parents=True, exist_ok=True)
    write_json(entries, out / "eval.json")
    fig, dance_fig = write_figures(curves, th, out, sheet_song)
    info = run_info(models, manifest, th, data, seqs, test, ref, entries, gens, fig, dance_fig, sheet_song, t0)
    write_markdown(entries, out / "EVAL.md", info)
    if readme:
        try:
            write_readme(readme, entries, info)
        except ValueError as e:  # a partial run (one protocol, no timing) leaves the README's figures as they were
            log(f"{readme} not written: {e}")
            readme = None
    figs = "".join(f", {out / f}" for f in (fig, dance_fig) if f)
    log(
        f"wrote {out / 'eval.json'}, {out / 'EVAL.md'}{figs}{f', {readme}' if readme else ''} "
        f"in {time.time() - t0:.0f} s ({sum(g.calls for g in gens)} CLI calls, "
        f"{sum(g.seconds for g in gens):.0f} s in the CLI)"
    )
    return entries


def model_arms(variants, gen, manifest: dict, th: dict, mpath, fact, fact_variants, data, log) -> list[Arm]:
    """-> the rows danced: `variants` of models/, then (given `fact`) the paper's FACT's `fact_variants` as
    FACT_ROWS (scored under models/' freezing thresholds either way)."""
    arms = [Arm(v, v, gen, manifest) for v in variants]
    if fact is not None:
        fact_manifest, fact_gen = model_set(Path(fact), None, data, "fact_", log)
        if load_thresholds(fact_manifest, manifest_file.path_of(fact)) != th:
            log(f"{fact}: other freezing thresholds than {mpath}; every row is scored under {mpath}'s")
        arms += [Arm(FACT_ROWS[v], v, fact_gen, fact_manifest) for v in fact_variants]
    return arms


def _segment_record(s, a: int) -> dict:
    # motion s's ground-truth 20-s segment from frame a, scored against its music
    return record(s.motion[a : a + SEG], music_beats_in(s.feat, s.offset + a, SEG), f"{s.name}@{a}")


@dataclass(frozen=True)
class Reference:
    """The FID reference: the held-out truth only (every test song's dance cut into the same 20-s segments); the
    training truth cut the same way is the gt_train row, real dance that is not the reference."""

    recs: list  # the held-out segments' records
    k: np.ndarray  # their kinetic features
    g: np.ndarray  # their geometric features
    train_gt: list  # the training motions
    train_recs: list  # their segments' records
    gt_train_row: dict | None  # the gt_train row (None under 2 training segments)

    @staticmethod
    def of(seqs, th: dict, data) -> "Reference":
        ref = [_segment_record(s, a) for s in seqs if s.split == "test" for a in segment_starts(len(s.motion))]
        if len(ref) < 2:
            raise ValueError(f"{data}: only {len(ref)} held-out ground-truth 20-s segments; FID needs at least 2")
        ref_k, ref_g = np.stack([r["kinetic"] for r in ref]), np.stack([r["geometric"] for r in ref])
        train_gt = [s.motion for s in seqs if s.split == "train"]
        train_recs = [_segment_record(s, a) for s in seqs if s.split == "train" for a in segment_starts(len(s.motion))]
        row = (
            score_row("gt_train", train_recs, ref_k, ref_g, *frozen_shares(train_gt, th))
            if len(train_recs) >= 2
            else None
        )
        return Reference(ref, ref_k, ref_g, train_gt, train_recs, row)

    def score(self, name: str, recs: list, motions: list, th: dict) -> dict:
        # a set's records and motions -> its row against this reference
        return score_row(name, recs, self.k, self.g, *frozen_shares(motions, th))

    def gt_rows(self, recs: list, motions: list, th: dict) -> list[dict]:
        # the truth's records and motions -> the gt row, then the gt_train row when there is one
        return [self.score("gt", recs, motions, th)] + ([self.gt_train_row] if self.gt_train_row else [])


@dataclass(frozen=True)
class Run:
    """What both protocols read: the data index and dir, the thresholds, the reference, the rows, the start time and
    the log."""

    index: dict
    data: Path
    th: dict
    ref: Reference
    arms: list
    t0: float
    log: object


def paper_protocol(ctx: Run, test: list, max_segments, music_swap: bool) -> dict:
    """The paper protocol's entry: every test song's 20-s segments, each seeded with its own 120 ground-truth frames
    (and, with music_swap, danced again on the next segment's music of another song), scored and with its bars."""
    index, data, th, ref = ctx.index, ctx.data, ctx.th, ctx.ref
    segs = [(s, a) for s in test for a in segment_starts(len(s.motion))]
    segs = segs[:max_segments] if max_segments else segs
    sets = {
        "gt": [
            record(s.motion[a : a + SEG], music_beats_in(s.feat, s.offset + a, SEG), f"{s.name}@{a}") for s, a in segs
        ]
    }
    gt_motion = [s.motion[a : a + SEG] for s, a in segs]
    rows = ref.gt_rows(sets["gt"], gt_motion, th)
    partner = music_partners([s.name for s, _ in segs]) if music_swap else [None] * len(segs)
    gt_view = view_row(
        "gt",
        [view_parts(m) for m in gt_motion],
        *sensitivity_over_pairs(
            [(gt_motion[i], gt_motion[j]) for i, j in enumerate(partner) if j is not None], end_s=SEG / FPS
        ),
    )
    view = [gt_view]
    for arm in ctx.arms:
        v, g, m = arm.variant, arm.gen, arm.manifest
        recs, motions, twins = [], [], []
        for i, (s, a) in enumerate(segs):
            x = paper_segment(g, index, data, m, v, s, a)
            motions.append(x)
            recs.append(record(x, music_beats_in(s.feat, s.offset + a, SEG), f"{s.name}@{a}:{arm.name}"))
            if partner[i] is not None:  # the same seed on another song's music
                twins.append((x, paper_segment(g, index, data, m, v, s, a, music=segs[partner[i]])))
        rows.append(ref.score(arm.name, recs, motions, th))
        view.append(
            view_row(
                arm.name,
                [view_parts(m) for m in motions],
                *sensitivity_over_pairs(twins, end_s=SEG / FPS),
                gt=gt_view,
            )
        )
        ctx.log(f"paper {arm.name}: {len(recs)} segments, {g.calls} CLI calls, {time.time() - ctx.t0:.0f} s")
    entry = protocol_entry(
        "paper",
        len(segs),
        rows,
        viewer=view,
        description=f"{len(segs)} non-overlapping 20-s segments of {len(test)} test songs, "
        + "each seeded with its own 120 ground-truth frames; "
        + f"{SEG} generated frames scored against the music of the segment. FID reference: {len(ref.recs)} "
        "held-out ground-truth segments (the test songs only; "
        + (
            "the gt row is the reference itself, so its FID is 0"
            if len(segs) == len(ref.recs)
            else f"the gt row's {len(segs)} segments are among them"
        )
        + f"; gt_train: the {len(ref.train_recs)} training segments against it). Music sensitivity: "
        + (
            "each segment generated again from the same seed on the music of the next segment of another "
            "test song, the two compared 10-20 s into the segment (gt: the two ground-truth segments)."
            if music_swap
            else "not measured (--no-music-swap)."
        ),
    )
    entry["targets"] = bar_targets(entry)
    return entry


def song_protocol(ctx: Run, song_test: list, song_arms: list, gen, manifest: dict, curves: dict) -> tuple[dict, dict]:
    """The song protocol's entry (whole test songs from the app's own seed: rows, freezing per minute, viewer rows,
    the repeat check, bars) and {arm name: its whole songs}; fills curves[song][arm name] with each dance."""
    index, data, th, ref = ctx.index, ctx.data, ctx.th, ctx.ref
    gt_whole = [s.motion for s in song_test]
    gt_recs = [
        record(s.motion[a : a + SEG], music_beats_in(s.feat, s.offset + a, SEG), f"{s.name}@{a}")
        for s in song_test
        for a in segment_starts(len(s.motion))
    ]
    rows = ref.gt_rows(gt_recs, gt_whole, th)
    # per minute, the windows while each song's music plays (the truth's captured span lies inside it)
    gt_ends = [sounding_end(music_beats_in(s.feat, s.offset, len(s.motion)), len(s.motion)) for s in song_test]
    per_minute = {"gt": freeze_per_minute(gt_whole, th, gt_ends)}
    pairs = same_key_pairs([genre_for(s, manifest) for s in song_test])  # songs of one genre share its seed
    gt_view = view_row(
        "gt",
        [view_parts(m) for m in gt_whole],
        *sensitivity_over_pairs([(gt_whole[i], gt_whole[j]) for i, j in pairs]),
    )
    view = [gt_view]
    wholes = {}
    for arm in song_arms:
        v, g, m = arm.variant, arm.gen, arm.manifest
        whole, recs = [], []
        for s in song_test:
            x = g(index[s.name]["audio"], v, genre=genre_for(s, m), features=feature_file(data, index[s.name]))
            whole.append(x)
            recs += [
                record(x[a : a + SEG], music_beats_in(s.feat, a, SEG), f"{s.name}@{a}:{arm.name}")
                for a in segment_starts(len(x))
            ]
            curves.setdefault(s.name, {})[arm.name] = x.astype(np.float32)  # what the cache holds, half the memory
        wholes[arm.name] = whole
        rows.append(ref.score(arm.name, recs, whole, th))
        ends = [sounding_end(music_beats_in(s.feat, 0, len(x)), len(x)) for s, x in zip(song_test, whole, strict=True)]
        per_minute[arm.name] = freeze_per_minute(whole, th, ends)
        view.append(
            view_row(
                arm.name,
                [view_parts(m) for m in whole],
                *sensitivity_over_pairs([(whole[i], whole[j]) for i, j in pairs]),
                gt=gt_view,
            )
        )
        ctx.log(f"song {arm.name}: {len(whole)} songs, {g.calls} CLI calls, {time.time() - ctx.t0:.0f} s")
    own = tuple(a.name for a in song_arms if a.gen is gen)
    repeat = repeat_check(gen, index, data, manifest, song_test, own, curves)
    entry = protocol_entry(
        "song",
        len(song_test),
        rows,
        freeze_per_minute=per_minute,
        viewer=view,
        repeat=repeat,
        description=f"{len(song_test)} whole test songs ({', '.join(s.name for s in song_test)}) from start "
        "to end with the app's own seed (its genre's, or all); freeze over whole songs, the other "
        "columns over their 20-s segments. The gt row covers only the span the dancers were "
        f"captured (part of each song). FID reference: the {len(ref.recs)} held-out ground-truth segments, as in "
        "the paper protocol. Music sensitivity: every pair of test songs sharing a seed "
        f"(the same genre; {len(pairs)} pairs), compared 10-60 s into the song; gt: the captured "
        "dances of the same pairs.",
    )
    entry["targets"] = bar_targets(entry)
    return entry, wholes


def write_figures(curves: dict, th: dict, out: Path, sheet_song) -> tuple[str | None, str | None]:
    """The song protocol's dances -> (fig_freezing.png of the longest song's baseline/full or FACT rows, fig_dance.png
    the contact sheet of sheet_song), each None when not drawn (no song protocol)."""
    fig = dance_fig = None
    if curves:
        song = max(curves, key=lambda n: len(next(iter(curves[n].values()))))
        shown = ("fact", "fact_full", "full") if "fact" in curves[song] else ("baseline", "full")
        pick = {v: curves[song][v] for v in shown if v in curves[song]}
        if pick:
            fig = "fig_freezing.png"
            plot_freezing(pick, th, out / fig, f"{song}: per-window change, {' vs '.join(pick)}")
        dance_fig = "fig_dance.png"
        plot_dance(sheet_song, curves[sheet_song.name], out / dance_fig)
    return fig, dance_fig


def run_info(models, manifest, th, data, seqs, test, ref, entries, gens, fig, dance_fig, sheet_song, t0) -> dict:
    """-> EVAL.md's run information: command, machine, date, seconds, models and version, thresholds, the truth's
    freezing, the figures and their captions, the label (placeholder models, another training list) and the
    discussion."""
    version = str(manifest.get("version", "unknown"))
    return {
        "command": "cd train && ../.venv/bin/python -m nonstop.eval.evaluate " + " ".join(sys.argv[1:]),
        "machine": os.environ.get("NONSTOP_MACHINE", "2-core CPU, Debian 12"),
        "date": time.strftime("%Y-%m-%d %H:%M"),
        "seconds": time.time() - t0,
        "models": str(models),
        "version": version,
        "thresholds": th,
        "gt_freeze_train": freeze_rate(ref.train_gt, th),
        "gt_freeze_test": freeze_rate([s.motion for s in test], th),
        "figure": fig,
        "figure_caption": "Per 1-s window: mean joint rotation change and root translation change per frame "
        "(spec/README.md Freezing) on one whole test song; shaded windows are frozen.",
        "dance_figure": dance_fig,
        "dance_caption": (
            f"Stick figures every 2 s over the first 36 s of {sheet_song.name} (the longest "
            "captured test dance), in song time from the capture's start; gt first, then every "
            "variant on the same music. A dance repeating with a period that divides 2 s shows the "
            "same pose in every column: read the sheet with period_s and loop_score."
            if dance_fig
            else ""
        ),
        "label": " ".join(
            x
            for x in (
                "**These are placeholder/fixture models, not trained ones: the numbers test the pipeline, not the "
                "method.**"
                if is_placeholder(version)
                else "",
                split_note(manifest, windows.data_hash(data)),
            )
            if x
        ),
        "discussion": discussion(entries, len(ref.recs), sum(g.calls for g in gens), sum(g.seconds for g in gens)),
    }


def split_note(manifest: dict, data_hash: str) -> str:
    """manifest + this data's training-list hash -> EVAL.md's warning when some variants were trained on another
    list (the beat-time dance of "beat_time" names its own, banks_data_hash), or ""."""
    bt = manifest.get("beat_time") or {}
    app = manifest.get("app_variant", "full")
    beat_ok = bool(bt) and bt.get("banks_data_hash") == data_hash
    if not manifest.get("data_hash") or manifest.get("data_hash") == data_hash:
        return ""
    if beat_ok:
        others = ", ".join(v for v in VARIANTS if v != app)
        return (
            f"**{app} (beat time) was trained on this data's training list (data hash {data_hash[:12]}); {others} "
            f"were trained on another (manifest data_hash {str(manifest['data_hash'])[:12]}), so some test songs here "
            "may have been in their training data.**"
        )
    return (
        "**The models were trained on another training list than this data's split (manifest data_hash "
        f"{str(manifest.get('data_hash'))[:12]} vs {data_hash[:12]}), so some test songs here may have been in their "
        "training data.**"
    )


def is_placeholder(version: str) -> bool:
    """Manifest version -> True for fixture / placeholder / partial exports."""
    v = version.lower()
    return any(w in v for w in ("fixture", "placeholder", "partial"))


def main(argv=None):
    ap = argparse.ArgumentParser(description="Score the shipped models like the paper (eval.json, EVAL.md, figure).")
    ap.add_argument("--models", default="../models")
    ap.add_argument("--data", default="../data")
    ap.add_argument("--out", default="../models")
    ap.add_argument("--variants", default=",".join(VARIANTS))
    ap.add_argument("--protocols", default="paper,song")
    ap.add_argument("--max-segments", type=int, default=None, help="cap the paper protocol's segment count")
    ap.add_argument("--max-songs", type=int, default=None, help="cap the number of test songs")
    ap.add_argument("--songs", default=None, help="comma-separated test motions for the song protocol (default all)")
    ap.add_argument("--song-variants", default=None, help="variants for the song protocol (default --variants)")
    ap.add_argument(
        "--cache", default=None, help="where generated motions are cached (default <data>/eval_cache/<version>)"
    )
    ap.add_argument(
        "--no-music-swap",
        action="store_true",
        help="paper protocol: skip the second generation per segment on another song's music "
        "(music sensitivity is then not measured there)",
    )
    ap.add_argument(
        "--no-timing",
        action="store_true",
        help="song protocol: skip the music-timing section (tempo versions, second take, music share)",
    )
    ap.add_argument(
        "--readme", default=None, help="also rewrite this README.md's eval section (npm run eval: ../README.md)"
    )
    ap.add_argument(
        "--fact",
        default=None,
        help="the paper's FACT model set, scored as the rows " + ", ".join(FACT_ROWS.values()) + " "
        "(default <models>/fact when it has a manifest; 'none': leave them out)",
    )
    ap.add_argument("--fact-variants", default=",".join(VARIANTS), help="which of its variants")
    a = ap.parse_args(argv)
    fact = None if a.fact == "none" else Path(a.fact or Path(a.models) / "fact")
    if a.fact is None and not manifest_file.path_of(fact).exists():
        fact = None  # no FACT beside these models: their own rows only
    evaluate(
        a.models,
        a.data,
        a.out,
        variants=tuple(a.variants.split(",")),
        protocols=tuple(a.protocols.split(",")),
        max_segments=a.max_segments,
        max_songs=a.max_songs,
        cache=a.cache,
        songs=set(a.songs.split(",")) if a.songs else None,
        song_variants=tuple(a.song_variants.split(",")) if a.song_variants else None,
        music_swap=not a.no_music_swap,
        timing=not a.no_timing,
        log=lambda s: print(s, flush=True),
        readme=a.readme,
        fact=fact,
        fact_variants=tuple(a.fact_variants.split(",")),
    )


if __name__ == "__main__":
    main()
