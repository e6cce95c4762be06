"""Beat time (nonstop.beat.units, nonstop.beat.dance): the shared vector replayed in Python, and known answers."""

import json
from pathlib import Path

import numpy as np
import pytest

from nonstop.beat.dance import FrameGrid, allowed_units, count_in, draw, join_count, level_grid, pick_genre, plan_dance
from nonstop.beat.units import Unit, attach, boundary_offsets, warp
from nonstop.noise import take_noise
from nonstop.ship.store import read_units

VECTORS = Path(__file__).resolve().parents[2] / "spec" / "vectors"


def test_vector_replays():
    ort = pytest.importorskip("onnxruntime")
    from nonstop.beat.dance import refine

    v = json.loads((VECTORS / "beat.json").read_text())
    man = json.loads((VECTORS / "beat" / "manifest.json").read_text())
    bt = man["beat_time"]
    data = read_units(VECTORS / "beat" / "units.bin", bt["units_dtype"])
    units = [Unit(t, g, "", b, bar, p, data[o : o + n]) for t, g, b, bar, p, o, n in bt["table"]]
    gdir = VECTORS / "generate"
    sess = ort.InferenceSession(str(VECTORS / "beat" / "chooser.onnx"))
    tb, rb = ort.InferenceSession(str(gdir / man["tb"])), ort.InferenceSession(str(gdir / man["rb"]))
    shape = (3, man["bank"]["codes"], man["bank"]["latent_width"])
    B, Kb, Vb = np.fromfile(gdir / man["genres"]["all"]["banks"], "<f4").reshape(shape)
    seed = np.fromfile(gdir / man["genres"]["all"]["seed"], "<f4").reshape(120, 219)

    def choose(past, music):
        prior = tb.run(["prior"], {"past": past[None], "keys": Kb, "values": Vb})[0]
        return sess.run(["logits"], {"motion": past[None], "music": music[None], "prior": prior})[0][0]

    grid = FrameGrid(np.array(v["beats"]), v["meter_song"], v["downbeat"])
    feat = np.array(v["features"], np.float32)

    def dance(take):
        noise = take_noise(take, 64, 1)[:, 0]
        plan, drawn, _ = plan_dance(
            choose, units, feat, grid, seed, v["frames"], v["genre"], noise, bt["temperature"], bt["echo"]
        )
        rbf = lambda w: rb.run(["refined"], {"motion": w[None], "bank": B})[0][0]  # noqa: E731
        return drawn, refine(plan, v["frames"], rbf, seams=[f for _, _, f in drawn])

    drawn, clip = dance(v["take"])
    assert [[u, b] for u, b, _ in drawn] == v["drawn"]
    assert np.abs(clip[120:] - np.array(v["clip"])).max() < 1e-4
    _, other = dance(v["take"] + 1)  # another take: other units, the comparison can fail
    assert np.abs(other[120:] - np.array(v["clip"])).max() > 1e-2


def test_units_file_roundtrip(tmp_path):
    """ship.write_units / read_units: rotations as float16 (exact halves come back as they were), translations float32,
    the rotations block first; float32 frames where the manifest names no units_dtype."""
    from nonstop.ship.store import UNITS_DTYPE, write_units

    rng = np.random.default_rng(0)
    x = rng.normal(0, 1, (5, 219)).astype(np.float32)
    dtype = write_units(tmp_path / "u.bin", x)
    assert dtype == UNITS_DTYPE and (tmp_path / "u.bin").stat().st_size == 5 * (216 * 2 + 3 * 4)
    y = read_units(tmp_path / "u.bin", dtype)
    assert np.array_equal(y[:, :216], x[:, :216].astype(np.float16).astype(np.float32))
    assert np.array_equal(y[:, 216:], x[:, 216:])
    x.astype("<f4").tofile(tmp_path / "f.bin")
    assert np.array_equal(read_units(tmp_path / "f.bin", None), x)
    with pytest.raises(ValueError, match="u.bin: 2218 bytes"):
        (tmp_path / "u.bin").write_bytes((tmp_path / "u.bin").read_bytes()[:-2])
        read_units(tmp_path / "u.bin", dtype)


def _unit(beats=2, period=30.0, genre="waltz", bar=0, tag="a"):
    n = 2 + int(beats * period) + 1
    x = np.zeros((n, 219), np.float32)
    x[:, :216] = np.tile(np.eye(3, dtype=np.float32).reshape(9), 24)
    x[:, 216] = np.arange(n) * 0.01  # walks along x, 1 cm a frame
    x[:, 217] = 0.9
    return Unit(tag, genre, "", beats, bar, period, x)


def test_warp_lands_the_units_beats_on_the_songs():
    u = _unit()
    w, f0 = warp(u, np.array([100.0, 120.0, 140.0]))
    assert f0 == 98
    x = w[:, 216] / 0.01
    assert x[100 - f0] == pytest.approx(1.0)  # beat 0 -> the unit's first frame
    assert x[120 - f0] == pytest.approx(31.0)  # beat 1 -> 30 frames on
    assert x[110 - f0] == pytest.approx(16.0)
    wrong, _ = warp(_unit(period=20.0), np.array([100.0, 120.0, 140.0]))
    assert wrong[120 - f0, 216] / 0.01 == pytest.approx(21.0)  # the unit's own period sets where its beats are


def test_attach_continues_position_facing_and_pose():
    u = _unit(beats=4)
    w, f0 = warp(u, np.array([100.0, 120.0, 140.0, 160.0, 180.0]))
    plan = np.zeros((100, 219), np.float32)
    plan[:, :216] = np.tile(np.eye(3, dtype=np.float32).reshape(9), 24)
    turn = np.array([[0, 0, 1], [0, 1, 0], [-1, 0, 0]], np.float32)  # facing +x
    plan[:, :9] = turn.reshape(9)
    plan[:, 216], plan[:, 218] = 5.0, np.arange(100) * 0.01  # stepping along +z
    r = 100 - f0
    new = attach(plan, w[r:], w[r - 2 : r])
    assert np.allclose(new[0, :9].reshape(3, 3)[:, 2], turn[:, 2], atol=1e-4)  # keeps the plan's facing
    step = new[1:, [216, 218]] - new[:-1, [216, 218]]
    assert np.abs(new[0, [216, 218]] - plan[-1, [216, 218]]).max() < 0.02  # starts where the plan stopped
    assert np.abs(step[-1] - [0.0, -0.015]).max() < 2e-3  # then the unit's way at the song's tempo (30 -> 20 frames
    # a beat: 1.5 cm a frame), turned: +x in the unit is -z


def test_level_grid_and_genre():
    g = FrameGrid(10 + 30 * np.arange(20.0), 4, 1)  # 120 BPM
    fast = level_grid(g, 60.0)
    assert np.diff(fast.beats)[0] == 60 and fast.meter == 2 and fast.beats[0] == g.beats[1]
    assert np.diff(level_grid(g, 240.0).beats)[0] == 15
    assert level_grid(g, 110.0) is g
    bpm = {"waltz": 86.0, "cha-cha": 124.0, "rumba": 100.0}
    assert pick_genre(FrameGrid(g.beats, 3, 0), bpm) == "waltz"
    assert pick_genre(g, bpm) == "cha-cha"
    assert pick_genre(FrameGrid(10 + 36 * np.arange(20.0), 4, 0), bpm) == "rumba"


def test_draw_and_mask():
    units = [_unit(bar=0), _unit(bar=1), _unit(genre="tango", bar=2), _unit(genre="tango", bar=0)]
    assert allowed_units(units, "waltz", 1).tolist() == [False, True, False, False]
    assert allowed_units(units, "tango", 0).tolist() == [False, False, False, True]  # 4/4: the whole bar
    assert allowed_units(units, "tango", 2).tolist() == [False, False, True, False]
    assert allowed_units(units, "waltz", 2).tolist() == [True, True, False, False]  # none at 2: the genre's
    pick, p = draw(np.array([0.0, 5.0, 0.0, 0.0]), np.array([True, False, True, True]), 3.0, 1.0)
    assert p[1] == 0 and pick == 3
    assert draw(np.zeros(4), np.ones(4, bool), -3.0, 1.0)[0] == 0


def test_count_in_and_join_count():
    # the genre's meter counts the grid: a cha-cha where the tracker heard 3/4 is counted in 4 from the same downbeat
    g3 = FrameGrid(10 + 30 * np.arange(20.0), 3, 2)
    g4 = count_in(g3, 4)
    assert g4.meter == 4 and g4.downbeat == 2 and g4.beats is g3.beats
    assert count_in(g3, 3) is g3 and count_in(g3, None) is g3
    # 4/4 units start on beat 1 or 3 of the bar (positions 0, 2): a seed ending on position 3 steps back one beat
    units = [_unit(beats=4, genre="rumba", bar=0), _unit(beats=2, genre="rumba", bar=2)]
    assert g4.bar_position(5) == 3
    assert join_count(units, "rumba", g4, 5) == (4, 1)
    assert join_count(units, "rumba", g4, 6) == (6, 0)
    assert join_count(units, "rumba", g4, 0) == (0, 0)  # no beat before: stays
    # a waltz whose units all start on the downbeat steps back to it, at most a bar
    waltz = [_unit(beats=3, bar=0)]
    assert join_count(waltz, "waltz", FrameGrid(g3.beats, 3, 0), 8) == (6, 2)


def test_plan_starts_on_the_count():
    # a seed that ends on beat 4 of a 4/4 bar: the first unit joins on beat 3, so that every unit starts where its bar
    # label says (without join_count every draw falls back to any place in the bar)
    units = [_unit(beats=4, genre="rumba", bar=0, tag="a"), _unit(beats=2, genre="rumba", bar=2, tag="b")]
    seed = units[0].frames[:120].copy()
    seed = np.concatenate([seed] * 2)[:120]
    grid = FrameGrid(24 + 30 * np.arange(40.0), 4, 0)  # beat 3 (position 3) at frame 114, the last one before 120
    choose = lambda past, music: np.zeros(len(units))  # noqa: E731
    _, drawn, _ = plan_dance(choose, units, np.zeros((1300, 35), np.float32), grid, seed, 600, "rumba", np.zeros(64))
    full = FrameGrid(np.concatenate([grid.beats[0] - 30 * np.arange(4, 0, -1), grid.beats]), 4, 4)
    assert [full.bar_position(b) % 2 for _, b, _ in drawn] == [0] * len(drawn)
    assert [units[u].bar for u, b, _ in drawn] == [full.bar_position(b) for _, b, _ in drawn]


def test_bar_pulse_favours_the_unit_whose_speed_keeps_the_bar():
    from nonstop.beat.network import bar_pulse

    def paced(depth, cycle_beats=3, beats=6, period=30.0):
        u = _unit(beats=beats, period=period)
        t = np.arange(len(u.frames))
        speed = 0.01 * (1 + depth * np.cos(2 * np.pi * t / (cycle_beats * period)))
        u.frames[:, 216] = np.cumsum(speed)
        return u

    units = [paced(0.8), paced(0.8, cycle_beats=2), paced(0.1), paced(0.0)]  # a 3/4 bar, a 2-beat sway, weak, none
    z = bar_pulse(units)
    assert abs(z.mean()) < 1e-6 and z.std() == pytest.approx(1.0, abs=1e-5)  # standardised over the genre
    assert int(np.argmax(z)) == 0 and z[0] > z[1] and z[0] > z[2] > z[3]


def test_bar_echo_favours_the_unit_that_keeps_the_last_bars_rhythm():
    from nonstop.beat.dance import bar_echo, echo_profiles
    from nonstop.beat.units import echo_profile

    # the profile: half-beat bin means, zero-mean, unit-norm; a flat speed has none
    ramp = echo_profile(np.repeat([1.0, 2.0, 3.0, 4.0], 15), 30.0, 2)
    assert ramp == pytest.approx(np.array([-3, -1, 1, 3]) / np.sqrt(20))
    assert not echo_profile(np.ones(60), 30.0, 2).any()

    def paced(early: bool, beats=4, period=30.0):  # fast in the first (or second) half of every beat
        u = _unit(beats=beats, period=period, genre="rumba")
        t = np.arange(len(u.frames)) - 1  # frame 1 is the first beat
        fast = (np.mod(t, period) < period / 2) == early
        u.frames[:, 216] = np.cumsum(np.where(fast, 0.02, 0.005))
        return u

    early, late, short = paced(True), paced(False), paced(True, beats=2)
    profiles = echo_profiles([early, late, short])
    assert [len(p) for p in profiles] == [8, 8, 4]  # its first bar (4/4), or all of a shorter unit
    # a dance whose last bar (frames 120 .. 240, 30 frames a beat) moved like `early`: it echoes early, not late
    motion = np.concatenate([early.frames[:1]] * 240)
    motion[:, 216] = np.cumsum(np.where(np.mod(np.arange(240), 30) < 15, 0.02, 0.005))  # the step into frame f
    e = bar_echo(motion, 120.0, 240.0, 4, profiles)
    assert e[0] > 0.99 and e[1] < -0.99 and e[2] > 0.99
    # a bar that does not lie inside the frames scores nothing
    assert not bar_echo(motion, 200.0, 320.0, 4, profiles).any()


def test_music_repeat_reads_how_much_the_next_bar_repeats_the_last():
    from nonstop.beat.dance import BEFORE, PER_BEAT, music_repeat

    t = np.arange(240) / PER_BEAT - BEFORE  # beats from the boundary
    music = np.zeros((240, 43), np.float32)
    music[:, 0] = np.exp(-0.5 * (np.mod(t, 1.0) / 0.1) ** 2) * (1 + (np.mod(t, 4) < 1))  # accented bars of 4
    assert music_repeat(music, 4) == pytest.approx(1.0, abs=1e-6)
    music[BEFORE * PER_BEAT :, 0] = music[BEFORE * PER_BEAT :, 0].max() - music[BEFORE * PER_BEAT :, 0]  # turned over
    assert music_repeat(music, 4) == 0.0
    assert music_repeat(np.zeros((240, 43), np.float32), 3) == 0.0  # flat: no repeat


def test_music_repeat_counts_only_above_its_floor():
    from nonstop.beat.dance import BEFORE, PER_BEAT, music_repeat
    from nonstop.spec import ECHO_FLOOR

    n, c = 4 * PER_BEAT, BEFORE * PER_BEAT
    rng = np.random.default_rng(3)
    bar = rng.standard_normal(n)
    other = rng.standard_normal(n)
    for mix, expect_zero in ((0.3, False), (1.5, True)):  # the next bar: the last one plus noise
        music = np.zeros((240, 43), np.float32)
        music[c - n : c, 0] = bar
        music[c : c + n, 0] = bar + mix * other
        corr = float(np.corrcoef(music[c - n : c, 0], music[c : c + n, 0])[0, 1])
        assert (corr < ECHO_FLOOR) == expect_zero, corr
        want = max(corr - ECHO_FLOOR, 0.0) / (1 - ECHO_FLOOR)
        assert music_repeat(music, 4) == pytest.approx(want, abs=1e-6)


def test_plan_never_draws_a_unit_twice_in_a_row():
    units = [_unit(beats=4, genre="rumba", bar=0, tag="a"), _unit(beats=4, genre="rumba", bar=0, tag="b")]
    grid = FrameGrid(24 + 30 * np.arange(40.0), 4, 0)
    choose = lambda past, music: np.array([50.0, 0.0])  # noqa: E731  (unit a, always, if it could)
    seed = np.concatenate([units[0].frames] * 2)[:120]
    _, drawn, _ = plan_dance(choose, units, np.zeros((1300, 35), np.float32), grid, seed, 600, "rumba", np.zeros(64))
    picks = [u for u, _, _ in drawn]
    assert picks[:4] == [0, 1, 0, 1]


def test_boundary_offsets_find_a_shifted_copy():
    rng = np.random.default_rng(0)
    from nonstop.data.windows import _axis_angle_to_matrix

    n = 900
    t = np.arange(n)[:, None, None] / 60.0
    aa = 0.3 * np.sin(2 * np.pi * rng.uniform(0.5, 2.0, (1, 24, 3)) * t + rng.uniform(0, 6, (1, 24, 3)))
    m = np.concatenate([_axis_angle_to_matrix(aa).reshape(n, 216), np.zeros((n, 3))], 1).astype(np.float32)
    m[:, 217] = 0.9
    shifted = np.concatenate([m[:12], m[:-12]])  # the same dance 12 frames late
    ann = {
        "tags": ["A", "B", "C", "D"],
        "beats": [4, 4, 4, 4],
        "start_s": 0.0,
        "period_s": 0.5,
        "genre": "waltz",
        "meter": 3,
    }
    off, rep = boundary_offsets({"x": m, "y": shifted}, {"x": ann, "y": ann})
    assert rep["pairs"] >= 3
    assert off["y"](300.0) - off["x"](300.0) == pytest.approx(12.0, abs=1.0)


def test_shipped_chooser_listens_to_the_music():
    # the shipped beat-time chooser (models/, with its TransitBank) through eval_beat: a distribution over the
    # waltz's units only, moved by the music (two songs' music at one past: the music's share of this choice > 0.05)
    pytest.importorskip("onnxruntime")
    from nonstop.beat.dance import beat_music
    from nonstop.eval.share import BeatChooser

    models = VECTORS.parents[1] / "models"
    man = json.loads((models / "manifest.json").read_text())
    if not man.get("beat_time"):
        pytest.skip("models/manifest.json has no beat_time")
    ch = BeatChooser(models, man)
    seed = np.fromfile(models / man["genres"]["waltz"]["seed"], "<f4").reshape(120, 219).copy()
    seed[:, 216] -= seed[0, 216]
    seed[:, 218] -= seed[0, 218]
    rng = np.random.default_rng(0)
    grid = FrameGrid(30.0 * np.arange(40), 3, 0)
    ps = []
    for k in range(2):
        feat = rng.normal(0, 1, (1300, 35)).astype(np.float32)
        feat[:, 0] = np.abs(feat[:, 0]) * (1 + (np.arange(1300) % (30 * (k + 2)) < 5))  # accents every 2 or 3 beats
        ps.append(ch.probs(ch(seed, beat_music(feat, grid, 8), "waltz"), "waltz", 2))
    waltz = np.array([u.genre == "waltz" for u in ch.units])
    for p in ps:
        assert abs(p.sum() - 1) < 1e-9 and p[~waltz].max() == 0
    assert 0.5 * np.abs(ps[0] - ps[1]).sum() > 0.05


def test_refinebank_shapes_the_body_at_seams_and_never_turns_the_root():
    """beat.dance.refine: a RefineBank that turns every window half round and moves it 1 m changes only the joints
    below the root, only within reach of a seam; the root's rotation and path over the floor are the plan's either way."""
    from nonstop.beat.dance import JOINT, refine
    from nonstop.rotations import orthonormalize

    rng = np.random.default_rng(3)
    T = 240
    R = orthonormalize(np.eye(3) + 0.05 * rng.normal(0, 1, (T, 24, 3, 3)))
    walk = np.stack([np.linspace(0, 2, T), np.full(T, 0.9), np.zeros(T)], 1)
    plan = np.concatenate([R.reshape(T, 216), walk], 1).astype(np.float32)
    half_turn = np.diag([-1.0, 1.0, -1.0])

    def turned(win):  # every joint turned half round about the vertical, the window moved 1 m
        out = win.copy()
        out[:, :216] = (half_turn @ win[:, :216].reshape(-1, 3, 3)).reshape(len(win), 216)
        out[:, 216] += 1.0
        return out

    alone, refined = refine(plan, 200, None, seams=[160]), refine(plan, 200, turned, seams=[160])
    assert np.array_equal(refined[:, :JOINT], alone[:, :JOINT])  # the root's heading
    assert np.array_equal(refined[:, [216, 218]], alone[:, [216, 218]])  # its path (its height: the grounded feet's)
    body = np.abs(refined[:, JOINT:216] - alone[:, JOINT:216]).max(1)
    assert body[:140].max() == 0.0 and body[140:180].max() > 0.5  # nothing before the seam's reach, then its body
    assert body[-1] < 0.1 * body.max()  # past the reach, the clip damps back onto the plan
