"""Train every stage from scratch (or resume), then export.  python -m nonstop.train.train --config configs/tiny.json --out runs/tiny

Stages (Sun et al. 2022):
  s1_ae    warm-up autoencoder E,D (continuous latents), so the bank init can encode windows
  s1_init  bank init: affinity-propagation centres of l-frame windows, encoded and averaged over frames (per genre + all)
  s1_vq    E, D, banks with nearest-code projection: recon + ||sg[z]-z'||^2 + commit_weight ||z-sg[z']||^2
           (straight-through)
  s1_tb    TB keys/values: decode each code, encode first half -> key, second half -> value; banks frozen from here
  s2       E, D with the soft (cosine) projection on reconstruction (denoising: noisy input, clean target)
  s3_<v>   predictor variants baseline, rb, full, tb, banks frozen: rollouts of the app's generation step
           (model.generation_step) on the model's own output, scored per frame against the truth on pose,
           velocity and acceleration (every term has one right answer per frame)
Every stage checkpoints to <out>/ckpt.pt (atomic) and resumes from it. Logs: <out>/log.txt, <out>/losses.jsonl.
Several processes: torchrun --nproc_per_node N -m nonstop.train.train ... (nonstop.train.dist: each rank draws its own batch of
the config's size, DDP averages the gradients, rank 0 logs and checkpoints; a run resumes with any N).
A second process can train some predictors beside the first (config "variants", "banks_from": it waits for the
banks of that run); nonstop.ship.export takes both runs.

The file reads in the order the data flows: the config (TrainConfig: every hyper-parameter, its default the shipped
value; configs/*.json state what differs, "inherits" names a config to start from), the run dir and its logs, the data, the models and their losses, the
optimiser and its schedule, the loop every stage runs, the checkpoint, the stages in the order they run, and train(),
which runs them.
"""

import argparse
import json
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field, fields
from functools import partial
from pathlib import Path
from typing import TextIO

import numpy as np
import torch

from nonstop.data.windows import (
    Windows,
    feature_stats,
    load_dataset,
    make_fixture,
    match_anchors,
    motion_stats,
    music_window,
    velocity_stats,
)
from nonstop.data.windows import recentre as recentre_window
from nonstop.eval.run_report import joint_angle_error, trans_error_cm
from nonstop.model.networks import (
    Config,
    Predictor,
    RefineBank,
    TransitBank,
    code_halves,
    count_params,
    generation_step,
    nearest_project,
    recentre,
)
from nonstop.model.rollout import rollout
from nonstop.ship.export import export
from nonstop.spec import (
    FPS,
    FUTURE,  # spec/motion.json "future_frames": the frames one generation step adds
    MUSIC,
    PAST,
    ROT,
)
from nonstop.train import dist
from nonstop.train.checkpoint import VARIANTS, load_checkpoint, step_modules, uses_tb

BANK_STAGES = ("s1_ae", "s1_init", "s1_vq", "s1_tb", "s2")  # what a run with banks_from takes from that run

# ---------------------------------------------------------------------------------------------------------------
# config


# the frame-time predictor with RefineBank and TransitBank around it, which trains TB's read decoder (stage s3_full,
# predictor_full.onnx): the variant this module calls "full". Not the app variant "full" that models/ ships since
# 0.8.0, which the beat-time chooser dances (ship.store.drop_beat_time_predictor drops this predictor there). The
# written name stays "full" (configs, checkpoints, the manifest): only the code's name is its own.
FRAME_FULL = "full"


@dataclass
class TrainConfig:
    """The training config: every hyper-parameter, its default the shipped run's value (configs/ship.json states
    nothing else). configs/*.json state what differs; an unknown key is an error. The dict-valued keys (model, batch,
    steps, fixture) merge key by key over the defaults."""

    data: str = "../data"  # data dir (motion/, features/) or "fixture"
    fixture: dict = field(default_factory=dict)  # make_fixture arguments when data is "fixture"
    seed: int = 0
    threads: int = 1  # torch CPU threads
    model: dict = field(default_factory=lambda: asdict(Config()))  # model.Config fields: its defaults, shipped
    batch: dict = field(default_factory=lambda: {"rb": 32, "pred": 16})  # windows per rank and step
    steps: dict = field(
        default_factory=lambda: {"ae": 1200, "vq": 500, "s2": 1600, "s3": {"full": 1000, "tb": 500}}
    )  # s3: int or per variant
    lr: float = 1e-3
    lr_s2: float = 5e-4
    warmup: int = 50  # every stage: steps of linear learning-rate warm-up
    lr_floor: float = 0.1  # every stage: the cosine schedule ends at this share of the stage's lr
    weight_decay: float = 0.01  # AdamW
    grad_clip: float = 1.0  # gradient norm clip
    ap_samples: int = 1000  # windows per bank for affinity propagation
    commit_weight: float = 0.2  # s1_vq: weight of the commitment term ||z - sg[z']||^2
    noise_sigma: float = 0.1  # RB input noise (raw units), uniform in [0, sigma] per window, every RB stage
    p_all: float = 0.5  # RB stages: probability of the all-genre bank
    p_all_pred: float = 0.3  # s3: the same
    mirror: bool = True  # left-right mirroring
    tempo: float = 0.1  # +-10% tempo stretch of music and motion together
    log_every: int = 50
    reset_every: int = 100  # s1_vq dead-code reset period (steps)
    ckpt_seconds: float = 90
    held_every: int = 400  # RB held-out reconstruction log period (steps; 0: off)
    vel_weight: float = 2.0  # velocity term (over the velocity std)
    acc_weight: float = 1.0  # acceleration term (over the acceleration std)
    trans_weight: float = 8.0  # predictor: root translation weight (y in the pose term; x,y,z in vel/acc)
    last_weight: float = 3.0  # RB: extra weight on the last future_frames frames of a window (the ones a step keeps)
    raw_weight: float = 0.5  # rb/full: weight of the predictor's own output before RB
    past_drop: float = 0.2  # s3: probability that a sample's past, but its last future_frames, is the mean pose
    rollout: list = field(default_factory=lambda: [[0, 1], [400, 2]])  # s3: [[from_step, own_output_steps], ...]
    probe_every: int = 500  # s3: music probe + rollout probe period (steps; 0: off)
    best_of: int = 1  # s3 with a noise input: draws per sample, the closest one is scored
    pick_weight: float = 0.1  # s3 with hypotheses (model.modes): weight of learning which one wins
    variants: list = field(default_factory=lambda: ["full", "tb"])  # s3 variants this run trains
    banks_from: str = ""  # run dir whose RB/TB/banks this run uses instead of training its own
    full_trains_read: bool = True  # s3_full also trains TB's read decoder (tb reuses it frozen)
    app_variant: str = "full"  # what the page's Nonstop mode and the CLI default run

    @staticmethod
    def from_dict(d: dict) -> "TrainConfig":
        """a config dict (load_config's) -> the config: its keys over the defaults; "model" resolved to every
        model.Config field."""
        known = {f.name for f in fields(TrainConfig)}
        unknown = sorted(set(d) - known)
        if unknown:
            raise ValueError(f"training config: unknown key(s) {unknown}; known: {sorted(known)}")
        cfg = TrainConfig(**merge(asdict(TrainConfig()), d))
        cfg.model = asdict(Config.from_dict(cfg.model))  # checks the model keys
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
        if isinstance(s, dict) and v not in s:
            raise ValueError(f"training config: variant {v!r} has no steps (steps.s3 {s})")
        return int(s[v] if isinstance(s, dict) else s)

    def rollout_steps(self, step: int) -> int:
        r = 1
        for start, n in self.rollout:
            if step >= start:
                r = int(n)
        return r


def merge(base: dict, over: dict) -> dict:
    """config dicts -> base with over's keys; a dict under both (model, batch, steps, fixture) merges key by key."""
    out = dict(base)
    for k, v in over.items():
        out[k] = {**base[k], **v} if isinstance(v, dict) and isinstance(base.get(k), dict) else v
    return out


def load_config(path: str | Path, _seen: tuple[Path, ...] = ()) -> dict:
    """configs/<name>.json -> its config dict, over the one it "inherits" (a path relative to it) when it names one."""
    path = Path(path)
    if path.resolve() in _seen:
        raise ValueError(f"{path}: inherits itself ({' -> '.join(str(p) for p in _seen)})")
    try:
        d = json.loads(path.read_text())
    except (OSError, ValueError) as e:
        raise ValueError(f"{path}: unreadable config ({e})") from e
    parent = d.pop("inherits", None)
    return merge(load_config(path.parent / parent, (*_seen, path.resolve())), d) if parent else d


# ---------------------------------------------------------------------------------------------------------------
# the run dir: this process's part in it, its logs, how far training got


@dataclass
class Run:
    """A run dir and this process's part in it. Rank 0 logs and checkpoints; done and cur are the checkpoint's."""

    out: Path
    rank: int
    world: int
    dev: torch.device
    draw_ranks: tuple[int, ...]  # the ranks whose batches this process draws and trains on together
    t0: float
    log_f: TextIO | None  # rank 0: log.txt
    loss_f: TextIO | None  # rank 0: losses.jsonl
    done: list[str] = field(default_factory=list)  # finished stages
    cur: dict | None = None  # the stage in progress: {stage, step, opt (optimizer state), rng (rank 0's)}
    imported: list[str] = field(default_factory=list)  # banks_from: the stages waited for at the last import

    @property
    def lead(self) -> bool:
        return self.rank == 0


def open_run(out: str | Path, draw_ranks: tuple[int, ...] | None = None) -> Run:
    """run dir (created), draw_ranks (default: this process's rank; one process given (0, 1) takes the step that 2
    ranks take together) -> the Run, its logs open on rank 0."""
    rank, world, dev = dist.setup()
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    lead = rank == 0
    return Run(
        out,
        rank,
        world,
        dev,
        draw_ranks or (rank,),
        time.time(),
        open(out / "log.txt", "a") if lead else None,
        open(out / "losses.jsonl", "a") if lead else None,
    )


def log(run: Run, msg: str) -> None:
    """rank 0: msg, time-stamped -> stdout and log.txt."""
    if not run.lead:
        return
    line = f"[{time.strftime('%H:%M:%S')}] {msg}"
    print(line, flush=True)
    run.log_f.write(line + "\n")
    run.log_f.flush()


def record(run: Run, stage: str, step: int, **losses: float) -> None:
    """appends one row to losses.jsonl; a non-finite loss stops training on every rank."""
    for k, v in losses.items():
        if not np.isfinite(v):
            raise FloatingPointError(f"{run.out}: loss {k} is {v} at {stage} step {step}: stopping")
    if not run.lead:
        return
    run.loss_f.write(json.dumps({"stage": stage, "step": step, "t": round(time.time() - run.t0, 1), **losses}) + "\n")
    run.loss_f.flush()


# ---------------------------------------------------------------------------------------------------------------
# data


@dataclass
class Data:
    """What training reads: the data dir, its training windows, its genres and its statistics (ckpt.pt holds the
    last two)."""

    dir: Path
    win: Windows  # the training windows
    genres: list[str]  # one bank each, then the all-genre bank
    stats: dict[str, np.ndarray]  # motion_mean, motion_std, vel_std, acc_std, feat_mean, feat_std


def load_data(cfg: TrainConfig, run: Run) -> Data:
    """config -> the data it names (a fixture: written into the run dir by rank 0) and its statistics."""
    if cfg.data == "fixture":  # written by rank 0 alone: the others wait, then read the same files
        data_dir = run.out / "fixture_data"
        if run.lead:
            make_fixture(data_dir, **cfg.fixture)
        dist.barrier()
    else:
        data_dir = Path(cfg.data)
    seqs = load_dataset(data_dir)
    genres = sorted({s.genre for s in seqs if s.genre != "unknown" and s.split != "test"})
    if not any(s.feat is not None and s.split == "train" for s in seqs):
        raise ValueError(f"{data_dir}: no training motion has features in {data_dir / 'features'}")
    fmean, fstd = feature_stats(seqs)
    win = Windows(seqs, genres, fmean, cfg.mirror, cfg.tempo)
    mmean, mstd = motion_stats(win, np.random.default_rng(cfg.seed))
    vstd, astd = velocity_stats(win, np.random.default_rng(cfg.seed))
    stats = {
        "motion_mean": mmean,
        "motion_std": mstd,
        "vel_std": vstd,
        "acc_std": astd,
        "feat_mean": fmean,
        "feat_std": fstd,
    }
    mins = {g: sum(len(s.motion) for s in seqs if s.genre == g) / FPS / 60 for g in sorted({s.genre for s in seqs})}
    log(
        run,
        f"data {data_dir}: {len(seqs)} sequences ({len(win.paired)} paired train, "
        f"{len(win.motion)} bank train, {len(win.held_out)} held out); minutes per genre "
        + ", ".join(f"{g} {n:.1f}" for g, n in mins.items()),
    )
    return Data(data_dir, win, genres, stats)


def held_windows(win: Windows) -> np.ndarray:
    """-> 64 fixed held-out windows (64,120,219) (bank training windows when nothing is held out)."""
    pool = win.held_out or win.motion
    rng = np.random.default_rng(77)
    return np.stack([win.rb_window(pool[i], rng, False) for i in rng.integers(0, len(pool), 64)])


def probe_inputs(win: Windows) -> list[np.ndarray]:
    """-> fixed held-out probe inputs: pasts (S,120,219), their songs' music (S,240+L,35), the truth that follows
    (S,L,219), and 8 music windows (8,240,35) from other songs (the one-step music probe)."""
    rng = np.random.default_rng(123)
    pool = [s for s in win.held_out if s.feat is not None] or win.paired
    L = min(10 * FPS, min(len(s.motion) for s in pool) - PAST - 1)
    L -= L % FUTURE
    pasts, musics, truths = [], [], []
    for j in range(4):
        s = pool[j % len(pool)]
        t0 = int(rng.integers(0, len(s.motion) - PAST - L))
        x = recentre_window(s.motion[t0 : t0 + PAST + L])
        pasts.append(x[:PAST]), truths.append(x[PAST:])
        musics.append(music_window(s.feat, s.offset + t0, 1.0, MUSIC + L - FUTURE, win.feat_mean))
    other = []
    for j in range(8):
        s = pool[(j * 3 + 1) % len(pool)]
        t0 = int(rng.integers(0, max(1, len(s.feat) - MUSIC)))
        other.append(music_window(s.feat, t0, 1.0, MUSIC, win.feat_mean))
    return [np.stack(pasts), np.stack(musics), np.stack(truths), np.stack(other)]


def tensors(dev: torch.device, *xs: np.ndarray) -> list[torch.Tensor]:
    """arrays -> float32 tensors on dev."""
    return [torch.as_tensor(x, dtype=torch.float32, device=dev) for x in xs]


def concat(batches: list[dict]) -> dict:
    """the batches {name: array (B,...)} of several ranks -> one batch of them all, in rank order."""
    return batches[0] if len(batches) == 1 else {k: np.concatenate([b[k] for b in batches]) for k in batches[0]}


# ---------------------------------------------------------------------------------------------------------------
# models and their losses


@dataclass
class Models:
    """What the stages train, as ckpt.pt holds it: RefineBank, TransitBank, a predictor per variant, and per bank
    (G = genres + all) its codes, TB keys and TB values (G,N,Z)."""

    config: Config
    rb: RefineBank
    tb: TransitBank
    preds: dict[str, Predictor]
    banks: torch.Tensor
    keys: torch.Tensor
    values: torch.Tensor


def build_models(cfg: TrainConfig, data: Data, dev: torch.device) -> Models:
    """config, data -> fresh models on dev, normalised with the data's stats (and the hypotheses' anchors drawn from
    it when the model has modes); banks, keys and values zero."""
    c = Config.from_dict(cfg.model)
    G = len(data.genres) + 1  # + the all-genre bank (last)
    rb = RefineBank(c).to(dev)
    tb = TransitBank(c).to(dev)
    preds = {v: Predictor(c, uses_tb(v)).to(dev) for v in VARIANTS}
    st = data.stats
    for mod in [rb.E, rb.D, tb.E] + [p for p in preds.values()]:
        (mod.mstats if isinstance(mod, Predictor) else mod.stats).set(st["motion_mean"], st["motion_std"])
    for p in preds.values():
        p.fstats.set(st["feat_mean"], st["feat_std"])
        p.vstats.set(np.zeros_like(st["vel_std"]), st["vel_std"])
    if c.modes:  # the hypotheses' anchors: true futures in the training data (data.match_anchors)
        rng = np.random.default_rng(cfg.seed + 1)
        anchors, starts = (torch.as_tensor(a, device=dev) for a in match_anchors(data.win, c.modes, rng))
        for p in preds.values():
            p.anchors.copy_(anchors)
            p.starts.copy_(starts)
    banks = torch.zeros(G, c.bank, c.z, device=dev)
    return Models(c, rb, tb, preds, banks, torch.zeros_like(banks), torch.zeros_like(banks))


def modules(models: Models, v: str, gid: torch.Tensor) -> dict:
    """variant, bank index (B,) -> the generation_step keyword arguments that variant runs with."""
    return step_modules(v, models.rb, models.tb, models.banks[gid], models.keys[gid], models.values[gid])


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


def recon_fn(cfg: TrainConfig, stats: dict, rb: RefineBank, dev: torch.device) -> Callable:
    """config, data stats, RefineBank (its pose std) -> recon(a, b, before=None, who="rb", per_sample=False): raw
    output a, target b (B,T,219) (+ the 2 frames before both) -> (loss, pose, vel, acc); see recon_loss.
    who "rb": rotations only (translation passes RB unchanged), the last future_frames of a window weighted up;
    who "pred": rotations + root y in the pose term, translation in velocity and acceleration."""
    vstd, astd = tensors(dev, stats["vel_std"], stats["acc_std"])
    w_pose = {"rb": dim_weights(0.0, 0.0, dev), "pred": dim_weights(cfg.trans_weight, 0.0, dev)}
    w_motion = {"rb": dim_weights(0.0, 0.0, dev), "pred": dim_weights(cfg.trans_weight, cfg.trans_weight, dev)}
    fw = torch.ones(PAST, device=dev)
    fw[PAST - FUTURE :] += cfg.last_weight
    frame_w = fw / fw.mean()

    def recon(a, b, before=None, who="rb", per_sample=False):
        return recon_loss(
            a,
            b,
            rb.E.stats.std,
            vstd,
            astd,
            w_pose[who],
            w_motion[who],
            cfg.vel_weight,
            cfg.acc_weight,
            before,
            frame_w if who == "rb" else None,
            per_sample,
        )

    return recon


# ---------------------------------------------------------------------------------------------------------------
# optimiser


def optimiser(cfg: TrainConfig, params: list[torch.nn.Parameter], lr: float) -> torch.optim.Optimizer:
    """a stage's parameters and learning rate -> its AdamW (weight_decay); schedule sets the rate at each step."""
    return torch.optim.AdamW(params, lr=lr, weight_decay=cfg.weight_decay)


def schedule(cfg: TrainConfig, lr: float, steps: int, i: int) -> float:
    """-> the learning rate at step i of a stage of `steps`: linear warm-up, then a cosine down to lr_floor * lr."""
    warm = min(1.0, (i + 1) / max(cfg.warmup, 1))
    return lr * warm * (cfg.lr_floor + (1 - cfg.lr_floor) * 0.5 * (1 + np.cos(np.pi * i / max(steps, 1))))


# ---------------------------------------------------------------------------------------------------------------
# the loop every stage runs


def stage_rng(cfg: TrainConfig, run: Run, rank: int, start: int = 0, state: dict | None = None) -> np.random.Generator:
    """-> the generator rank `rank` draws this stage's batches from, from step `start` (rank 0: the checkpoint's
    state when there is one; the others are seeded by their rank and the step, so any number of ranks resumes)."""
    if rank == 0:
        rng = np.random.default_rng(cfg.seed + len(run.done))
        if state:
            rng.bit_generator.state = state
        return rng
    return np.random.default_rng([cfg.seed + len(run.done), rank, start])


def loop(
    cfg: TrainConfig,
    run: Run,
    data: Data,
    models: Models,
    stage: str,
    params: list[torch.nn.Parameter],
    steps: int,
    sample: Callable[[np.random.Generator, int], dict],
    step_fn: Callable[[dict, int], dict],
    lr: float,
    held: np.ndarray | None = None,
    probe_fn: Callable[[int], None] | None = None,
) -> None:
    """runs step_fn(sample(rng, step), step) -> {loss: tensor, ...} for `steps` steps, resuming mid-stage, then
    marks the stage done. sample draws one rank's batch {name: array (B,...)}; a process drawing for several ranks
    trains on their batches together. Rank 0: held (fixed windows) -> RB's held-out reconstruction every held_every
    steps; probe_fn(step) every probe_every steps."""
    if stage in run.done:
        return
    opt = optimiser(cfg, params, lr)
    start, state = 0, None
    if run.cur and run.cur["stage"] == stage:
        start, state = run.cur["step"], run.cur["rng"]
        if run.cur["opt"]:
            opt.load_state_dict(run.cur["opt"])
    rngs = [stage_rng(cfg, run, r, start, state if r == 0 else None) for r in run.draw_ranks]
    step_fn = dist.wrap(params, step_fn, run.dev)
    every, last_save, t_stage = cfg.log_every, time.time(), time.time()
    log(run, f"{stage}: steps {start}..{steps}" + (f" on {run.world} ranks" if run.world > 1 else ""))
    for i in range(start, steps):
        for g in opt.param_groups:
            g["lr"] = schedule(cfg, lr, steps, i)
        losses = step_fn(concat([sample(rng, i) for rng in rngs]), i)
        opt.zero_grad(set_to_none=True)
        losses["loss"].backward()
        torch.nn.utils.clip_grad_norm_(params, cfg.grad_clip)
        opt.step()
        if i % every == 0 or i == steps - 1:
            vals = dist.mean({k: float(v.detach()) for k, v in losses.items()}, run.dev)
            if run.world > 1:
                vals["ranks_apart"] = dist.spread(params)  # 0.0: every rank holds the same weights
            record(run, stage, i, **vals)
            log(
                run,
                f"{stage} {i}/{steps} "
                + " ".join(f"{k} {v:.4f}" for k, v in vals.items())
                + f" ({(time.time() - t_stage) / (i - start + 1):.2f} s/step)",
            )
        if run.lead and held is not None and ((i + 1) % cfg.held_every == 0 or i == steps - 1):
            held_recon(run, models, stage, i + 1, held)
        if run.lead and probe_fn and ((i + 1) % cfg.probe_every == 0 or i == steps - 1 or i == start):
            probe_fn(i + 1)
        if time.time() - last_save > cfg.ckpt_seconds:
            save(cfg, run, data, models, {"stage": stage, "step": i + 1, "opt": opt, "rng": rngs[0]})
            last_save = time.time()
    run.done.append(stage)
    save(cfg, run, data, models)
    log(run, f"{stage}: done in {time.time() - t_stage:.0f} s")


# ---------------------------------------------------------------------------------------------------------------
# checkpoint


def save(cfg: TrainConfig, run: Run, data: Data, models: Models, cur: dict | None = None) -> None:
    """rank 0: everything trained so far -> <out>/ckpt.pt (atomic); cur: the stage in progress {stage, step, opt, rng}
    (None: between stages)."""
    if not run.lead:
        return
    run.cur = cur and {
        "stage": cur["stage"],
        "step": cur["step"],
        "opt": cur["opt"].state_dict() if cur["opt"] else None,
        "rng": cur["rng"].bit_generator.state if cur["rng"] else None,
    }
    state = {
        "cfg": asdict(cfg),
        "genres": data.genres,
        "stats": data.stats,
        "done": run.done,
        "cur": run.cur,
        "rb": models.rb.state_dict(),
        "tb": models.tb.state_dict(),
        "preds": {v: p.state_dict() for v, p in models.preds.items()},
        "banks": models.banks.detach(),
        "keys": models.keys,
        "values": models.values,
        "data_dir": str(data.dir),
    }
    tmp = run.out / "ckpt.pt.tmp"
    torch.save(state, tmp)
    tmp.replace(run.out / "ckpt.pt")


def resume(run: Run, models: Models) -> bool:
    """<out>/ckpt.pt, when there is one -> its weights in models, its progress in run."""
    path = run.out / "ckpt.pt"
    if not path.exists():
        return False
    ck = load_checkpoint(path, run.dev)
    models.rb.load_state_dict(ck["rb"])
    models.tb.load_state_dict(ck["tb"])
    run.done, run.cur = ck["done"], ck["cur"]
    for v, p in models.preds.items():  # a predictor whose stage has not started is built fresh from the config
        if f"s3_{v}" in run.done or (run.cur and run.cur["stage"] == f"s3_{v}"):
            p.load_state_dict(ck["preds"][v])
    models.banks, models.keys, models.values = ck["banks"], ck["keys"], ck["values"]
    log(run, f"resumed from {path}: done {run.done}, in progress {run.cur and (run.cur['stage'], run.cur['step'])}")
    return True


def import_banks(cfg: TrainConfig, run: Run, data: Data, models: Models, need: tuple[str, ...] = ()) -> None:
    """waits until the run in banks_from has finished stage 2 (and `need`), then takes its RB, TB and banks."""
    path = Path(cfg.banks_from) / "ckpt.pt"
    while True:
        ck = load_checkpoint(path, run.dev) if path.exists() else None
        if ck and "s2" in ck["done"] and all(n in ck["done"] for n in need):
            break
        log(run, f"waiting for {path} to finish s2{' and ' + ', '.join(need) if need else ''}")
        time.sleep(60)
    for k in ("motion_mean", "motion_std"):  # the banks see motion only
        if not np.allclose(np.asarray(ck["stats"][k]), np.asarray(data.stats[k]), atol=1e-5):
            raise ValueError(f"{path}: its {k} differs from this run's: not the same data and seed")
    models.rb.load_state_dict(ck["rb"])
    models.tb.load_state_dict(ck["tb"])
    models.banks, models.keys, models.values = ck["banks"], ck["keys"], ck["values"]
    run.done += [s for s in BANK_STAGES if s not in run.done]
    run.imported = list(need)
    save(cfg, run, data, models)
    log(run, f"took RB, TB and banks from {path} (its stages {ck['done']})")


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


# ---------------------------------------------------------------------------------------------------------------
# stage 1: the banks (autoencoder, bank init, VQ, TB keys and values)


def rb_sample(cfg: TrainConfig, win: Windows, rng: np.random.Generator, p_all: float = 0.5) -> dict:
    """-> one rank's RB batch: clean windows x (B,120,219), their bank gid (B,) and the noise the input gets
    (Gaussian, of a std uniform in [0, noise_sigma] per window)."""
    B, sig = cfg.batch["rb"], cfg.noise_sigma
    x, gid = win.rb_batch(rng, B, p_all=p_all)
    if sig <= 0:
        return {"x": x, "gid": gid, "noise": np.zeros_like(x)}
    noise = rng.standard_normal(x.shape, dtype=np.float32) * (rng.random((B, 1, 1)) * sig).astype(np.float32)
    return {"x": x, "gid": gid, "noise": noise}


def rb_tensors(dev: torch.device, b: dict) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """an RB batch -> (clean x, noisy x, bank index) on the device."""
    x, noise = tensors(dev, b["x"], b["noise"])
    return x, x + noise, torch.as_tensor(b["gid"], device=dev)


def soft_project_weights(rb: RefineBank, x: torch.Tensor, bank: torch.Tensor) -> torch.Tensor:
    """RB, windows (B,120,219), bank (N,Z) -> projection weights (B,n,N)."""
    return rb.project(rb.encode(x), bank)[1]


def held_recon(run: Run, models: Models, stage: str, step: int, held: np.ndarray) -> None:
    """logs RB reconstruction (deg, cm) of the fixed held-out windows held through the all-genre bank (soft
    projection; before the banks exist, through the continuous latents)."""
    banked = "s1_init" in run.done
    with torch.no_grad():
        (x,) = tensors(run.dev, held)
        z = models.rb.encode(x)
        out = models.rb.D(models.rb.project(z, models.banks[-1])[0] if banked else z).cpu().numpy()
    deg, cm = joint_angle_error(out, held), trans_error_cm(out, held)
    if banked:
        w = soft_project_weights(models.rb, x, models.banks[-1])
        ent = float(-(w * (w + 1e-12).log()).sum(-1).mean())
        used = int(torch.unique(w.argmax(-1)).numel())
        record(
            run,
            f"{stage}_held",
            step,
            top_weight=float(w.max(-1).values.mean()),
            entropy=ent,
            codes_used=used,
            scale=float(models.rb.log_scale.exp()),
        )
    kept = PAST - FUTURE  # where the window's last future_frames start: the frames a generation step keeps
    mv = float(
        np.abs(np.diff(out[:, kept:], axis=1)).mean() / max(np.abs(np.diff(held[:, kept:], axis=1)).mean(), 1e-9)
    )
    record(run, f"{stage}_held", step, recon_deg=deg, recon_cm=cm, last20_motion_ratio=mv)
    log(
        run,
        f"{stage} held-out RB recon at step {step}: {deg:.2f} deg, {cm:.1f} cm, last-20-frame motion {mv:.2f} x truth",
    )


def stage_ae(cfg: TrainConfig, run: Run, data: Data, models: Models, recon: Callable, held: np.ndarray | None) -> None:
    """s1_ae: E and D as an autoencoder on continuous latents (denoising)."""

    def step(b: dict, i: int) -> dict:
        x, xn, _ = rb_tensors(run.dev, b)
        loss, pose, vel, acc = recon(models.rb.D(models.rb.encode(xn)), x)
        return {"loss": loss, "pose": pose, "vel": vel, "acc": acc}

    params = [p for n, p in models.rb.named_parameters() if n != "log_scale"]
    sample = lambda rng, i: rb_sample(cfg, data.win, rng)
    loop(cfg, run, data, models, "s1_ae", params, cfg.steps["ae"], sample, step, cfg.lr, held)


def affinity_centres(x: np.ndarray, n_target: int, rng: np.random.Generator, tries: int = 8) -> np.ndarray:
    """windows (M,F) -> indices of about n_target affinity-propagation exemplars (bisection on the preference,
    as a percentile of the off-diagonal similarities)."""
    from sklearn.cluster import AffinityPropagation  # heavy: sklearn only for the bank init (s1_init)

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


def stage_init(cfg: TrainConfig, run: Run, data: Data, models: Models) -> None:
    """s1_init: each bank's codes: the encoded affinity-propagation centres of ap_samples windows of its genre (the
    last bank: of every genre), filled up with random windows."""
    if "s1_init" in run.done:
        return
    rng = np.random.default_rng(cfg.seed)
    N, M = models.config.bank, cfg.ap_samples
    win = data.win
    pools = [[s for s in win.motion if s.genre == g] for g in data.genres] + [win.motion]
    for g, pool in enumerate(pools):
        x = np.stack([win.rb_window(pool[j], rng, False) for j in rng.integers(0, len(pool), M)])
        centres = affinity_centres((x[:, ::10] / data.stats["motion_std"]).reshape(M, -1), N, rng)
        pick = list(centres) + list(
            rng.choice(np.setdiff1d(np.arange(M), centres), max(0, N - len(centres)), replace=False)
        )
        with torch.no_grad():
            codes = models.rb.E(tensors(run.dev, x[pick[:N]])[0]).mean(dim=1)
        models.banks[g] = codes
        dist.from_rank0(models.banks)
        name = data.genres[g] if g < len(data.genres) else "all"
        log(
            run,
            f"s1_init bank {name}: {len(pool)} sequences, AP on {M} windows -> {len(centres)} centres, "
            f"{max(0, N - len(centres))} filled with random windows",
        )
    run.done.append("s1_init")
    save(cfg, run, data, models)


def stage_vq(cfg: TrainConfig, run: Run, data: Data, models: Models, recon: Callable, held: np.ndarray | None) -> None:
    """s1_vq: E, D and the banks with the nearest code (straight-through to E); codes no rank used for reset_every
    steps are reset to current latents."""
    if "s1_vq" in run.done:
        return
    bank = models.banks = torch.nn.Parameter(models.banks.detach().clone())
    usage = torch.zeros(*bank.shape[:2], device=run.dev)
    reset_rng = np.random.default_rng(cfg.seed + 1000 + run.rank)

    def reset_dead(usage: torch.Tensor, zs: torch.Tensor) -> None:
        # codes no rank used since the last reset -> random current latents of rank 0 (+ noise); keeps every bank
        # alive
        with torch.no_grad():
            dead = (usage == 0).nonzero()
            if len(dead) and run.lead:
                pick = torch.as_tensor(reset_rng.integers(0, len(zs), len(dead)), device=run.dev)
                jitter = torch.as_tensor(reset_rng.standard_normal(zs[pick].shape, dtype=np.float32), device=run.dev)
                bank[dead[:, 0], dead[:, 1]] = zs[pick] + 0.01 * jitter
            dist.from_rank0(bank)

    def step(b: dict, i: int) -> dict:
        x, xn, gid = rb_tensors(run.dev, b)
        z = models.rb.encode(xn)
        zq, idx = nearest_project(z, bank[gid])
        rec, pose, vel, acc = recon(models.rb.D(z + (zq - z).detach()), x)  # straight-through to E
        code = (z.detach() - zq).pow(2).mean()
        commit = (z - zq.detach()).pow(2).mean()
        usage.index_put_((gid[:, None].expand_as(idx), idx), torch.ones_like(idx, dtype=torch.float), accumulate=True)
        if (i + 1) % cfg.reset_every == 0:
            reset_dead(dist.total(usage), z.detach().reshape(-1, z.shape[-1]))
            usage.zero_()
        return {"loss": rec + code + cfg.commit_weight * commit, "pose": pose, "vel": vel, "acc": acc, "code": code}

    params = [p for n, p in models.rb.named_parameters() if n != "log_scale"] + [bank]
    sample = lambda rng, i: rb_sample(cfg, data.win, rng, cfg.p_all)
    loop(cfg, run, data, models, "s1_vq", params, cfg.steps["vq"], sample, step, cfg.lr, held)
    models.banks = bank.detach()


def stage_tb(cfg: TrainConfig, run: Run, data: Data, models: Models) -> None:
    """s1_tb: TB's encoder from RB's; each code decoded, its first half encoded -> key, its second -> value."""
    if "s1_tb" in run.done:
        return
    models.tb.E.load_state_dict(models.rb.E.state_dict())
    with torch.no_grad():
        for g in range(models.banks.shape[0]):
            models.keys[g], models.values[g] = code_halves(models.rb, models.tb.E, models.banks[g])
    dist.from_rank0(models.keys, models.values)
    run.done.append("s1_tb")
    save(cfg, run, data, models)
    log(run, "s1_tb: keys/values derived; banks frozen")


# ---------------------------------------------------------------------------------------------------------------
# stage 2: RefineBank


def stage_s2(cfg: TrainConfig, run: Run, data: Data, models: Models, recon: Callable, held: np.ndarray | None) -> None:
    """s2: E and D through the soft projection onto the frozen banks (denoising)."""

    def step(b: dict, i: int) -> dict:
        x, xn, gid = rb_tensors(run.dev, b)
        # the decoder's output itself (RB's seam is fixed arithmetic on the kept frames, applied in the loop)
        loss, pose, vel, acc = recon(models.rb.D(models.rb.project(models.rb.encode(xn), models.banks[gid])[0]), x)
        return {"loss": loss, "pose": pose, "vel": vel, "acc": acc, "scale": models.rb.log_scale.exp().detach()}

    sample = lambda rng, i: rb_sample(cfg, data.win, rng, cfg.p_all)
    loop(cfg, run, data, models, "s2", list(models.rb.parameters()), cfg.steps["s2"], sample, step, cfg.lr_s2, held)


# ---------------------------------------------------------------------------------------------------------------
# stage 3: the predictors, one variant at a time


def best_of_rollout(
    models: Models,
    recon: Callable,
    rot_vstd: torch.Tensor,
    pred: Predictor,
    past: torch.Tensor,
    music: torch.Tensor,
    fut: torch.Tensor,
    before: torch.Tensor,
    noise: torch.Tensor | None,
    gid: torch.Tensor,
    v: str,
) -> list[torch.Tensor]:
    """R steps (noise (B,R,M,noise)); at each, the predictor's hypotheses (model.modes) or best_of noise draws per
    sample from one predictor pass; the one closest to the truth is scored and fed on (winner takes all: every true
    future gets a hypothesis near it, so none has to be the mean of all) -> (loss, pose, vel, acc, raw, pick) means
    over samples and steps; raw: the loss of the chosen future before RB; pick: the cross-entropy of the hypotheses'
    probabilities against the winner (0 without modes). rot_vstd: (216,) the rotations' velocity std."""
    R = fut.shape[1] // FUTURE
    mods = modules(models, v, gid)
    frames, prev_true, terms, raws, picks = past, before, [], [], []
    for r in range(R):
        truth = fut[:, r * FUTURE : (r + 1) * FUTURE]
        prev = (frames[:, -2:], prev_true)

        def choose(draws, prev=prev, truth=truth):
            # world futures (B,M,20,219) -> (B,) the draw nearest the truth in pose and velocity over their stds (every
            # hypothesis moves as the data moves, so the nearest is not the stillest; noise draws of a regressor are
            # scored the same way)
            with torch.no_grad():
                own = torch.cat([prev[0][:, None, -1:].expand(-1, draws.shape[1], -1, -1), draws], dim=2)
                true = torch.cat([prev[1][:, -1:], truth], dim=1)[:, None]
                a = (own.diff(dim=2)[..., :ROT] / rot_vstd).flatten(2)
                t = (true.diff(dim=2)[..., :ROT] / rot_vstd).flatten(2)
                pose = ((draws - truth[:, None])[..., :ROT] / pred.mstats.std[:ROT]).pow(2).mean((-1, -2))
                return (pose + (a - t).pow(2).mean(-1)).argmin(1)

        nz = None if models.config.modes else noise[:, r]
        new, raw, pick = generation_step(
            pred,
            frames[:, -PAST:],
            music[:, r * FUTURE : r * FUTURE + MUSIC],
            noise=nz,
            choose=choose,
            **mods,
        )
        terms.append(recon(new, truth, prev, "pred"))
        raws.append(recon(raw, truth, prev, "pred")[0])
        picks.append(pick)
        frames = torch.cat([frames, new], dim=1)
        prev_true = fut[:, (r + 1) * FUTURE - 2 : (r + 1) * FUTURE]
    return [torch.stack([t[i] for t in terms]).mean() for i in range(4)] + [
        torch.stack(raws).mean(),
        torch.stack(picks).mean(),
    ]


def probe(run: Run, data: Data, models: Models, inputs: list[np.ndarray], v: str, step: int) -> None:
    """logs, for predictor variant v: the one-step music probe (mean change of a prediction across 8 music windows
    over its mean frame-to-frame change) and a 10-s rollout from 4 held-out pasts (probe_inputs): speed and jitter of
    its rotations against the truth's, and music sensitivity (the 4 pasts with their songs swapped)."""
    pasts, musics, truths, other = inputs
    pred = models.preds[v]
    was = pred.training
    pred.eval()
    with torch.no_grad():
        gid = torch.full((len(other),), len(data.genres), device=run.dev)
        (p,) = tensors(run.dev, np.repeat(pasts[:1], len(other), 0))
        (o,) = tensors(run.dev, other)
        g = torch.Generator().manual_seed(0)
        nz = lambda n, *shape: torch.randn(n, *shape, models.config.noise, generator=g) if models.config.noise else None
        y = generation_step(
            pred, p, o, noise=nz(1).expand(len(o), -1) if models.config.noise else None, **modules(models, v, gid)
        )[..., :ROT]
        change = (y[:, None] - y[None]).abs().mean((2, 3)).sum() / (len(y) * (len(y) - 1))
        music_probe = float(change / (y[:, 1:] - y[:, :-1]).abs().mean())
        P, Mu, T = tensors(run.dev, pasts, musics, truths)
        gid = torch.full((len(P),), len(data.genres), device=run.dev)
        steps = T.shape[1] // FUTURE
        noise = nz(len(P), steps)
        gen = rollout(pred, P, Mu, steps, noise=noise, **modules(models, v, gid))
        swapped = rollout(pred, P, Mu.roll(1, 0), steps, noise=noise, **modules(models, v, gid))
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
    record(run, f"s3_{v}_probe", step, **vals)
    log(run, f"s3_{v} probe at step {step}: " + " ".join(f"{k} {x:.3f}" for k, x in vals.items()))


def stage_s3(
    cfg: TrainConfig,
    run: Run,
    data: Data,
    models: Models,
    recon: Callable,
    probes: list[np.ndarray] | None,
    v: str,
) -> None:
    """s3_<v>: predictor variant v (and, for full with full_trains_read, TB's read decoder), RB and TB's encoder
    frozen, on rollouts of rollout_steps(step) generation steps; probes (probe_inputs): probed every probe_every."""
    B, pred, c = cfg.batch["pred"], models.preds[v], models.config
    for p in list(models.rb.parameters()) + list(models.tb.E.parameters()):
        p.requires_grad_(False)
    read = v == FRAME_FULL and cfg.full_trains_read
    for p in models.tb.read.parameters():
        p.requires_grad_(read)
    params = list(pred.parameters()) + (list(models.tb.read.parameters()) if read else [])
    rot_vstd = tensors(run.dev, data.stats["vel_std"][:ROT])[0]
    M = 1 if c.modes else max(cfg.best_of, 1)  # noise draws per sample and step

    def sample(rng: np.random.Generator, i: int) -> dict:
        # -> one rank's batch: past (B,120,219), music, future (B,R*20,219), bank gid (B,), which pasts drop
        # their far past (B,), the noise input (B,R,M,noise) of R rollout steps
        R = cfg.rollout_steps(i)
        past, music, fut, gid = data.win.pred_batch(rng, B, p_all=cfg.p_all_pred, steps=R)
        drop = rng.random(B) < cfg.past_drop if cfg.past_drop > 0 else np.zeros(B, bool)
        noise = rng.standard_normal((B, R, M, c.noise), dtype=np.float32)
        return {"past": past, "music": music, "fut": fut, "gid": gid, "drop": drop, "noise": noise}

    def step(b: dict, i: int) -> dict:
        past, music, fut, noise = tensors(run.dev, b["past"], b["music"], b["fut"], b["noise"])
        gid, R = torch.as_tensor(b["gid"], device=run.dev), noise.shape[1]
        noise = noise if c.noise else None
        before = past[:, -2:]  # the true frames the future continues from
        if cfg.past_drop > 0:  # motion-input dropout: the far past becomes the mean pose, the last future_frames stay
            drop = torch.as_tensor(b["drop"], device=run.dev)[:, None, None]
            mean = recentre(pred.mstats.mean.expand_as(past[:, : PAST - FUTURE]).clone(), -past[:, :1])
            past = torch.cat([torch.where(drop, mean, past[:, : PAST - FUTURE]), past[:, PAST - FUTURE :]], dim=1)
        mods = modules(models, v, gid)
        raw, losses = None, {}
        if c.modes or (c.noise and cfg.best_of > 1):
            loss, pose, vel, acc, raw, pick = best_of_rollout(
                models, recon, rot_vstd, pred, past, music, fut, before, noise, gid, v
            )
            losses["pick"] = pick
            loss = loss + cfg.pick_weight * pick
        else:
            out = rollout(pred, past, music, R, noise=None if noise is None else noise[:, :, 0], **mods)
            loss, pose, vel, acc = recon(out, fut, before, "pred")
        losses.update({"pose": pose, "vel": vel, "acc": acc, "rollout": torch.tensor(float(R))})
        if mods["rb"] is not None and cfg.raw_weight > 0:  # the predictor's own output, before RB
            if raw is None:
                nz = None if noise is None else noise[:, 0, 0]
                first = generation_step(pred, past, music[:, :MUSIC], noise=nz, **{**mods, "rb": None, "bank": None})
                raw = recon(first, fut[:, :FUTURE], before, "pred")[0]
            losses["raw"] = raw
            loss = loss + cfg.raw_weight * raw
        return {"loss": loss, **losses}

    probe_fn = (lambda n: probe(run, data, models, probes, v, n)) if probes is not None else None
    loop(cfg, run, data, models, f"s3_{v}", params, cfg.s3_steps(v), sample, step, cfg.lr, probe_fn=probe_fn)


# ---------------------------------------------------------------------------------------------------------------
# the whole run


def train(cfg: dict | TrainConfig, out: str | Path, draw_ranks: tuple[int, ...] | None = None) -> Run:
    """config dict or TrainConfig, run dir -> the finished Run (trains every missing stage, resuming; under
    torchrun, this rank's part of it)."""
    # config
    cfg = cfg if isinstance(cfg, TrainConfig) else TrainConfig.from_dict(cfg)
    for v in cfg.variants:
        cfg.s3_steps(v)  # every variant it trains has its steps, before any stage runs
    torch.set_num_threads(cfg.threads)
    torch.manual_seed(cfg.seed)
    run = open_run(out, draw_ranks)
    log(run, f"config {json.dumps(asdict(cfg))}")
    # data
    data = load_data(cfg, run)
    # models, their losses, and what training has done so far
    models = build_models(cfg, data, run.dev)
    log(
        run,
        f"params: predictor {count_params(models.preds['baseline'])} (with prior "
        f"{count_params(models.preds[FRAME_FULL])}), RB {count_params(models.rb)}, TB {count_params(models.tb)}; "
        f"device {run.dev}, threads {torch.get_num_threads()}, ranks {run.world}",
    )
    resume(run, models)
    recon = recon_fn(cfg, data.stats, models.rb, run.dev)
    # stages 1 and 2: the banks, RefineBank, TransitBank (or theirs, from banks_from)
    if not cfg.banks_from:
        held = held_windows(data.win) if cfg.held_every else None
        stage_ae(cfg, run, data, models, recon, held)
        stage_init(cfg, run, data, models)
        stage_vq(cfg, run, data, models, recon, held)
        stage_tb(cfg, run, data, models)
        stage_s2(cfg, run, data, models, recon, held)
    if cfg.banks_from and "s2" not in run.done and any(d.startswith("s3_") for d in run.done):
        # banks redone (--redo s2) after this run's predictors trained: take them again
        import_banks(cfg, run, data, models)
    # stage 3: the predictors
    probes = probe_inputs(data.win) if cfg.probe_every and cfg.variants else None
    for v in [v for v in VARIANTS if v in cfg.variants]:
        if cfg.banks_from and v != "baseline" and f"s3_{v}" not in run.done:  # baseline needs no bank
            # tb reuses FRAME_FULL's read decoder
            need = (f"s3_{FRAME_FULL}",) if v == "tb" and FRAME_FULL not in cfg.variants else ()
            if "s2" not in run.done or not set(need) <= set(run.imported):
                import_banks(cfg, run, data, models, need)
        stage_s3(cfg, run, data, models, recon, probes, v)
    log(run, f"training done in {time.time() - run.t0:.0f} s (this process)")
    return run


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
    cfg = TrainConfig.from_dict(load_config(a.config))
    rank = dist.setup()[0]
    if a.redo and rank == 0:
        redo(Path(a.out), a.redo)
    dist.barrier()  # the redo is written before any rank reads the checkpoint
    run = train(cfg, a.out)
    if not a.no_export and run.lead:
        export([Path(a.out)], Path(a.out) / "export", log=partial(log, run))
    dist.close()


if __name__ == "__main__":
    main()
