"""Train every stage from scratch (or resume), then export.  python -m nonstop.train --config configs/tiny.json --out runs/tiny

Stages (Sun et al. 2022):
  s1_ae    warm-up autoencoder E,D (continuous latents), so the bank init can encode windows
  s1_init  bank init: affinity-propagation centres of l-frame windows, encoded and averaged over frames (per genre + all)
  s1_vq    E, D, banks with nearest-code projection: recon + ||sg[z]-z'||^2 + 0.2||z-sg[z']||^2 (straight-through)
  s1_tb    TB keys/values: decode each code, encode first half -> key, second half -> value; banks frozen from here
  s2       E, D with the soft projection on reconstruction (denoising: noisy input, clean target)
  s3_<v>   predictor variants baseline, rb, full, tb: L2 on the future frames (after RB for rb/full), banks frozen
Every stage checkpoints to <out>/ckpt.pt (atomic) and resumes from it. Logs: <out>/log.txt, <out>/losses.jsonl.
"""
import argparse
import copy
import json
import time
from pathlib import Path

import numpy as np
import torch

from . import data as D
from .model import (Config, Predictor, RefineBank, TransitBank, code_halves, count_params, nearest_project, recentre,
                    soft_project, PAST, K)

VARIANTS = ("full", "baseline", "rb", "tb")  # full first: it trains the TB read decoder that tb reuses frozen


class Run:
    """Everything a run trains and its bookkeeping; saved whole in ckpt.pt."""

    def __init__(self, cfg, out):
        self.cfg, self.out = cfg, Path(out)
        self.out.mkdir(parents=True, exist_ok=True)
        self.dev = torch.device("cuda" if torch.cuda.is_available() else "cpu")
        self.t0 = time.time()
        self.log_f = open(self.out / "log.txt", "a")
        self.loss_f = open(self.out / "losses.jsonl", "a")

    # ---- logging
    def log(self, msg):
        line = f"[{time.strftime('%H:%M:%S')}] {msg}"
        print(line, flush=True)
        self.log_f.write(line + "\n")
        self.log_f.flush()

    def record(self, stage, step, **losses):
        for k, v in losses.items():
            if not np.isfinite(v):
                raise FloatingPointError(f"{self.out}: loss {k} is {v} at {stage} step {step}: stopping")
        self.loss_f.write(json.dumps({"stage": stage, "step": step, "t": round(time.time() - self.t0, 1), **losses}) + "\n")
        self.loss_f.flush()

    # ---- data
    def load_data(self):
        cfg = self.cfg
        if cfg["data"] == "fixture":
            data_dir = D.make_fixture(self.out / "fixture_data", **cfg.get("fixture", {}))
        else:
            data_dir = Path(cfg["data"])
        self.data_dir = data_dir
        seqs = D.load_dataset(data_dir)
        genres = sorted({s.genre for s in seqs if s.genre != "unknown" and s.split != "test"})
        if not any(s.feat is not None and s.split == "train" for s in seqs):
            raise ValueError(f"{data_dir}: no training motion has features in {data_dir / 'features'}")
        fmean, fstd = D.feature_stats(seqs)
        self.win = D.Windows(seqs, genres, fmean, cfg.get("mirror", True), cfg.get("tempo", 0.1))
        self.genres = genres
        mmean, mstd = D.motion_stats(self.win, np.random.default_rng(cfg["seed"]))
        vstd = D.velocity_stats(self.win, np.random.default_rng(cfg["seed"]))
        self.stats = {"motion_mean": mmean, "motion_std": mstd, "vel_std": vstd, "feat_mean": fmean, "feat_std": fstd}
        mins = {g: sum(len(s.motion) for s in seqs if s.genre == g) / D.FPS / 60 for g in sorted({s.genre for s in seqs})}
        self.log(f"data {data_dir}: {len(seqs)} sequences ({len(self.win.paired)} paired train, "
                 f"{len(self.win.motion)} bank train, {len(self.win.held_out)} held out); minutes per genre "
                 + ", ".join(f"{g} {m:.1f}" for g, m in mins.items()))

    # ---- models
    def build(self):
        c = self.c = Config.from_dict(self.cfg.get("model", {}))
        G = len(self.genres) + 1  # + the all-genre bank (last)
        self.rb = RefineBank(c).to(self.dev)
        self.tb = TransitBank(c).to(self.dev)
        self.preds = {v: Predictor(c, v in ("tb", "full")).to(self.dev) for v in VARIANTS}
        for m in [self.rb.E, self.rb.D, self.tb.E] + [p for p in self.preds.values()]:
            st = m.mstats if isinstance(m, Predictor) else m.stats
            st.set(self.stats["motion_mean"], self.stats["motion_std"])
        for p in self.preds.values():
            p.fstats.set(self.stats["feat_mean"], self.stats["feat_std"])
        self.banks = torch.zeros(G, c.bank, c.z, device=self.dev)
        self.keys = torch.zeros_like(self.banks)
        self.values = torch.zeros_like(self.banks)
        self.done, self.cur = [], None  # finished stages; (stage, step, optimizer state) of the one in progress
        self.log(f"params: predictor {count_params(self.preds['baseline'])} (with prior "
                 f"{count_params(self.preds['full'])}), RB {count_params(self.rb)}, TB {count_params(self.tb)}; "
                 f"device {self.dev}, threads {torch.get_num_threads()}")

    def state(self):
        return {"cfg": self.cfg, "genres": self.genres, "stats": self.stats, "done": self.done, "cur": self.cur,
                "rb": self.rb.state_dict(), "tb": self.tb.state_dict(),
                "preds": {v: p.state_dict() for v, p in self.preds.items()},
                "banks": self.banks, "keys": self.keys, "values": self.values, "data_dir": str(self.data_dir)}

    def save(self, stage=None, step=0, opt=None, rng=None):
        self.cur = None if stage is None else {"stage": stage, "step": step, "opt": opt.state_dict() if opt else None,
                                               "rng": rng.bit_generator.state if rng else None}
        tmp = self.out / "ckpt.pt.tmp"
        torch.save(self.state(), tmp)
        tmp.replace(self.out / "ckpt.pt")

    def resume(self):
        path = self.out / "ckpt.pt"
        if not path.exists():
            return False
        ck = load_checkpoint(path, self.dev)
        self.rb.load_state_dict(ck["rb"])
        self.tb.load_state_dict(ck["tb"])
        for v, p in self.preds.items():
            p.load_state_dict(ck["preds"][v])
        self.banks, self.keys, self.values = ck["banks"], ck["keys"], ck["values"]
        self.done, self.cur = ck["done"], ck["cur"]
        self.log(f"resumed from {path}: done {self.done}, in progress {self.cur and (self.cur['stage'], self.cur['step'])}")
        return True

    # ---- a generic training loop with checkpoints
    def loop(self, stage, params, steps, step_fn, lr, every_held=0):
        """runs step_fn(rng, step) -> {loss: tensor, ...} for `steps` steps, resuming mid-stage."""
        if stage in self.done:
            return
        opt = torch.optim.AdamW(params, lr=lr, weight_decay=0.01)
        rng = np.random.default_rng(self.cfg["seed"] + len(self.done))
        start = 0
        if self.cur and self.cur["stage"] == stage:
            start = self.cur["step"]
            if self.cur["opt"]:
                opt.load_state_dict(self.cur["opt"])
            if self.cur["rng"]:
                rng.bit_generator.state = self.cur["rng"]
        sched = lambda i: lr * min(1.0, (i + 1) / 50) * (0.1 + 0.9 * 0.5 * (1 + np.cos(np.pi * i / max(steps, 1))))
        every, last_save, t_stage = self.cfg.get("log_every", 50), time.time(), time.time()
        self.log(f"{stage}: steps {start}..{steps}")
        for i in range(start, steps):
            for g in opt.param_groups:
                g["lr"] = sched(i)
            losses = step_fn(rng, i)
            opt.zero_grad(set_to_none=True)
            losses["loss"].backward()
            torch.nn.utils.clip_grad_norm_(params, 1.0)
            opt.step()
            if i % every == 0 or i == steps - 1:
                vals = {k: float(v.detach()) for k, v in losses.items()}
                self.record(stage, i, **vals)
                self.log(f"{stage} {i}/{steps} " + " ".join(f"{k} {v:.4f}" for k, v in vals.items())
                         + f" ({(time.time() - t_stage) / (i - start + 1):.2f} s/step)")
            if every_held and ((i + 1) % every_held == 0 or i == steps - 1):
                self.held_recon(stage, i + 1)
            if time.time() - last_save > self.cfg.get("ckpt_seconds", 120):
                self.save(stage, i + 1, opt, rng)
                last_save = time.time()
        self.done.append(stage)
        self.save()
        self.log(f"{stage}: done in {time.time() - t_stage:.0f} s")

    def tensor(self, *xs):
        return [torch.as_tensor(x, dtype=torch.float32, device=self.dev) for x in xs]

    def nloss(self, a, b):
        # raw model-space a, b -> mean squared error in normalised units
        return (((a - b) / self.rb.E.stats.std) ** 2).mean()

    def recon(self, a, b, before=None, stage=""):
        # raw output a, target b (B,T,219) (+ the frame before both) -> (loss, pose, vel); see recon_loss
        if not hasattr(self, "w_dim"):
            self.w_dim = dim_weights(self.cfg.get("trans_weight", 1.0), self.dev)
            self.vstd = torch.as_tensor(self.stats["vel_std"], dtype=torch.float32, device=self.dev)
        get = lambda k, d: self.cfg.get(f"{stage}{k}", self.cfg.get(k, d))  # e.g. s3_vel_weight overrides vel_weight
        return recon_loss(a, b, self.rb.E.stats.std, self.vstd, self.w_dim, get("vel_weight", 1.0), before,
                          get("speed_weight", 0.0))

    def held_recon(self, stage, step):
        """logs RB reconstruction (deg, cm) of 64 fixed held-out windows through the all-genre bank (soft projection;
        before the banks exist, through the continuous latents)."""
        from .metrics import joint_angle_error, trans_error_cm
        if not hasattr(self, "held_x"):
            pool = self.win.held_out or self.win.motion
            rng = np.random.default_rng(77)
            self.held_x = np.stack([self.win.rb_window(pool[i], rng, False) for i in rng.integers(0, len(pool), 64)])
        with torch.no_grad():
            x, = self.tensor(self.held_x)
            z = self.rb.encode(x)
            out = self.rb.D(soft_project(z, self.banks[-1])[0] if "s1_init" in self.done else z).cpu().numpy()
        deg, cm = joint_angle_error(out, self.held_x), trans_error_cm(out, self.held_x)
        mv = float(np.abs(np.diff(out[:, PAST - K:], axis=1)).mean() / max(np.abs(np.diff(self.held_x[:, PAST - K:], axis=1)).mean(), 1e-9))
        self.record(f"{stage}_held", step, recon_deg=deg, recon_cm=cm, last20_motion_ratio=mv)
        self.log(f"{stage} held-out RB recon at step {step}: {deg:.2f} deg, {cm:.1f} cm, last-20-frame motion "
                 f"{mv:.2f} x truth")

    # ---- stage 1
    def stage_ae(self):
        B = self.cfg["batch"]["rb"]

        def step(rng, i):
            x, = self.tensor(self.win.rb_batch(rng, B)[0])
            loss, pose, vel, speed = self.recon(self.rb.D(self.rb.encode(x)), x)
            return {"loss": loss, "pose": pose, "vel": vel, "speed": speed}
        self.loop("s1_ae", list(self.rb.parameters()), self.cfg["steps"]["ae"], step, self.cfg["lr"],
                  self.cfg.get("held_every", 0))

    def stage_init(self):
        if "s1_init" in self.done:
            return
        from sklearn.cluster import AffinityPropagation
        rng = np.random.default_rng(self.cfg["seed"])
        N, M = self.c.bank, self.cfg["ap_samples"]
        pools = [[s for s in self.win.motion if s.genre == g] for g in self.genres] + [self.win.motion]
        for g, pool in enumerate(pools):
            x = np.stack([self.win.rb_window(pool[j], rng, False) for j in rng.integers(0, len(pool), M)])
            centres = affinity_centres((x[:, ::10] / self.stats["motion_std"]).reshape(M, -1), N, rng)
            pick = list(centres) + list(rng.choice(np.setdiff1d(np.arange(M), centres), max(0, N - len(centres)),
                                                   replace=False))
            with torch.no_grad():
                codes = self.rb.E(self.tensor(x[pick[:N]])[0]).mean(dim=1)
            self.banks[g] = codes
            name = self.genres[g] if g < len(self.genres) else "all"
            self.log(f"s1_init bank {name}: {len(pool)} sequences, AP on {M} windows -> {len(centres)} centres, "
                     f"{max(0, N - len(centres))} filled with random windows")
        self.done.append("s1_init")
        self.save()

    def stage_vq(self):
        B, G, N = self.cfg["batch"]["rb"], self.banks.shape[0], self.c.bank
        self.banks.requires_grad_(True)
        usage = torch.zeros(G, N, device=self.dev)

        def step(rng, i):
            xn, gid = self.win.rb_batch(rng, B, p_all=self.cfg.get("p_all", 0.5))
            x, = self.tensor(xn)
            gid = torch.as_tensor(gid, device=self.dev)
            z = self.rb.encode(x)
            zq, idx = nearest_project(z, self.banks[gid])
            rec, pose, vel, speed = self.recon(self.rb.D(z + (zq - z).detach()), x)  # straight-through to E
            code = (z.detach() - zq).pow(2).mean()
            commit = (z - zq.detach()).pow(2).mean()
            usage.index_put_((gid[:, None].expand_as(idx), idx), torch.ones_like(idx, dtype=torch.float), accumulate=True)
            if (i + 1) % self.cfg.get("reset_every", 100) == 0:
                self.reset_dead(usage, z.detach().reshape(-1, z.shape[-1]), rng)
                usage.zero_()
            return {"loss": rec + code + 0.2 * commit, "pose": pose, "vel": vel, "speed": speed, "code": code}
        self.loop("s1_vq", list(self.rb.parameters()) + [self.banks], self.cfg["steps"]["vq"], step, self.cfg["lr"],
                  self.cfg.get("held_every", 0))
        self.banks = self.banks.detach()

    def reset_dead(self, usage, zs, rng):
        # codes unused since the last reset -> random current latents (+ noise); keeps every bank alive
        with torch.no_grad():
            dead = (usage == 0).nonzero()
            if len(dead):
                pick = torch.as_tensor(rng.integers(0, len(zs), len(dead)), device=self.dev)
                self.banks[dead[:, 0], dead[:, 1]] = zs[pick] + 0.01 * torch.randn_like(zs[pick])

    def stage_tb(self):
        if "s1_tb" in self.done:
            return
        self.tb.E.load_state_dict(self.rb.E.state_dict())
        with torch.no_grad():
            for g in range(self.banks.shape[0]):
                self.keys[g], self.values[g] = code_halves(self.rb, self.tb.E, self.banks[g])
        self.done.append("s1_tb")
        self.save()
        self.log("s1_tb: keys/values derived; banks frozen")

    # ---- stage 2
    def stage_s2(self):
        B, sig = self.cfg["batch"]["rb"], self.cfg.get("noise_sigma", 0.05)

        def step(rng, i):
            xn, gid = self.win.rb_batch(rng, B, p_all=self.cfg.get("p_all", 0.5))
            x, = self.tensor(xn)
            noisy = x + torch.randn_like(x) * torch.rand(B, 1, 1, device=self.dev) * sig if sig > 0 else x
            bank = self.banks[torch.as_tensor(gid, device=self.dev)]
            zp, _ = soft_project(self.rb.encode(noisy), bank)
            loss, pose, vel, speed = self.recon(self.rb.D(zp), x)
            return {"loss": loss, "pose": pose, "vel": vel, "speed": speed}
        self.loop("s2", list(self.rb.parameters()), self.cfg["steps"]["s2"], step, self.cfg.get("lr_s2", self.cfg["lr"]),
                  self.cfg.get("held_every", 0))

    # ---- stage 3
    def refine(self, past, future, bank):
        """RB step of generation, batched: past (B,120,219), future (B,20,219) -> new frames (B,20,219)."""
        window = torch.cat([past[:, K:], future], dim=1)
        ref = window[:, :1]
        refined = self.rb(recentre(window, ref), bank)
        return recentre(refined[:, PAST - K:], -ref)

    def stage_s3(self, v):
        B, pred = self.cfg["batch"]["pred"], self.preds[v]
        frozen = list(self.rb.parameters()) + list(self.tb.E.parameters())
        frozen += list(self.tb.read.parameters()) if v != "full" else []
        for p in frozen:
            p.requires_grad_(False)
        for p in self.tb.read.parameters():
            p.requires_grad_(v == "full")
        params = list(pred.parameters()) + (list(self.tb.read.parameters()) if v == "full" else [])

        def step(rng, i):
            past, music, fut, gid = self.win.pred_batch(rng, B, p_all=self.cfg.get("p_all_pred", 0.3))
            past, music, fut = self.tensor(past, music, fut)
            gid = torch.as_tensor(gid, device=self.dev)
            prior = self.tb(past, self.keys[gid], self.values[gid]) if v in ("tb", "full") else None
            out = pred(past, music, prior)
            raw = self.recon(out, fut, past[:, -1:], "s3_")[0]
            if v in ("rb", "full"):
                ref = self.recon(self.refine(past, out, self.banks[gid]), fut, past[:, -1:], "s3_")[0]
                return {"loss": ref + raw, "refined": ref, "raw": raw}
            return {"loss": raw}
        self.loop(f"s3_{v}", params, self.cfg["steps"]["s3"], step, self.cfg["lr"])


def dim_weights(trans_weight, device="cpu"):
    """-> (219,) loss weight per model-space dim: rotations 1, translation trans_weight, scaled to mean 1."""
    w = torch.ones(219, device=device)
    w[216:] = trans_weight
    return w / w.mean()


def joint_speeds(x):
    """raw (B,T,219) -> (B,T-1,25): per frame pair, each joint's |R_t - R_{t-1}|_F (2 sqrt2 sin(angle/2)) and the
    root's displacement |trans_t - trans_{t-1}|."""
    d = x[:, 1:] - x[:, :-1]
    rot = d[..., :216].reshape(*d.shape[:2], 24, 9)
    return torch.cat([(rot.pow(2).sum(-1) + 1e-8).sqrt(), (d[..., 216:].pow(2).sum(-1, keepdim=True) + 1e-8).sqrt()], -1)


def recon_loss(a, b, std, vstd, w_dim, vel_weight=1.0, before=None, speed_weight=0.0):
    """raw (B,T,219) output a, target b (+ the frame before both, (B,1,219)) -> (loss, pose, vel, speed): weighted MSE
    on poses over the pose std and on frame differences over the velocity std; a still output pays the whole
    velocity term (about 1 per dim). speed: squared error of each joint's speed (not its direction), over the
    target's mean squared speed: MSE alone lets a smooth, slow output win where the motion is not predictable; the
    speed term keeps the output moving as fast as the truth (a still output pays 1)."""
    pose = ((((a - b) / std) ** 2) * w_dim).mean()
    if before is not None:
        a, b = torch.cat([before, a], 1), torch.cat([before, b], 1)
    dv = (a[:, 1:] - a[:, :-1]) - (b[:, 1:] - b[:, :-1])
    vel = (((dv / vstd) ** 2) * w_dim).mean()
    sa, sb = joint_speeds(a), joint_speeds(b)
    speed = ((sa - sb) ** 2).mean((0, 1)) / (sb.pow(2).mean((0, 1)) + 1e-8)
    speed = speed.mean()
    return pose + vel_weight * vel + speed_weight * speed, pose, vel, speed


def affinity_centres(x, n_target, rng, tries=8):
    """windows (M,F) -> indices of about n_target affinity-propagation exemplars (bisection on the preference,
    as a percentile of the off-diagonal similarities)."""
    from sklearn.cluster import AffinityPropagation
    x = x.astype(np.float64)
    sq = (x ** 2).sum(1)
    S = np.minimum(-(sq[:, None] + sq[None, :] - 2 * x @ x.T), 0.0)
    off = S[~np.eye(len(x), dtype=bool)]
    lo, hi, best = 0.0, 100.0, None
    for _ in range(tries):
        q = 0.5 * (lo + hi)
        ap = AffinityPropagation(affinity="precomputed", preference=float(np.percentile(off, q)), random_state=0,
                                 max_iter=200, convergence_iter=15, damping=0.7).fit(S)
        c = ap.cluster_centers_indices_
        c = np.zeros(0, int) if c is None else np.asarray(c)
        if best is None or abs(len(c) - n_target) < abs(len(best) - n_target):
            best = c
        if len(c) > n_target:
            hi = q  # too many centres: lower preference
        else:
            lo = q
        if abs(len(c) - n_target) <= max(2, n_target // 20):
            break
    if len(best) > n_target:
        best = rng.choice(best, n_target, replace=False)
    return best


def load_checkpoint(path, device="cpu"):
    """ckpt.pt -> dict; a clear error when it is missing or corrupt."""
    try:
        ck = torch.load(path, map_location=device, weights_only=False)
    except Exception as e:
        raise ValueError(f"{path}: corrupt or unreadable checkpoint ({e})") from e
    need = {"cfg", "genres", "stats", "done", "rb", "tb", "preds", "banks", "keys", "values"}
    if not isinstance(ck, dict) or not need <= set(ck):
        raise ValueError(f"{path}: not a Nonstop checkpoint (missing {sorted(need - set(ck) if isinstance(ck, dict) else need)})")
    return ck


def train(cfg, out):
    torch.set_num_threads(cfg.get("threads", 1))
    torch.manual_seed(cfg["seed"])
    run = Run(cfg, out)
    run.log(f"config {json.dumps(cfg)}")
    run.load_data()
    run.build()
    run.resume()
    run.stage_ae()
    run.stage_init()
    run.stage_vq()
    run.stage_tb()
    run.stage_s2()
    for v in VARIANTS:
        run.stage_s3(v)
    run.log(f"training done in {time.time() - run.t0:.0f} s (this process)")
    return run


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--config", required=True)
    ap.add_argument("--out", required=True)
    ap.add_argument("--no-export", action="store_true")
    a = ap.parse_args()
    cfg = json.loads(Path(a.config).read_text())
    run = train(cfg, a.out)
    if not a.no_export:
        from .export import export
        export(Path(a.out), Path(a.out) / "export", log=run.log)


if __name__ == "__main__":
    main()
