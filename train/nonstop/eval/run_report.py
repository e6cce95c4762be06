"""What a training run measures, written whole into models/REPORT.md (a rerun rewrites it; analysis a person writes
lives in models/NOTES.md).

    python -m nonstop.eval.run_report --run runs/ship --run runs/ship_side --out ../models

1. stages: steps, wall time and seconds per step of every stage, from each run's losses.jsonl;
2. RefineBank on held-out windows: reconstruction without the bank (continuous latents) and through it, the speed of
   the 20 frames a generation step keeps against the truth, denoising, and bank usage (assignment entropy, codes used);
3. predictor probes logged during training (one-step music probe, 10-s rollout speed, jitter, music sensitivity);
4. 30-s dances from every variant on the held-out songs through model.rollout (the PyTorch twin of the app's loop):
   freezing rate and speed against the truth.
"""

import argparse
import json
import os
import time
from pathlib import Path

import numpy as np
import torch

from nonstop.data import windows
from nonstop.eval.freezing import freezing_rate
from nonstop.model.rollout import generate_dance
from nonstop.rotations import orthonormalize
from nonstop.ship.export import freezing_stats, load_run, make_seed
from nonstop.skeleton import NUM_JOINTS
from nonstop.spec import FUTURE, PAST, ROT
from nonstop.train.checkpoint import VARIANTS, step_modules

# ---------------------------------------------------------------- errors


def joint_angle_error(a, b) -> float:
    """model-space (...,T,219) a, b -> mean geodesic angle (degrees) between a's orthonormalised rotations and b's."""
    ra = orthonormalize(a[..., :ROT].reshape(-1, 3, 3).astype(np.float64))
    rb_ = b[..., :ROT].reshape(-1, 3, 3).astype(np.float64)
    rel = np.swapaxes(ra, -1, -2) @ rb_
    cos = np.clip((np.trace(rel, axis1=-2, axis2=-1) - 1) / 2, -1, 1)
    return float(np.degrees(np.arccos(cos)).mean())


def trans_error_cm(a, b) -> float:
    """model-space a, b -> mean root translation error (cm)."""
    return float(np.linalg.norm(a[..., ROT:] - b[..., ROT:], axis=-1).mean() * 100)


def motion_ratio(a, b, frames=slice(PAST - FUTURE, PAST)) -> float:
    """windows a, b (B,T,219) -> mean |frame-to-frame change| of a's rotations over b's, in the given frames."""
    da = np.abs(np.diff(a[:, frames, :ROT], axis=1)).mean()
    return float(da / max(np.abs(np.diff(b[:, frames, :ROT], axis=1)).mean(), 1e-12))


# ---------------------------------------------------------------- measurements


def rb_measurements(rb, win, bank, n_windows=256) -> dict:
    """RB, windows, the all-genre bank -> reconstruction without/through the bank, kept-frame speed, denoising."""
    held = win.held_out or win.motion
    rng = np.random.default_rng(123)
    x = np.stack([win.rb_window(held[i], rng, False) for i in rng.integers(0, len(held), n_windows)])
    xt = torch.as_tensor(x)
    with torch.no_grad():
        plain = rb.D(rb.encode(xt)).numpy()
        through = rb(xt, bank).numpy()
        g = np.random.default_rng(5)
        denoise = []
        for sigma in (0.02, 0.05, 0.1, 0.2):
            # every frame noisy: the bank's refinement (the decoder's output) and RB with its seam, whose kept frames
            # start from the (noisy) last past frame and its velocity
            noisy = x + g.normal(0, sigma, x.shape).astype(np.float32)
            nt = torch.as_tensor(noisy)
            decoded = rb.D(rb.project(rb.encode(nt), bank)[0]).numpy()
            den = rb(nt, bank).numpy()
            # the loop's case: a clean past, the 20 predicted frames noisy; error of those frames before and after
            kept = x.copy()
            kept[:, PAST - FUTURE :] += g.normal(0, sigma, kept[:, PAST - FUTURE :].shape).astype(np.float32)
            kept_out = rb(torch.as_tensor(kept), bank).numpy()
            denoise.append(
                {
                    "sigma": sigma,
                    "noisy_deg": joint_angle_error(noisy, x),
                    "decoded_deg": joint_angle_error(decoded, x),
                    "refined_deg": joint_angle_error(den, x),
                    "kept_noisy_deg": joint_angle_error(kept[:, PAST - FUTURE :], x[:, PAST - FUTURE :]),
                    "kept_refined_deg": joint_angle_error(kept_out[:, PAST - FUTURE :], x[:, PAST - FUTURE :]),
                }
            )
    return {
        "windows": n_windows,
        "held_out_sequences": len(win.held_out),
        "without_bank_deg": joint_angle_error(plain, x),
        "through_bank_deg": joint_angle_error(through, x),
        "kept_speed_ratio": motion_ratio(through, x),
        "kept_speed_ratio_without_bank": motion_ratio(plain, x),
        "scale": float(rb.log_scale.detach().exp()) if rb.c.proj == "cosine" else None,
        "denoise": denoise,
    }


def bank_usage(rb, win, banks, names, n_windows=256) -> dict:
    """RB, windows, banks (G,N,Z) -> per bank: codes used (argmax), perplexity of the mean assignment, mean entropy
    of one latent's assignment (nats), mean largest weight."""
    rng = np.random.default_rng(7)
    x = np.stack([win.rb_window(win.motion[i], rng, False) for i in rng.integers(0, len(win.motion), n_windows)])
    out = {}
    with torch.no_grad():
        z = rb.encode(torch.as_tensor(x))
        for gi, name in enumerate(names):
            w = rb.project(z, banks[gi])[1].reshape(-1, banks.shape[1]).numpy()
            p = w.mean(0)
            out[name] = {
                "codes_used": int((np.bincount(w.argmax(1), minlength=len(p)) > 0).sum()),
                "N": len(p),
                "perplexity": float(np.exp(-(p * np.log(p + 1e-12)).sum())),
                "entropy_nats": float(-(w * np.log(w + 1e-12)).sum(1).mean()),
                "mean_max_weight": float(w.max(1).mean()),
            }
    return out


def generation(ck, rb, tb, preds, win, seconds) -> dict:
    """-> per variant: freezing rate and rotation speed over the truth's, for `seconds`-s dances on the held-out songs
    from the all-genre seed."""
    st = {k: np.asarray(v) for k, v in ck["stats"].items()}
    fz = freezing_stats(ck["data_dir"])
    songs = [s for s in win.held_out if s.feat is not None][:8]
    bank, keys, values = ck["banks"][-1], ck["keys"][-1], ck["values"][-1]
    seed, _ = make_seed(rb, bank)
    out = {"seconds": seconds, "songs": [s.name for s in songs], "gt_freezing_rate": fz["ground_truth_test_rate"]}
    truth_speed = np.mean([np.abs(np.diff(s.motion[:, :ROT], axis=0)).mean() for s in songs])
    for v, p in preds.items():
        gen = []
        for s in songs:
            m = generate_dance(
                p,
                seed,
                s.feat[max(s.offset, 0) :],
                st["feat_mean"],
                seconds * windows.FPS,
                **step_modules(v, rb, tb, bank, keys, values),
            )
            if not np.isfinite(m).all():
                raise ValueError(f"variant {v}: NaN in the generated dance of {s.name}")
            gen.append(m)
        rt = [(m[:, :ROT].reshape(-1, NUM_JOINTS, 3, 3), m[:, ROT:]) for m in gen]
        out[v] = {
            "freezing_rate": freezing_rate(rt, fz["pose_threshold"], fz["trans_threshold"]),
            "speed_ratio": float(np.mean([np.abs(np.diff(m[PAST:, :ROT], axis=0)).mean() for m in gen]) / truth_speed),
        }
    return out


def passes(rows: list[dict]) -> list[list[dict]]:
    """one stage's logged rows in file order -> its passes: a new one starts where the step falls back (the stage
    trained again with train --redo, from the weights the first pass left)."""
    out = []
    for x in rows:
        if not out or x["step"] < out[-1][-1]["step"]:
            out.append([])
        out[-1].append(x)
    return out


def pass_name(stage: str, k: int) -> str:
    # stage, 0-based pass -> its name in the tables
    return stage if k == 0 else f"{stage} again (pass {k + 1}, from pass {k}'s weights)"


def stage_table(run_dirs) -> list[dict]:
    """run dirs -> one row per stage and pass: run, stage, steps, wall seconds, seconds per step (from losses.jsonl:
    the time between consecutive logged rows of the stage inside one process; "t" restarts at 0 when a run is
    resumed)."""
    rows = []
    for r in run_dirs:
        recs = [json.loads(line) for line in (Path(r) / "losses.jsonl").read_text().splitlines()]
        recs = [x for x in recs if not x["stage"].endswith(("_held", "_probe"))]
        for stage in dict.fromkeys(x["stage"] for x in recs):
            for k, rs in enumerate(passes([x for x in recs if x["stage"] == stage])):
                pairs = [(a, b) for a, b in zip(rs, rs[1:]) if b["t"] > a["t"] and b["step"] > a["step"]]
                wall = sum(b["t"] - a["t"] for a, b in pairs)
                counted = sum(b["step"] - a["step"] for a, b in pairs)
                steps = rs[-1]["step"] + 1
                rows.append(
                    {
                        "run": Path(r).name,
                        "stage": pass_name(stage, k),
                        "steps": steps,
                        "seconds": wall * steps / max(counted, 1),
                        "s_per_step": wall / max(counted, 1),
                    }
                )
    return rows


def logged(run_dirs, suffix) -> dict:
    """run dirs, "_probe" or "_held" -> {stage: [rows]} of the measurements logged during training."""
    out = {}
    for r in run_dirs:
        for line in (Path(r) / "losses.jsonl").read_text().splitlines():
            x = json.loads(line)
            if x["stage"].endswith(suffix):
                out.setdefault(x["stage"], []).append(x)
    return out


def evaluate_runs(run_dirs, seconds=30) -> dict:
    """run dirs -> every measurement of this module, as one JSON-able dict."""
    torch.set_num_threads(1)
    ck, c, rb, tb, preds = load_run(run_dirs)
    seqs = windows.load_dataset(ck["data_dir"])
    st = {k: np.asarray(v) for k, v in ck["stats"].items()}
    win = windows.Windows(seqs, ck["genres"], st["feat_mean"])
    names = list(ck["genres"]) + ["all"]
    return {
        "runs": [str(r) for r in run_dirs],
        "done": ck["done"],
        "config": ck["cfg"],
        "data": {
            "sequences": len(seqs),
            "paired_train": len(win.paired),
            "bank_train": len(win.motion),
            "held_out": len(win.held_out),
            "minutes": {
                g: sum(len(s.motion) for s in seqs if s.genre == g) / windows.FPS / 60
                for g in sorted({s.genre for s in seqs})
            },
        },
        "stages": stage_table(run_dirs),
        "rb": rb_measurements(rb, win, ck["banks"][-1]),
        "banks": bank_usage(rb, win, ck["banks"], names),
        "probes": logged(run_dirs, "_probe"),
        "held": logged(run_dirs, "_held"),
        "generation": generation(ck, rb, tb, preds, win, seconds),
    }


# ---------------------------------------------------------------- the report


def _f(x, nd=3):
    return "-" if x is None else f"{x:.{nd}f}" if isinstance(x, float) else str(x)


def write_report(res: dict, path, info: dict) -> None:
    """measurements + {command, machine, date, seconds} -> REPORT.md, whole."""
    L = _header_lines(res, info) + _stage_lines(res) + _rb_lines(res) + _held_lines(res["held"])
    L += _probe_lines(res["probes"]) + _generation_lines(res["generation"])
    Path(path).write_text("\n".join(L))


def _header_lines(res: dict, info: dict) -> list[str]:
    # the title, where the numbers come from, the data and the config
    return [
        "# models/: how the shipped models were trained, and what the run measures",
        "",
        f"Written by `{info['command']}` on {info['machine']}, {info['date']} ({info['seconds']:.0f} s). "
        "Every number below comes from that command or from the training logs it reads "
        f"({', '.join('`' + r + '/losses.jsonl`' for r in res['runs'])}). Analysis: [NOTES.md](NOTES.md).",
        "",
        "## Data",
        "",
        f"{res['data']['sequences']} sequences: {res['data']['paired_train']} paired (music + dance) train sequences "
        f"for the predictors, {res['data']['bank_train']} for the banks (with motion-only data), "
        f"{res['data']['held_out']} held out. Minutes per genre: "
        + ", ".join(f"{g} {m:.1f}" for g, m in sorted(res["data"]["minutes"].items(), key=lambda kv: -kv[1]))
        + ".",
        "",
        "## Config",
        "",
        "```json",
        json.dumps(res["config"], indent=1),
        "```",
        "",
    ]


def _stage_lines(res: dict) -> list[str]:
    # the stages table and the total training time
    rows = [
        f"| {r['run']} | {r['stage']} | {r['steps']} | {r['seconds']:.0f} | {r['s_per_step']:.2f} |"
        for r in res["stages"]
    ]
    L = ["## Stages", "", "| run | stage | steps | wall s | s/step |", "|---|---|---|---|---|", *rows]
    total = sum(r["seconds"] for r in res["stages"])
    return L + [
        "",
        f"Total {total / 60:.0f} min of training over all stages and runs (the runs ran side by side, one "
        "torch thread each).",
        "",
    ]


def _rb_lines(res: dict) -> list[str]:
    # RefineBank: reconstruction, kept-frame speed, projection, denoising and bank usage
    L, rb = ["## RefineBank (held-out windows, all-genre bank)", ""], res["rb"]
    ae = [r for r in res["held"].get("s1_ae_held", []) if "recon_deg" in r]
    ae_deg = ae[-1]["recon_deg"] if ae else None
    L += [
        f"- Reconstruction through the bank: {rb['through_bank_deg']:.2f} deg ({rb['windows']} windows of "
        f"{rb['held_out_sequences']} held-out sequences); the plain autoencoder at the end of stage 1 (continuous "
        f"latents, 64 held-out windows, training log): {_f(ae_deg, 2)} deg"
        + (f" ({rb['through_bank_deg'] / ae_deg:.2f}x)." if ae_deg else ".")
        + " The root translation passes RB unchanged. (The stage-2 decoder fed continuous latents, which it was "
        f"not trained on, gives {rb['without_bank_deg']:.2f} deg.)",
        f"- Speed of the 20 frames a step keeps, over the truth's: {rb['kept_speed_ratio']:.2f} through the bank.",
        f"- Projection: cosine similarity times a learned scale of {_f(rb['scale'], 2)}.",
        "",
        "Denoising (deg against the clean window). Every frame noisy: the input, the bank's refinement (the "
        "decoder's output through the bank), and RB with its seam (the kept frames start from the noisy frame 99 "
        "and its velocity). The loop's case: a clean past, Gaussian noise on the 20 predicted frames only; the error "
        "of those 20 frames before and after RB with its seam.",
        "",
        "| input noise sigma | every frame: input | through the bank | RB with seam | loop's case: prediction | "
        "after RB |",
        "|---|---|---|---|---|---|",
    ]
    L += [
        f"| {d['sigma']} | {d['noisy_deg']:.2f} | {d['decoded_deg']:.2f} | {d['refined_deg']:.2f} | "
        f"{d['kept_noisy_deg']:.2f} | {d['kept_refined_deg']:.2f} |"
        for d in rb["denoise"]
    ]
    L += [
        "",
        "| bank | codes used (of N) | perplexity | assignment entropy (nats) | mean largest weight |",
        "|---|---|---|---|---|",
    ]
    return L + [
        f"| {n} | {b['codes_used']} / {b['N']} | {b['perplexity']:.1f} | {b['entropy_nats']:.2f} | "
        f"{b['mean_max_weight']:.3f} |"
        for n, b in res["banks"].items()
    ]


def _held_lines(held: dict) -> list[str]:
    # the held-out reconstruction logged during training, one row per logged step of each pass (none: no lines)
    if not held:
        return []
    L = [
        "",
        "Held-out reconstruction logged during training (64 windows, the decoder's own output, rotations; "
        "after the bank exists, through the all-genre bank):",
        "",
        "| stage | step | deg | last-20 speed / truth | mean largest weight | entropy (nats) | codes used |",
        "|---|---|---|---|---|---|---|",
    ]
    for stage, rows in held.items():
        for k, part in enumerate(passes(rows)):
            merged = {}
            for r in part:
                merged.setdefault(r["step"], {}).update(r)
            for step, r in merged.items():
                if "recon_deg" not in r:
                    continue
                L.append(
                    f"| {pass_name(stage[:-5], k)} | {step} | {r['recon_deg']:.2f} | "
                    f"{r['last20_motion_ratio']:.2f} | {_f(r.get('top_weight'))} | {_f(r.get('entropy'), 2)} "
                    f"| {_f(r.get('codes_used'))} |"
                )
    return L


def _probe_lines(probes: dict) -> list[str]:
    # the predictor probes logged during training
    rows = [
        f"| {stage[:-6]} | {r['step']} | {r['music_probe']:.3f} | {r['roll_speed_ratio']:.2f} | "
        f"{r['roll_jitter']:.2f} | {r['music_sensitivity']:.2f} | {r['gt_jitter']:.2f} |"
        for stage, logged in probes.items()
        for r in logged
    ]
    head = "| stage | step | music probe | rollout speed / truth | jitter | music sensitivity | truth jitter |"
    return [
        "",
        "## Predictor probes during training",
        "",
        "One-step music probe: one held-out past with 8 music windows; the mean change of the prediction between "
        "windows over its mean frame-to-frame change. Rollout: 10 s from 4 held-out pasts with their own music; "
        "speed of the rotations over the truth's, jitter of the rotation entries (1-frame path over 1/10 of the "
        "10-frame distance; truth in the last column), and music sensitivity (the same pasts with the songs "
        "swapped: distance between the two dances in the second 5 s over the distance between random moments).",
        "",
        head,
        "|---|---|---|---|---|---|---|",
        *rows,
    ]


def _generation_lines(g: dict) -> list[str]:
    # the PyTorch loop's dances per variant, and where the app's measurements are
    L = [
        "",
        f"## {g['seconds']}-s dances (PyTorch loop, all-genre seed and bank, {len(g['songs'])} held-out songs)",
        "",
        f"Songs: {', '.join(g['songs'])}. Ground truth of these songs freezes {_f(g['gt_freezing_rate'])}.",
        "",
        "| variant | freezing rate | rotation speed / truth |",
        "|---|---|---|",
    ]
    L += [f"| {v} | {g[v]['freezing_rate']:.3f} | {g[v]['speed_ratio']:.2f} |" for v in VARIANTS if v in g]
    return L + [
        "",
        "The app's measurements (whole songs through the shipped ONNX graphs and `npm run generate`) are in "
        "[EVAL.md](EVAL.md).",
        "",
    ]


def plot_losses(run_dirs, png) -> None:
    """losses.jsonl of each run -> one PNG with a panel per stage (log-scale loss vs step)."""
    import matplotlib  # heavy: matplotlib only for the loss plot

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # after use("Agg"): no display needed

    rows = [json.loads(line) for r in run_dirs for line in (Path(r) / "losses.jsonl").read_text().splitlines()]
    stages = [s for s in dict.fromkeys(r["stage"] for r in rows) if not s.endswith(("_held", "_probe"))]
    fig, axes = plt.subplots(1, len(stages), figsize=(3 * len(stages), 2.6))
    for ax, s in zip(np.atleast_1d(axes), stages):
        rs = [r for r in rows if r["stage"] == s]
        for k in [k for k in rs[-1] if k not in ("stage", "step", "t", "rollout", "scale")]:
            ax.plot([r["step"] for r in rs if k in r], [r[k] for r in rs if k in r], label=k)
        ax.set_yscale("log")
        ax.set_title(s, fontsize=9)
        ax.legend(fontsize=6)
    fig.tight_layout()
    fig.savefig(png, dpi=80)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--run", action="append", required=True, help="run dir (again for a side run)")
    ap.add_argument("--out", required=True, help="models dir: REPORT.md, run_eval.json, loss_curves.png")
    ap.add_argument("--seconds", type=int, default=30)
    a = ap.parse_args()
    t0 = time.time()
    runs = [Path(r) for r in a.run]
    res = json.loads(json.dumps(evaluate_runs(runs, a.seconds), default=float))
    out = Path(a.out)
    (out / "run_eval.json").write_text(json.dumps(res, indent=1, default=float))
    plot_losses(runs, out / "loss_curves.png")
    info = {
        "command": "cd train && ../.venv/bin/python -m nonstop.eval.run_report "
        + " ".join(f"--run {r}" for r in a.run)
        + f" --out {a.out}",
        "machine": os.environ.get("NONSTOP_MACHINE", "2-core CPU, Debian 12, torch 1 thread"),
        "date": time.strftime("%Y-%m-%d %H:%M"),
        "seconds": time.time() - t0,
    }
    write_report(res, out / "REPORT.md", info)
    print(f"wrote {out / 'REPORT.md'}, {out / 'run_eval.json'}, {out / 'loss_curves.png'}")


if __name__ == "__main__":
    main()
