"""The genre check's pure parts: tempo factors, per-beat and per-bar following, its controls, FID subsets, bars."""

import numpy as np

from nonstop.eval.viewer import genres as G
from nonstop.spec import FPS, ROT

PERIOD = 36  # frames a beat (100 BPM)


def song(levels, loud, period=PERIOD, first=12) -> dict:
    """a synthetic song dict as song_at gives it: beats every `period` frames from `first`, the onset column at
    levels[j] through beat j, the loudness column at loud[k] through bar k (downbeat at beat 0)."""
    n = len(levels)
    beats = first + period * np.arange(n + 1, dtype=np.float64)
    f = np.zeros((int(beats[-1]) + period, 35), np.float32)
    for j in range(n):
        a, b = int(beats[j]), int(beats[j + 1])
        f[a:b, G.ONSET] = levels[j]
        f[a:b, G.LOUDNESS] = loud[j // G.METER]
    return {"name": "s", "factor": 1.0, "features": f, "beats": beats, "grid": {"bpm": 100.0, "downbeat": 0}}


def dancer(s: dict) -> np.ndarray:
    """(T, 219) a body that travels along x, its speed dipping to near 0 on every beat and scaled by each beat's
    onset level: a dance in time with the song and its accents."""
    T = len(s["features"])
    t = np.arange(T, dtype=np.float64)
    b = s["beats"]
    j = np.clip(np.searchsorted(b, t, side="right") - 1, 0, len(b) - 2)
    phase = (t - b[j]) / (b[j + 1] - b[j])
    v = s["features"][:, G.ONSET].astype(np.float64) * (1.0 - 0.95 * np.cos(2 * np.pi * phase))
    x = np.cumsum(v) / FPS
    m = np.zeros((T, 219))
    m[:, :ROT] = np.tile(np.eye(3).reshape(-1), 24)
    m[:, ROT] = x
    m[:, ROT + 1] = 0.95
    return m


def test_tempo_factor_keeps_range_and_moves_by_octaves():
    assert G.tempo_factor(100, 125) == 0.8
    assert abs(G.tempo_factor(135, 60) - 1.125) < 1e-12  # 2.25 is outside: half of it
    assert abs(G.tempo_factor(80, 200) - 0.8) < 1e-12  # 0.4 is outside: twice it
    assert G.tempo_factor(80, 160) == 0.5  # the bound itself is inside


def test_interval_means_bars_and_correlation():
    x = np.arange(10, dtype=np.float64)
    assert np.allclose(G.interval_means(x, [0, 2, 5, 12]), [0.5, 3.0])  # the last interval runs past the end
    assert np.allclose(G.bar_edges(np.arange(10.0), 1), [1, 5, 9])
    assert abs(G.correlation([1, 2, 3, 4], [2, 4, 6, 8, 100]) - 1.0) < 1e-12  # truncated to the shorter
    assert G.correlation([1, 1, 1], [1, 2, 3]) is None and G.correlation([1, 2], [1, 2]) is None
    assert G.above_control([{"real": 0.5, "control": 0.1}, {"real": 0.1, "control": 0.2}]) == 0.5
    assert G.above_control([{"real": None, "control": 0.1}]) == 0.0 and G.above_control([]) is None


def test_control_grid_keeps_the_spacing_and_shifts_under_a_beat():
    b = 10 + PERIOD * np.arange(20.0)
    shifted = [G.control_grid(b, np.random.default_rng(k)) - b for k in range(20)]
    for d in shifted:
        assert np.allclose(d, d[0]) and 0 <= d[0] < PERIOD
    assert len({round(float(d[0]), 6) for d in shifted}) == 20  # a different phase per draw
    a = G.control_grid(b, np.random.default_rng(3))
    assert np.array_equal(a, G.control_grid(b, np.random.default_rng(3)))  # a fixed seed: the same control


def test_a_dance_on_its_songs_accents_beats_its_control():
    rng = np.random.default_rng(0)
    levels, other_levels = rng.uniform(0.5, 2.0, 48), rng.uniform(0.5, 2.0, 48)
    a, b = song(levels, rng.uniform(size=12)), song(other_levels, rng.uniform(size=12))
    m = dancer(a)
    r = G.dance_row(m, {"beat_level": 1, "genre_why": "picked"}, a, b, np.random.default_rng(1))
    assert r["accent"]["real"] > 0.95 and r["accent"]["real"] > r["accent"]["control"] + 0.5
    assert r["lock"]["beat"] > G.BARS["lock"]  # its stops on the beats lock
    assert r["share"] > 0.7 and r["longest_s"] > 20  # one pose held: every window past the first 4 s replays
    assert r["about"]["frames"] == len(m) and r["about"]["beat_level"] == 1
    # the per-bar loudness: a dance whose per-bar speed follows the bars' loudness does, one that does not, not
    v = a["features"][:-1, G.LOUDNESS].astype(np.float64)
    assert G.following(v, a, b, G.LOUDNESS, per_bar=True)["real"] > 0.99
    flat = np.ones(len(v))
    assert G.following(flat, a, b, G.LOUDNESS, per_bar=True)["real"] is None


def test_segments_and_fid_block():
    pos = np.zeros((int(12.5 * FPS), 24, 3))
    assert [len(s) for s in G.segments(pos)] == [300, 300]
    assert len(G.segments(pos, start=120)) == 2 and len(G.segments(pos, start=200)) == 1
    rng = np.random.default_rng(0)
    ref = (rng.normal(size=(80, 6)), rng.normal(size=(80, 4)))
    train = (rng.normal(size=(60, 6)), rng.normal(size=(60, 4)))
    near = (rng.normal(size=(30, 6)), rng.normal(size=(30, 4)))
    far = (rng.normal(3.0, 0.3, size=(30, 6)), rng.normal(3.0, 0.3, size=(30, 4)))
    a = G.fid_block(near, train, ref, np.random.default_rng(1), draws=5)
    z = G.fid_block(far, train, ref, np.random.default_rng(1), draws=5)
    assert a["fid_k"] < 3 * a["truth_fid_k"] and z["fid_k"] > 10 * z["truth_fid_k"]
    assert z["dist_g"] < 0.5 * z["truth_dist_g"] and a["dist_g"] > 0.8 * a["truth_dist_g"]
    assert a["truth_fid_k"] == z["truth_fid_k"]  # the truth's own figure does not depend on the dances' values


def figures(**over) -> dict:
    g = {
        "tempo": 100.0,
        "replay_share": 0.04,
        "truth_replay_share": 0.0,
        "longest_s": 4.0,
        "skate": 0.12,
        "truth_skate": 0.1,
        "skate_ratio": 1.2,
        "jitter_ratio": 1.0,
        "speed_ratio": 1.0,
        "lock": {"beat": 1.2, "half": 2.4},
        "lock_control": {"beat": 0.8, "half": 0.9},
        "fid_k": 30.0,
        "truth_fid_k": 25.0,
        "fid_g": 40.0,
        "truth_fid_g": 20.0,
        "dist_k": 9.0,
        "truth_dist_k": 10.0,
        "dist_g": 7.0,
        "truth_dist_g": 8.0,
        "accent": {"above_control": 1.0, "real": 0.3, "control": 0.0},
        "energy": {"above_control": 0.5, "real": 0.1, "control": 0.2},
        "takes": {"pose_distance": 0.9, "timing": 0.1},
        "tempo_follow": {"error_pct": -5.0, "levels": [1.0, 1.0]},
        "units_per_min": 14.0,
        "loop": {"share": 0.02, "longest_s": 2.5, "units_per_min": 12.0},
    }
    return g | over


def test_bars_and_their_marks():
    k = G.bars(figures())
    assert k["replay_share"] and k["longest_s"] and k["skate"] and k["fid_k"] and k["dist_k"] and k["accent"]
    assert k["lock"]  # the half beat, the better level, is over 2 though the beat is not
    assert not k["fid_g"] and not k["dist_g"] and not k["energy"]  # 2x the truth's FID; 0.875x its Dist; half
    assert not k["takes"] and k["tempo"]  # timing 0.1 under 0.3; the period ratio 5% off, within 8%
    assert G.bars(figures(tempo_follow={"error_pct": 9.0}))["tempo"] is False
    assert G.bars(figures(tempo_follow={"error_pct": None}))["tempo"] is None
    # danced at double time when slowed: the cell says so
    t = {"error_pct": -48.0, "levels": [2.0, 1.0]}
    assert not G.bars(figures(tempo_follow=t))["tempo"] and "-48.0% (danced at levels 2 / 1)" in G.tempo_cell(t, False)
    k = G.bars(figures(replay_share=0.06, longest_s=6.5, skate_ratio=None, lock={"beat": None, "half": None}))
    assert not k["replay_share"] and not k["longest_s"] and k["skate"] is None and k["lock"] is None
    g = figures()
    row = G.table_row("pop", g | {"bars": G.bars(g)})
    assert row.startswith("| pop | 100 |") and row.count("not met") == 4 and row.endswith("| 9 of 13 |")
    assert "| 14.0 | 0.020 / 2.5 s, 12.0 a min met |" in row
    assert G.bars(figures(loop={"share": 0.02, "longest_s": 7.0, "units_per_min": 3.0}))["loop"] is False
    assert G.units_per_min({"units": [{"tag": "a"}, {"tag": "b"}, {"tag": "a"}]}, 3600) == 2.0
    assert "half met" in row


def test_a_song_tracked_at_half_tempo_is_brought_to_the_octave():
    slow = song(np.ones(12), np.ones(3), period=2 * PERIOD) | {"grid": {"bpm": 50.0, "downbeat": 1}}
    m = G.octave_matched(slow, 100.0)
    assert np.allclose(np.diff(m["beats"]), PERIOD) and len(m["beats"]) == 2 * len(slow["beats"]) - 1
    assert m["grid"]["downbeat"] == 2 and m["beats"][2] == slow["beats"][1] and m["grid"]["bpm"] == 100.0
    back = G.octave_matched(m, 50.0)
    assert np.allclose(back["beats"], slow["beats"]) and back["grid"]["downbeat"] == 1
    assert G.octave_matched(slow, 55.0) is slow  # within the octave: as it is
    report = {
        "genres": {
            "house": {"tempo": 100.0, "songs": [{"song": "s", "factor": 1.0, "tracked_bpm": 50.0, "beat_level": 2}]}
        }
    }
    assert "reads 50.0 BPM" in "\n".join(G.notes(report))
