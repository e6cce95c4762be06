"""models/BEAT_TIME.md, written whole from a chooser run (scores.json, log.txt) and the exported manifest.

write_report(run, models, machine) -> models/BEAT_TIME.md: the units, the chooser's training and its music
weights, the bar-pulse prior's and the bar echo's tuning tables (python -m nonstop.beat.chooser --export)
"""

import json
from pathlib import Path

from nonstop.beat.config import ChooserConfig
from nonstop.ship import manifest as manifest_file


def write_report(run: Path, models: Path, machine: str, rules: tuple = ChooserConfig.log_rules) -> Path:
    """a chooser run (scores.json, log.txt) + the exported manifest -> models/BEAT_TIME.md, written whole; `rules`:
    the (rhythm, energy) the training logged its "share, with rules" at."""
    sc = json.loads((Path(run) / "scores.json").read_text())
    bt = manifest_file.read(models)["beat_time"]
    rows = [json.loads(x) for x in (Path(run) / "log.txt").read_text().splitlines() if x.startswith('{"step"')]
    L = units_section(sc, bt, run, machine) + chooser_section(sc, rows, rules)
    if "pulse" in sc:
        L += pulse_section(sc)
    if "echo" in sc:
        L += echo_section(sc)
    path = Path(models) / "BEAT_TIME.md"
    path.write_text("\n".join(L))
    return path


def units_section(sc: dict, bt: dict, run: Path, machine: str) -> list[str]:
    """-> the title, where the report comes from, and the units: their genres, tempi, boundaries and phases."""
    genres = {}
    for t in bt["table"]:
        genres.setdefault(t[1], []).append(t)
    b = sc["boundaries"]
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
    return L


def chooser_section(sc: dict, rows: list[dict], rules: tuple) -> list[str]:
    """-> the chooser: its training log (one row per logged step) and the music's weights it was scored at."""
    w = sc["weights"]
    L = [
        "",
        "Consistency: the mean resultant length of the units' speed-pulse phases (1: every unit pulses at the same "
        "place in the beat or bar; 0: anywhere). Each unit is re-cut by under half a beat to its genre's beat phase, "
        "and a 4/4 unit takes bar position 0 or 2 from its own bar pulse (units.align_phases, bar_labels).",
        "",
        "## The chooser",
        f"- Training boundaries: {sc['fit']} (fit), {sc['val']} (validation songs); best validation loss "
        f"{sc['val_loss']:.3f} at step {sc['best_step']}.",
        "- The music's share of the choice at each checkpoint (held-out songs; the learned part alone, and with "
        f"rhythm {rules[0]:g}, energy {rules[1]:g}):",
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
    return L


def pulse_section(sc: dict) -> list[str]:
    """-> the bar-pulse prior: how its weight was chosen (--tune-pulse) and the weights' table."""
    pu = sc["pulse"]
    L = [
        "## The bar-pulse prior",
        "",
        f"Each unit's bar pulse (how strongly its speed repeats with its genre's bar, standardised over the genre's "
        f"units) is added to its logit times a weight, chosen by `python -m nonstop.beat.chooser --tune-pulse` on "
        f"the validation songs ({', '.join(pu['songs'])}): each danced for its first {pu['seconds']:.0f} s as "
        "takes 0 and 7 (its tracked grid and features, the genre's seed, beat.dance.plan_dance without "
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
    return L


def echo_section(sc: dict) -> list[str]:
    """-> the bar echo: how its weight was chosen (--tune-echo) and the weights' table."""
    ec = sc["echo"]
    tr = ", ".join(f"{n} {v}" for n, v in ec["truth_bar_autocorrelation"].items())
    L = [
        "## The bar echo",
        "",
        "At each boundary every unit's logit gains a weight times the cosine of its first beats' speed profile "
        "(half-beat bins, zero-mean, unit-norm) with the plan's over the same beats of the bar before the boundary "
        '(beat.dance.bar_echo; spec/motion.json "echo"), times how much the music\'s next bar repeats its last '
        "(beat.dance.music_repeat: the onset envelope's correlation over the bar before and after the boundary, "
        'read above its floor, spec/motion.json "echo".repeat_floor): where the music clearly repeats its bar '
        "a dancer keeps the last bar's rhythm in the next. The "
        "unit drawn last is not drawn again (the dances repeat a CAU at 0.8% of their boundaries). The weight is "
        f"chosen by `python -m nonstop.beat.chooser --tune-echo` on the validation songs ({', '.join(ec['songs'])}): "
        f"each danced whole as take 0 and for its first {ec['second_s']:.0f} s as take 7 (its tracked grid and "
        "features, the genre's seed, the shipped bar-pulse weight, beat.dance.plan_dance without RefineBank); "
        "bar autocorrelation = the autocorrelation of the dance's speed signal at the song's bar (meter x the "
        "median beat of its tracked grid), mean over songs and both takes; takes = the two takes' speed-signal "
        "correlation (mean); share = the music's share of the choice at the validation boundaries, the echo of "
        "the captured bar before each boundary included (weighed by each music's repeat); share at beats = the same "
        "at the captured dance's beats every 4 s, as EVAL.md reads it on the held-out songs "
        "(eval.share.share_at_beats). The shipped weight has the highest bar autocorrelation "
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
    return L
