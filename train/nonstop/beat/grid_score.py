"""Score the song grids (src/audio/grid.ts, written as <stem>.grid.json by `npm run features`) against the ChoreoNet
annotations of the Tang 2018 songs, with librosa.beat.beat_track as a reference row; writes the whole report.

    cd train && ../.venv/bin/python -m nonstop.beat.grid_score --shared ../shared/data --features ../data/features \\
        --out BEAT_REPORT.md

Truth (a derived grid; the annotations hold no per-beat times): choreography/<G>.json gives each dance's start_pos and
end_pos in 25-fps music frames and its CAU lengths in beats, which tile the span; so the beat period is
(end_pos - start_pos) / 25 / sum(durations) s, the beats are start + k * period over the span, and the first is a
downbeat. Meter: spec/genres.json (waltz, W, 3, the others 4), checked against the CAU lengths (waltz CAUs are multiples
of 3 beats).
Per song: Acc1 (tempo within 4%), Acc2 (also at 2x, 3x, 1/2, 1/3), meter, downbeat phase (most of our downbeats in
the span within 70 ms of a truth downbeat), beat F-measure (mir_eval, +-70 ms) over the span.
Truth check: the onset envelope's autocorrelation at the truth period over the span (the .npy's column 0). Where it
is below TRUTH_PERIODICITY the derived period is not a periodicity of the audio (the CAU beat counts do not add up
to the music's beats there), whatever tracker is scored.
"""

import argparse
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from nonstop.spec import GENRES, METER, read  # GENRES, METER: spec/genres.json

TOLERANCE = 0.07  # s
ACC = 0.04
MUSIC_FPS = 25  # choreography start_pos / end_pos
TRUTH_PERIODICITY = 0.1


@dataclass
class Truth:
    name: str
    start: float  # s
    end: float
    period: float  # s per beat
    meter: int
    durations: list

    @property
    def bpm(self) -> float:
        return 60.0 / self.period

    def beats(self) -> np.ndarray:
        n = int(round((self.end - self.start) / self.period))
        return self.start + self.period * np.arange(n)

    def downbeats(self) -> np.ndarray:
        return self.beats()[:: self.meter]


def load_truth(shared: Path, names: set) -> dict:
    """shared data dir, song stems -> {stem: Truth} for the annotated dances among them."""
    out = {}
    for g in GENRES:
        for d in json.loads((shared / "choreonet_annotations" / "choreography" / f"{g}.json").read_text()):
            if d["name"] not in names:
                continue
            start, end = d["start_pos"] / MUSIC_FPS, d["end_pos"] / MUSIC_FPS
            out[d["name"]] = Truth(
                d["name"], start, end, (end - start) / sum(d["durations"]), METER[GENRES[g]], d["durations"]
            )
    return out


def tempo_right(ours: float, truth: float, factors=(1.0,)) -> bool:
    """tempo, truth tempo, allowed metrical factors -> within ACC of the truth at one of them."""
    return any(abs(ours / (truth * f) - 1) <= ACC for f in factors)


def downbeat_right(beats: np.ndarray, downbeat: int, meter: int, truth: Truth) -> bool:
    """our beats (s), first downbeat index, meter, truth -> most of our downbeats in the span sit on a truth downbeat."""
    idx = np.arange(len(beats))
    ours = beats[(idx - downbeat) % meter == 0]
    ours = ours[(ours >= truth.start - TOLERANCE) & (ours <= truth.end)]
    if len(ours) == 0:
        return False
    downs = truth.downbeats()
    hits = np.min(np.abs(ours[:, None] - downs[None, :]), axis=1) <= TOLERANCE
    return bool(hits.mean() > 0.5)


def beat_f(beats: np.ndarray, truth: Truth) -> float:
    """our beats (s), truth -> mir_eval F-measure (+-70 ms) against the derived grid over the annotated span."""
    import mir_eval  # heavy, optional: only the beat F-measure reads it

    est = beats[(beats >= truth.start - TOLERANCE) & (beats <= truth.end + TOLERANCE)]
    return float(mir_eval.beat.f_measure(truth.beats(), est, TOLERANCE))


def truth_periodicity(onset: np.ndarray, fps: float, truth: Truth) -> float:
    """onset envelope per frame, fps, truth -> autocorrelation (mean removed, lag 0 = 1) at the truth period."""
    x = onset[int(truth.start * fps) : int(truth.end * fps)].astype(np.float64)
    x = x - x.mean()
    lag = truth.period * fps
    lo = int(np.floor(lag))
    if len(x) <= lo + 1 or not np.any(x):
        return 0.0
    ac = [np.dot(x[: len(x) - k], x[k:]) / (len(x) - k) for k in (lo, lo + 1)]
    return float(((1 - (lag - lo)) * ac[0] + (lag - lo) * ac[1]) / (np.dot(x, x) / len(x)))


def librosa_row(mp3: Path, truth: Truth) -> tuple:
    """song, truth -> librosa.beat.beat_track's tempo and beats (s) on the annotated span (+-2 s), sr 22050."""
    import librosa  # heavy, optional: only the reference row (librosa.beat.beat_track) reads it

    offset = max(0.0, truth.start - 2.0)
    y, sr = librosa.load(mp3, sr=22050, offset=offset, duration=truth.end - offset + 2.0)
    tempo, beats = librosa.beat.beat_track(y=y, sr=sr, units="time")
    return float(np.atleast_1d(tempo)[0]), np.asarray(beats) + offset


def score(shared: Path, features: Path, with_librosa: bool = True) -> list:
    """shared data dir, folder of <stem>.grid.json and <stem>.npy -> one dict of scores per annotated song."""
    songs = {p.stem: p for p in sorted((shared / "tang2018").glob("*.mp3"))}
    truths = load_truth(shared, set(songs))
    fps = read("features.json")["fps"]
    rows = []
    for name, t in sorted(truths.items()):
        g = json.loads((features / f"{name}.grid.json").read_text())
        beats = np.asarray(g["beats"], dtype=np.float64)
        npy = features / f"{name}.npy"
        row = {
            "song": name,
            "truth_bpm": t.bpm,
            "truth_meter": t.meter,
            "cau_multiples": float(np.mean([d % t.meter == 0 for d in t.durations])),
            "truth_periodicity": truth_periodicity(np.load(npy)[:, 0], fps, t) if npy.is_file() else float("nan"),
            "bpm": float(g["bpm"]),
            "meter": int(g["meter"]),
            "clear_beat": bool(g["clear_beat"]),
            "acc1": tempo_right(g["bpm"], t.bpm),
            "acc2": tempo_right(g["bpm"], t.bpm, (1, 2, 3, 0.5, 1 / 3)),
            "meter_right": int(g["meter"]) == t.meter,
            "downbeat_right": downbeat_right(beats, int(g["downbeat"]), int(g["meter"]), t),
            "f": beat_f(beats, t),
        }
        if with_librosa:
            lb_bpm, lb_beats = librosa_row(songs[name], t)
            row |= {"librosa_bpm": lb_bpm, "librosa_acc1": tempo_right(lb_bpm, t.bpm), "librosa_f": beat_f(lb_beats, t)}
        rows.append(row)
    return rows


def summary(rows: list) -> dict:
    """per-song rows -> the shares (0..1) and means over them, on all songs and on the truth-consistent ones."""
    share = lambda key, rs: float(np.mean([r[key] for r in rs])) if rs else float("nan")  # noqa: E731
    consistent = [r for r in rows if r["truth_periodicity"] >= TRUTH_PERIODICITY]
    out = {
        "songs": len(rows),
        "acc1": share("acc1", rows),
        "acc2": share("acc2", rows),
        "meter": share("meter_right", rows),
        "downbeat": share("downbeat_right", rows),
        "f": share("f", rows),
        "consistent_songs": len(consistent),
        "consistent_acc1": share("acc1", consistent),
    }
    if rows and "librosa_f" in rows[0]:
        out |= {"librosa_f": share("librosa_f", rows), "librosa_acc1": share("librosa_acc1", rows)}
    return out


def report(rows: list) -> str:
    """rows -> the whole BEAT_REPORT.md text."""
    s = summary(rows)
    yes = lambda b: "yes" if b else "**no**"  # noqa: E731
    pct = lambda v: f"{100 * v:.1f}%"  # noqa: E731
    lib = "librosa_f" in s
    waltz = [r for r in rows if r["truth_meter"] == 3]
    duple = [r for r in rows if r["truth_meter"] == 4]
    lines = [
        "# Beat, downbeat and meter against the ChoreoNet annotations (Tang 2018 songs)",
        "",
        "Written whole by `cd train && ../.venv/bin/python -m nonstop.beat.grid_score --shared ../shared/data "
        "--features ../data/features --out BEAT_REPORT.md` from the `<stem>.grid.json` files of `npm run features` "
        "(src/audio/grid.ts). The truth is a **derived grid**: the annotations give each dance's span and its CAU "
        "lengths in beats, so the beat period is span / beat count and the truth beats are start + k * period, the first "
        "a downbeat; no per-beat times exist. Beat F-measure: mir_eval, +-70 ms, over the annotated span.",
        "",
        f"- Songs: {s['songs']}. Tempo Acc1 (+-4%): **{pct(s['acc1'])}**; Acc2 (also x2, x3, /2, /3): {pct(s['acc2'])}; "
        f"meter right: **{pct(s['meter'])}**; downbeat phase right: {pct(s['downbeat'])}.",
        f"- Mean beat F against the derived grid: ours {s['f']:.3f}"
        + (
            f", librosa.beat.beat_track {s['librosa_f']:.3f} (its tempo Acc1 {pct(s['librosa_acc1'])})." if lib else "."
        ),
        f"- Bar (Acc1 >= 90%, meter >= 90% of the songs): Acc1 {'met' if s['acc1'] >= 0.9 else '**not met**'}, "
        f"meter {'met' if s['meter'] >= 0.9 else '**not met**'}.",
        f"- Truth check: on {s['songs'] - s['consistent_songs']} songs the onset envelope's autocorrelation at the truth "
        f"period over the span is below {TRUTH_PERIODICITY} (column `truth AC`): there the CAU beat counts do not match a "
        f"periodicity of the audio. On the other {s['consistent_songs']} songs, Acc1 is {pct(s['consistent_acc1'])}.",
        f"- Meter check: waltz CAUs are multiples of 3 beats in {pct(np.mean([r['cau_multiples'] for r in waltz]))} of "
        f"cases (mean over {len(waltz)} waltzes); the other dances' CAUs are multiples of 4 in "
        f"{pct(np.mean([r['cau_multiples'] for r in duple]))} (mean over {len(duple)}).",
        "",
        "| song | truth BPM | truth AC | ours BPM | Acc1 | Acc2 | meter (truth) | downbeat | F"
        + (" | librosa BPM | librosa Acc1 | librosa F" if lib else "")
        + " |",
        "|---|---|---|---|---|---|---|---|---" + ("|---|---|---" if lib else "") + "|",
    ]
    for r in rows:
        ours = f"{r['bpm']:.1f}" + ("" if r["clear_beat"] else " (no clear beat)")
        line = (
            f"| {r['song']} | {r['truth_bpm']:.1f} | {r['truth_periodicity']:.2f} | {ours} | {yes(r['acc1'])} | "
            f"{yes(r['acc2'])} | {r['meter']} ({r['truth_meter']}) | {yes(r['downbeat_right'])} | {r['f']:.3f}"
        )
        if lib:
            line += f" | {r['librosa_bpm']:.1f} | {yes(r['librosa_acc1'])} | {r['librosa_f']:.3f}"
        lines.append(line + " |")
    return "\n".join(lines) + "\n"


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--shared", type=Path, default=Path("../shared/data"))
    p.add_argument("--features", type=Path, default=Path("../data/features"))
    p.add_argument("--out", type=Path, default=Path("BEAT_REPORT.md"))
    p.add_argument("--no-librosa", action="store_true", help="skip the librosa reference row")
    a = p.parse_args(argv)
    rows = score(a.shared, a.features, with_librosa=not a.no_librosa)
    a.out.write_text(report(rows))
    s = summary(rows)
    print(
        f"{a.out}: {s['songs']} songs, Acc1 {s['acc1']:.3f}, meter {s['meter']:.3f}, downbeat {s['downbeat']:.3f}, F {s['f']:.3f}"
    )


if __name__ == "__main__":
    main()
