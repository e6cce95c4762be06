"""Train every stage from scratch (or resume), then export.  python -m nonstop.train --config configs/tiny.json --out runs/tiny

Stages (Sun et al. 2022):
  s1_ae    warm-up autoencoder E,D (continuous latents), so the bank init can encode windows
  s1_init  bank init: affinity-propagation centres of l-frame windows, encoded and averaged over frames (per genre + all)
  s1_vq    E, D, banks with nearest-code projection: recon + ||sg[z]-z'||^2 + 0.2||z-sg[z']||^2 (straight-through)
  s1_tb    TB keys/values: decode each code, encode first half -> key, second half -> value; banks frozen from here
  s2       E, D with the soft (cosine) projection on reconstruction (denoising: noisy input, clean target)
  s3_<v>   predictor variants baseline, rb, full, tb, banks frozen: rollouts of the app's generation step
           (model.generation_step) on the model's own output, scored per frame against the truth on pose,
           velocity and acceleration (every term has one right answer per frame)
Every stage checkpoints to <out>/ckpt.pt (atomic) and resumes from it. Logs: <out>/log.txt, <out>/losses.jsonl.
Several processes: torchrun --nproc_per_node N -m nonstop.train ... (nonstop.dist: each rank draws its own batch of
the config's size, DDP averages the gradients, rank 0 logs and checkpoints; a run resumes with any N).
A second process can train some predictors beside the first (config "variants", "banks_from": it waits for the
banks of that run); nonstop.export takes both runs.
"""

import argparse
import json
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path

import numpy as np
import torch

from . import data as D
from . import dist
from .checkpoint import VARIANTS, load_checkpoint, step_modules, uses_tb
from .model import (
    MUSIC,
    PAST,
    ROT,
    Config,
    K,
    Predictor,
    RefineBank,
    TransitBank,
    code_halves,
    count_params,
    generation_step,
    nearest_project,
    recentre,
    rollout,
)

S1_STAGES = ("s1_ae", "s1_init", "s1_vq", "s1_tb", "s2")


@dataclass
class TrainConfig:
    """The training config, defaults in one place (configs/*.json override them; an unknown key is an error)."""

    data: str = "../data"  # data dir (motion/, features/) or "fixture"
    fixture: dict = field(default_factory=dict)  # make_fixture arguments when data is "fixture"
    seed: int = 0
    threads: int = 1  # torch CPU threads
    model: dict = field(default_factory=dict)  # model.Config fields
    batch: dict = field(default_factory=lambda: {"rb": 32, "pred": 32})
    steps: dict = field(
        default_factory=lambda: {"ae": 1200, "vq": 600, "s2": 1500, "s3": 1500}
    )  # s3: int or per variant
    lr: float = 1e-3
    lr_s2: float = 1e-3
    ap_samples: int = 1000  # windows per bank for affinity propagation
    noise_sigma: float = 0.1  # RB input noise (raw units), uniform in [0, sigma] per window, every RB stage
    p_all: float = 0.5  # RB stages: probability of the all-genre bank
    p_all_pred: float = 0.3  # s3: the same
    mirror: bool = True  # left-right mirroring
    tempo: float = 0.1  # +-10% tempo stretch of music and motion together
    log_every: int = 50
    reset_every: int = 100  # s1_vq dead-code reset period (steps)
    ckpt_seconds: float = 90
    held_every: int = 500  # RB held-out reconstruction log period (steps)
    vel_weight: float = 1.0  # velocity term (over the velocity std)
    acc_weight: float = 1.0  # acceleration term (over the acceleration std)
    trans_weight: float = 8.0  # predictor: root translation weight (y in the pose term; x,y,z in vel/acc)
    last_weight: float = 3.0  # RB: extra weight on the last K frames of a window (the ones a step keeps)
    raw_weight: float = 0.5  # rb/full: weight of the predictor's own output before RB
    past_drop: float = 0.0  # s3: probability that a sample's past, but its last K frames, is the mean pose
    rollout: list = field(default_factory=lambda: [[0, 1]])  # s3: [[from_step, steps_fed_its_own_output], ...]
    probe_every: int = 200  # s3: music probe + rollout probe period (steps; 0: off)
    best_of: int = 1  # s3 with a noise input: draws per sample, the closest one is scored
    pick_weight: float = 0.1  # s3 with hypotheses (model.modes): weight of learning which one wins
    variants: list = field(default_factory=lambda: list(VARIANTS))  # s3 variants this run trains
    banks_from: str = ""  # run dir whose RB/TB/banks this run uses instead of training its own
    full_trains_read: bool = True  # s3_full also trains TB's read decoder (tb reuses it frozen)
    app_variant: str = "full"  # what the page's Nonstop mode and the CLI default run

    @staticmethod
    def from_dict(d: dict) -> "TrainConfig":
        known = {f.name for f in fields(TrainConfig)}
        unknown = sorted(set(d) - known)
        if unknown:
            raise ValueError(f"training config: unknown key(s) {unknown}; known: {sorted(known)}")
        cfg = TrainConfig(**d)
        Config.from_dict(cfg.model)  # checks the model keys
        for k in set(cfg.batch) - {"rb", "pred"}:
            raise ValueError(f"training config: unknown batch key {k!r}")
        for k in set(cfg.steps) - {"ae", "vq", "s2", "s3"}:
            raise ValueError(f"training config: unknown steps key {k!r}")
        for v in cfg.variants:
            if v not in VARIANTS:
                raise ValueError(f"training config: unknown variant {v!r}; known: {list(VARIANTS)}")
        if cfg.app_variant not in VARIANTS:
            raise ValueError(f"training config: app_variant {cfg.app_variant!r} is not one of {list(VARIANTS)}")
        return cfg

    def s3_steps(self, v: str) -> int:
        s = self.steps["s3"]
        return int(s[v] if isinstance(s, dict) else s)

    def rollout_steps(self, step: int) -> int:
        r = 1
        for start, n in self.rollout:
            if step >= start:
                r = int(n)
        return r


class Run:
    """Everything a run trains and its bookkeeping; saved whole in ckpt.pt."""

    def __init__(self, cfg: TrainConfig, out: str | Path, draw_ranks: tuple[int, ...] | None = None) -> None:
        # draw_ranks: the ranks whose batches this process draws and trains on together (default: its own rank;
        # one process given (0, 1) takes the step that 2 ranks take together)
        self.cfg, self.out = cfg, Path(out)
        self.rank, self.world, self.dev = dist.setup()
        self.draw_ranks = draw_ranks or (self.rank,)
        self.lead = self.rank == 0  # rank 0 logs and checkpoints
        self.out.mkdir(parents=True, exist_ok=True)
        self.t0 = time.time()
        self.log_f = open(self.out / "log.txt", "a") if self.lead else None
        self.loss_f = open(self.out / "losses.jsonl", "a") if self.lead else None

    # ---- logging
    def log(self, msg: str) -> None:
        if not self.lead:
            return
        line = f"[{time.strftime('%H:%M:%S')}] {msg}"
        print(line, flush=True)
        self.log_f.write(line + "\n")
        self.log_f.flush()

    def record(self, stage: str, step: int, **losses: float) -> None:
        for k, v in losses.items():
            if not np.isfinite(v):
                raise FloatingPointError(f"{self.out}: loss {k} is {v} at {stage} step {step}: stopping")
        if not self.lead:
            return
        self.loss_f.write(
            json.dumps({"stage": stage, "step": step, "t": round(time.time() - self.t0, 1), **losses}) + "\n"
        )
        self.loss_f.flush()

    # ---- data
    def load_data(self) -> None:
        cfg = self.cfg
        if cfg.data == "fixture":  # written by rank 0 alone: the others wait, then read the same files
            data_dir = self.out / "fixture_data"
            if self.lead:
                D.make_fixture(data_dir, **cfg.fixture)
            dist.barrier()
        else:
            data_dir = Path(cfg.data)
        self.data_dir = data_dir
        seqs = D.load_dataset(data_dir)
        genres = sorted({s.genre for s in seqs if s.genre != "unknown" and s.split != "test"})
        if not any(s.feat is not None and s.split == "train" for s in seqs):
            raise ValueError(f"{data_dir}: no training motion has features in {data_dir / 'features'}")
        fmean, fstd = D.feature_stats(seqs)
        self.win = D.Windows(seqs, genres, fmean, cfg.mirror, cfg.tempo)
        self.genres = genres
        mmean, mstd = D.motion_stats(self.win, np.random.default_rng(cfg.seed))
        vstd, astd = D.velocity_stats(self.win, np.random.default_rng(cfg.seed))
        self.stats = {
            "motion_mean": mmean,
            "motion_std": mstd,
            "vel_std": vstd,
            "acc_std": astd,
            "feat_mean": fmean,
            "feat_std": fstd,
        }
        mins = {
            g: sum(len(s.motion) for s in seqs if s.genre == g) / D.FPS / 60 for g in sorted({s.genre for s in seqs})
        }
        self.log(
            f"data {data_dir}: {len(seqs)} sequences ({len(self.win.paired)} paired train, "
            f"{len(self.win.motion)} bank train, {len(self.win.held_out)} held out); minutes per genre "
            + ", ".join(f"{g} {m:.1f}" for g, m in mins.items())
        )

    # ---- models
    def build(self) -> None:
        c = self.c = Config.from_dict(self.cfg.model)
        G = len(self.genres) + 1  # + the all-genre bank (last)
        self.rb = RefineBank(c).to(self.dev)
        self.tb = TransitBank(c).to(self.dev)
        self.preds = {v: Predictor(c, uses_tb(v)).to(self.dev) for v in VARIANTS}
        for m in [self.rb.E, self.rb.D, self.tb.E] + [p for p in self.preds.values()]:
            st = m.mstats if isinstance(m, Predictor) else m.stats
            st.set(self.stats["motion_mean"], self.stats["motion_std"])
        for p in self.preds.values():
            p.fstats.set(self.stats["feat_mean"], self.stats["feat_std"])
            p.vstats.set(np.zeros_like(self.stats["vel_std"]), self.stats["vel_std"])
        if c.modes:  # the hypotheses' anchors: true futures in the training data (data.match_anchors)
            rng = np.random.default_rng(self.cfg.seed + 1)
            anchors, starts = (torch.as_tensor(a, device=self.dev) for a in D.match_anchors(self.win, c.modes, rng))
            for p in self.preds.values():
                p.anchors.copy_(anchors)
                p.starts.copy_(starts)
        self.banks = torch.zeros(G, c.bank, c.z, device=self.dev)
        self.keys = torch.zeros_like(self.banks)
        self.values = torch.zeros_like(self.banks)
        self.done, self.cur = [], None  # finished stages; (stage, step, optimizer state) of the one in progress
        self.log(
            f"params: predictor {count_params(self.preds['baseline'])} (with prior "
            f"{count_params(self.preds['full'])}), RB {count_params(self.rb)}, TB {count_params(self.tb)}; "
            f"device {self.dev}, threads {torch.get_num_threads()}, ranks {self.world}"
        )

    def state(self) -> dict:
        return {
            "cfg": asdict(self.cfg),
            "genres": self.genres,
            "stats": self.stats,
            "done": self.done,
            "cur": self.cur,
            "rb": self.rb.state_dict(),
            "tb": self.tb.state_dict(),
            "preds": {v: p.state_dict() for v, p in self.preds.items()},
            "banks": self.banks.detach(),
            "keys": self.keys,
            "values": self.values,
            "data_dir": str(self.data_dir),
        }

    def save(
        self,
        stage: str | None = None,
        step: int = 0,
        opt: torch.optim.Optimizer | None = None,
        rng: np.random.Generator | None = None,
    ) -> None:
        if not self.lead:
            return
        self.cur = (
            None
            if stage is None
            else {
                "stage": stage,
                "step": step,
                "opt": opt.state_dict() if opt else None,
                "rng": rng.bit_generator.state if rng else None,
            }
        )
        tmp = self.out / "ckpt.pt.tmp"
        torch.save(self.state(), tmp)
        tmp.replace(self.out / "ckpt.pt")

    def resume(self) -> bool:
        path = self.out / "ckpt.pt"
        if not path.exists():
            return False
        ck = load_checkpoint(path, self.dev)
        self.rb.load_state_dict(ck["rb"])
        self.tb.load_state_dict(ck["tb"])
        self.done, self.cur = ck["done"], ck["cur"]
        for v, p in self.preds.items():  # a predictor whose stage has not started is built fresh from the config
            if f"s3_{v}" in self.done or (self.cur and self.cur["stage"] == f"s3_{v}"):
                p.load_state_dict(ck["preds"][v])
        self.banks, self.keys, self.values = ck["banks"], ck["keys"], ck["values"]
        self.log(
            f"resumed from {path}: done {self.done}, in progress {self.cur and (self.cur['stage'], self.cur['step'])}"
        )
        return True

    # ---- a generic training loop with checkpoints
    def stage_rng(self, rank: int, start: int = 0, state: dict | None = None) -> np.random.Generator:
        """-> the generator rank `rank` draws this stage's batches from, from step `start` (rank 0: the checkpoint's
        state when there is one; the others are seeded by their rank and the step, so any number of ranks resumes)."""
        if rank == 0:
            rng = np.random.default_rng(self.cfg.seed + len(self.done))
            if state:
                rng.bit_generator.state = state
            return rng
        return np.random.default_rng([self.cfg.seed + len(self.done), rank, start])

    def loop(
        self,
        stage: str,
        params: list[torch.nn.Parameter],
        steps: int,
        sample: Callable[[np.random.Generator, int], dict],
        step_fn: Callable[[dict, int], dict],
        lr: float,
        every_held: int = 0,
        probe: Callable[[int], None] | None = None,
    ) -> None:
        """runs step_fn(sample(rng, step), step) -> {loss: tensor, ...} for `steps` steps, resuming mid-stage.
        sample draws one rank's batch {name: array (B,...)}; a process drawing for several ranks trains on their
        batches together."""
        if stage in self.done:
            return
        opt = torch.optim.AdamW(params, lr=lr, weight_decay=0.01)
        start, state = 0, None
        if self.cur and self.cur["stage"] == stage:
            start, state = self.cur["step"], self.cur["rng"]
            if self.cur["opt"]:
                opt.load_state_dict(self.cur["opt"])
        rngs = [self.stage_rng(r, start, state if r == 0 else None) for r in self.draw_ranks]
        step_fn = dist.wrap(params, step_fn, self.dev)
        sched = lambda i: lr * min(1.0, (i + 1) / 50) * (0.1 + 0.9 * 0.5 * (1 + np.cos(np.pi * i / max(steps, 1))))
        every, last_save, t_stage = self.cfg.log_every, time.time(), time.time()
        self.log(f"{stage}: steps {start}..{steps}" + (f" on {self.world} ranks" if self.world > 1 else ""))
        for i in range(start, steps):
            for g in opt.param_groups:
                g["lr"] = sched(i)
            losses = step_fn(concat([sample(rng, i) for rng in rngs]), i)
            opt.zero_grad(set_to_none=True)
            losses["loss"].backward()
            torch.nn.utils.clip_grad_norm_(params, 1.0)
            opt.step()
            if i % every == 0 or i == steps - 1:
                vals = dist.mean({k: float(v.detach()) for k, v in losses.items()}, self.dev)
                if self.world > 1:
                    vals["ranks_apart"] = dist.spread(params)  # 0.0: every rank holds the same weights
                self.record(stage, i, **vals)
                self.log(
                    f"{stage} {i}/{steps} "
                    + " ".join(f"{k} {v:.4f}" for k, v in vals.items())
                    + f" ({(time.time() - t_stage) / (i - start + 1):.2f} s/step)"
                )
            if self.lead and every_held and ((i + 1) % every_held == 0 or i == steps - 1):
                self.held_recon(stage, i + 1)
            if self.lead and probe and ((i + 1) % self.cfg.probe_every == 0 or i == steps - 1 or i == start):
                probe(i + 1)
            if time.time() - last_save > self.cfg.ckpt_seconds:
                self.save(stage, i + 1, opt, rngs[0])
                last_save = time.time()
        self.done.append(stage)
        self.save()
        self.log(f"{stage}: done in {time.time() - t_stage:.0f} s")

    def tensor(self, *xs: np.ndarray) -> list[torch.Tensor]:
        return [torch.as_tensor(x, dtype=torch.float32, device=self.dev) for x in xs]

    def recon(
        self,
        a: torch.Tensor,
        b: torch.Tensor,
        before: torch.Tensor | tuple[torch.Tensor, torch.Tensor] | None = None,
        who: str = "rb",
        per_sample: bool = False,
    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor]:
        # raw output a, target b (B,T,219) (+ the 2 frames before both) -> (loss, pose, vel, acc); see recon_loss.
        # who "rb": rotations only (translation passes RB unchanged), the last K frames weighted up;
        # who "pred": rotations + root y in the pose term, translation in velocity and acceleration
        if not hasattr(self, "weights"):
            t = lambda k: torch.as_tensor(self.stats[k], dtype=torch.float32, device=self.dev)
            self.vstd, self.astd = t("vel_std"), t("acc_std")
            self.weights = {
                "rb": dim_weights(0.0, 0.0, self.dev),
                "pred": dim_weights(self.cfg.trans_weight, 0.0, self.dev),
            }
            self.weights_motion = {
                "rb": dim_weights(0.0, 0.0, self.dev),
                "pred": dim_weights(self.cfg.trans_weight, self.cfg.trans_weight, self.dev),
            }
            fw = torch.ones(PAST, device=self.dev)
            fw[PAST - K :] += self.cfg.last_weight
            self.frame_w = fw / fw.mean()
        fw = self.frame_w if who == "rb" else None
        return recon_loss(
            a,
            b,
            self.rb.E.stats.std,
            self.vstd,
            self.astd,
            self.weights[who],
            self.weights_motion[who],
            self.cfg.vel_weight,
            self.cfg.acc_weight,
            before,
            fw,
            per_sample,
        )

    def held_recon(self, stage: str, step: int) -> None:
        """logs RB reconstruction (deg, cm) of 64 fixed held-out windows through the all-genre bank (soft projection;
        before the banks exist, through the continuous latents)."""
        from .run_report import joint_angle_error, trans_error_cm

        if not hasattr(self, "held_x"):
            pool = self.win.held_out or self.win.motion
            rng = np.random.default_rng(77)
            self.held_x = np.stack([self.win.rb_window(pool[i], rng, False) for i in rng.integers(0, len(pool), 64)])
        with torch.no_grad():
            (x,) = self.tensor(self.held_x)
            z = self.rb.encode(x)
            out = self.rb.D(self.rb.project(z, self.banks[-1])[0] if "s1_init" in self.done else z).cpu().numpy()
        deg, cm = joint_angle_error(out, self.held_x), trans_error_cm(out, self.held_x)
        if "s1_init" in self.done:
            w = soft_project_weights(self.rb, x, self.banks[-1])
            ent = float(-(w * (w + 1e-12).log()).sum(-1).mean())
            used = int(torch.unique(w.argmax(-1)).numel())
            self.record(
                f"{stage}_held",
                step,
                top_weight=float(w.max(-1).values.mean()),
                entropy=ent,
                codes_used=used,
                scale=float(self.rb.log_scale.exp()),
            )
        mv = float(
            np.abs(np.diff(out[:, PAST - K :], axis=1)).mean()
            / max(np.abs(np.diff(self.held_x[:, PAST - K :], axis=1)).mean(), 1e-9)
        )
        self.record(f"{stage}_held", step, recon_deg=deg, recon_cm=cm, last20_motion_ratio=mv)
        self.log(
            f"{stage} held-out RB recon at step {step}: {deg:.2f} deg, {cm:.1f} cm, last-20-frame motion "
            f"{mv:.2f} x truth"
        )

    # ---- stage 1
    def rb_sample(self, rng: np.random.Generator, p_all: float = 0.5) -> dict:
        """-> one rank's RB batch: clean windows x (B,120,219), their bank gid (B,) and the noise the input gets
        (Gaussian, of a std uniform in [0, noise_sigma] per window)."""
        B, sig = self.cfg.batch["rb"], self.cfg.noise_sigma
        x, gid = self.win.rb_batch(rng, B, p_all=p_all)
        if sig <= 0:
            return {"x": x, "gid": gid, "noise": np.zeros_like(x)}
        noise = rng.standard_normal(x.shape, dtype=np.float32) * (rng.random((B, 1, 1)) * sig).astype(np.float32)
        return {"x": x, "gid": gid, "noise": noise}

    def rb_tensors(self, b: dict) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        # an RB batch -> (clean x, noisy x, bank index) on the device
        x, noise = self.tensor(b["x"], b["noise"])
        return x, x + noise, torch.as_tensor(b["gid"], device=self.dev)

    def stage_ae(self) -> None:
        def step(b: dict, i: int) -> dict:
            x, xn, _ = self.rb_tensors(b)
            loss, pose, vel, acc = self.recon(self.rb.D(self.rb.encode(xn)), x)
            return {"loss": loss, "pose": pose, "vel": vel, "acc": acc}

        self.loop(
            "s1_ae",
            [p for n, p in self.rb.named_parameters() if n != "log_scale"],
            self.cfg.steps["ae"],
            lambda rng, i: self.rb_sample(rng),
            step,
            self.cfg.lr,
            self.cfg.held_every,
        )

    def stage_init(self) -> None:
        if "s1_init" in self.done:
            return

        rng = np.random.default_rng(self.cfg.seed)
        N, M = self.c.bank, self.cfg.ap_samples
        pools = [[s for s in self.win.motion if s.genre == g] for g in self.genres] + [self.win.motion]
        for g, pool in enumerate(pools):
            x = np.stack([self.win.rb_window(pool[j], rng, False) for j in rng.integers(0, len(pool), M)])
            centres = affinity_centres((x[:, ::10] / self.stats["motion_std"]).reshape(M, -1), N, rng)
            pick = list(centres) + list(
                rng.choice(np.setdiff1d(np.arange(M), centres), max(0, N - len(centres)), replace=False)
            )
            with torch.no_grad():
                codes = self.rb.E(self.tensor(x[pick[:N]])[0]).mean(dim=1)
            self.banks[g] = codes
            dist.from_rank0(self.banks)
            name = self.genres[g] if g < len(self.genres) else "all"
            self.log(
                f"s1_init bank {name}: {len(pool)} sequences, AP on {M} windows -> {len(centres)} centres, "
                f"{max(0, N - len(centres))} filled with random windows"
            )
        self.done.append("s1_init")
        self.save()

    def stage_vq(self) -> None:
        G, N = self.banks.shape[0], self.c.bank
        self.banks = torch.nn.Parameter(self.banks.detach().clone())
        usage = torch.zeros(G, N, device=self.dev)
        reset_rng = np.random.default_rng(self.cfg.seed + 1000 + self.rank)

        def step(b: dict, i: int) -> dict:
            x, xn, gid = self.rb_tensors(b)
            z = self.rb.encode(xn)
            zq, idx = nearest_project(z, self.banks[gid])
            rec, pose, vel, acc = self.recon(self.rb.D(z + (zq - z).detach()), x)  # straight-through to E
            code = (z.detach() - zq).pow(2).mean()
            commit = (z - zq.detach()).pow(2).mean()
            usage.index_put_(
                (gid[:, None].expand_as(idx), idx), torch.ones_like(idx, dtype=torch.float), accumulate=True
            )
            if (i + 1) % self.cfg.reset_every == 0:
                self.reset_dead(dist.total(usage), z.detach().reshape(-1, z.shape[-1]), reset_rng)
                usage.zero_()
            return {"loss": rec + code + 0.2 * commit, "pose": pose, "vel": vel, "acc": acc, "code": code}

        self.loop(
            "s1_vq",
            [p for n, p in self.rb.named_parameters() if n != "log_scale"] + [self.banks],
            self.cfg.steps["vq"],
            lambda rng, i: self.rb_sample(rng, self.cfg.p_all),
            step,
            self.cfg.lr,
            self.cfg.held_every,
        )
        self.banks = self.banks.detach()

    def reset_dead(self, usage: torch.Tensor, zs: torch.Tensor, rng: np.random.Generator) -> None:
        # codes no rank used since the last reset -> random current latents of rank 0 (+ noise); keeps every bank
        # alive
        with torch.no_grad():
            dead = (usage == 0).nonzero()
            if len(dead) and self.lead:
                pick = torch.as_tensor(rng.integers(0, len(zs), len(dead)), device=self.dev)
                jitter = torch.as_tensor(rng.standard_normal(zs[pick].shape, dtype=np.float32), device=self.dev)
                self.banks[dead[:, 0], dead[:, 1]] = zs[pick] + 0.01 * jitter
            dist.from_rank0(self.banks)

    def stage_tb(self) -> None:
        if "s1_tb" in self.done:
            return
        self.tb.E.load_state_dict(self.rb.E.state_dict())
        with torch.no_grad():
            for g in range(self.banks.shape[0]):
                self.keys[g], self.values[g] = code_halves(self.rb, self.tb.E, self.banks[g])
        dist.from_rank0(self.keys, self.values)
        self.done.append("s1_tb")
        self.save()
        self.log("s1_tb: keys/values derived; banks frozen")

    # ---- stage 2
    def stage_s2(self) -> None:
        def step(b: dict, i: int) -> dict:
            x, xn, gid = self.rb_tensors(b)
            # the decoder's output itself (RB's seam is fixed arithmetic on the kept frames, applied in the loop)
            loss, pose, vel, acc = self.recon(self.rb.D(self.rb.project(self.rb.encode(xn), self.banks[gid])[0]), x)
            return {"loss": loss, "pose": pose, "vel": vel, "acc": acc, "scale": self.rb.log_scale.exp().detach()}

        sample = lambda rng, i: self.rb_sample(rng, self.cfg.p_all)
        self.loop(
            "s2", list(self.rb.parameters()), self.cfg.steps["s2"], sample, step, self.cfg.lr_s2, self.cfg.held_every
        )

    # ---- stage 3
    def modules(self, v: str, gid: torch.Tensor) -> dict:
        # variant, bank index (B,) -> the generation_step keyword arguments that variant runs with
        return step_modules(v, self.rb, self.tb, self.banks[gid], self.keys[gid], self.values[gid])

    def stage_s3(self, v: str) -> None:
        B, pred, cfg = self.cfg.batch["pred"], self.preds[v], self.cfg
        for p in list(self.rb.parameters()) + list(self.tb.E.parameters()):
            p.requires_grad_(False)
        read = v == "full" and cfg.full_trains_read
        for p in self.tb.read.parameters():
            p.requires_grad_(read)
        params = list(pred.parameters()) + (list(self.tb.read.parameters()) if read else [])

        M = 1 if self.c.modes else max(cfg.best_of, 1)  # noise draws per sample and step

        def sample(rng: np.random.Generator, i: int) -> dict:
            # -> one rank's batch: past (B,120,219), music, future (B,R*K,219), bank gid (B,), which pasts drop
            # their far past (B,), the noise input (B,R,M,noise) of R rollout steps
            R = cfg.rollout_steps(i)
            past, music, fut, gid = self.win.pred_batch(rng, B, p_all=cfg.p_all_pred, steps=R)
            drop = rng.random(B) < cfg.past_drop if cfg.past_drop > 0 else np.zeros(B, bool)
            noise = rng.standard_normal((B, R, M, self.c.noise), dtype=np.float32)
            return {"past": past, "music": music, "fut": fut, "gid": gid, "drop": drop, "noise": noise}

        def step(b: dict, i: int) -> dict:
            past, music, fut, noise = self.tensor(b["past"], b["music"], b["fut"], b["noise"])
            gid, R = torch.as_tensor(b["gid"], device=self.dev), noise.shape[1]
            noise = noise if self.c.noise else None
            before = past[:, -2:]  # the true frames the future continues from
            if cfg.past_drop > 0:  # motion-input dropout: the far past becomes the mean pose, the last K frames stay
                drop = torch.as_tensor(b["drop"], device=self.dev)[:, None, None]
                mean = recentre(pred.mstats.mean.expand_as(past[:, : PAST - K]).clone(), -past[:, :1])
                past = torch.cat([torch.where(drop, mean, past[:, : PAST - K]), past[:, PAST - K :]], dim=1)
            mods = self.modules(v, gid)
            raw, losses = None, {}
            if self.c.modes or (self.c.noise and cfg.best_of > 1):
                loss, pose, vel, acc, raw, pick = self.best_of_rollout(pred, past, music, fut, before, noise, gid, v)
                losses["pick"] = pick
                loss = loss + cfg.pick_weight * pick
            else:
                out = rollout(pred, past, music, R, noise=None if noise is None else noise[:, :, 0], **mods)
                loss, pose, vel, acc = self.recon(out, fut, before, "pred")
            losses.update({"pose": pose, "vel": vel, "acc": acc, "rollout": torch.tensor(float(R))})
            if mods["rb"] is not None and cfg.raw_weight > 0:  # the predictor's own output, before RB
                if raw is None:
                    nz = None if noise is None else noise[:, 0, 0]
                    first = generation_step(
                        pred, past, music[:, :MUSIC], noise=nz, **{**mods, "rb": None, "bank": None}
                    )
                    raw = self.recon(first, fut[:, :K], before, "pred")[0]
                losses["raw"] = raw
                loss = loss + cfg.raw_weight * raw
            return {"loss": loss, **losses}

        self.loop(
            f"s3_{v}",
            params,
            cfg.s3_steps(v),
            sample,
            step,
            cfg.lr,
            probe=(lambda n: self.probe(v, n)) if cfg.probe_every else None,
        )

    def best_of_rollout(
        self,
        pred: Predictor,
        past: torch.Tensor,
        music: torch.Tensor,
        fut: torch.Tensor,
        before: torch.Tensor,
        noise: torch.Tensor | None,
        gid: torch.Tensor,
        v: str,
    ) -> list[torch.Tensor]:
        """R steps (noise (B,R,M,noise)); at each, the predictor's hypotheses (c.modes) or best_of noise draws per sample from one predictor
        pass; the one closest to the truth is scored and fed on (winner takes all: every true future gets a
        hypothesis near it, so none has to be the mean of all) -> (loss, pose, vel, acc, raw, pick) means over
        samples and steps; raw: the loss of the chosen future before RB; pick: the cross-entropy of the hypotheses'
        probabilities against the winner (0 without c.modes)."""
        R = fut.shape[1] // K
        mods = self.modules(v, gid)
        self.rot_vstd = torch.as_tensor(self.stats["vel_std"][:ROT], dtype=torch.float32, device=self.dev)
        frames, prev_true, terms, raws, picks = past, before, [], [], []
        for r in range(R):
            truth = fut[:, r * K : (r + 1) * K]
            prev = (frames[:, -2:], prev_true)

            def choose(
                draws, prev=prev, truth=truth
            ):  # world futures (B,M,K,219) -> (B,) the draw nearest the truth in pose and velocity
                with torch.no_grad():  # over their stds (every hypothesis moves as the data moves, so the nearest is
                    # not the stillest; noise draws of a regressor are scored the same way)
                    own = torch.cat([prev[0][:, None, -1:].expand(-1, draws.shape[1], -1, -1), draws], dim=2)
                    true = torch.cat([prev[1][:, -1:], truth], dim=1)[:, None]
                    a = (own.diff(dim=2)[..., :ROT] / self.rot_vstd).flatten(2)
                    t = (true.diff(dim=2)[..., :ROT] / self.rot_vstd).flatten(2)
                    pose = ((draws - truth[:, None])[..., :ROT] / pred.mstats.std[:ROT]).pow(2).mean((-1, -2))
                    return (pose + (a - t).pow(2).mean(-1)).argmin(1)

            nz = None if self.c.modes else noise[:, r]
            new, raw, pick = generation_step(
                pred, frames[:, -PAST:], music[:, r * K : r * K + MUSIC], noise=nz, choose=choose, **mods
            )
            terms.append(self.recon(new, truth, prev, "pred"))
            raws.append(self.recon(raw, truth, prev, "pred")[0])
            picks.append(pick)
            frames = torch.cat([frames, new], dim=1)
            prev_true = fut[:, (r + 1) * K - 2 : (r + 1) * K]
        return [torch.stack([t[i] for t in terms]).mean() for i in range(4)] + [
            torch.stack(raws).mean(),
            torch.stack(picks).mean(),
        ]

    def probe_data(self) -> list[np.ndarray]:
        """-> fixed held-out probe inputs: pasts (S,120,219), their songs' music (S,240+L,35), the truth that follows
        (S,L,219), and 8 music windows (8,240,35) from other songs (the one-step music probe)."""
        if hasattr(self, "_probe"):
            return self._probe
        rng = np.random.default_rng(123)
        pool = [s for s in self.win.held_out if s.feat is not None] or self.win.paired
        L = min(10 * D.FPS, min(len(s.motion) for s in pool) - PAST - 1)
        L -= L % K
        pasts, musics, truths = [], [], []
        for j in range(4):
            s = pool[j % len(pool)]
            t0 = int(rng.integers(0, len(s.motion) - PAST - L))
            x = D.recentre(s.motion[t0 : t0 + PAST + L])
            pasts.append(x[:PAST]), truths.append(x[PAST:])
            musics.append(D.music_window(s.feat, s.offset + t0, 1.0, MUSIC + L - K, self.win.feat_mean))
        other = []
        for j in range(8):
            s = pool[(j * 3 + 1) % len(pool)]
            t0 = int(rng.integers(0, max(1, len(s.feat) - MUSIC)))
            other.append(D.music_window(s.feat, t0, 1.0, MUSIC, self.win.feat_mean))
        self._probe = [np.stack(pasts), np.stack(musics), np.stack(truths), np.stack(other)]
        return self._probe

    def probe(self, v: str, step: int) -> None:
        """logs, for predictor variant v: the one-step music probe (mean change of a prediction across 8 music windows
        over its mean frame-to-frame change) and a 10-s rollout from 4 held-out pasts: speed and jitter of its
        rotations against the truth's, and music sensitivity (the 4 pasts with their songs swapped)."""
        pasts, musics, truths, other = self.probe_data()
        pred = self.preds[v]
        was = pred.training
        pred.eval()
        with torch.no_grad():
            gid = torch.full((len(other),), len(self.genres), device=self.dev)
            (p,) = self.tensor(np.repeat(pasts[:1], len(other), 0))
            (o,) = self.tensor(other)
            g = torch.Generator().manual_seed(0)
            nz = lambda n, *shape: torch.randn(n, *shape, self.c.noise, generator=g) if self.c.noise else None
            y = generation_step(
                pred, p, o, noise=nz(1).expand(len(o), -1) if self.c.noise else None, **self.modules(v, gid)
            )[..., :ROT]
            change = (y[:, None] - y[None]).abs().mean((2, 3)).sum() / (len(y) * (len(y) - 1))
            music_probe = float(change / (y[:, 1:] - y[:, :-1]).abs().mean())
            P, Mu, T = self.tensor(pasts, musics, truths)
            gid = torch.full((len(P),), len(self.genres), device=self.dev)
            steps = T.shape[1] // K
            noise = nz(len(P), steps)
            gen = rollout(pred, P, Mu, steps, noise=noise, **self.modules(v, gid))
            swapped = rollout(pred, P, Mu.roll(1, 0), steps, noise=noise, **self.modules(v, gid))
        pred.train(was)
        g, t, sw = gen[..., :ROT].numpy(), T[..., :ROT].numpy(), swapped[..., :ROT].numpy()
        speed = float(np.abs(np.diff(g, axis=1)).mean() / np.abs(np.diff(t, axis=1)).mean())
        jit = lambda x: float(
            (np.abs(np.diff(x, axis=1)).sum(-1)[:, :-9].mean()) / (np.abs(x[:, 10:] - x[:, :-10]).sum(-1).mean() / 10)
        )
        half = g.shape[1] // 2
        apart = np.abs(g[:, half:] - sw[:, half:]).mean()
        rng = np.random.default_rng(0)
        i, j = rng.integers(0, g.shape[1], 256), rng.integers(0, g.shape[1], 256)
        within = np.abs(g[:, i] - g[:, j]).mean()
        vals = {
            "music_probe": music_probe,
            "roll_speed_ratio": speed,
            "roll_jitter": jit(g),
            "gt_jitter": jit(t),
            "music_sensitivity": float(apart / max(within, 1e-9)),
        }
        self.record(f"s3_{v}_probe", step, **vals)
        self.log(f"s3_{v} probe at step {step}: " + " ".join(f"{k} {x:.3f}" for k, x in vals.items()))

    def import_banks(self, need: tuple[str, ...] = ()) -> None:
        """waits until the run in banks_from has finished stage 2 (and `need`), then takes its RB, TB and banks."""
        path = Path(self.cfg.banks_from) / "ckpt.pt"
        while True:
            ck = load_checkpoint(path, self.dev) if path.exists() else None
            if ck and "s2" in ck["done"] and all(n in ck["done"] for n in need):
                break
            self.log(f"waiting for {path} to finish s2{' and ' + ', '.join(need) if need else ''}")
            time.sleep(60)
        for k in ("motion_mean", "motion_std"):  # the banks see motion only
            if not np.allclose(np.asarray(ck["stats"][k]), np.asarray(self.stats[k]), atol=1e-5):
                raise ValueError(f"{path}: its {k} differs from this run's: not the same data and seed")
        self.rb.load_state_dict(ck["rb"])
        self.tb.load_state_dict(ck["tb"])
        self.banks, self.keys, self.values = ck["banks"], ck["keys"], ck["values"]
        self.done += [s for s in S1_STAGES if s not in self.done]
        self.imported = list(need)
        self.save()
        self.log(f"took RB, TB and banks from {path} (its stages {ck['done']})")


def concat(batches: list[dict]) -> dict:
    """the batches {name: array (B,...)} of several ranks -> one batch of them all, in rank order."""
    return batches[0] if len(batches) == 1 else {k: np.concatenate([b[k] for b in batches]) for k in batches[0]}


def dim_weights(y_weight: float, xz_weight: float, device: str | torch.device = "cpu") -> torch.Tensor:
    """-> (219,) loss weight per model-space dim: rotations 1, root y y_weight, root x,z xz_weight."""
    w = torch.ones(ROT + 3, device=device)
    w[ROT] = w[ROT + 2] = xz_weight
    w[ROT + 1] = y_weight
    return w


def recon_loss(
    a: torch.Tensor,
    b: torch.Tensor,
    std: torch.Tensor,
    vstd: torch.Tensor,
    astd: torch.Tensor,
    w_pose: torch.Tensor,
    w_motion: torch.Tensor,
    vel_weight: float = 1.0,
    acc_weight: float = 1.0,
    before: torch.Tensor | tuple[torch.Tensor, torch.Tensor] | None = None,
    frame_w: torch.Tensor | None = None,
    per_sample: bool = False,
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor]:
    """raw (B,T,219) output a, target b (+ the 2 frames before each: before (B,2,219) for both, or a pair
    (a's, b's)) -> (loss, pose, vel, acc), each a mean, or with per_sample each (B,).

    Weighted MSE of poses over the pose std (w_pose per dim, frame_w (T,) per frame), of frame differences over the
    velocity std and of second differences over the acceleration std (w_motion per dim). Every term compares the
    output with the one true frame at the same time: none rewards motion in a direction the truth does not take."""
    dims = (1, 2) if per_sample else (0, 1, 2)
    fw = torch.ones(a.shape[1], device=a.device) if frame_w is None else frame_w
    pose = ((((a - b) / std) ** 2) * w_pose * fw[:, None]).mean(dims) / w_pose.mean()
    if before is not None:
        ba, bb = before if isinstance(before, tuple) else (before, before)
        a, b = torch.cat([ba, a], 1), torch.cat([bb, b], 1)
        fw = torch.cat([fw[:1].expand(ba.shape[1]), fw])
    dv = (a[:, 1:] - a[:, :-1]) - (b[:, 1:] - b[:, :-1])
    vel = ((((dv / vstd) ** 2) * w_motion) * fw[1:, None]).mean(dims) / w_motion.mean()
    da = dv[:, 1:] - dv[:, :-1]
    acc = ((((da / astd) ** 2) * w_motion) * fw[2:, None]).mean(dims) / w_motion.mean()
    return pose + vel_weight * vel + acc_weight * acc, pose, vel, acc


def soft_project_weights(rb: RefineBank, x: torch.Tensor, bank: torch.Tensor) -> torch.Tensor:
    """RB, windows (B,120,219), bank (N,Z) -> projection weights (B,n,N)."""
    return rb.project(rb.encode(x), bank)[1]


def affinity_centres(x: np.ndarray, n_target: int, rng: np.random.Generator, tries: int = 8) -> np.ndarray:
    """windows (M,F) -> indices of about n_target affinity-propagation exemplars (bisection on the preference,
    as a percentile of the off-diagonal similarities)."""
    from sklearn.cluster import AffinityPropagation

    x = x.astype(np.float64)
    sq = (x**2).sum(1)
    S = np.minimum(-(sq[:, None] + sq[None, :] - 2 * x @ x.T), 0.0)
    off = S[~np.eye(len(x), dtype=bool)]
    lo, hi, best = 0.0, 100.0, None
    for _ in range(tries):
        q = 0.5 * (lo + hi)
        ap = AffinityPropagation(
            affinity="precomputed",
            preference=float(np.percentile(off, q)),
            random_state=0,
            max_iter=200,
            convergence_iter=15,
            damping=0.7,
        ).fit(S)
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


def train(cfg: dict | TrainConfig, out: str | Path, draw_ranks: tuple[int, ...] | None = None) -> "Run":
    """config dict or TrainConfig, run dir -> the finished Run (trains every missing stage, resuming; under
    torchrun, this rank's part of it)."""
    cfg = cfg if isinstance(cfg, TrainConfig) else TrainConfig.from_dict(cfg)
    torch.set_num_threads(cfg.threads)
    torch.manual_seed(cfg.seed)
    run = Run(cfg, out, draw_ranks)
    run.log(f"config {json.dumps(asdict(cfg))}")
    run.load_data()
    run.build()
    run.resume()
    if not cfg.banks_from:
        run.stage_ae()
        run.stage_init()
        run.stage_vq()
        run.stage_tb()
        run.stage_s2()
    if cfg.banks_from and "s2" not in run.done and any(d.startswith("s3_") for d in run.done):
        run.import_banks()  # banks redone (--redo s2) after this run's predictors trained: take them again
    for v in [v for v in VARIANTS if v in cfg.variants]:
        if cfg.banks_from and v != "baseline" and f"s3_{v}" not in run.done:  # baseline needs no bank
            need = ("s3_full",) if v == "tb" and "full" not in cfg.variants else ()  # tb reuses full's read decoder
            if "s2" not in run.done or not set(need) <= set(getattr(run, "imported", [])):
                run.import_banks(need)
        run.stage_s3(v)
    run.log(f"training done in {time.time() - run.t0:.0f} s (this process)")
    return run


def redo(out: Path, stage: str) -> None:
    """run dir, stage -> its checkpoint with that stage marked not done (nothing else changes), so the next train()
    trains it again from the weights it holds."""
    path = out / "ckpt.pt"
    ck = load_checkpoint(path)
    if stage not in ck["done"]:
        raise ValueError(f"{path}: stage {stage} is not done, nothing to redo (done: {ck['done']})")
    ck["done"] = [s for s in ck["done"] if s != stage]
    ck["cur"] = None
    torch.save(ck, path)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--config", required=True)
    ap.add_argument("--out", required=True)
    ap.add_argument("--no-export", action="store_true")
    ap.add_argument(
        "--redo",
        choices=["s2"],
        help="train this stage again from the checkpoint's weights (its config's "
        "steps), keeping the later stages (a run with banks_from imports "
        "the banks again)",
    )
    a = ap.parse_args()
    cfg = TrainConfig.from_dict(json.loads(Path(a.config).read_text()))
    rank = dist.setup()[0]
    if a.redo and rank == 0:
        redo(Path(a.out), a.redo)
    dist.barrier()  # the redo is written before any rank reads the checkpoint
    run = train(cfg, a.out)
    if not a.no_export and run.lead:
        from .export import export

        export([Path(a.out)], Path(a.out) / "export", log=run.log)
    dist.close()


if __name__ == "__main__":
    main()
