"""The beat-time chooser: units from the training dances, and a chooser trained to pick the unit that came next.

    cd train && ../.venv/bin/python -m nonstop.beat.chooser --data ../data --shared ../../shared/data \\
        --models ../models --out runs/beat [--steps 3000]

1. Library: every CAU of the training ranges (units.cut_units), one unit per tag (its first occurrence).
2. Examples: every CAU boundary with 120 frames of past before it: (past, the music around that beat in beat time,
   its bar position, the genre) -> the tag that came next. One right answer per boundary.
3. Chooser: a Predictor with one mode per unit (model.Predictor.choice_logits): the past and the music through its
   streams, TransitBank's prior (the shipped tb.onnx, frozen, with the genre's bank) as extra tokens, and the price
   of blending from the past's last pose into each unit's entry.
4. Training: cross-entropy over the allowed units (the genre's, starting at that bar position); the past stretched
   by up to 10% in time (the music is in beat time already); the checkpoint with the lowest validation loss (a
   share of the training songs' boundaries) is kept.
5. Scores (written to <out>/scores.json): top-1 and perplexity on validation, and the music's share of the choice:
   at fixed pasts of the held-out songs, the total-variation distance between the choice under the song's music and
   under another held-out song's music at a boundary of the same bar position.
"""

import argparse
import json
import time
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import torch
import torch.nn.functional as F

from nonstop.beat.dance import Grid, allowed_units, bar_echo, beat_music, echo_profiles, genre_bpm, music_repeat
from nonstop.beat.units import (
    METER,
    Unit,
    align_phases,
    boundary_offsets,
    cau_frames,
    cut_units,
    load_annotations,
    speed_pulse,
    unit_speed,
)
from nonstop.data import windows
from nonstop.model.networks import Chooser, Config, Predictor
from nonstop.spec import DIM, FEAT, FPS, FUTURE, MUSIC, MUSIC_DIM, PAST, ROT

CHOOSER = {
    "d": 96,
    "heads": 4,
    "ff": 192,
    "motion_layers": 1,
    "audio_layers": 1,
    "cross_layers": 1,
    "motion_stride": 4,
    "music_stride": 8,
    "prior": 4,
    "noise": 1,
    "blend": 8.0,
    "trans_blend": 16.0,
}


def dance_grid(ann: dict, offset: int) -> Grid:
    """annotation + the feature frame of motion frame 0 -> the dance's annotated grid in feature frames (the first
    beat a downbeat)."""
    return Grid(
        offset + cau_frames(ann)[:1] + np.arange(sum(ann["beats"]) + 1) * ann["period_s"] * FPS, ann["meter"], 0
    )


def build(data_dir, shared) -> tuple[list[Unit], list[dict], dict, dict]:
    """-> (library: one unit per tag of the training ranges, boundary examples of every annotated paired Seq,
    {file name: (full motion, 35 features, feature offset, split, genre)}, the boundary check's report). Boundaries
    are the annotated ones moved onto the motion (units.boundary_offsets, fitted on the training files)."""
    ann = load_annotations(shared)
    seqs = windows.load_dataset(data_dir)
    files, ranges = {}, {}
    for s in seqs:
        name, start = windows.range_of(s.name)
        if name not in ann or s.feat is None:
            continue
        if name not in files:
            full, _ = windows.load_motion(Path(data_dir) / "motion" / f"{name}.npz")
            files[name] = (full, s.feat[:, :FEAT], s.offset - start, s.split, s.genre)
        ranges.setdefault(name, []).append((start, start + len(s.motion)))
    disagree = {n: r for n in files if (r := tempo_disagrees(Path(data_dir), n, ann[n]))}
    train_files = {n: f[0] for n, f in files.items() if f[3] == "train"}
    offsets, report = boundary_offsets(train_files, ann)
    library, seen = [], set()
    for name in sorted(files, key=lambda n: (n in disagree, n)):  # a tag's unit from a dance whose grid fits its song
        full, _, _, split, _ = files[name]
        if split != "train":
            continue
        for u in cut_units(full, ann[name], name, ranges[name], offset=offsets[name]):
            if u.tag not in seen:
                seen.add(u.tag)
                library.append(u)
    library.sort(key=lambda u: (u.genre, u.tag))
    library, report["phase"] = align_phases(library, {n: f[0] for n, f in files.items()})
    tag_index = {u.tag: i for i, u in enumerate(library)}
    examples = []
    for name in sorted(n for n in files if n not in disagree):  # the music in beat time needs a grid that fits it
        full, feat, off, split, genre = files[name]
        a = ann[name]
        cut, B = cau_frames(a), np.concatenate([[0], np.cumsum(a["beats"])])
        if name in offsets:
            cut = cut + offsets[name](cut)
        grid = dance_grid(a, off)
        for i, tag in enumerate(a["tags"]):
            f = int(round(cut[i]))
            inside = any(s + PAST <= f and f + FUTURE < e for s, e in ranges[name])
            if not inside:
                continue
            examples.append(
                {
                    "name": name,
                    "split": split,
                    "genre": a["genre"],
                    "frame": f,
                    "beat": int(B[i]),
                    "bar": int(B[i] % a["meter"]),
                    "target": tag_index.get(tag, -1),
                    "grid": grid,
                }
            )
    report["annotation_tempo_disagrees"] = disagree
    return library, examples, files, report


def tempo_disagrees(data_dir: Path, name: str, ann: dict, tol: float = 0.06) -> dict | None:
    """-> {annotated, tracked} BPM where the song has a clear beat (its .grid.json from npm run features) and the
    annotation's beat period matches it at no level (x 1/2, 2/3, 1, 3/2, 2) within `tol`: the annotated grid does
    not fit the music, so its boundaries teach no choice (the music in beat time would be misplaced) and its units
    are used only for tags no other dance has; None otherwise."""
    path = data_dir / "features" / f"{name}.grid.json"
    if not path.exists():
        return None
    g = json.loads(path.read_text())
    if not g.get("steady", False):
        return None
    annotated = 60.0 / ann["period_s"]
    if any(abs(annotated * k / g["bpm"] - 1) <= tol for k in (0.5, 2 / 3, 1.0, 1.5, 2.0)):
        return None
    return {"annotated": round(annotated, 2), "tracked": round(float(g["bpm"]), 2)}


def speed_profile(u: Unit, beats: int = 12) -> np.ndarray:
    """unit -> (beats,) its mean joint speed in each of its first `beats` beats (FK world joints), zero-mean and
    unit-norm over the beats it has, 0 past them (model.Chooser's profiles)."""
    sp = unit_speed(u)
    beat = np.floor(np.arange(len(sp)) / u.period).astype(int)
    n = min(u.beats, beats)
    prof = np.array([sp[beat == k].mean() if (beat == k).any() else 0.0 for k in range(n)])
    prof = prof - prof.mean()
    prof = prof / max(np.linalg.norm(prof), 1e-9)
    return np.concatenate([prof, np.zeros(beats - n)]).astype(np.float32)


def bar_pulse(library: list[Unit]) -> np.ndarray:
    """units -> (U,) how strongly each unit's mean joint speed repeats with its genre's bar (|units.speed_pulse| at
    one cycle per bar), standardised over the genre's units (model.Chooser's `pulse`)."""
    z = np.array([abs(speed_pulse(u, METER.get(u.genre, 4))) for u in library])
    out = np.zeros(len(library))
    for g in {u.genre for u in library}:
        k = np.array([u.genre == g for u in library])
        out[k] = (z[k] - z[k].mean()) / max(z[k].std(), 1e-9)
    return out.astype(np.float32)


def make_chooser(
    library: list[Unit],
    stats: dict,
    rhythm: float = 0.0,
    energy: float = 0.0,
    temperature: float = 1.0,
    pulse: float = 0.0,
) -> Chooser:
    """units -> an untrained chooser: Predictor(modes = len(units), with the prior) whose anchors are the units'
    first FUTURE frames and starts their entry pose and velocity, normalisation from `stats`, and the units' speed
    profiles for the rhythm match (weight `rhythm`)."""
    c = Config(**{**CHOOSER, "modes": len(library)})
    p = Predictor(c, use_prior=True)
    anchors = np.stack([u.frames[1 : 1 + FUTURE] for u in library])
    starts = np.stack([np.concatenate([u.frames[0, :ROT], u.frames[1, :ROT] - u.frames[0, :ROT]]) for u in library])
    p.anchors.copy_(torch.as_tensor(anchors))
    p.starts.copy_(torch.as_tensor(starts))
    p.mstats.set(*stats["motion"])
    p.vstats.set(np.zeros_like(stats["vel"]), stats["vel"])
    p.fstats.set(*stats["music"])
    lively = np.array([unit_speed(u).mean() * u.period for u in library])  # m per beat: lively at any tempo
    lively = (lively - lively.mean()) / max(lively.std(), 1e-9)
    ch = Chooser(p, np.stack([speed_profile(u) for u in library]), lively, rhythm, energy, temperature)
    ch.pulse.copy_(torch.as_tensor(bar_pulse(library)))
    ch.pulse_weight.fill_(float(pulse))
    return ch


def beat_files(man: dict) -> tuple[str, str, dict]:
    """manifest -> (rb, tb, {genre: bank file}) of the beat-time dance: its own where "beat_time" names them."""
    bt = man.get("beat_time") or {}
    banks = {g: e["banks"] for g, e in man["genres"].items()}
    return bt.get("rb", man["rb"]), bt.get("tb", man["tb"]), {**banks, **bt.get("banks", {})}


class TB:
    """The shipped TransitBank of the beat-time dance (beat_files) with each genre's keys and values:
    past (B,120,219) -> prior (B, prior_tokens, prior_d)."""

    def __init__(self, models: Path):
        import onnxruntime as ort

        self.models = Path(models)
        man = json.loads((self.models / "manifest.json").read_text())
        self.shape = (3, man["bank"]["codes"], man["bank"]["latent_width"])  # bank ++ keys ++ values
        _, tb, self.files = beat_files(man)
        opts = ort.SessionOptions()
        opts.intra_op_num_threads = 1
        self.sess = ort.InferenceSession(str(self.models / tb), opts)
        self.banks = {}

    def bank(self, genre: str):
        g = genre if genre in self.files else "all"
        if g not in self.banks:
            b = np.fromfile(self.models / self.files[g], dtype="<f4").reshape(self.shape)
            self.banks[g] = (b[1].copy(), b[2].copy())
        return self.banks[g]

    def __call__(self, past: np.ndarray, genre: str) -> np.ndarray:
        k, v = self.bank(genre)
        return self.sess.run(["prior"], {"past": past.astype(np.float32), "keys": k, "values": v})[0]


def sample(ex: dict, files: dict, rng: np.random.Generator | None, feat_override=None, grid_override=None):
    """example -> (past (120,219) recentred, beat-time music (240,MUSIC_DIM)); with rng the past is stretched in time
    by up to 10% (ending at the boundary)."""
    full, feat, _, _, _ = files[ex["name"]]
    f = ex["frame"]
    step = float(rng.uniform(0.9, 1.1)) if rng is not None else 1.0
    start = f - step * PAST
    past = windows.resample(full, start, step, PAST) if start >= 0 else full[f - PAST : f]
    music = beat_music(
        feat if feat_override is None else feat_override,
        ex["grid"] if grid_override is None else grid_override,
        ex["beat"],
    )
    return windows.recentre(past.astype(np.float32)), music


def masks(library, exs) -> np.ndarray:
    """-> (B,U) bool: the units allowed at each example's boundary, its own target always among them."""
    m = np.stack([allowed_units(library, e["genre"], e["bar"]) for e in exs])
    for i, e in enumerate(exs):
        if e.get("target", -1) >= 0:
            m[i, e["target"]] = True
    return m


def batch(exs, files, library, tb: TB, rng):
    past, music = zip(*[sample(e, files, rng) for e in exs])
    past = np.stack(past)
    prior = np.concatenate([tb(past[i : i + 1], e["genre"]) for i, e in enumerate(exs)])
    return (
        torch.as_tensor(past),
        torch.as_tensor(np.stack(music)),
        torch.as_tensor(prior),
        torch.as_tensor(masks(library, exs)),
        torch.as_tensor([e["target"] for e in exs]),
    )


def masked_logits(chooser, past, music, prior, mask):
    return chooser(past, music, prior).masked_fill(~mask, -1e9)


def smoothed_ce(logits, target, mask, eps: float):
    """cross-entropy with label smoothing over the allowed units only: (1 - eps) on the unit that came next, eps
    spread evenly over the allowed ones (the masked ones stay at 0)."""
    logp = torch.log_softmax(logits, -1)
    nll = -logp.gather(1, target[:, None])[:, 0]
    spread = -(logp * mask).sum(-1) / mask.sum(-1)
    return ((1 - eps) * nll + eps * spread).mean()


def music_share(
    pred, library, examples, files, tb, max_pairs: int = 200, rng=None, pool=None, echo: float = 0.0
) -> dict:
    """The music's share of the choice: at fixed pasts of held-out boundaries, the total-variation distance between
    the choice under the song's own music and under another held-out song's music at a boundary of the same bar
    position (the same genre's units allowed; with `echo`, the bar echo of the captured bar before the boundary, the
    same under both, times how much each music repeats its bar there). -> {share, pairs, own_entropy}."""
    rng = rng or np.random.default_rng(0)
    held = pool if pool is not None else [e for e in examples if e["split"] == "test"]
    profiles = echo_profiles(library) if echo else None
    tvs, ents = [], []
    if len(held) < 2:
        return {"share": None, "pairs": 0}
    for e in [held[i] for i in rng.permutation(len(held))[:max_pairs]]:
        others = [o for o in held if o["name"] != e["name"] and o["bar"] == e["bar"]]
        if not others:
            continue
        o = others[int(rng.integers(len(others)))]
        past, own = sample(e, files, None)
        _, other = sample(o, files, None)
        prior = torch.as_tensor(tb(past[None], e["genre"]))
        mask = torch.as_tensor(masks(library, [e]))
        with torch.no_grad():
            lg = masked_logits(
                pred,
                torch.as_tensor(past[None]).repeat(2, 1, 1),
                torch.as_tensor(np.stack([own, other])),
                prior.repeat(2, 1, 1),
                mask.repeat(2, 1),
            )
        if echo:  # the same captured bar under both, weighed by how much each music repeats its bar there
            rep = torch.as_tensor([music_repeat(m, e["grid"].meter) for m in (own, other)], dtype=torch.float64)
            lg = lg.double() + echo * rep[:, None] * torch.as_tensor(boundary_echo(e, files, profiles))[None]
        p = torch.softmax(lg.double(), -1).numpy()
        tvs.append(0.5 * np.abs(p[0] - p[1]).sum())
        ents.append(float(-(p[0] * np.log(np.maximum(p[0], 1e-12))).sum()))
    return {"share": float(np.mean(tvs)), "pairs": len(tvs), "own_perplexity": float(np.exp(np.mean(ents)))}


def boundary_echo(ex: dict, files: dict, profiles: list) -> np.ndarray:
    """boundary example -> (U,) the bar echo of the captured bar before it (its annotated bar's length, ending at the
    boundary frame) against every unit's echo profile (beat_dance.bar_echo)."""
    full = files[ex["name"]][0]
    g, b = ex["grid"], ex["beat"]
    length = float(np.diff(g.frame(np.array([b - g.meter, b], np.float64)))[0])
    return bar_echo(full, ex["frame"] - length, float(ex["frame"]), g.meter, profiles)


def train(args) -> dict:
    torch.manual_seed(0)
    torch.set_num_threads(args.threads)
    rng = np.random.default_rng(0)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    log = open(out / "log.txt", "w")

    def say(msg):
        print(msg, flush=True)
        log.write(msg + "\n")
        log.flush()

    library, examples, files, boundary = build(args.data, args.shared)
    say(f"boundaries checked against the motion: {json.dumps(boundary)}")
    train_ex = [e for e in examples if e["split"] == "train" and e["target"] >= 0]
    val_songs = set(validation_songs(examples)) if args.val else set()
    val = [e for e in train_ex if e["name"] in val_songs]
    fit = [e for e in train_ex if e["name"] not in val_songs]
    say(
        f"library {len(library)} units ({', '.join(f'{g} {sum(u.genre == g for u in library)}' for g in sorted({u.genre for u in library}))}); "
        f"boundaries: fit {len(fit)}, validation {len(val)} ({len(val_songs)} songs), held-out {sum(e['split'] == 'test' for e in examples)}"
    )
    man = json.loads((Path(args.models) / "manifest.json").read_text())
    stats = {
        "motion": (np.array(man["motion_norm"]["mean"], np.float32), np.array(man["motion_norm"]["std"], np.float32)),
        "vel": np.maximum(np.concatenate([np.diff(f[0], axis=0) for f in files.values()]).std(0), 1e-3),
        "music": (
            np.array(man["feature_norm"]["mean"], np.float32)[:MUSIC_DIM],
            np.array(man["feature_norm"]["std"], np.float32)[:MUSIC_DIM],
        ),
    }
    pred = make_chooser(library, stats)
    tb = TB(Path(args.models))
    opt = torch.optim.AdamW(pred.parameters(), lr=args.lr, weight_decay=0.05)
    vb = batch(val, files, library, tb, None) if val else None
    best, t0 = (float("inf"), -1), time.time()
    for step in range(1, args.steps + 1):
        pred.train()
        exs = [fit[i] for i in rng.integers(0, len(fit), args.batch)]
        past, music, prior, mask, target = batch(exs, files, library, tb, rng)
        loss = smoothed_ce(masked_logits(pred, past, music, prior, mask), target, mask, args.smooth)
        opt.zero_grad()
        loss.backward()
        opt.step()
        if step % args.log_every == 0 or step == args.steps:
            pred.eval()
            row = {"step": step, "loss": float(loss.detach()), "s": round(time.time() - t0, 1)}
            if vb is not None:
                with torch.no_grad():
                    lg = masked_logits(pred, *vb[:4])
                    row["val_loss"] = float(F.cross_entropy(lg, vb[4]))
                    row["val_top1"] = float((lg.argmax(-1) == vb[4]).float().mean())
                # the music's share of the choice at this checkpoint (held-out songs): the learned part alone, and
                # with the default rules (rhythm 4, energy 2)
                row["share_learned"] = music_share(pred, library, examples, files, tb, max_pairs=60)["share"]
                pred.rhythm.fill_(4.0)
                pred.energy.fill_(2.0)
                row["share_rules"] = music_share(pred, library, examples, files, tb, max_pairs=60)["share"]
                pred.rhythm.fill_(0.0)
                pred.energy.fill_(0.0)
                if row["val_loss"] < best[0]:
                    best = (row["val_loss"], step)
                    torch.save(pred.state_dict(), out / "chooser.pt")
            else:
                torch.save(pred.state_dict(), out / "chooser.pt")
            say(json.dumps(row))
    pred.load_state_dict(torch.load(out / "chooser.pt"))
    pred.eval()
    # the music's weight in the choice: every (temperature, rhythm, energy) is scored on the validation songs (the
    # music's share of the choice there, and the log-likelihood of the unit that came next); the shipped one is the
    # most likely of those whose share reaches args.share; the held-out songs' share is reported for it
    table = []
    for T in (1.0, 2.0, 4.0):
        for r in (0.0, 2.0, 4.0, 8.0):
            for e in (0.0, 1.0, 2.0, 4.0):
                pred.temperature.fill_(T)
                pred.rhythm.fill_(r)
                pred.energy.fill_(e)
                row = {"temperature": T, "rhythm": r, "energy": e}
                row["val_share"] = music_share(pred, library, examples, files, tb, pool=val)["share"]
                with torch.no_grad():
                    lg = masked_logits(pred, *vb[:4])
                row["val_nll"] = float(F.cross_entropy(lg, vb[4]))
                row["val_top5"] = float((lg.topk(5, -1).indices == vb[4][:, None]).any(-1).float().mean())
                table.append(row)
                say(json.dumps(row))
    ok = [r for r in table if r["val_share"] is not None and r["val_share"] >= args.share] or table
    pick = min(ok, key=lambda r: r["val_nll"])
    pred.temperature.fill_(pick["temperature"])
    pred.rhythm.fill_(pick["rhythm"])
    pred.energy.fill_(pick["energy"])
    held = music_share(pred, library, examples, files, tb)
    learned_only = {"temperature": pick["temperature"], "rhythm": 0.0, "energy": 0.0}
    pred.rhythm.fill_(0.0)
    pred.energy.fill_(0.0)
    held_learned = music_share(pred, library, examples, files, tb)
    pred.rhythm.fill_(pick["rhythm"])
    pred.energy.fill_(pick["energy"])
    torch.save(pred.state_dict(), out / "chooser.pt")
    say(
        f"chosen {json.dumps(pick)}; held-out music share {json.dumps(held)}; without the rules {json.dumps(held_learned)}"
    )
    scores = {
        "boundaries": boundary,
        "best_step": best[1],
        "val_loss": best[0],
        "weights": pick,
        "held_out_music_share": held,
        "held_out_music_share_learned_only": {**learned_only, **held_learned},
        "table": table,
        "library": len(library),
        "fit": len(fit),
        "val": len(val),
    }
    (out / "scores.json").write_text(json.dumps(scores, indent=1))
    torch.save({"library": library, "config": pred.pred.c.to_dict(), "weights": pick}, out / "library.pt")
    say(json.dumps(scores))
    return scores


def run_chooser(run: Path, library: list[Unit], pulse: float = 0.0) -> Chooser:
    """a beat_train run + its units -> its trained chooser (chooser.pt: the network, normalisation, temperature,
    rhythm and energy) in eval mode, with the bar-pulse weight `pulse` (not in the state dict)."""
    stats = {  # placeholders: chooser.pt holds the normalisation
        "motion": (np.zeros(DIM, np.float32), np.ones(DIM, np.float32)),
        "vel": np.ones(DIM, np.float32),
        "music": (np.zeros(MUSIC_DIM, np.float32), np.ones(MUSIC_DIM, np.float32)),
    }
    ch = make_chooser(library, stats, pulse=pulse)
    ch.load_state_dict(torch.load(Path(run) / "chooser.pt"))
    return ch.eval()


def validation_songs(examples: list[dict]) -> list[str]:
    """boundary examples -> the training songs held out of the chooser's fit: every fifth or so, at most 5, and one
    of every genre with at least 3 songs there (its middle one, in place of the last pick of the genre picked most),
    so that each genre's weights can be chosen on a song of that genre."""
    songs = sorted({e["name"] for e in examples if e["split"] == "train" and e["target"] >= 0})
    genre = {e["name"]: e["genre"] for e in examples}
    picks = songs[:: max(2, len(songs) // 5)][:5]
    for g in sorted({genre[n] for n in songs}):
        own = [n for n in songs if genre[n] == g]
        if len(own) >= 3 and not any(genre[n] == g for n in picks):
            most = max({genre[n] for n in picks}, key=lambda x: sum(genre[n] == x for n in picks))
            picks.remove(next(n for n in reversed(picks) if genre[n] == most))
            picks.append(own[len(own) // 2])
    return sorted(picks)


def torch_logits(ch, tb, past, music, genre: str) -> np.ndarray:
    """a chooser in eval mode, TransitBank (TB), past (120,219) recentred, music (240,MUSIC_DIM), genre -> its logits
    (U,) with the genre's prior, as chooser.onnx gives them."""
    prior = torch.as_tensor(tb(past[None], genre))
    with torch.no_grad():
        return ch(torch.as_tensor(past[None]), torch.as_tensor(music[None]), prior)[0].numpy()


def validation_dance(ch, tb, library, files, data, models, man, name, take, frames=None, echo=0.0):
    """the run's chooser dances a song of the data (its tracked grid and features, the genre's seed, no RefineBank:
    beat_dance.plan_dance) -> (its first `frames` world frames (None: the whole song), its grid)."""
    from nonstop.beat.dance import plan_dance
    from nonstop.eval.share import load_grid
    from nonstop.noise import take_noise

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


def tuning(args) -> SimpleNamespace:
    """args (--out run, --models, --data, --shared) -> what a weight's tuning reads: the run, its library (checked
    against the data's), examples, files, the manifest, the run's chooser (bar-pulse weight 0), TransitBank and the
    validation songs with their boundaries."""
    run, models, data = Path(args.out), Path(args.models), Path(args.data)
    library, examples, files, _ = build(args.data, args.shared)
    lib = torch.load(run / "library.pt", weights_only=False)
    assert [u.tag for u in lib["library"]] == [u.tag for u in library], "the run's library is not this data's"
    val_names = validation_songs(examples)
    return SimpleNamespace(
        run=run,
        models=models,
        data=data,
        lib=lib,
        library=lib["library"],
        examples=examples,
        files=files,
        man=json.loads((models / "manifest.json").read_text()),
        ch=run_chooser(run, lib["library"]),
        tb=TB(models),
        val_names=val_names,
        val=[e for e in examples if e["name"] in val_names and e["target"] >= 0],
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
    """a tuning + an echo weight -> the run's chooser behind eval_beat.BeatChooser's interface (called (past, music,
    genre) -> logits; probs; units, genre_bpm, echo, profiles), so that a tuning reads the music's share as EVAL.md
    does through the shipped graphs."""

    def __init__(self, t: SimpleNamespace, echo: float):
        self.t, self.units, self.echo = t, t.library, float(echo)
        self.genre_bpm = {g: genre_bpm(t.library, g) for g in {u.genre for u in t.library} | {"all"}}
        self.profiles = echo_profiles(t.library) if echo else None
        # the loop's draw temperature (the manifest's, as BeatChooser reads it); the weights' "temperature" is the
        # chooser's own, inside its logits already
        self.temperature = float((t.man.get("beat_time") or {}).get("temperature", 1.0))

    def __call__(self, past, music, genre: str) -> np.ndarray:
        return torch_logits(self.t.ch, self.t.tb, past, music, genre)

    def probs(self, logits, genre: str, bar: int) -> np.ndarray:
        from nonstop.eval.share import choice_probs

        return choice_probs(self.units, logits, genre, bar, self.temperature)


def tune_pulse(args, weights=(0.0, 0.5, 1.0, 2.0), seconds: float = 60.0) -> dict:
    """The bar-pulse prior's weight, chosen on the validation songs: for each weight the chooser of the run in
    args.out dances each validation song's first `seconds` (its tracked grid and features, the genre's seed, no
    RefineBank: beat_dance.plan_dance) as takes 0 and 7; scored by the periodicity strength of its speed signal over
    the truth's on the same song (quality.speed_period; capped at 1), and the agreement of the two takes. The shipped
    weight is the one with the highest mean capped strength ratio whose validation music share stays at least
    args.share; it is written into the run's weights (library.pt, scores.json "pulse")."""
    from nonstop.eval import quality
    from nonstop.eval.score import split_motion
    from nonstop.fk import fk

    t = tuning(args)
    models, data, library, examples, files, man = t.models, t.data, t.library, t.examples, t.files, t.man
    ch, tb = t.ch, t.tb
    val_names, val = t.val_names, t.val
    frames = int(seconds * FPS)

    def speed(x):
        return quality.speed_signal(fk(*split_motion(x)))

    def dance(name, take):
        return validation_dance(ch, tb, library, files, data, models, man, name, take, frames)[0]

    truth = {n: quality.speed_period(speed(files[n][0]))[1] for n in val_names}
    table = []
    for w in weights:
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
    ok = [r for r in table if r["val_share"] is not None and r["val_share"] >= args.share] or table[:1]
    pick = max(ok, key=lambda r: r["val_strength_ratio"])
    return keep_choice(t, "pulse", {"songs": val_names, "seconds": seconds, "table": table, "chosen": pick["pulse"]})


def tune_echo(args, weights=(0.0, 4.0, 8.0, 16.0, 32.0, 64.0), second_s: float = 45.0) -> dict:
    """The bar echo's weight, chosen on the validation songs: for each weight the chooser of the run in args.out (with
    its bar-pulse weight) dances each validation song whole as take 0 and its first `second_s` as take 7
    (validation_dance: no RefineBank); scored by the autocorrelation of the speed signal at the song's bar (meter x
    its tracked grid's median beat; quality.autocorrelation), mean over songs and the two takes; the takes'
    agreement is shown beside it. The shipped weight is the one with the
    highest mean bar autocorrelation whose validation music share (with the echo) stays at least args.share, both at
    the annotated boundaries (music_share) and at beats every 4 s as EVAL.md reads it (eval_beat.share_at_beats); it
    is written into the run's weights (library.pt, scores.json "echo")."""
    from nonstop.eval import quality
    from nonstop.eval.score import split_motion
    from nonstop.eval.share import load_grid, share_at_beats
    from nonstop.fk import fk

    t = tuning(args)
    models, data, library, examples, files, man = t.models, t.data, t.library, t.examples, t.files, t.man
    ch, tb = t.ch, t.tb
    val_names, val = t.val_names, t.val
    ch.pulse_weight.fill_(float(t.lib["weights"].get("pulse", 0.0)))

    def at_bar(x, grid):
        s = quality.speed_signal(fk(*split_motion(x)))
        lag = int(round(grid.meter * float(np.median(np.diff(grid.beats)))))
        return s, float(quality.autocorrelation(s, lag)[lag])

    truth = {n: at_bar(files[n][0], load_grid(data / "features" / f"{n}.grid.json"))[1] for n in val_names}
    # the validation songs' captured dance, for the music's share at their beats as EVAL.md reads it on the held-out
    # songs (eval_beat.share_at_beats: pasts every 4 s, not only at annotated boundaries)
    val_seqs = [
        s for s in windows.load_dataset(data, min_frames=60) if s.feat is not None and s.name.split("@")[0] in val_names
    ]
    table = []
    for w in weights:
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
    ok = [r for r in table if all(r[k] is not None and r[k] >= args.share for k in shares)] or table[:1]
    pick = max(ok, key=lambda r: r["val_bar_autocorrelation"])
    record = {
        "songs": val_names,
        "second_s": second_s,
        "truth_bar_autocorrelation": {n: round(v, 3) for n, v in truth.items()},
        "table": table,
        "chosen": pick["echo"],
    }
    return keep_choice(t, "echo", record)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--data", default="../data")
    ap.add_argument("--shared", default="../../shared/data")
    ap.add_argument("--models", default="../models")
    ap.add_argument("--out", default="runs/beat")
    ap.add_argument("--steps", type=int, default=2000)
    ap.add_argument("--batch", type=int, default=32)
    ap.add_argument("--lr", type=float, default=5e-4)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--log-every", type=int, default=100)
    ap.add_argument("--no-val", dest="val", action="store_false")
    ap.add_argument("--smooth", type=float, default=0.2, help="label smoothing of the choice's cross-entropy")
    ap.add_argument("--share", type=float, default=0.55, help="the music's share of the choice to reach (validation)")
    ap.add_argument("--export", action="store_true", help="export the run in --out into --models (no training)")
    ap.add_argument("--version", default=None, help="with --export: the manifest's version")
    ap.add_argument("--machine", default="the project's shared 2-core CPU box, Debian 12, no GPU")
    ap.add_argument("--banks", help="export a training run's banks, RB and TB (its stages 1-2) into --models/beat")
    ap.add_argument("--tune-pulse", action="store_true", help="choose the run's bar-pulse weight on validation songs")
    ap.add_argument("--tune-echo", action="store_true", help="choose the run's bar-echo weight on validation songs")
    args = ap.parse_args(argv)
    if args.tune_pulse:
        print(json.dumps(tune_pulse(args)))
    elif args.tune_echo:
        print(json.dumps(tune_echo(args)))
    elif args.banks:
        print(json.dumps(export_banks(Path(args.banks), Path(args.models))))
    elif args.export:
        print(json.dumps(export_beat(Path(args.out), Path(args.models), version=args.version)))
        print(write_report(Path(args.out), Path(args.models), args.machine))
    else:
        train(args)


# ---------------------------------------------------------------------------------------------------------------
# export: models/chooser.onnx, models/units.bin, models/units.json, the manifest's "beat_time"


def export_beat(run: Path, models: Path, temperature: float = 1.0, version: str | None = None) -> dict:
    """a beat_train run -> the shipped beat-time files in `models` and the manifest's "beat_time" entry:
    chooser.onnx (motion [B,120,219], music [B,240,MUSIC_DIM], prior [B,prior_tokens,prior_d] -> logits [B,U]),
    units.bin (every unit's frames in the order of the table, stored as beat_time.units_dtype says: ship.write_units)
    and the table in the manifest (one row per unit: tag, genre, beats, bar, period, offset and frames into
    units.bin)."""
    from nonstop.beat.units import pack
    from nonstop.ship.export import export_graph
    from nonstop.ship.store import write_units

    lib = torch.load(run / "library.pt", weights_only=False)
    library, weights = lib["library"], lib["weights"]
    man_path = models / "manifest.json"
    man = json.loads(man_path.read_text())
    ch = run_chooser(run, library, pulse=weights.get("pulse", 0.0))
    P, Dp = man["dims"]["prior_tokens"], man["dims"]["prior_d"]
    ex = {
        "motion": torch.zeros(2, PAST, DIM),
        "music": torch.zeros(2, MUSIC, MUSIC_DIM),
        "prior": torch.zeros(2, P, Dp),
    }
    export_graph(ch, ["motion", "music", "prior"], "logits", ex, models / "chooser.onnx")
    frames, table = pack(library)
    units_dtype = write_units(models / "units.bin", frames)
    bpm = {g: round(genre_bpm(library, g), 3) for g in [*sorted({u.genre for u in library}), "all"]}
    man["beat_time"] = {
        **{k: v for k, v in man.get("beat_time", {}).items() if k in ("rb", "tb", "banks", "banks_data_hash")},
        "chooser": "chooser.onnx",
        "units": "units.bin",
        "units_dtype": units_dtype,
        "table": [[u["tag"], u["genre"], u["beats"], u["bar"], u["period"], u["offset"], u["frames"]] for u in table],
        "table_columns": ["tag", "genre", "beats", "bar", "period", "offset", "frames"],
        "count": len(library),
        "temperature": temperature,
        "echo": float(weights.get("echo", 0.0)),
        "weights": weights,
        "genre_bpm": bpm,
        "meter": {g: METER[g] for g in bpm if g in METER},
    }
    if version:
        man["version"] = version
    man["created"] = time.strftime("%Y-%m-%dT%H:%M:%S")
    man_path.write_text(json.dumps(man, indent=1) + "\n")
    from nonstop.ship.store import drop_beat_time_predictor, weights_to_half

    drop_beat_time_predictor(models)  # the app variant now dances in beat time: its frame-time predictor is dead
    weights_to_half(models)  # the chooser's weights as float16, its arithmetic float32
    return json.loads(man_path.read_text())["beat_time"]


def export_banks(run: Path, models: Path, sub: str = "beat") -> dict:
    """a training run's stage 1-2 (runs/<x>/ckpt.pt: the banks, RefineBank, TransitBank) -> models/<sub>/rb.onnx,
    tb.onnx and banks/<genre>.bin, named in the manifest's "beat_time" (the beat-time dance's own banks, trained on
    the split's training list; the other variants keep theirs)."""
    from nonstop.model.networks import RefineBank, TransitBank
    from nonstop.ship.export import check_finite, example_inputs, export_graph
    from nonstop.train.checkpoint import load_checkpoint

    ck = load_checkpoint(Path(run) / "ckpt.pt")
    for need in ("s1_vq", "s1_tb", "s2"):
        if need not in ck["done"]:
            raise ValueError(f"{run}: stage {need} is not done ({ck['done']})")
    c = Config.from_dict(ck["cfg"].get("model", {}))
    rb, tb = RefineBank(c), TransitBank(c)
    rb.load_state_dict(ck["rb"])
    tb.load_state_dict(ck["tb"])
    rb.eval()
    tb.eval()
    out = Path(models) / sub
    (out / "banks").mkdir(parents=True, exist_ok=True)
    ex = example_inputs(c)
    export_graph(rb, ["motion", "bank"], "refined", ex, out / "rb.onnx")
    export_graph(tb, ["past", "keys", "values"], "prior", ex, out / "tb.onnx")
    banks = {}
    for g, name in enumerate(list(ck["genres"]) + ["all"]):
        blob = np.concatenate([ck[k][g].detach().cpu().float().numpy() for k in ("banks", "keys", "values")])
        check_finite(f"{sub}/banks/{name}.bin", blob)
        blob.astype("<f4").tofile(out / "banks" / f"{name}.bin")
        banks[name] = f"{sub}/banks/{name}.bin"
    man_path = Path(models) / "manifest.json"
    man = json.loads(man_path.read_text())
    bt = man.setdefault("beat_time", {})
    bt.update(
        {
            "rb": f"{sub}/rb.onnx",
            "tb": f"{sub}/tb.onnx",
            "banks": banks,
            "banks_data_hash": windows.data_hash(ck["data_dir"]),
        }
    )
    man_path.write_text(json.dumps(man, indent=1) + "\n")
    return {"rb": bt["rb"], "tb": bt["tb"], "banks": sorted(banks)}


def write_report(run: Path, models: Path, machine: str) -> Path:
    """a beat_train run (scores.json, log.txt) + the exported manifest -> models/BEAT_TIME.md, written whole."""
    sc = json.loads((Path(run) / "scores.json").read_text())
    man = json.loads((Path(models) / "manifest.json").read_text())
    bt = man["beat_time"]
    rows = [json.loads(x) for x in (Path(run) / "log.txt").read_text().splitlines() if x.startswith('{"step"')]
    genres = {}
    for t in bt["table"]:
        genres.setdefault(t[1], []).append(t)
    b = sc["boundaries"]
    w = sc["weights"]
    L = [
        "# Beat time: the units, the chooser and the music's share of the choice",
        "",
        f"Written whole by `python -m nonstop.beat.chooser --export --out {run}` from the run's `scores.json` and "
        f"`log.txt` (trained on {machine}). Nothing here is typed by hand.",
        "",
        "## Units",
        f"- {len(bt['table'])} units, one per choreographic action unit (CAU) of the training ranges "
        f"(train/split.json): " + ", ".join(f"{g} {len(v)}" for g, v in sorted(genres.items())) + ".",
        "- Tempo of each genre's units (median, BPM): "
        + ", ".join(f"{g} {v:.1f}" for g, v in sorted(bt["genre_bpm"].items()))
        + ".",
        f"- Boundaries checked against the motion (units.boundary_offsets): {b['pairs']} occurrences of a tag matched "
        f"to its first occurrence (median {b['median_match_cm']:.2f} cm at the best shift, median shift "
        f"{b['median_shift_frames']:.0f} frames, residual of the fitted drift {b['median_residual_frames']:.2f} frames).",
        "- Dances whose annotated beat period fits the song's tracked tempo at no level (their boundaries teach no "
        "choice; their units only for tags no other dance has): "
        + ", ".join(
            f"{n} (annotated {v['annotated']}, tracked {v['tracked']} BPM)"
            for n, v in sorted(b.get("annotation_tempo_disagrees", {}).items())
        )
        + ".",
        "",
        "| genre | beat pulse consistency before | after | bar pulse consistency before | after | units at bar 2 |",
        "|---|---|---|---|---|---|",
    ]
    for g, p in sorted(b.get("phase", {}).items()):
        L.append(
            f"| {g} | {p['consistency_before']} | {p['consistency_after']} | {p.get('bar_consistency_before', '-')} "
            f"| {p.get('bar_consistency_after', '-')} | {p.get('bar_2', '-')} |"
        )
    L += [
        "",
        "Consistency: the mean resultant length of the units' speed-pulse phases (1: every unit pulses at the same "
        "place in the beat or bar; 0: anywhere). Each unit is re-cut by under half a beat to its genre's beat phase, "
        "and a 4/4 unit takes bar position 0 or 2 from its own bar pulse (units.align_phases, bar_labels).",
        "",
        "## The chooser",
        f"- Training boundaries: {sc['fit']} (fit), {sc['val']} (validation songs); best validation loss "
        f"{sc['val_loss']:.3f} at step {sc['best_step']}.",
        "- The music's share of the choice at each checkpoint (held-out songs; the learned part alone, and with "
        "rhythm 4, energy 2):",
        "",
        "| step | loss | validation loss | validation top-1 | share, learned | share, with rules |",
        "|---|---|---|---|---|---|",
    ]
    for r in rows:
        L.append(
            f"| {r['step']} | {r['loss']:.3f} | {r.get('val_loss', float('nan')):.3f} | "
            f"{r.get('val_top1', float('nan')):.3f} | {r.get('share_learned', float('nan')):.3f} | "
            f"{r.get('share_rules', float('nan')):.3f} |"
        )
    L += [
        "",
        "The music's weights, scored on the validation songs (share: the music's share of the choice there; nll: of "
        "the unit that came next):",
        "",
        "| temperature | rhythm | energy | validation share | validation nll | validation top-5 |",
        "|---|---|---|---|---|---|",
    ]
    for r in sc["table"]:
        L.append(
            f"| {r['temperature']} | {r['rhythm']} | {r['energy']} | {r['val_share']:.3f} | {r['val_nll']:.3f} | "
            f"{r['val_top5']:.3f} |"
        )
    h, hl = sc["held_out_music_share"], sc["held_out_music_share_learned_only"]
    L += [
        "",
        f"Shipped: temperature {w['temperature']}, rhythm {w['rhythm']}, energy {w['energy']} (the likeliest with a "
        f"validation share of at least the target). On the held-out songs the music's share of the choice is "
        f"**{h['share']:.3f}** over {h['pairs']} fixed pasts (perplexity {h['own_perplexity']:.1f}; without the "
        f"bar-pulse prior below); the learned part alone: {hl['share']:.3f}.",
        "",
    ]
    if "pulse" in sc:
        pu = sc["pulse"]
        L += [
            "## The bar-pulse prior",
            "",
            f"Each unit's bar pulse (how strongly its speed repeats with its genre's bar, standardised over the genre's "
            f"units) is added to its logit times a weight, chosen by `python -m nonstop.beat.chooser --tune-pulse` on "
            f"the validation songs ({', '.join(pu['songs'])}): each danced for its first {pu['seconds']:.0f} s as "
            "takes 0 and 7 (its tracked grid and features, the genre's seed, beat_dance.plan_dance without "
            "RefineBank); strength ratio = the periodicity strength of the dance's speed signal over the truth's on "
            "the same song, capped at 1 (mean); takes = the two takes' speed-signal correlation (mean); share = the "
            "music's share of the choice at the validation boundaries. The shipped weight has the highest strength "
            "ratio with a share of at least the target.",
            "",
            "| weight | strength ratio | takes | share | per song |",
            "|---|---|---|---|---|",
        ]
        for r in pu["table"]:
            per = ", ".join(f"{n} {v}" for n, v in r["per_song"].items())
            L.append(
                f"| {r['pulse']} | {r['val_strength_ratio']:.3f} | {r['val_take_agreement']:.3f} | "
                f"{r['val_share']:.3f} | {per} |"
            )
        L += ["", f"Shipped: bar-pulse weight **{pu['chosen']}**.", ""]
    if "echo" in sc:
        ec = sc["echo"]
        tr = ", ".join(f"{n} {v}" for n, v in ec["truth_bar_autocorrelation"].items())
        L += [
            "## The bar echo",
            "",
            "At each boundary every unit's logit gains a weight times the cosine of its first beats' speed profile "
            "(half-beat bins, zero-mean, unit-norm) with the plan's over the same beats of the bar before the boundary "
            '(beat_dance.bar_echo; spec/motion.json "echo"), times how much the music\'s next bar repeats its last '
            "(beat_dance.music_repeat: the onset envelope's correlation over the bar before and after the boundary, "
            'read above its floor, spec/motion.json "echo".repeat_floor): where the music clearly repeats its bar '
            "a dancer keeps the last bar's rhythm in the next. The "
            "unit drawn last is not drawn again (the dances repeat a CAU at 0.8% of their boundaries). The weight is "
            f"chosen by `python -m nonstop.beat.chooser --tune-echo` on the validation songs ({', '.join(ec['songs'])}): "
            f"each danced whole as take 0 and for its first {ec['second_s']:.0f} s as take 7 (its tracked grid and "
            "features, the genre's seed, the shipped bar-pulse weight, beat_dance.plan_dance without RefineBank); "
            "bar autocorrelation = the autocorrelation of the dance's speed signal at the song's bar (meter x the "
            "median beat of its tracked grid), mean over songs and both takes; takes = the two takes' speed-signal "
            "correlation (mean); share = the music's share of the choice at the validation boundaries, the echo of "
            "the captured bar before each boundary included (weighed by each music's repeat); share at beats = the same "
            "at the captured dance's beats every 4 s, as EVAL.md reads it on the held-out songs "
            "(eval_beat.share_at_beats). The shipped weight has the highest bar autocorrelation "
            f"with both shares at least the target. The truth's own bar autocorrelation there: {tr}.",
            "",
            "| weight | bar autocorrelation | takes | share | share at beats | per song (take 0, take 7) |",
            "|---|---|---|---|---|---|",
        ]
        for r in ec["table"]:
            per = ", ".join(f"{n} {v[0]} / {v[1]}" for n, v in r["per_song"].items())
            beats = r.get("val_share_at_beats")
            L.append(
                f"| {r['echo']} | {r['val_bar_autocorrelation']:.3f} | {r['val_take_agreement']:.3f} | "
                f"{r['val_share']:.3f} | {'-' if beats is None else f'{beats:.3f}'} | {per} |"
            )
        L += ["", f"Shipped: bar-echo weight **{ec['chosen']}**.", ""]
    path = Path(models) / "BEAT_TIME.md"
    path.write_text("\n".join(L))
    return path


if __name__ == "__main__":
    main()
