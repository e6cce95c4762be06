"""What a viewer sees, from a training checkpoint, before any export: dances of every held-out song from one seed
through model.rollout (the PyTorch twin of the app's loop), scored with nonstop.eval.quality.

    python -m research.song_probe --run runs/ship --run runs/probe_phase --variant baseline --seconds 60

Prints one JSON line: music sensitivity (mean over pairs of consecutive held-out songs, the same seed and take),
speed and limb (root-relative) speed over the truth's, limb sustain (last quarter over first), the mean |frame
difference| of the rotation entries and of the root translation (m) per 10 s (truth's rotation figure beside), jitter, loop score, travel over the truth's, and the freezing rate;
FID_k and FID_g of the dances' 20-s segments against every ground-truth 20-s segment (EVAL.md's reference; the
truth's own segments of the same songs and length beside); and the acceleration at each position in the generation
step (step_accel: m/s^2 of the pelvis on the floor and in height, and of the joints about the pelvis, for the frame
centred on step frame k = 0..19, the truth's mean beside): a seam between steps or inside RefineBank's window shows
as a spike at one k.
"""

import argparse
import json
import time

import numpy as np
import torch

from nonstop.data import windows
from nonstop.eval import quality as Q
from nonstop.eval.contact_sheet import plot_contact_sheet
from nonstop.eval.freezing import freezing_rate
from nonstop.eval.score import SEG, record, segment_starts
from nonstop.model import networks as M
from nonstop.model.rollout import generate_dance
from nonstop.ship.export import freezing_stats, make_seed
from nonstop.skeleton import NUM_JOINTS
from nonstop.spec import FPS, FUTURE, PAST, ROT
from nonstop.train.checkpoint import load_checkpoint, step_modules, uses_tb


def load(run_dirs, variant):
    """[banks run, predictor runs...] -> (ckpt of the first, rb, tb, the variant's predictor from the last run that
    finished it or is training it, that run's checkpoint)."""
    cks = [load_checkpoint(f"{r}/ckpt.pt") for r in run_dirs]
    ck = cks[0]
    c = M.Config.from_dict(ck["cfg"]["model"])
    rb, tb = M.RefineBank(c), M.TransitBank(c)
    rb.load_state_dict(ck["rb"]), tb.load_state_dict(ck["tb"])
    src = next(
        k
        for k in reversed(cks)  # the last run that finished the variant or is training it
        if f"s3_{variant}" in k["done"] or (k["cur"] or {}).get("stage") == f"s3_{variant}"
    )
    pred = M.Predictor(M.Config.from_dict(src["cfg"]["model"]), uses_tb(variant))
    pred.load_state_dict(src["preds"][variant])
    for m in (rb, tb, pred):
        m.eval()
    return ck, rb, tb, pred, src


def segment_fids(seqs, songs, gen, frames) -> dict:
    """all sequences, the probe's songs, their generated frames -> FID_k, FID_g of the generated 20-s segments and the
    FID_k of the same songs' truth cut the same way, each against every train and test truth 20-s segment."""
    cut = lambda m, n: [record(m[a : a + SEG], [], "probe") for a in segment_starts(min(len(m), n))]
    ref = [r for s in seqs if s.split in ("train", "test") for r in cut(s.motion, len(s.motion))]
    got = [r for g in gen for r in cut(g, len(g))]
    truth = [r for s in songs for r in cut(s.motion, frames - PAST)]
    k = lambda rs: np.stack([r["kinetic"] for r in rs])
    g = lambda rs: np.stack([r["geometric"] for r in rs])
    if len(got) < 2:
        return {"fid_k": None, "fid_g": None, "gt_fid_k": None, "segments": len(got)}
    return {
        "fid_k": Q.fid(k(got), k(ref)),
        "fid_g": Q.fid(g(got), g(ref)),
        "gt_fid_k": Q.fid(k(truth), k(ref)),
        "segments": len(got),
    }


def accelerations(m) -> dict:
    """world frames (T,219) -> per frame 1..T-2 the acceleration (m/s^2) centred on it: pelvis on the floor (x, z),
    pelvis height (y), and the joints relative to the pelvis (mean over joints)."""
    p = Q.positions(m[:, :ROT].reshape(-1, NUM_JOINTS, 3, 3), m[:, ROT:])
    a = (p[2:] - 2 * p[1:-1] + p[:-2]) * FPS**2
    return {
        "pelvis_floor": np.linalg.norm(a[:, 0, [0, 2]], axis=-1),
        "pelvis_height": np.abs(a[:, 0, 1]),
        "limbs": np.linalg.norm(a - a[:, :1], axis=-1).mean(1),
    }


def step_accel(dances, start=PAST) -> dict:
    """world frames (T,219) each, generated from frame `start` in FUTURE-frame steps -> per step position k (0..FUTURE-1) the
    mean of each of accelerations() over the frames at step frame k."""
    sums, n = {}, np.zeros(FUTURE)
    for m in dances:
        t = np.arange(1, len(m) - 1)
        keep = t >= start
        k = (t[keep] - start) % FUTURE
        for name, v in accelerations(m).items():
            sums[name] = sums.get(name, 0) + np.bincount(k, v[keep], FUTURE)
        n += np.bincount(k, None, FUTURE)
    return {name: [round(float(x), 2) for x in v / np.maximum(n, 1)] for name, v in sums.items()}


def truth_accel(motions) -> dict:
    """ground-truth world frames (T,219) each -> each of accelerations(), averaged over all their frames."""
    per = [accelerations(m) for m in motions]
    return {name: round(float(np.mean(np.concatenate([a[name] for a in per]))), 2) for name in per[0]}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--run", action="append", required=True)
    ap.add_argument("--variant", default="baseline")
    ap.add_argument("--seconds", type=int, default=60)
    ap.add_argument("--take", type=int, default=0)
    ap.add_argument("--temperature", type=float, help="draw the hypotheses at this temperature (default: the model's)")
    ap.add_argument(
        "--modules",
        help="run the variant's predictor in this variant's loop (default: its own), e.g. "
        "baseline's predictor with RefineBank: --variant baseline --modules rb",
    )
    ap.add_argument("--sheet", help="also write a contact sheet PNG here: the first 3 songs' dances and truths")
    ap.add_argument("--rb-sharpen", type=float, default=1.0, help="multiply RefineBank's projection scale by this")
    a = ap.parse_args()
    torch.set_num_threads(1)
    t0 = time.time()
    ck, rb, tb, pred, src = load(a.run, a.variant)
    if a.temperature:
        pred.c.temperature = a.temperature
    with torch.no_grad():
        rb.log_scale += float(np.log(a.rb_sharpen))
    seqs = windows.load_dataset(ck["data_dir"])
    songs = [s for s in seqs if s.split == "test" and s.feat is not None][:8]
    st = {k: np.asarray(v) for k, v in src["stats"].items()}
    bank, keys, values = ck["banks"][-1], ck["keys"][-1], ck["values"][-1]
    seed, _ = make_seed(rb, bank)
    mods = step_modules(a.modules or a.variant, rb, tb, bank, keys, values)
    frames = a.seconds * FPS
    pos, truth, gen = [], [], []
    for s in songs:
        m = generate_dance(pred, seed, s.feat[max(s.offset, 0) :], st["feat_mean"], frames, take=a.take, **mods)
        gen.append(m[PAST:])
        pos.append(Q.positions(m[:, :ROT].reshape(-1, NUM_JOINTS, 3, 3), m[:, ROT:]))
        t = s.motion[:frames]
        truth.append(Q.positions(t[:, :ROT].reshape(-1, NUM_JOINTS, 3, 3), t[:, ROT:]))
    if a.sheet:
        rows = {}
        for i in range(min(3, len(songs))):
            rows[songs[i].name[:12]] = gen[i]
            rows[f"truth {i + 1}"] = songs[i].motion[:frames]
        plot_contact_sheet(
            rows,
            a.sheet,
            f"{a.variant} in the {a.modules or a.variant} loop, from the app's seed",
            seconds=min(a.seconds, 36),
        )
    sens = [Q.music_sensitivity(pos[i], pos[(i + 1) % len(pos)]) for i in range(len(pos))]
    vm = Q.viewer_measures([Q.viewer_parts(p[M.PAST :]) for p in pos])
    vt = Q.viewer_measures([Q.viewer_parts(p) for p in truth])
    fz = freezing_stats(ck["data_dir"])
    frozen = freezing_rate(
        [(m[:, :ROT].reshape(-1, NUM_JOINTS, 3, 3), m[:, ROT:]) for m in gen],
        fz["pose_threshold"],
        fz["trans_threshold"],
    )
    rot_speed = lambda ms: [
        float(np.mean([np.abs(np.diff(m[i : i + 10 * FPS, :ROT], axis=0)).mean() for m in ms]))
        for i in range(0, min(len(m) for m in ms) - 10 * FPS + 1, 10 * FPS)
    ]
    gen_trans = [
        float(np.mean([np.linalg.norm(np.diff(m[i : i + 10 * FPS, ROT:], axis=0), axis=-1).mean() for m in gen]))
        for i in range(0, min(len(m) for m in gen) - 10 * FPS + 1, 10 * FPS)
    ]
    out = {
        "runs": a.run,
        "variant": a.variant,
        "modules": a.modules or a.variant,
        "seconds": a.seconds,
        "temperature": getattr(pred.c, "temperature", None),
        "rb_scale": float(rb.log_scale.exp()),
        "music_sensitivity": float(np.mean([x for x in sens if x is not None])),
        "speed_ratio": vm["speed"] / vt["speed"],
        "limb_speed_ratio": vm["limb_speed"] / vt["limb_speed"],
        "limb_sustain": vm["limb_sustain"],
        "gt_limb_sustain": vt["limb_sustain"],
        "rot_speed_per_10s": [round(x, 5) for x in rot_speed(gen)],
        "gt_rot_speed": round(float(np.mean(rot_speed([s.motion[:frames] for s in songs]))), 5),
        "trans_speed_per_10s": [round(x, 5) for x in gen_trans],
        "jitter": vm["jitter"],
        "gt_jitter": vt["jitter"],
        "loop": vm["loop_score"],
        "gt_loop": vt["loop_score"],
        "travel_ratio": vm["travel"] / vt["travel"],
        "grounding": vm["grounding"],
        "freezing": frozen,
        "gt_freezing": fz["ground_truth_test_rate"],
        **segment_fids(seqs, songs, gen, frames),
        "step_accel": step_accel([np.concatenate([seed, g]) for g in gen]),
        "gt_accel": truth_accel([s.motion[:frames] for s in songs]),
        "wall_s": round(time.time() - t0),
    }
    print(json.dumps(out))


if __name__ == "__main__":
    main()
