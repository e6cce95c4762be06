"""Train the beat-time chooser to pick the unit that came next, and choose its music weights on validation songs.

    train(ChooserConfig()) -> scores (written to <out>/scores.json; <out>/chooser.pt, library.pt, log.txt)

1. Training: cross-entropy over the allowed units (the genre's, starting at that bar position), label-smoothed; the
   past stretched by up to 10% in time (the music is in beat time already); the checkpoint with the lowest
   validation loss (a share of the training songs' boundaries) is kept.
2. The music's weights: every (temperature, rhythm, energy) of the config's grid is scored on the validation songs;
   the shipped one is the likeliest whose music share there reaches the config's target.
3. Scores: top-1 and loss on validation, and the music's share of the choice (music_share): at fixed pasts of the
   held-out songs, the total-variation distance between the choice under the song's music and under another
   held-out song's music at a boundary of the same bar position.
"""

import json
import time
from pathlib import Path

import numpy as np
import torch
import torch.nn.functional as F

from nonstop.beat.config import ChooserConfig
from nonstop.beat.dance import bar_echo, echo_profiles, music_repeat
from nonstop.beat.examples import batch, build, masks, sample, validation_songs
from nonstop.beat.network import TB, make_chooser, masked_logits
from nonstop.ship import manifest as manifest_file
from nonstop.spec import MUSIC_DIM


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
    boundary frame) against every unit's echo profile (beat.dance.bar_echo)."""
    full = files[ex["name"]][0]
    g, b = ex["grid"], ex["beat"]
    length = float(np.diff(g.frame(np.array([b - g.meter, b], np.float64)))[0])
    return bar_echo(full, ex["frame"] - length, float(ex["frame"]), g.meter, profiles)


def norm_stats(man: dict, files: dict) -> dict:
    """manifest + the data's files -> the chooser's normalisation: the shipped motion and music statistics, the
    velocity std of the data's motion."""
    return {
        "motion": (np.array(man["motion_norm"]["mean"], np.float32), np.array(man["motion_norm"]["std"], np.float32)),
        "vel": np.maximum(np.concatenate([np.diff(f[0], axis=0) for f in files.values()]).std(0), 1e-3),
        "music": (
            np.array(man["feature_norm"]["mean"], np.float32)[:MUSIC_DIM],
            np.array(man["feature_norm"]["std"], np.float32)[:MUSIC_DIM],
        ),
    }


def fit(cfg: ChooserConfig, pred, library, examples, files, tb, fit_ex, vb, say) -> tuple:
    """the untrained chooser -> (best validation loss, its step), training cfg.steps steps; <out>/chooser.pt holds
    the checkpoint of the lowest validation loss (the last one without validation songs)."""
    rng = np.random.default_rng(cfg.seed)
    out = Path(cfg.out)
    opt = torch.optim.AdamW(pred.parameters(), lr=cfg.lr, weight_decay=cfg.weight_decay)
    best, t0 = (float("inf"), -1), time.time()
    for step in range(1, cfg.steps + 1):
        pred.train()
        exs = [fit_ex[i] for i in rng.integers(0, len(fit_ex), cfg.batch)]
        past, music, prior, mask, target = batch(exs, files, library, tb, rng, cfg.stretch)
        loss = smoothed_ce(masked_logits(pred, past, music, prior, mask), target, mask, cfg.smooth)
        opt.zero_grad()
        loss.backward()
        opt.step()
        if step % cfg.log_every == 0 or step == cfg.steps:
            pred.eval()
            row = {"step": step, "loss": float(loss.detach()), "s": round(time.time() - t0, 1)}
            if vb is not None:
                with torch.no_grad():
                    lg = masked_logits(pred, *vb[:4])
                    row["val_loss"] = float(F.cross_entropy(lg, vb[4]))
                    row["val_top1"] = float((lg.argmax(-1) == vb[4]).float().mean())
                # the music's share of the choice at this checkpoint (held-out songs): the learned part alone, and
                # with the default rules (cfg.log_rules: rhythm, energy)
                row["share_learned"] = music_share(pred, library, examples, files, tb, max_pairs=cfg.log_pairs)["share"]
                pred.rhythm.fill_(cfg.log_rules[0])
                pred.energy.fill_(cfg.log_rules[1])
                row["share_rules"] = music_share(pred, library, examples, files, tb, max_pairs=cfg.log_pairs)["share"]
                pred.rhythm.fill_(0.0)
                pred.energy.fill_(0.0)
                if row["val_loss"] < best[0]:
                    best = (row["val_loss"], step)
                    torch.save(pred.state_dict(), out / "chooser.pt")
            else:
                torch.save(pred.state_dict(), out / "chooser.pt")
            say(json.dumps(row))
    return best


def set_weights(pred, temperature: float, rhythm: float, energy: float) -> None:
    pred.temperature.fill_(temperature)
    pred.rhythm.fill_(rhythm)
    pred.energy.fill_(energy)


def score_weights(cfg: ChooserConfig, pred, library, examples, files, tb, val, vb, say) -> list[dict]:
    """the trained chooser -> one row per (temperature, rhythm, energy) of the config's grid: the music's share of
    the choice on the validation songs, the log-likelihood and top-5 of the unit that came next there."""
    table = []
    for T in cfg.temperatures:
        for r in cfg.rhythms:
            for e in cfg.energies:
                set_weights(pred, T, r, e)
                row = {"temperature": T, "rhythm": r, "energy": e}
                row["val_share"] = music_share(pred, library, examples, files, tb, pool=val)["share"]
                with torch.no_grad():
                    lg = masked_logits(pred, *vb[:4])
                row["val_nll"] = float(F.cross_entropy(lg, vb[4]))
                row["val_top5"] = float((lg.topk(5, -1).indices == vb[4][:, None]).any(-1).float().mean())
                table.append(row)
                say(json.dumps(row))
    return table


def train(cfg: ChooserConfig) -> dict:
    """the config -> the run in cfg.out (chooser.pt, library.pt, scores.json, log.txt); -> the scores."""
    torch.manual_seed(cfg.seed)
    torch.set_num_threads(cfg.threads)
    out = Path(cfg.out)
    out.mkdir(parents=True, exist_ok=True)
    log = open(out / "log.txt", "w")

    def say(msg):
        print(msg, flush=True)
        log.write(msg + "\n")
        log.flush()

    library, examples, files, boundary = build(cfg.data, cfg.shared)
    say(f"boundaries checked against the motion: {json.dumps(boundary)}")
    train_ex = [e for e in examples if e["split"] == "train" and e["target"] >= 0]
    val_songs = set(validation_songs(examples)) if cfg.val else set()
    val = [e for e in train_ex if e["name"] in val_songs]
    fit_ex = [e for e in train_ex if e["name"] not in val_songs]
    say(
        f"library {len(library)} units ({', '.join(f'{g} {sum(u.genre == g for u in library)}' for g in sorted({u.genre for u in library}))}); "
        f"boundaries: fit {len(fit_ex)}, validation {len(val)} ({len(val_songs)} songs), held-out {sum(e['split'] == 'test' for e in examples)}"
    )
    pred = make_chooser(library, norm_stats(manifest_file.read(cfg.models), files))
    tb = TB(Path(cfg.models))
    vb = batch(val, files, library, tb, None) if val else None
    best = fit(cfg, pred, library, examples, files, tb, fit_ex, vb, say)
    pred.load_state_dict(torch.load(out / "chooser.pt"))
    pred.eval()
    # the music's weight in the choice: the shipped one is the most likely of those whose validation share reaches
    # cfg.share; the held-out songs' share is reported for it
    table = score_weights(cfg, pred, library, examples, files, tb, val, vb, say)
    ok = [r for r in table if r["val_share"] is not None and r["val_share"] >= cfg.share] or table
    pick = min(ok, key=lambda r: r["val_nll"])
    set_weights(pred, pick["temperature"], pick["rhythm"], pick["energy"])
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
        "fit": len(fit_ex),
        "val": len(val),
    }
    (out / "scores.json").write_text(json.dumps(scores, indent=1))
    torch.save({"library": library, "config": pred.pred.c.to_dict(), "weights": pick}, out / "library.pt")
    say(json.dumps(scores))
    return scores
