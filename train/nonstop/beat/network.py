"""The beat-time chooser's network: a Predictor with one mode per unit, and the prior it reads.

make_chooser builds it over a library of units (model.Chooser: model.Predictor.choice_logits, the units' speed
profiles for the rhythm match, their liveliness for the energy match, their bar pulse); run_chooser loads a trained
run's; TB is the shipped TransitBank of the beat-time dance whose prior the chooser reads as extra tokens.
"""

from pathlib import Path

import numpy as np
import onnxruntime as ort
import torch

from nonstop.beat.units import METER, Unit, speed_pulse, unit_speed
from nonstop.model.networks import Chooser, Config, Predictor
from nonstop.ship import manifest as manifest_file
from nonstop.spec import DIM, FUTURE, MUSIC_DIM, ROT

# the network's sizes (model.Config fields; "modes" is the library's size). n and temperature are the values the
# chooser has always had (model.Config's defaults before they became the frame-time models' shipped ones); the
# chooser draws with its own temperature (model.Chooser) and reads no bank latents
CHOOSER = {
    "d": 96,
    "heads": 4,
    "ff": 192,
    "motion_layers": 1,
    "audio_layers": 1,
    "cross_layers": 1,
    "motion_stride": 4,
    "music_stride": 8,
    "n": 4,
    "prior": 4,
    "noise": 1,
    "temperature": 1.0,
    "blend": 8.0,
    "trans_blend": 16.0,
}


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


def run_chooser(run: Path, library: list[Unit], pulse: float = 0.0) -> Chooser:
    """a chooser run + its units -> its trained chooser (chooser.pt: the network, normalisation, temperature,
    rhythm and energy) in eval mode, with the bar-pulse weight `pulse` (not in the state dict)."""
    stats = {  # placeholders: chooser.pt holds the normalisation
        "motion": (np.zeros(DIM, np.float32), np.ones(DIM, np.float32)),
        "vel": np.ones(DIM, np.float32),
        "music": (np.zeros(MUSIC_DIM, np.float32), np.ones(MUSIC_DIM, np.float32)),
    }
    ch = make_chooser(library, stats, pulse=pulse)
    ch.load_state_dict(torch.load(Path(run) / "chooser.pt"))
    return ch.eval()


class TB:
    """The shipped TransitBank of the beat-time dance (manifest.beat_files) with each genre's keys and values:
    past (B,120,219) -> prior (B, prior_tokens, prior_d)."""

    def __init__(self, models: Path):
        self.models = Path(models)
        man = manifest_file.read(self.models)
        self.shape = (3, man["bank"]["codes"], man["bank"]["latent_width"])  # bank ++ keys ++ values
        _, tb, self.files = manifest_file.beat_files(man)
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


def masked_logits(chooser, past, music, prior, mask):
    """-> the chooser's logits (B,U) with the units not allowed at each boundary (mask False) at -1e9."""
    return chooser(past, music, prior).masked_fill(~mask, -1e9)


def torch_logits(ch, tb, past, music, genre: str) -> np.ndarray:
    """a chooser in eval mode, TransitBank (TB), past (120,219) recentred, music (240,MUSIC_DIM), genre -> its logits
    (U,) with the genre's prior, as chooser.onnx gives them."""
    prior = torch.as_tensor(tb(past[None], genre))
    with torch.no_grad():
        return ch(torch.as_tensor(past[None]), torch.as_tensor(music[None]), prior)[0].numpy()
