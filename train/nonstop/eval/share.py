"""The music's share of a beat-time chooser's choice, through the shipped graphs (chooser.onnx with tb.onnx's prior).

    share, pairs = beat_music_share(models, manifest, data, songs)

At fixed pasts (the ground-truth 120 frames before a beat of a held-out song, every `every_s` seconds), the
choice distribution (softmax of the chooser's logits over the manifest's temperature, over the units the loop allows
there: the genre's, starting at that place in the bar, beat.dance.allowed_units: what the loop draws from; the
logits with the bar echo of the captured bar before the beat times how much that music repeats its bar, as the loop
adds it) under the song's own music in beat time (its features and the grid
`npm run features` tracked) is compared with the one under another held-out song's music at a beat of the same bar
position: the total-variation distance, averaged (quality.music_share).
"""

import json
from pathlib import Path

import numpy as np
import onnxruntime as ort

from nonstop.beat.dance import FrameGrid, allowed_units, bar_echo, beat_music, echo_profiles, level_grid, music_repeat
from nonstop.beat.units import METER, Unit
from nonstop.data.windows import recentre
from nonstop.eval import quality
from nonstop.ship.manifest import beat_files
from nonstop.ship.store import read_units
from nonstop.spec import FEAT, FPS, PAST


def load_grid(path: Path) -> FrameGrid:
    """<stem>.grid.json (npm run features) -> FrameGrid in FPS frames."""
    g = json.loads(Path(path).read_text())
    return FrameGrid(np.asarray(g["beats"], np.float64) * FPS, int(g["meter"]), int(g["downbeat"]))


class BeatChooser:
    """models dir + manifest -> callable (past (120,219) recentred, music (240,MUSIC_DIM), genre) -> logits (U,)."""

    def __init__(self, models, manifest: dict):
        self.models, self.m = Path(models), manifest
        bt = manifest["beat_time"]
        opts = ort.SessionOptions()
        opts.intra_op_num_threads = 1
        self.chooser = ort.InferenceSession(str(self.models / bt["chooser"]), opts)
        _, tb, self.banks = beat_files(manifest)
        self.tb = ort.InferenceSession(str(self.models / tb), opts)
        data = read_units(self.models / bt["units"], bt.get("units_dtype"))
        self.units = [Unit(t, g, "", b, bar, p, data[o : o + n]) for t, g, b, bar, p, o, n in bt["table"]]
        self.genre_bpm = bt["genre_bpm"]
        self.source = bt["chooser"]
        self.echo = float(bt["echo"])
        self.profiles = echo_profiles(self.units) if self.echo else None

    def __call__(self, past, music, genre: str) -> np.ndarray:
        g = genre if genre in self.banks else "all"
        codes, width = int(self.m["bank"]["codes"]), int(self.m["bank"]["latent_width"])
        _, keys, values = np.fromfile(self.models / self.banks[g], "<f4").reshape(3, codes, width)
        prior = self.tb.run(["prior"], {"past": past[None], "keys": keys, "values": values})[0]
        return self.chooser.run(["logits"], {"motion": past[None], "music": music[None], "prior": prior})[0][0]

    def probs(self, logits, genre: str, bar: int) -> np.ndarray:
        return choice_probs(self.units, logits, genre, bar, float(self.m["beat_time"]["temperature"]))


def choice_probs(units: list, logits, genre: str, bar: int, temperature: float) -> np.ndarray:
    """units, logits (U,), genre, bar position, temperature -> softmax(logits / T) over the units the loop allows
    there (beat.dance.allowed_units)."""
    allowed = allowed_units(units, genre, bar)
    z = np.where(allowed, np.asarray(logits, np.float64) / temperature, -np.inf)
    p = np.exp(z - z.max())
    return p / p.sum()


def beat_music_share(models, manifest: dict, data, songs: list, every_s: float = 4.0, per_song: int = 20):
    """held-out Seqs (whole songs with features) -> (music share, pasts used), through the shipped graphs."""
    return share_at_beats(BeatChooser(models, manifest), data, songs, every_s, per_song)


def share_at_beats(ch, data, songs: list, every_s: float = 4.0, per_song: int = 20):
    """a chooser (BeatChooser's interface: called (past, music, genre) -> logits, probs(logits, genre, bar), units,
    genre_bpm, echo, profiles) + Seqs with features (whole songs, or pieces named <song>@a-b) -> (music share, pasts
    used). Each piece is paired with the next piece of another song."""
    name = lambda s: s.name.split("@")[0]  # noqa: E731  (the song a piece is cut from: its features and grid)
    grids, feats = {}, {}
    for s in songs:
        grids[s.name] = load_grid(Path(data) / "features" / f"{name(s)}.grid.json")  # Tang: the song is named so
        feats[s.name] = s.feat[:, :FEAT]
    same, other = [], []
    for i, s in enumerate(songs):
        genre = s.genre
        g = level_grid(grids[s.name], ch.genre_bpm.get(genre, ch.genre_bpm["all"]))
        others = [o for o in songs if name(o) != name(s)]
        if not others:
            continue
        o = others[i % len(others)]
        go = level_grid(grids[o.name], ch.genre_bpm.get(genre, ch.genre_bpm["all"]))
        beats = [b for b in range(len(g.beats)) if PAST <= g.beats[b] - s.offset < len(s.motion) - 1]
        step = max(1, int(round(every_s * FPS / max(np.median(np.diff(g.beats)), 1))))
        for b in beats[::step][:per_song]:
            f = int(round(g.beats[b] - s.offset))
            past = recentre(np.asarray(s.motion[f - PAST : f], np.float32))
            bar = g.bar_position(b)
            bo = [k for k in range(len(go.beats)) if go.bar_position(k) == bar % go.meter]
            if not bo:
                continue
            k = bo[len(bo) // 2 + (b % max(1, len(bo) // 2))] if len(bo) > 1 else bo[0]
            m = METER.get(genre, g.meter)
            own, alt = beat_music(feats[s.name], g, b), beat_music(feats[o.name], go, k)
            echo = np.zeros(len(ch.units))
            if ch.echo:  # the bar echo of the captured bar before the boundary, weighed by each music's repeat
                start, end = g.frame(np.array([b - m, b], np.float64)) - s.offset
                echo = ch.echo * bar_echo(s.motion, start, end, m, ch.profiles)
            same.append(ch.probs(ch(past, own, genre) + echo * music_repeat(own, m), genre, bar))
            other.append(ch.probs(ch(past, alt, genre) + echo * music_repeat(alt, m), genre, bar))
    if not same:
        return None, 0
    return quality.music_share(np.stack(same), np.stack(other)), len(same)
