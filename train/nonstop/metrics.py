"""Freezing metric (spec/README.md "Freezing"): per-window pose and translation speed, thresholds, frozen rate."""
import numpy as np

WINDOW = 60


def frame_angles(rotmat):
    """local rotations (T,24,3,3) -> geodesic angle of R_{t-1}^T R_t per pair and joint (T-1,24), radians."""
    rel = np.einsum("tjik,tjil->tjkl", rotmat[:-1].astype(np.float64), rotmat[1:].astype(np.float64))
    # atan2(sin, cos) equals arccos((tr-1)/2) on exact rotations and stays accurate near 0 on float32 input
    cos = (np.trace(rel, axis1=-2, axis2=-1) - 1.0) / 2.0
    axis = np.stack([rel[..., 2, 1] - rel[..., 1, 2], rel[..., 0, 2] - rel[..., 2, 0], rel[..., 1, 0] - rel[..., 0, 1]], -1)
    return np.arctan2(np.linalg.norm(axis, axis=-1) / 2.0, cos)


def window_deltas(rotmat, trans):
    """motion (T,24,3,3), (T,3) -> (delta_pose (W,), delta_trans (W,)) over non-overlapping 60-frame windows."""
    rotmat, trans = np.asarray(rotmat), np.asarray(trans, dtype=np.float64)
    W = len(rotmat) // WINDOW
    dp, dt = np.zeros(W), np.zeros(W)
    for w in range(W):
        s = slice(w * WINDOW, (w + 1) * WINDOW)
        dp[w] = frame_angles(rotmat[s]).mean()
        dt[w] = np.linalg.norm(np.diff(trans[s], axis=0), axis=-1).mean()
    return dp, dt


def frozen_flags(delta_pose, delta_trans, pose_threshold, trans_threshold):
    """per-window deltas -> bool (W,): frozen when both are at or below their thresholds."""
    return (np.asarray(delta_pose) <= pose_threshold) & (np.asarray(delta_trans) <= trans_threshold)


def thresholds(motions):
    """[(rotmat, trans), ...] training motions -> {pose_threshold, trans_threshold}: 25th percentiles over windows."""
    dps, dts = zip(*[window_deltas(r, t) for r, t in motions])
    dp, dt = np.concatenate(dps), np.concatenate(dts)
    if len(dp) == 0:
        raise ValueError("freezing thresholds: no 60-frame window in the training motions")
    return {"pose_threshold": float(np.percentile(dp, 25)), "trans_threshold": float(np.percentile(dt, 25))}


def freezing_rate(motions, pose_threshold, trans_threshold):
    """[(rotmat, trans), ...] -> fraction of all windows that are frozen."""
    flags = [frozen_flags(*window_deltas(r, t), pose_threshold, trans_threshold) for r, t in motions]
    flags = np.concatenate(flags) if flags else np.zeros(0, bool)
    return float(flags.mean()) if len(flags) else 0.0


def _rot_y(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def _rot_x(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def vector_motions():
    """the motions of spec/vectors/freezing.json: name -> (rotmat (T,24,3,3), trans (T,3)), all deterministic."""
    rng = np.random.default_rng(7)
    base = np.stack([_rot_y(a) @ _rot_x(b) for a, b in rng.uniform(-0.5, 0.5, (24, 2))])

    def make(T, speed, trans_speed, still_from=None):
        t = np.arange(T, dtype=np.float64)
        if still_from is not None:
            t = np.minimum(t, still_from)
        ph = rng.uniform(0, 2 * np.pi, 24)
        rot = np.stack([np.stack([base[j] @ _rot_x(speed * np.sin(0.1 * ti + ph[j])) for j in range(24)]) for ti in t])
        trans = np.stack([trans_speed * t, 0.9 + 0.0 * t, 0.5 * trans_speed * t], -1)
        return rot, trans

    return {
        "still": make(60, 0.0, 0.0),
        "moving": make(120, 0.4, 0.01),
        "moving_then_still": make(130, 0.4, 0.01, still_from=60),  # trailing 10 frames dropped
        "sway_in_place": make(61, 0.4, 0.0),  # moves the joints, not the root
        "slide": make(60, 0.0, 0.01),  # still joints, moving root: not frozen
        "slow_drift": make(60, 0.02, 0.001),  # both below the thresholds: frozen
    }


def write_vectors(path, pose_threshold=0.005, trans_threshold=0.002):
    """spec/vectors/freezing.json: motions + expected per-window delta_pose, delta_trans, frozen for given thresholds."""
    import json
    out = {"description": "Freezing test vectors (spec/README.md Freezing), written by train/nonstop/metrics.py "
                          "write_vectors. angle per joint = atan2(|v|/2, (trace-1)/2), v = (r21-r12, r02-r20, r10-r01) of "
                          "R_{t-1}^T R_t. rotmat is (T,24,3,3) row-major flattened per frame (216), trans (T,3).",
           "pose_threshold": pose_threshold, "trans_threshold": trans_threshold, "motions": []}
    for name, (rot, trans) in vector_motions().items():
        rot, trans = np.round(rot, 6), np.round(trans, 6)  # the expectations are computed from the stored numbers
        dp, dt = window_deltas(rot, trans)
        out["motions"].append({
            "name": name, "frames": len(rot),
            "rotmat": [[float(v) for v in f] for f in rot.reshape(len(rot), -1)],
            "trans": [[float(v) for v in f] for f in trans],
            "delta_pose": dp.tolist(), "delta_trans": dt.tolist(),
            "frozen": frozen_flags(dp, dt, pose_threshold, trans_threshold).tolist()})
    with open(path, "w") as f:
        json.dump(out, f, separators=(",", ":"))


# ---------------------------------------------------------------------------------------------------------------
# run evaluation (models/REPORT.md): RB reconstruction and denoising, bank usage, predictor error, freezing of
# generated dances.  python -m nonstop.metrics --run runs/ship --png ../models/loss_curves.png

def joint_angle_error(a, b):
    """model-space (…,T,219) a, b -> mean geodesic angle (degrees) between a's orthonormalised rotations and b's."""
    from .export import orthonormalise
    ra = orthonormalise(a[..., :216].reshape(-1, 3, 3).astype(np.float64))
    rb_ = b[..., :216].reshape(-1, 3, 3).astype(np.float64)
    rel = np.swapaxes(ra, -1, -2) @ rb_
    cos = np.clip((np.trace(rel, axis1=-2, axis2=-1) - 1) / 2, -1, 1)
    return float(np.degrees(np.arccos(cos)).mean())


def trans_error_cm(a, b):
    return float(np.linalg.norm(a[..., 216:] - b[..., 216:], axis=-1).mean() * 100)


def generate(pred, seed, feat, feat_mean, frames, rb=None, tb=None, bank=None, keys=None, values=None):
    """the generation loop of spec/README.md in PyTorch: seed (120,219) world, song features (Tf,35) -> (frames,219)."""
    import torch
    from .export import orthonormalise
    m = [seed.astype(np.float32)]
    total = np.concatenate(m)
    t = 120
    pad = lambda a, b: np.concatenate([feat[max(a, 0):min(b, len(feat))]] +
                                      [np.tile(feat_mean, (max(0, b - max(a, len(feat))), 1))]).astype(np.float32)
    with torch.no_grad():
        while t < frames:
            past = total[t - 120:t].copy()
            ref = past[0, [216, 218]].copy()
            past[:, [216, 218]] -= ref
            music = pad(t - 120, t + 120)
            pt, mt = torch.as_tensor(past[None]), torch.as_tensor(music[None])
            prior = tb(pt, keys, values) if pred.use_prior else None
            fut = pred(pt, mt, prior)[0].numpy()
            if rb is not None:
                win = np.concatenate([past[20:], fut])
                r2 = win[0, [216, 218]].copy()
                win[:, [216, 218]] -= r2
                fut = rb(torch.as_tensor(win[None]), bank)[0].numpy()[100:]
                fut[:, [216, 218]] += r2
            fut[:, :216] = orthonormalise(fut[:, :216].reshape(20, 24, 3, 3).astype(np.float64)).reshape(20, 216)
            fut[:, [216, 218]] += ref
            total = np.concatenate([total, fut.astype(np.float32)])
            t += 20
    return total[:frames]


def evaluate_run(run_dir, seconds=30, n_windows=256):
    """run dir -> dict of held-out measurements (see the module section comment)."""
    import torch
    from . import data as D
    from .export import load_run, make_seed
    ck, c, rb, tb, preds = load_run(run_dir)
    seqs = D.load_dataset(ck["data_dir"])
    st = {k: np.asarray(v) for k, v in ck["stats"].items()}
    win = D.Windows(seqs, ck["genres"], st["feat_mean"])
    held = win.held_out or win.motion
    rng = np.random.default_rng(123)
    x = np.stack([win.rb_window(held[i], rng, False) for i in rng.integers(0, len(held), n_windows)])
    xt = torch.as_tensor(x)
    bank_all = ck["banks"][-1]
    out = {"held_out_sequences": len(win.held_out), "windows": n_windows}
    with torch.no_grad():
        rec = rb(xt, bank_all).numpy()
        out["rb_recon"] = {"angle_deg": joint_angle_error(rec, x), "trans_cm": trans_error_cm(rec, x)}
        g = np.random.default_rng(5)
        out["denoise"] = []
        for sigma in (0.01, 0.02, 0.05, 0.1):
            noisy = x + g.normal(0, sigma, x.shape).astype(np.float32)
            den = rb(torch.as_tensor(noisy), bank_all).numpy()
            out["denoise"].append({"sigma": sigma, "noisy_deg": joint_angle_error(noisy, x),
                                   "refined_deg": joint_angle_error(den, x),
                                   "noisy_cm": trans_error_cm(noisy, x), "refined_cm": trans_error_cm(den, x)})
        # bank usage: soft assignments of every latent of training+held-out windows to each bank
        xa = np.stack([win.rb_window(win.motion[i], rng, False) for i in rng.integers(0, len(win.motion), n_windows)])
        z = rb.encode(torch.as_tensor(np.concatenate([xa, x])))
        out["banks"] = {}
        for gi, name in enumerate(list(ck["genres"]) + ["all"]):
            from .model import soft_project
            _, w = soft_project(z, ck["banks"][gi])
            w = w.reshape(-1, w.shape[-1]).numpy()
            p = w.mean(0)
            used = np.bincount(w.argmax(1), minlength=len(p))
            out["banks"][name] = {"codes_argmax_used": int((used > 0).sum()), "N": len(p),
                                  "perplexity": float(np.exp(-(p * np.log(p + 1e-12)).sum())),
                                  "mean_max_weight": float(w.max(1).mean())}
        # predictor error on held-out paired windows (normalised units), and after RB
        pool = [s for s in win.held_out if s.feat is not None] or win.paired
        past, music, fut, _ = win.pred_batch(np.random.default_rng(9), n_windows, pool=pool, aug=False, p_all=1.0)
        pt, mt = torch.as_tensor(past), torch.as_tensor(music)
        std = st["motion_std"]
        out["predictor"] = {}
        for v, p in preds.items():
            prior = tb(pt, ck["keys"][-1], ck["values"][-1]) if p.use_prior else None
            f = p(pt, mt, prior).numpy()
            out["predictor"][v] = {"future_nmse": float((((f - fut) / std) ** 2).mean()),
                                   "future_angle_deg": joint_angle_error(f, fut)}
    # freezing of generated dances on the held-out songs (all-genre banks), per variant
    from .export import freezing_stats
    fz = freezing_stats(ck["data_dir"])
    songs = pool[:8]
    seed, _ = make_seed(rb, bank_all)
    out["generation"] = {"seconds": seconds, "songs": [s.name for s in songs], "thresholds": fz}
    for v, p in preds.items():
        gen = []
        for s in songs:
            feat = s.feat[max(s.offset, 0):]
            m = generate(p, seed, feat, st["feat_mean"], seconds * 60, rb=rb if v in ("rb", "full") else None,
                         tb=tb, bank=bank_all, keys=ck["keys"][-1], values=ck["values"][-1])
            if not np.isfinite(m).all():
                raise ValueError(f"{run_dir}: NaN in the generated dance of variant {v}")
            gen.append((m[:, :216].reshape(-1, 24, 3, 3), m[:, 216:]))
        dp = np.concatenate([window_deltas(r, t)[0] for r, t in gen])
        out["generation"][v] = {"freezing_rate": freezing_rate(gen, fz["pose_threshold"], fz["trans_threshold"]),
                                "mean_delta_pose": float(dp.mean())}
    return out


def plot_losses(run_dir, png):
    """losses.jsonl -> one PNG with a panel per stage (log-scale loss vs step)."""
    import json
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    rows = [json.loads(l) for l in open(f"{run_dir}/losses.jsonl")]
    stages = list(dict.fromkeys(r["stage"] for r in rows))
    fig, axes = plt.subplots(1, len(stages), figsize=(3 * len(stages), 2.6))
    for ax, s in zip(np.atleast_1d(axes), stages):
        rs = [r for r in rows if r["stage"] == s]
        keys = [k for k in rs[-1] if k not in ("stage", "step", "t")]
        for k in keys:
            ax.plot([r["step"] for r in rs if k in r], [r[k] for r in rs if k in r], label=k)
        ax.set_yscale("log")
        ax.set_title(s, fontsize=9)
        ax.legend(fontsize=6)
    fig.tight_layout()
    fig.savefig(png, dpi=80)


def main():
    import argparse
    import json
    ap = argparse.ArgumentParser()
    ap.add_argument("--run")
    ap.add_argument("--png")
    ap.add_argument("--vectors")
    ap.add_argument("--seconds", type=int, default=30)
    a = ap.parse_args()
    if a.vectors:
        write_vectors(a.vectors)
    if a.run:
        import torch
        torch.set_num_threads(1)
        res = evaluate_run(a.run, a.seconds)
        with open(f"{a.run}/eval.json", "w") as f:
            json.dump(res, f, indent=1)
        print(json.dumps(res, indent=1))
        if a.png:
            plot_losses(a.run, a.png)


if __name__ == "__main__":
    main()
