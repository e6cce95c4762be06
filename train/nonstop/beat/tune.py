"""Tune a trained chooser's bar-pulse and bar-echo weights on the validation songs (danced, not only scored).

    tune_pulse(ChooserConfig()) / tune_echo(ChooserConfig()) -> the record, its chosen weight written into the run's
    weights (<out>/library.pt) and the record into its scores.json ("pulse", "echo")

Each weight of the config's grid (ChooserConfig.pulses, .echoes) dances the validation songs with the run's chooser
(validation_dance: the song's tracked grid and features, the genre's seed, beat.dance.plan_dance without RefineBank).
"""

import json
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import torch

from nonstop.beat.config import ChooserConfig
from nonstop.beat.dance import echo_profiles, genre_bpm, plan_dance
from nonstop.beat.examples import build, validation_songs
from nonstop.beat.network import TB, run_chooser, torch_logits
from nonstop.beat.train_chooser import music_share
from nonstop.data import windows
from nonstop.eval import quality
from nonstop.eval.score import split_motion
from nonstop.eval.share import choice_probs, load_grid, share_at_beats
from nonstop.fk import fk
from nonstop.noise import take_noise
from nonstop.ship import manifest as manifest_file
from nonstop.spec import DIM, FEAT, FPS, PAST


def validation_dance(ch, tb, library, files, data, models, man, name, take, frames=None, echo=0.0):
    """the run's chooser dances a song of the data (its tracked grid and features, the genre's seed, no RefineBank:
    beat.dance.plan_dance) -> (its first `frames` world frames (None: the whole song), its grid)."""
    genre = files[name][4]
    feat = np.load(data / "features" / f"{name}.npy")[:, :FEAT]
    grid = load_grid(data / "features" / f"{name}.grid.json")
    seed = np.fromfile(models / man["genres"].get(genre, man["genres"]["all"])["seed"], "<f4").reshape(PAST, DIM)
    frames = len(feat) if frames is None else frames

    def choose(past, music):
        return torch_logits(ch, tb, past, music, genre)

    noise = take_noise(take, 2000, 1)[:, 0]
    plan, _, _ = plan_dance(choose, library, feat, grid, seed, frames, genre, noise, echo=echo)
    return plan[:frames], grid


def tuning(cfg: ChooserConfig) -> SimpleNamespace:
    """the config (out: the run, models, data, shared) -> what a weight's tuning reads: the run, its library (checked
    against the data's), examples, files, the manifest, the run's chooser (bar-pulse weight 0), TransitBank and the
    validation songs with their boundaries, and the loop's draw temperature: the manifest's where its "beat_time" has
    a chooser, else the one the export writes there (cfg.temperature)."""
    run, models, data = Path(cfg.out), Path(cfg.models), Path(cfg.data)
    library, examples, files, _ = build(cfg.data, cfg.shared)
    lib = torch.load(run / "library.pt", weights_only=False)
    assert [u.tag for u in lib["library"]] == [u.tag for u in library], "the run's library is not this data's"
    val_names = validation_songs(examples)
    man = manifest_file.read(models)
    bt = man.get("beat_time") or {}
    return SimpleNamespace(
        run=run,
        models=models,
        data=data,
        lib=lib,
        library=lib["library"],
        examples=examples,
        files=files,
        man=man,
        ch=run_chooser(run, lib["library"]),
        tb=TB(models),
        val_names=val_names,
        val=[e for e in examples if e["name"] in val_names and e["target"] >= 0],
        draw_temperature=float(bt["temperature"]) if "chooser" in bt else cfg.temperature,
    )


def keep_choice(t: SimpleNamespace, key: str, record: dict) -> dict:
    """a tuning + the weight's name + its record ({..., "chosen"}) -> the record, with the chosen weight written into
    the run's weights (library.pt) and the record into its scores.json under `key`."""
    t.lib["weights"] = {**t.lib["weights"], key: record["chosen"]}
    torch.save(t.lib, t.run / "library.pt")
    sc = json.loads((t.run / "scores.json").read_text())
    sc["weights"] = t.lib["weights"]
    sc[key] = record
    (t.run / "scores.json").write_text(json.dumps(sc, indent=1))
    return record


class TorchBeatChooser:
    """a tuning + an echo weight -> the run's chooser behind eval.share.BeatChooser's interface (called (past, music,
    genre) -> logits; probs; units, genre_bpm, echo, profiles), so that a tuning reads the music's share as EVAL.md
    does through the shipped graphs."""

    def __init__(self, t: SimpleNamespace, echo: float):
        self.t, self.units, self.echo = t, t.library, float(echo)
        self.genre_bpm = {g: genre_bpm(t.library, g) for g in {u.genre for u in t.library} | {"all"}}
        self.profiles = echo_profiles(t.library) if echo else None
        # the loop's draw temperature (the manifest's, as BeatChooser reads it: tuning); the weights' "temperature"
        # is the chooser's own, inside its logits already
        self.temperature = t.draw_temperature

    def __call__(self, past, music, genre: str) -> np.ndarray:
        return torch_logits(self.t.ch, self.t.tb, past, music, genre)

    def probs(self, logits, genre: str, bar: int) -> np.ndarray:
        return choice_probs(self.units, logits, genre, bar, self.temperature)


def tune_pulse(cfg: ChooserConfig) -> dict:
    """The bar-pulse prior's weight, chosen on the validation songs: for each weight of cfg.pulses the chooser of the
    run in cfg.out dances each validation song's first cfg.pulse_seconds (its tracked grid and features, the genre's seed, no
    RefineBank: beat.dance.plan_dance) as takes 0 and 7; scored by the periodicity strength of its speed signal over
    the truth's on the same song (quality.speed_period; capped at 1), and the agreement of the two takes. The shipped
    weight is the one with the highest mean capped strength ratio whose validation music share stays at least
    cfg.share; it is written into the run's weights (library.pt, scores.json "pulse")."""
    t = tuning(cfg)
    models, data, library, examples, files, man = t.models, t.data, t.library, t.examples, t.files, t.man
    ch, tb = t.ch, t.tb
    val_names, val = t.val_names, t.val
    seconds = cfg.pulse_seconds
    frames = int(seconds * FPS)

    def speed(x):
        return quality.speed_signal(fk(*split_motion(x)))

    def dance(name, take):
        return validation_dance(ch, tb, library, files, data, models, man, name, take, frames)[0]

    truth = {n: quality.speed_period(speed(files[n][0]))[1] for n in val_names}
    table = []
    for w in cfg.pulses:
        ch.pulse_weight.fill_(float(w))
        ratios, agree = [], []
        for n in val_names:
            a, b = speed(dance(n, 0)), speed(dance(n, 7))
            st = quality.speed_period(a)[1]
            ratios.append(min((st or 0.0) / truth[n], 1.0) if truth[n] else 0.0)
            agree.append(quality.timing_agreement(a, b) or 0.0)
        share = music_share(ch, library, examples, files, tb, pool=val)["share"]
        row = {
            "pulse": w,
            "val_strength_ratio": float(np.mean(ratios)),
            "val_take_agreement": float(np.mean(agree)),
            "val_share": share,
            "per_song": {n: round(r, 3) for n, r in zip(val_names, ratios, strict=True)},
        }
        table.append(row)
        print(json.dumps(row), flush=True)
    ok = [r for r in table if r["val_share"] is not None and r["val_share"] >= cfg.share] or table[:1]
    pick = max(ok, key=lambda r: r["val_strength_ratio"])
    return keep_choice(t, "pulse", {"songs": val_names, "seconds": seconds, "table": table, "chosen": pick["pulse"]})


def tune_echo(cfg: ChooserConfig) -> dict:
    """The bar echo's weight, chosen on the validation songs: for each weight of cfg.echoes the chooser of the run in
    cfg.out (with its bar-pulse weight) dances each validation song whole as take 0 and its first cfg.echo_second_s
    as take 7
    (validation_dance: no RefineBank); scored by the autocorrelation of the speed signal at the song's bar (meter x
    its tracked grid's median beat; quality.autocorrelation), mean over songs and the two takes; the takes'
    agreement is shown beside it. The shipped weight is the one with the
    highest mean bar autocorrelation whose validation music share (with the echo) stays at least cfg.share, both at
    the annotated boundaries (music_share) and at beats every 4 s as EVAL.md reads it (eval.share.share_at_beats); it
    is written into the run's weights (library.pt, scores.json "echo")."""
    t = tuning(cfg)
    models, data, library, examples, files, man = t.models, t.data, t.library, t.examples, t.files, t.man
    ch, tb = t.ch, t.tb
    val_names, val = t.val_names, t.val
    second_s = cfg.echo_second_s
    ch.pulse_weight.fill_(float(t.lib["weights"].get("pulse", 0.0)))

    def at_bar(x, grid):
        s = quality.speed_signal(fk(*split_motion(x)))
        lag = int(round(grid.meter * float(np.median(np.diff(grid.beats)))))
        return s, float(quality.autocorrelation(s, lag)[lag])

    truth = {n: at_bar(files[n][0], load_grid(data / "features" / f"{n}.grid.json"))[1] for n in val_names}
    # the validation songs' captured dance, for the music's share at their beats as EVAL.md reads it on the held-out
    # songs (eval.share.share_at_beats: pasts every 4 s, not only at annotated boundaries)
    val_seqs = [
        s for s in windows.load_dataset(data, min_frames=60) if s.feat is not None and s.name.split("@")[0] in val_names
    ]
    table = []
    for w in cfg.echoes:
        bars, agree, per_song = [], [], {}
        for n in val_names:
            (a, grid), (b, _) = (
                validation_dance(ch, tb, library, files, data, models, man, n, 0, None, w),
                validation_dance(ch, tb, library, files, data, models, man, n, 7, int(second_s * FPS), w),
            )
            (sa, ba), (sb, bb) = at_bar(a, grid), at_bar(b, grid)
            bars += [ba, bb]
            agree.append(quality.timing_agreement(sa, sb) or 0.0)
            per_song[n] = [round(ba, 3), round(bb, 3)]
        share = music_share(ch, library, examples, files, tb, pool=val, echo=w)["share"]
        at_beats, _ = share_at_beats(TorchBeatChooser(t, w), data, val_seqs)
        row = {
            "echo": w,
            "val_bar_autocorrelation": float(np.mean(bars)),
            "val_take_agreement": float(np.mean(agree)),
            "val_share": share,
            "val_share_at_beats": at_beats,
            "per_song": per_song,
        }
        table.append(row)
        print(json.dumps(row), flush=True)
    shares = ("val_share", "val_share_at_beats")
    ok = [r for r in table if all(r[k] is not None and r[k] >= cfg.share for k in shares)] or table[:1]
    pick = max(ok, key=lambda r: r["val_bar_autocorrelation"])
    record = {
        "songs": val_names,
        "second_s": second_s,
        "truth_bar_autocorrelation": {n: round(v, 3) for n, v in truth.items()},
        "table": table,
        "chosen": pick["echo"],
    }
    return keep_choice(t, "echo", record)
