"""The whole Nonstop model in one file, in the order data flows (Sun et al. 2022, "You Never Stop Dancing").

1. Predictor: motion transformer + audio transformer -> cross-modal transformer -> the next FUTURE frames: with modes (the
   shipped predictors) one of `modes` training futures chosen by its logits and blended into from the past; with
   modes = 0, regressed velocities. Chooser (beat time, the app's full variant) wraps it to choose whole units.
2. RefineBank (RB): encoder E -> n latents over the window -> soft projection onto a bank B -> decoder D.
3. TransitBank (TB): query encoder (a frozen copy of E) -> mean-pool -> read keys K / values V -> read decoder
   -> P extra tokens for the predictor.

Every module takes and returns raw model-space motion (spec/README.md): normalisation is inside, as buffers.
"""

import math
from dataclasses import asdict, dataclass

import numpy as np
import torch
import torch.nn as nn
import torch.nn.functional as F

from nonstop.beat.units import blend_curve
from nonstop.fk import fk_torch
from nonstop.frames import recentre  # (B,T,219) with trans x,z relative to ref (B,1,219)'s
from nonstop.skeleton import NUM_JOINTS
from nonstop.spec import DIM, FUTURE, GROUND_BAND, GROUND_HEIGHT, GROUND_JOINTS, MUSIC, MUSIC_DIM, PAST, ROT


@dataclass
class Config:
    """The frame-time models' sizes and options, each default the shipped value (models/manifest.json
    "config.model", TrainConfig.model; the beat-time chooser states its own: beat.network.CHOOSER)."""

    d: int = 96  # transformer width (predictor, RB, TB); the prior's token width, manifest dims.prior_d
    heads: int = 4
    ff: int = 192  # MLP hidden width
    motion_layers: int = 1
    audio_layers: int = 1
    cross_layers: int = 2
    motion_stride: int = 4  # past motion frames per token
    music_stride: int = 8  # music frames per token
    rb_layers: int = 1  # layers in E
    rb_dec_layers: int = 2  # layers in D (a transformer over the 120 frame tokens)
    z: int = 64  # latent width Z (RB bank, TB keys/values): manifest bank.latent_width
    n: int = 8  # latents per l=120 window: manifest bank.latents (l: bank.window)
    bank: int = 256  # N codes per bank: manifest bank.codes
    prior: int = 4  # P extra tokens from TB: manifest dims.prior_tokens
    seam: float = 8.0  # RB: the kept frames start from the last kept input frame's pose and velocity and blend
    # into the decoded ones over about this many frames (critically damped; 0: off)
    proj: str = "cosine"  # RB/bank projection: "cosine" (softmax of scale * cosine similarity) or "dot" (B^T z)
    proj_scale: float = 10.0  # initial learned inverse temperature of the cosine projection
    noise: int = 1  # predictor: size of the per-step random input (FiLM on the output tokens; 0: deterministic)
    modes: int = 256  # predictor: choose the next FUTURE frames among this many real futures of the training data
    # (anchors, data.match_anchors), each with a learned probability: training scores the one
    # closest to the truth; generation draws one with the step's noise. 0: regress one future
    # (the noise, if any, modulates it)
    temperature: float = 2.0  # modes: generation draws from softmax(logits / temperature) (> 1: more varied choices)
    blend: float = 8.0  # modes: the past blends into the drawn anchor's poses over about this many frames (a
    # critically damped offset), and the logits pay for the distance from the past's last pose
    # to each anchor's start
    velocity_price: bool = False  # modes: the logits also pay for the distance from the past's last velocity to
    # each anchor's start velocity (the blend carries the velocity over either way)
    trans_blend: float = 16.0  # modes: the root translation starts with the past's last velocity and blends into
    # the anchor's travel over about this many frames (critically damped)
    trans_price: float = 1.0  # modes: the logits also pay this share of the pose price for the distance from the
    # past's last floor velocity (root x, z) to each anchor's first

    @staticmethod
    def from_dict(d):
        """a dict of model.Config fields (the others at their defaults) -> the config, or a ValueError naming the
        unknown or inconsistent keys."""
        unknown = sorted(set(d) - set(Config.__dataclass_fields__))
        if unknown:
            raise ValueError(f"model config: unknown key(s) {unknown}; known: {sorted(Config.__dataclass_fields__)}")
        c = Config(**d)
        if c.modes and not c.noise:
            raise ValueError("model config: modes needs a noise input (noise >= 1) to draw the hypothesis with")
        if c.modes and (c.blend <= 0 or c.trans_blend <= 0):
            raise ValueError(
                "model config: modes needs blend > 0 and trans_blend > 0 (the frames over which the past "
                "blends into an anchor)"
            )
        if c.proj not in ("cosine", "dot"):
            raise ValueError(f"model config: proj must be 'cosine' or 'dot', got {c.proj!r}")
        return c

    def to_dict(self):
        return asdict(self)


# ---------------------------------------------------------------------------------------------------------------
# shared pieces


class Block(nn.Module):
    """Pre-LN transformer block: (B,T,d) -> (B,T,d)."""

    def __init__(self, d, heads, ff):
        super().__init__()
        self.heads = heads
        self.ln1, self.ln2 = nn.LayerNorm(d), nn.LayerNorm(d)
        self.qkv, self.proj = nn.Linear(d, 3 * d), nn.Linear(d, d)
        self.mlp = nn.Sequential(nn.Linear(d, ff), nn.GELU(), nn.Linear(ff, d))

    def attend(self, x):
        # (B,T,d) -> (B,T,d): full (unmasked) multi-head self-attention
        B, T, d = x.shape
        q, k, v = self.qkv(x).reshape(B, T, 3, self.heads, d // self.heads).permute(2, 0, 3, 1, 4)
        w = torch.softmax(q @ k.transpose(-1, -2) / math.sqrt(d // self.heads), dim=-1)
        return self.proj((w @ v).transpose(1, 2).reshape(B, T, d))

    def forward(self, x):
        x = x + self.attend(self.ln1(x))
        return x + self.mlp(self.ln2(x))


class Stats(nn.Module):
    """Normalisation buffers: raw (…,D) <-> normalised (…,D)."""

    def __init__(self, dim):
        super().__init__()
        self.register_buffer("mean", torch.zeros(dim))
        self.register_buffer("std", torch.ones(dim))

    def set(self, mean, std):
        self.mean.copy_(torch.as_tensor(mean, dtype=torch.float32))
        self.std.copy_(torch.as_tensor(std, dtype=torch.float32))

    def norm(self, x):
        return (x - self.mean) / self.std

    def denorm(self, x):
        return x * self.std + self.mean


# ---------------------------------------------------------------------------------------------------------------
# 1. Predictor


def blend_weights(frames: float) -> np.ndarray:
    """-> (FUTURE,2) float32: per future frame k = 1..FUTURE, the weights of the past's pose offset and velocity offset in a
    critically damped blend at rate 1/frames: x(k) = (x0 (1 + k/f) + v0 k) exp(-k/f), so x(0) = x0, x'(0) = v0."""
    return blend_curve(FUTURE, frames).astype(np.float32)


def facing(R0):
    """root rotations (...,3,3) -> (...,3,3) the turn about y that takes +z to the root's facing (its z axis on the
    floor): [[c,0,s],[0,1,0],[-s,0,c]] with (s, c) the facing's normalised (x, z)."""
    f = R0[..., [0, 2], 2]
    f = f / f.norm(dim=-1, keepdim=True).clamp(min=1e-6)
    s, c = f[..., 0], f[..., 1]
    z, o = torch.zeros_like(s), torch.ones_like(s)
    return torch.stack([c, z, s, z, o, z, -s, z, c], dim=-1).reshape(*s.shape, 3, 3)


class Predictor(nn.Module):
    """motion [B,120,219] + music [B,240,MUSIC_DIM] (+ prior [B,P,d]) (+ noise [B,c.noise]) -> future [B,20,219]
    (same reference as motion).

    The motion goes in as pose and velocity (each over its own std, so a frame's motion is as visible as its pose);
    motion, music (and TB's prior) tokens meet in the cross-modal transformer, whose FUTURE / motion_stride output tokens
    stand for the next FUTURE frames.

    c.modes > 0 (the shipped predictors: configs/ship.json has modes = 256): it chooses and regresses nothing. Its
    anchors are `modes` real FUTURE-frame futures of training windows (data.match_anchors). mode_head on the mean output
    token gives one logit per anchor, minus the price of blending the past into that anchor (match: the pose gap,
    and the root's velocity gap on the floor); the step's noise draws one anchor from softmax(logits / temperature)
    (the inverse CDF at Phi(noise[0])). The future is that anchor turned to the past's facing, its poses reached from
    the past's last pose and velocity by a critically damped blend over about c.blend frames, its root travel added
    to the past's last root position. In training every anchor is played this way, the one nearest the truth (pose
    and velocity) is the target, and the logits learn it by cross-entropy (generation_step's pick loss).

    c.modes = 0: it regresses. head gives per-frame velocity corrections (over the velocity std), added to the past's
    last rotation velocity and integrated from the last frame (decode): an untrained predictor keeps moving as the
    past did; c.noise, when set, modulates the output tokens (one draw, one future).

    The paper's predictor, FACT (Li et al. 2021), regresses the next frames themselves with an L2 loss against the
    truth; the shipped predictor never outputs a pose of its own, only a choice among training futures and the blend
    into it. In beat time the app's full variant runs Chooser instead, which chooses whole units on the song's beat
    grid from this predictor's choice_logits."""

    def __init__(self, c: Config, use_prior: bool):
        super().__init__()
        self.c, self.use_prior = c, use_prior
        self.mstats, self.fstats, self.vstats = Stats(DIM), Stats(MUSIC_DIM), Stats(DIM)
        self.m_tokens, self.a_tokens = PAST // c.motion_stride, MUSIC // c.music_stride
        self.m_in = nn.Linear(2 * DIM * c.motion_stride, c.d)
        self.a_in = nn.Linear(MUSIC_DIM * c.music_stride, c.d)
        self.m_pos = nn.Parameter(torch.randn(self.m_tokens, c.d) * 0.02)
        self.a_pos = nn.Parameter(torch.randn(self.a_tokens, c.d) * 0.02)
        self.motion_tf = nn.Sequential(*[Block(c.d, c.heads, c.ff) for _ in range(c.motion_layers)])
        self.audio_tf = nn.Sequential(*[Block(c.d, c.heads, c.ff) for _ in range(c.audio_layers)])
        if use_prior:
            self.p_in = nn.Linear(c.d, c.d)
            self.p_pos = nn.Parameter(torch.randn(c.prior, c.d) * 0.02)
        if c.noise and not c.modes:  # the step's noise modulates the output tokens (FiLM): one draw = one future
            self.n_in = nn.Sequential(nn.Linear(c.noise, c.d), nn.GELU(), nn.Linear(c.d, 2 * c.d))
        self.cross_tf = nn.Sequential(*[Block(c.d, c.heads, c.ff) for _ in range(c.cross_layers)])
        self.ln = nn.LayerNorm(c.d)
        self.out_tokens = FUTURE // c.motion_stride
        if c.modes:  # hypothesis m: anchor m's future poses (data.match_anchors), blended into from the past's
            self.register_buffer("anchors", torch.zeros(c.modes, FUTURE, DIM))  # raw, facing +z at their start
            self.mode_head = nn.Linear(c.d, c.modes)
            self.register_buffer("starts", torch.zeros(c.modes, 2 * ROT))  # each anchor's last past pose, velocity
            self.register_buffer("blend_w", torch.as_tensor(blend_weights(c.blend)))
            self.register_buffer("trans_w", torch.as_tensor(blend_weights(c.trans_blend))[:, 1:], persistent=False)
            self.cost_w = nn.Parameter(torch.zeros(2))  # softplus -> the logits' price of pose / velocity distance
        else:
            self.head = nn.Linear(c.d, DIM * c.motion_stride)
            nn.init.zeros_(self.head.weight)
            nn.init.zeros_(self.head.bias)

    def embed_motion(self, xn, vn):
        # normalised pose and velocity (B,120,219) each -> motion tokens (B,120/stride,d), one per stride frames
        B = xn.shape[0]
        return self.motion_tf(self.m_in(torch.cat([xn, vn], -1).reshape(B, self.m_tokens, -1)) + self.m_pos)

    def embed_music(self, mn):
        # normalised music (B,240,MUSIC_DIM) -> audio tokens (B,60,d), stride-4 frame groups
        B = mn.shape[0]
        return self.audio_tf(self.a_in(mn.reshape(B, self.a_tokens, -1)) + self.a_pos)

    def decode(self, v, motion, vel):
        # velocity corrections (B,[M,]20,219) over the velocity std, raw past and its velocity (B,120,219) -> raw
        # future (B,[M,]20,219): per frame a velocity, integrated from the last past frame. Rotations: the past's last
        # velocity (mean of its last 4) + the correction; root translation: the correction alone (no velocity carried
        # over, so no drift builds up)
        lead = v.shape[:-2]
        v = v * self.vstats.std
        carry = vel[:, -4:].mean(1)
        carry = carry * (torch.arange(DIM, device=carry.device) < ROT)
        carry = carry.reshape(carry.shape[0], *([1] * (len(lead) - 1)), 1, DIM)
        last = motion[:, -1:].reshape(motion.shape[0], *([1] * (len(lead) - 1)), 1, DIM)
        return last + torch.cumsum(carry + v, dim=-2)

    def match(self, motion, vel, pick=None, hypotheses=True):
        # raw past and its velocity (B,120,219) (+ pick (B,) one anchor each) -> the hypotheses (B,M or 1,20,219)
        # (None when not `hypotheses`: generation prices every anchor but plays one) and the cost of blending into
        # each (B,M or 1) (data.match_anchors). The anchors face +z at their start: they are
        # turned about y to face as the past's last root does. Rotations: the anchor's future poses plus a critically
        # damped offset from the past's last pose and velocity (the anchor's start and its velocity there), so the
        # first frame continues the past and the anchor's own poses take over within about c.blend frames. Root
        # translation: the past's last plus the anchor's offsets from its start, plus a critically damped velocity
        # offset (the past's last step minus the anchor's first), gone within about c.trans_blend frames; the logits
        # also pay for that offset's floor part (c.trans_price)
        B = motion.shape[0]
        last, v = motion[:, -1], vel[:, -4:].mean(1)
        fut, starts = (
            (self.anchors, self.starts) if pick is None else (self.anchors[pick][:, None], self.starts[pick][:, None])
        )
        first = fut[..., 0, ROT:].expand(B, -1, -1)  # (B,M,3): each anchor's first step (sliced before the expand)
        fut, starts = fut.expand(B, -1, -1, -1), starts.expand(B, -1, -1)
        Y = facing(last[:, :9].reshape(B, 3, 3))[:, None]  # (B,1,3,3)

        def turn(rot):  # (B,M,...,216) -> the same with joint 0 turned by Y
            r0 = rot[..., :9].reshape(*rot.shape[:-1], 3, 3)
            y = Y.reshape(B, 1, *([1] * (rot.dim() - 3)), 3, 3)
            return torch.cat([(y @ r0).flatten(-2), rot[..., 9:]], dim=-1)

        x0 = last[:, None, :ROT] - turn(starts[..., :ROT])
        v0 = v[:, None, :ROT] - turn(starts[..., ROT:]) if hypotheses or self.c.velocity_price else None
        travel = (Y @ first[..., None])[..., 0]  # (B,M,3): each anchor's first step, turned
        tv0 = vel[:, -1:, ROT:] - travel  # the past's last step minus it
        cw = F.softplus(self.cost_w)
        cost = cw[0] * (
            (x0 / self.mstats.std[:ROT]).pow(2).mean(-1)
            + self.c.trans_price * (tv0[..., [0, 2]] / self.vstats.std[[ROT, ROT + 2]]).pow(2).mean(-1)
        )
        if self.c.velocity_price:
            cost = cost + cw[1] * (v0 / self.vstats.std[:ROT]).pow(2).mean(-1)
        if not hypotheses:
            return None, cost
        w_pose, w_vel = self.blend_w[:, :1], self.blend_w[:, 1:]  # (FUTURE,1) each
        rot = turn(fut[..., :ROT]) + w_pose * x0[:, :, None] + w_vel * v0[:, :, None]
        trans = (
            last[:, None, None, ROT:] + (Y[:, :, None] @ fut[..., ROT:, None])[..., 0] + self.trans_w * tv0[:, :, None]
        )
        return torch.cat([rot, trans], dim=-1), cost

    def tokens(self, motion, music, prior=None):
        # -> output tokens (B,FUTURE/stride,d) and the past's velocity (B,120,219)
        xn, mn = self.mstats.norm(motion), self.fstats.norm(music)
        vel = torch.cat([motion[:, 1:2] - motion[:, :1], motion[:, 1:] - motion[:, :-1]], dim=1)
        parts = [self.embed_motion(xn, vel / self.vstats.std), self.embed_music(mn)]
        if self.use_prior:
            parts.insert(0, self.p_in(prior) + self.p_pos)
        h = self.cross_tf(torch.cat(parts, dim=1))
        m_end = h.shape[1] - self.a_tokens
        tok = self.ln(h[:, m_end - self.out_tokens : m_end])
        return tok, vel

    def hypotheses(self, motion, music, prior=None):
        """c.modes: -> every hypothesis (B,modes,20,219) (match: the past blending into each anchor) and their logits
        (B,modes)."""
        tok, vel = self.tokens(motion, music, prior)
        hyp, cost = self.match(motion, vel)
        return hyp, self.mode_head(tok.mean(1)) - cost

    def choice_logits(self, motion, music, prior=None):
        """c.modes: -> the hypotheses' logits (B,modes) without building them: the music's and the past's say minus the
        price of blending into each (the beat-time chooser's output, one logit per unit)."""
        tok, vel = self.tokens(motion, music, prior)
        return self.mode_head(tok.mean(1)) - self.match(motion, vel, hypotheses=False)[1]

    def forward(self, motion, music, prior=None, noise=None):
        # noise (B,c.noise) ~ N(0,1) per step when c.noise. With c.modes its first entry draws the hypothesis (inverse
        # CDF of the hypotheses' probabilities at Phi(noise)). Without, it modulates the output tokens, or (B,M,c.noise)
        # gives M draws at once (training's best-of-M)
        tok, vel = self.tokens(motion, music, prior)
        if self.c.modes:  # draw first, then integrate only the drawn anchor (the probabilities do not need the rest)
            u = 0.5 * (1 + torch.erf(noise[:, :1] / math.sqrt(2.0)))
            logits = self.mode_head(tok.mean(1)) - self.match(motion, vel, hypotheses=False)[1]
            probs = torch.softmax(logits / self.c.temperature, -1)
            pick = (torch.cumsum(probs, -1) < u).sum(-1).clamp(max=self.c.modes - 1)
            return self.match(motion, vel, pick)[0][:, 0]
        if self.c.noise:
            many = noise.dim() == 3
            z = noise if many else noise[:, None]
            scale, shift = self.n_in(z)[:, :, None].chunk(2, dim=-1)
            tok = tok[:, None] * (1 + scale) + shift
            if not many:
                tok = tok[:, 0]
        return self.decode(self.head(tok).reshape(*tok.shape[:-2], FUTURE, DIM), motion, vel)


class Chooser(nn.Module):
    """Beat time: motion [B,120,219] + music in beat time [B,240,MUSIC_DIM] (the beats b-4 .. b+12 around the
    boundary beat b, 15 frames each; beat.dance.beat_music) + prior [B,P,d] -> logits [B,U], one per unit.

    logits = the predictor's say (past, music, prior; Predictor.choice_logits, which also prices the blend into each
    unit's entry), all over `temperature`,
      + rhythm * the match of each unit's accents with the music's: the mean onset envelope of each of the 12 beats
        after b (standardised over them) against the unit's own mean joint speed per beat (`profiles`, zero-mean and
        unit-norm over the unit's beats, 0 past its end or its 12th beat),
      + energy * the music's loudness over those 12 beats (mfcc 0, in the training songs' standard deviations) times
        each unit's liveliness (`lively`: its mean joint speed, standardised over the units): loud music, big moves,
      + pulse_weight * each unit's bar pulse (`pulse`: how strongly its speed repeats with its genre's bar,
        standardised over the genre's units; beat.network.bar_pulse): a prior for units that keep the bar. `pulse` is
        derived from the units and `pulse_weight` set from the run's weights, so neither is in the state dict."""

    def __init__(
        self, pred: "Predictor", profiles, lively, rhythm: float = 0.0, energy: float = 0.0, temperature: float = 1.0
    ):
        super().__init__()
        self.pred = pred
        self.register_buffer("profiles", torch.as_tensor(np.asarray(profiles, np.float32)))  # (U, 12)
        self.register_buffer("lively", torch.as_tensor(np.asarray(lively, np.float32)))  # (U,)
        self.register_buffer("rhythm", torch.tensor(float(rhythm)))
        self.register_buffer("energy", torch.tensor(float(energy)))
        self.register_buffer("temperature", torch.tensor(float(temperature)))
        self.register_buffer("pulse", torch.zeros(len(self.lively)), persistent=False)  # (U,)
        self.register_buffer("pulse_weight", torch.tensor(0.0), persistent=False)

    def music_profile(self, music):
        # raw beat-time music (B,240,MUSIC_DIM) -> the mean onset envelope of each beat b .. b+11, standardised (B,12)
        per = MUSIC // 16
        env = music[:, 4 * per :, 0].reshape(music.shape[0], -1, per).mean(-1)
        env = env - env.mean(-1, keepdim=True)
        return env / env.std(-1, keepdim=True).clamp(min=1e-6)

    def loudness(self, music):
        # raw beat-time music (B,240,MUSIC_DIM) -> (B,1) mean mfcc 0 over the 12 beats after b, in training std
        s = self.pred.fstats
        return ((music[:, 4 * (MUSIC // 16) :, 1] - s.mean[1]) / s.std[1]).mean(-1, keepdim=True)

    def forward(self, motion, music, prior):
        match = self.music_profile(music) @ self.profiles.T / math.sqrt(self.profiles.shape[1])
        learned = self.pred.choice_logits(motion, music, prior) / self.temperature
        return (
            learned
            + self.rhythm * match
            + self.energy * self.loudness(music) * self.lively
            + self.pulse_weight * self.pulse
        )


# ---------------------------------------------------------------------------------------------------------------
# 2. RefineBank


class Encoder(nn.Module):
    """E: motion (B,T<=120,219), recentred -> per-frame latents (B,T,Z)."""

    def __init__(self, c: Config):
        super().__init__()
        self.stats = Stats(DIM)
        self.inp = nn.Linear(DIM, c.d)
        self.pos = nn.Parameter(torch.randn(PAST, c.d) * 0.02)
        self.tf = nn.Sequential(*[Block(c.d, c.heads, c.ff) for _ in range(c.rb_layers)])
        self.out = nn.Linear(c.d, c.z)

    def forward(self, x):
        T = x.shape[1]
        return self.out(self.tf(self.inp(self.stats.norm(x)) + self.pos[:T]))


def interp_matrix(n, T=PAST):
    """-> (T,n) weights that linearly interpolate n segment-centre values at every frame, and extend the first and last
    segments' lines past the end centres (rows sum to 1; no frame holds a value still)."""
    centres = (torch.arange(n, dtype=torch.float32) + 0.5) * T / n - 0.5
    t = torch.arange(T, dtype=torch.float32)
    j = torch.clamp(torch.div(t - centres[0], T / n, rounding_mode="floor"), 0, n - 2).long()
    a = (t - centres[j]) / (T / n)
    w = torch.zeros(T, n)
    w[torch.arange(T), j] = 1 - a
    w[torch.arange(T), j + 1] = a
    return w


class Decoder(nn.Module):
    """D: n latents (B,n,Z) -> motion (B,120,219).

    Every frame token = its learned positional query + the latents interpolated at its time; the n latents also
    ride along as n extra tokens, so every frame can attend to all of them; a transformer over the n+120 tokens,
    then a linear read of the 120 frame tokens.
    """

    def __init__(self, c: Config):
        super().__init__()
        self.n, self.stats = c.n, Stats(DIM)
        self.inp = nn.Linear(c.z, c.d)
        self.pos = nn.Parameter(torch.randn(PAST, c.d) * 0.02)
        self.lat_pos = nn.Parameter(torch.randn(c.n, c.d) * 0.02)
        self.register_buffer("interp", interp_matrix(c.n), persistent=False)
        self.tf = nn.Sequential(*[Block(c.d, c.heads, c.ff) for _ in range(c.rb_dec_layers)])
        self.ln = nn.LayerNorm(c.d)
        self.out = nn.Linear(c.d, DIM)

    def tokens(self, z):
        # latents (B,n,Z) -> tokens (B,n+120,d): n latent tokens, then 120 frame queries
        e = self.inp(z)
        return torch.cat([e + self.lat_pos, self.interp @ e + self.pos], dim=1)

    def forward(self, z):
        h = self.tf(self.tokens(z))[:, self.n :]
        return self.stats.denorm(self.out(self.ln(h)))


def pool_latents(lat, n):
    """per-frame latents (B,120,Z) -> n latents (B,n,Z), each the mean of one 120/n-frame segment."""
    B, T, Z = lat.shape
    return lat.reshape(B, n, T // n, Z).mean(dim=2)


def soft_project(z, bank, scale=None):
    """z (B,n,Z), bank (N,Z) or one per sample (B,N,Z) -> (z' = B softmax(s), weights (B,n,N)).

    scale None: s = B^T z (the paper's dot product, which saturates to one code on raw vectors);
    scale given: s = scale * cos(z, B) (cosine similarity with a temperature: a real convex mix of codes)."""
    if scale is None:
        s = z @ bank.transpose(-1, -2)
    else:
        s = scale * F.normalize(z, dim=-1) @ F.normalize(bank, dim=-1).transpose(-1, -2)
    w = torch.softmax(s, dim=-1)
    return w @ bank, w


def nearest_project(z, bank):
    """z (B,n,Z), bank (B,N,Z) one per sample -> (nearest code (B,n,Z), index (B,n))."""
    d = z.pow(2).sum(-1, keepdim=True) - 2 * z @ bank.transpose(-1, -2) + bank.pow(2).sum(-1)[:, None, :]
    idx = d.argmin(-1)
    return torch.gather(bank, 1, idx[..., None].expand(-1, -1, bank.shape[-1])), idx


class RefineBank(nn.Module):
    """motion [B,120,219] (recentred on frame 0), bank [N,Z] -> refined [B,120,219].

    The rotations go through the bank; the root translation passes through unchanged (it stays outside the bank:
    the bank holds body motion, and the loop's grounding sets the root height)."""

    def __init__(self, c: Config):
        super().__init__()
        self.c = c
        self.E, self.D = Encoder(c), Decoder(c)
        self.log_scale = nn.Parameter(torch.tensor(math.log(c.proj_scale)))
        self.register_buffer("seam_w", torch.as_tensor(blend_weights(c.seam if c.seam > 0 else 1.0)), persistent=False)

    def encode(self, x):
        # motion (B,120,219) -> n latents (B,n,Z)
        return pool_latents(self.E(x), self.c.n)

    def scale(self):
        # -> the cosine projection's inverse temperature, or None for the dot product
        return self.log_scale.exp() if self.c.proj == "cosine" else None

    def project(self, z, bank):
        # latents (B,n,Z), bank -> (projected latents, weights)
        return soft_project(z, bank, self.scale())

    def forward(self, motion, bank):
        out = self.D(self.project(self.encode(motion), bank)[0])
        out = seam(out, motion, self.seam_w) if self.c.seam > 0 else out
        return torch.cat([out[..., :ROT], motion[..., ROT:]], dim=-1)


def seam(out, motion, w):
    """decoded (B,120,219), RB input, w (FUTURE,2) = blend_weights(c.seam) -> the decoded frames with a critically damped
    offset from frame 99 on: a generation step keeps frames 100..119, so they start at the real past's last pose and
    velocity instead of jumping to the bank's reconstruction, and follow the decoded motion within about c.seam frames."""
    last = PAST - FUTURE - 1
    x0 = motion[:, last : last + 1] - out[:, last : last + 1]
    v0 = (motion[:, last : last + 1] - motion[:, last - 1 : last]) - (out[:, last : last + 1] - out[:, last - 1 : last])
    return torch.cat([out[:, :last], out[:, last:] + torch.cat([x0, w[:, :1] * x0 + w[:, 1:] * v0], 1)], 1)


# ---------------------------------------------------------------------------------------------------------------
# 3. TransitBank


class TransitBank(nn.Module):
    """past [B,120,219], keys [N,Z], values [N,Z] -> prior [B,P,d].

    q = mean-pooled encoding of the last l/2 past frames (recentred), r = V softmax(K^T q), read decoder r -> P tokens.
    """

    def __init__(self, c: Config):
        super().__init__()
        self.c = c
        self.E = Encoder(c)  # query encoder: a frozen copy of RB's stage-1 encoder (keys were made with it)
        self.read = nn.Sequential(nn.Linear(c.z, c.d), nn.GELU(), nn.Linear(c.d, c.prior * c.d))

    def query(self, past):
        # past (B,120,219) -> q (B,Z): recent half, recentred on its first frame, encoded and averaged
        half = past[:, PAST // 2 :]
        return self.E(recentre(half, half[:, :1])).mean(dim=1)

    def forward(self, past, keys, values):
        # keys/values (N,Z), or one pair per sample (B,N,Z) in training
        w = torch.softmax(self.query(past)[:, None, :] @ keys.transpose(-1, -2), dim=-1)
        r = (w @ values)[:, 0]
        return self.read(r).reshape(past.shape[0], self.c.prior, self.c.d)


def code_halves(rb: RefineBank, enc: Encoder, bank):
    """bank (N,Z) -> (keys, values) (N,Z): decode each code to l frames, encode each half (recentred), average."""
    motion = rb.D(bank[:, None, :].expand(-1, rb.c.n, -1))
    first, second = motion[:, : PAST // 2], motion[:, PAST // 2 :]
    keys = enc(recentre(first, first[:, :1])).mean(dim=1)
    values = enc(recentre(second, second[:, :1])).mean(dim=1)
    return keys, values


# ---------------------------------------------------------------------------------------------------------------
# 4. The generation step (spec/README.md; the same step as src/model/generate.ts), for training rollouts and any
#    Python-side generation (the loop of steps: model.rollout)


def orthonormalise(x, iters=8):
    """(...,219) frames -> the same with each 3x3 rotation replaced by its nearest rotation (polar factor by
    Frobenius-scaled Newton iterations X <- (g X + (g X)^-T) / 2, differentiable; the app uses the exact polar factor).
    Not rotations.orthonormalize (SVD, the spec's rule, which the numpy loops use): the SVD's gradient is NaN at an
    exact rotation (three equal singular values), and training rolls out through this step."""
    R = x[..., :ROT].reshape(*x.shape[:-1], NUM_JOINTS, 3, 3)
    for _ in range(iters):
        inv_t = torch.linalg.inv(R).transpose(-1, -2)
        g = (inv_t.pow(2).sum((-1, -2), keepdim=True) / R.pow(2).sum((-1, -2), keepdim=True)).sqrt().sqrt()
        R = 0.5 * (g * R + inv_t / g)
    return torch.cat([R.reshape(*x.shape[:-1], ROT), x[..., ROT:]], dim=-1)


def ground(x):
    """(...,219) world frames -> the same with root y shifted so the lowest of spec's ground joints is not below the
    ground height nor above it plus the band (spec/motion.json "ground"); a frame already in the band is unchanged."""
    pos = fk_torch(x[..., :ROT].reshape(*x.shape[:-1], NUM_JOINTS, 3, 3), x[..., ROT:])
    low = pos[..., list(GROUND_JOINTS), 1].min(dim=-1).values - GROUND_HEIGHT
    shift = torch.zeros_like(x[..., ROT:])
    shift[..., 1] = torch.clamp(low, max=0) + torch.clamp(low - GROUND_BAND, min=0)
    return torch.cat([x[..., :ROT], x[..., ROT:] - shift], dim=-1)


def generation_step(pred, past, music, rb=None, bank=None, tb=None, keys=None, values=None, noise=None, choose=None):
    """One step of the loop. past (B,120,219) world frames, music (B,240,MUSIC_DIM) (+ noise (B,c.noise) when the
    predictor takes one) -> next FUTURE world frames (B,FUTURE,219).

    1. recentre the past on its first frame; 2. prior = TB(past) when the predictor takes one; 3. future =
    predictor(past, music, prior); 4. with RB: refine [past[-(l-FUTURE):] ++ future] recentred on its first frame and keep
    its last FUTURE frames; 5. orthonormalise, undo the recentring, ground.
    Training's best-of-M: the predictor's hypotheses (c.modes), or M futures from noise (B,M,c.noise), at step 3;
    choose(world futures (B,M,FUTURE,219)) -> (B,) picks one per sample, and the step goes on with it; it then returns
    (frames, the chosen future before RB and orthonormalisation in world frames, the cross-entropy of the hypotheses'
    logits against the pick (0 without c.modes))."""
    ref = past[:, :1]
    local = recentre(past, ref)
    prior = tb(local, keys, values) if pred.use_prior else None
    pick_loss = None
    if choose is not None and pred.c.modes:
        fut, logits = pred.hypotheses(local, music, prior)
    else:
        fut = pred(local, music, prior, noise)
    if choose is not None:
        pick = choose(fut + _offset(ref)[:, None])
        fut = fut[torch.arange(fut.shape[0], device=fut.device), pick]
        pick_loss = F.cross_entropy(logits, pick) if pred.c.modes else torch.zeros((), device=fut.device)
    raw = fut
    if rb is not None:
        win = torch.cat([local[:, FUTURE:], fut], dim=1)
        wref = win[:, :1]
        fut = recentre(rb(recentre(win, wref), bank)[:, -FUTURE:], -wref)
    out = ground(recentre(orthonormalise(fut), -ref))
    return out if choose is None else (out, recentre(raw, -ref), pick_loss)


def _offset(ref):
    # (B,1,219) reference frame -> (B,1,219) holding only its trans x,z (what recentre subtracts)
    off = torch.zeros_like(ref)
    off[..., ROT] = ref[..., ROT]
    off[..., ROT + 2] = ref[..., ROT + 2]
    return off


def count_params(m):
    return sum(p.numel() for p in m.parameters())
