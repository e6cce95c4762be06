"""Known answers for the music-timing measures (quality.py "in time with the music"): dances built on a beat grid
pass them, random dances and dances that ignore the tempo fail them."""

import numpy as np
import pytest

from nonstop.eval import quality as Q
from nonstop.spec import FPS


def beat_dance(beats, T, rng, joints=24, noise=0.0, moves=None):
    """(T,J,3) joints whose speed dips to 0 at every beat frame and peaks between beats, with a stronger first beat
    of every bar of three (a waltz): each joint moves along its own random line and turns back every bar. Beat
    frames can be any spacing; `moves` seeds the lines (two takes: other moves, same timing)."""
    b = np.asarray(beats, np.float64)
    t = np.arange(T, dtype=np.float64)
    j = np.clip(np.searchsorted(b, t, side="right") - 1, 0, len(b) - 2)
    ph = np.clip((t - b[j]) / (b[j + 1] - b[j]), 0, 1)
    accent = np.where(j % 3 == 0, 1.6, 1.0)
    speed = accent * (1 - np.cos(2 * np.pi * ph))  # zero at every beat
    turn = np.where((j // 3) % 2 == 0, 1.0, -1.0)  # back and forth, one bar each way
    path = np.cumsum(speed * turn) / FPS
    d = (np.random.default_rng(moves) if moves is not None else rng).normal(0, 1, (joints, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    pos = 0.2 * path[:, None, None] * d[None]
    return pos + rng.normal(0, noise, pos.shape) if noise else pos


def grid(period_s, T, start=30):
    """Beat frames every period_s seconds from `start` over T frames (a little past the end)."""
    return np.arange(start, T + 3 * period_s * FPS, period_s * FPS)


def ou_dance(T, rng, tau_s=0.2, sd=0.1, joints=24):
    """(T,J,3) joints wandering as independent Ornstein-Uhlenbeck processes: no period, no timing."""
    a = np.exp(-1 / (tau_s * FPS))
    x = np.zeros((T, joints, 3))
    n = rng.normal(0, sd * np.sqrt(1 - a * a), (T, joints, 3))
    for i in range(1, T):
        x[i] = a * x[i - 1] + n[i]
    return x


def random_units(T, rng, joints=24):
    """(T,J,3): straight moves of random length (0.3-1.2 s) at random speeds, one after another (random units at
    random times)."""
    steps = np.zeros((T, joints, 3))
    t = 0
    while t < T:
        n = int(rng.uniform(0.3, 1.2) * FPS)
        v = rng.normal(0, 0.02, (joints, 3))
        ramp = np.sin(np.pi * (np.arange(n) + 0.5) / n)[:, None, None]
        steps[t : t + n] = (ramp * v)[: T - t]
        t += n
    return np.cumsum(steps, axis=0)


# ---------------------------------------------------------------- speed signal


def test_speed_signal_is_mean_world_joint_speed_minus_its_3s_trend():
    T = 1200
    t = np.arange(T) / FPS
    v = 1.0 + 0.5 * np.sin(2 * np.pi * t / 1.0) + 0.2 * t / 20  # m/s: a 1-s pulse on a slow rise
    x = np.concatenate([[0.0], np.cumsum(v[1:] / FPS)])
    pos = np.zeros((T, 24, 3))
    pos[..., 0] = x[:, None]  # every joint (pelvis too) travels: world speed counts the travel
    sig = Q.speed_signal(pos)
    assert sig.shape == (T - 1,)
    mid = slice(200, T - 200)  # away from the ends, where the clipped window bends the trend
    want = 0.5 * np.sin(2 * np.pi * t[1:] / 1.0)
    assert np.abs(sig[mid] - want[mid]).max() < 0.01  # the pulse stays, the 1 m/s and the slow rise are gone
    still = Q.speed_signal(np.tile(pos[:1], (T, 1, 1)))
    assert np.allclose(still, 0)
    steady = Q.speed_signal(pos * 0 + np.arange(T)[:, None, None] * np.array([0.01, 0, 0]))
    assert np.allclose(steady, 0, atol=1e-12)  # constant speed: all trend


# ---------------------------------------------------------------- period and periodicity strength


def test_speed_period_finds_the_bar_not_the_beat():
    rng = np.random.default_rng(0)
    T = 60 * 90
    beats = grid(0.7, T)  # 86 bpm waltz: beats 0.7 s, bars 2.1 s
    pos = beat_dance(beats, T, rng)
    period, strength = Q.speed_period(Q.speed_signal(pos))
    assert period == pytest.approx(2.1, abs=0.02)  # the accent makes the bar the highest peak
    assert strength > 0.6
    lo, _ = Q.speed_period(Q.speed_signal(pos), lo_s=0.3, hi_s=1.0)
    assert lo == pytest.approx(0.7, abs=0.02)  # the beat is the peak within 1 s


def test_a_peak_beside_the_highest_is_not_its_fraction():
    # two pulse trains, 2.23 s and 2.08 s apart: autocorrelation peaks at 2.23 (0.49) and 2.08 (0.47, 0.96x), as
    # a dance whose bars vary reads; the highest is the period, since 2.23 / 2.08 is no integer ratio (a rule that
    # deferred to any peak within 10% of a multiple, 1 included, read 2.08)
    t = np.arange(60 * 90) / FPS

    def train(period, width=0.02):
        d = np.minimum(t % period, period - t % period)
        return np.exp(-0.5 * (d / width) ** 2)

    sig = train(2.23) + 0.95 * train(2.08)
    ac = Q.autocorrelation(sig, 200)
    assert ac[125] > 0.9 * ac[134] and ac[125] < ac[134]
    period, _ = Q.speed_period(sig)
    assert period == pytest.approx(2.23, abs=0.01)


def test_a_pure_pulse_has_strength_one_and_noise_has_little():
    t = np.arange(60 * 60) / FPS
    period, strength = Q.speed_period(np.sin(2 * np.pi * t / 1.37))
    assert period == pytest.approx(1.37, abs=0.005) and strength == pytest.approx(1.0, abs=0.02)
    rng = np.random.default_rng(1)
    _, weak = Q.speed_period(Q.speed_signal(ou_dance(60 * 60, rng)))
    assert weak is None or weak < 0.15
    assert Q.speed_period(np.zeros(600)) == (None, None)
    assert Q.speed_period(np.sin(np.arange(30))) == (None, None)  # too short for 0.3 s of lag at half the signal


def test_autocorrelation_matches_the_direct_sum():
    x = np.random.default_rng(2).normal(0, 1, 500)
    ac = Q.autocorrelation(x, 50)
    y = x - x.mean()
    want = [np.mean(y[: len(y) - k] * y[k:]) / np.mean(y * y) for k in range(51)]
    assert np.allclose(ac, want) and ac[0] == pytest.approx(1.0)


# ---------------------------------------------------------------- tempo following


def test_a_dance_in_beat_time_follows_the_tempo_and_a_fixed_tempo_dance_does_not():
    rng = np.random.default_rng(3)
    T = 60 * 70
    bar = 2.1
    slow = Q.speed_period(Q.speed_signal(beat_dance(grid(bar / 3 / Q.TEMPO_SLOW, T), T, rng)))[0]
    fast = Q.speed_period(Q.speed_signal(beat_dance(grid(bar / 3 / Q.TEMPO_FAST, T), T, rng)))[0]
    ok = Q.tempo_following(slow, fast)
    assert ok["expected"] == pytest.approx(1.15 / 0.85) and ok["expected"] == pytest.approx(1.353, abs=1e-3)
    assert abs(ok["error_pct"]) < 2
    stuck = Q.tempo_following(*(Q.speed_period(Q.speed_signal(beat_dance(grid(0.7, T), T, rng)))[0] for _ in range(2)))
    assert stuck["ratio"] == pytest.approx(1.0, abs=0.01) and stuck["error_pct"] < -20  # fails the +-8% bar
    assert Q.tempo_following(None, 2.0)["error_pct"] is None


def test_takes_pooled_read_the_period_one_take_misses():
    # three takes of one 2-s bar, each with its own strong off-bar wobble: one take alone can read its wobble, the
    # takes' autocorrelations averaged read the bar they share
    t = np.arange(60 * 45) / FPS
    rng = np.random.default_rng(11)
    takes = [
        np.cos(2 * np.pi * t / 2.0)
        + 1.3 * np.cos(2 * np.pi * t / w + rng.uniform(0, 6))
        + 0.1 * rng.standard_normal(len(t))
        for w in (2.45, 1.6, 3.15)
    ]
    alone = [Q.speed_period(x)[0] for x in takes]
    assert any(abs(p - 2.0) > 0.2 for p in alone)
    assert Q.speed_period(takes)[0] == pytest.approx(2.0, abs=0.05)
    assert Q.speed_period(takes[:1]) == Q.speed_period(takes[0])  # a list of one is that signal


def test_tempo_periods_search_the_same_span_of_the_music():
    # one dance stretched exactly to 0.85x and 1.15x, whose two-bar peak outweighs its bar (alternate bars differ):
    # two bars lie within 4 s only at 1.15x, so one range in seconds for both reads a bar at 0.85x and two bars at
    # 1.15x (ratio 0.68); the same span of the music reads two bars in both
    rng = np.random.default_rng(7)
    t = np.arange(60 * 60) / FPS
    bar = 1.87

    def dance(tempo):
        u = t * tempo / bar  # bars of the original song played at `tempo`
        return np.cos(2 * np.pi * u) + 0.6 * np.cos(np.pi * u) + 0.05 * rng.standard_normal(len(t))

    slow, fast = dance(Q.TEMPO_SLOW), dance(Q.TEMPO_FAST)
    fixed = Q.tempo_following(Q.speed_period(slow)[0], Q.speed_period(fast)[0])
    assert fixed["ratio"] == pytest.approx(0.68, abs=0.03)  # the flaw the span fixes
    ok = Q.tempo_following(*Q.tempo_periods(slow, fast))
    assert abs(ok["error_pct"]) < 2
    still = Q.tempo_following(*Q.tempo_periods(dance(1.0), dance(1.0)))  # a dance that ignores the tempo fails
    assert abs(still["error_pct"]) > 8


# ---------------------------------------------------------------- timing agreement


def test_two_takes_on_one_beat_grid_agree_and_two_songs_do_not():
    rng = np.random.default_rng(4)
    T = 60 * 70
    beats = grid(0.7, T)
    a = Q.speed_signal(beat_dance(beats, T, rng, moves=1, noise=0.002))
    b = Q.speed_signal(beat_dance(beats, T, rng, moves=2, noise=0.002))  # other moves, same timing
    other = Q.speed_signal(beat_dance(grid(0.61, T, start=11), T, rng, moves=3))  # another song
    assert Q.timing_agreement(a, b) > 0.8
    assert abs(Q.timing_agreement(a, other)) < 0.15
    r1, r2 = (Q.speed_signal(random_units(T, np.random.default_rng(s))) for s in (5, 6))
    assert abs(Q.timing_agreement(r1, r2)) < 0.15  # a near-random chooser's two takes
    assert Q.timing_agreement(a, a) == pytest.approx(1.0)
    assert Q.timing_agreement(a[:700], b[:700]) is None  # under 2 s after 10 s


# ---------------------------------------------------------------- beat locking


def test_a_dance_on_the_beats_locks_to_them_and_not_to_the_stretched_control():
    rng = np.random.default_rng(7)
    T = 60 * 90
    beats = grid(0.7, T)
    lock = Q.beat_locking(Q.speed_signal(beat_dance(beats, T, rng, noise=0.001)), beats)
    assert lock["plv"] > 0.8 and lock["plv_control"] < 0.25 and lock["beats"] > 60
    assert lock["plv"] / lock["plv_control"] > 3 and lock["plv_chance"] == pytest.approx(
        np.sqrt(np.log(100) / lock["beats"])
    )
    assert Q.lock_ratio(lock["plv"], lock["plv_control"], lock["plv_chance"]) > 3


@pytest.mark.parametrize("seed", [8, 9, 10])
def test_random_dances_lock_to_neither(seed):
    T = 60 * 90
    beats = grid(0.7, T)
    units = Q.beat_locking(Q.speed_signal(random_units(T, np.random.default_rng(seed))), beats)
    t = np.arange(T)[:, None, None] / FPS
    sine = 0.1 * np.sin(2 * np.pi * t / (0.7 * 1.37) + seed) * np.ones((1, 24, 3))  # a swing at an unrelated rate
    swing = Q.beat_locking(Q.speed_signal(sine), beats)
    for r in (units, swing):
        assert r["plv"] < 0.3
        assert Q.lock_ratio(r["plv"], r["plv_control"], r["plv_chance"]) < 1.5  # far from the bar of 2


def test_beat_phases_and_spaced_beats():
    b = np.array([0, 10, 20, 40])
    assert np.allclose(Q.beat_phases([0, 5, 15, 30, 39, 40, -1], b), [0, 0.5, 0.5, 0.5, 0.95])
    assert np.allclose(Q.spaced_beats([10, 20, 30, 40], 1.15), [10, 21.5, 33])
    assert Q.phase_locking([0.25, 0.25, 0.25]) == pytest.approx(1.0)
    assert Q.phase_locking([0.0, 0.5]) == pytest.approx(0.0, abs=1e-12)
    assert Q.phase_locking([0.1]) is None
    assert Q.lock_ratio(0.05, 0.005, 0.2) == pytest.approx(0.25)  # tiny control: the chance level is the floor
    assert Q.lock_ratio(0.6, 0.3, 0.1) == pytest.approx(2.0) and Q.lock_ratio(0.6, None, 0.1) is None
    rng = np.random.default_rng(0)  # the chance level is exceeded by 1% of random phase sets
    hits = [Q.phase_locking(rng.random(200)) > Q.chance_locking(200) for _ in range(3000)]
    assert 0.003 < np.mean(hits) < 0.02


# ---------------------------------------------------------------- music share


def test_music_share_known_answers():
    p = np.array([[0.5, 0.5, 0.0], [0.2, 0.3, 0.5]])
    assert Q.music_share(p, p) == 0.0
    assert Q.music_share([[1.0, 0.0]], [[0.0, 1.0]]) == pytest.approx(1.0)  # disjoint
    q = np.array([[0.0, 0.5, 0.5], [0.2, 0.3, 0.5]])
    assert Q.music_share(p, q) == pytest.approx(0.25)  # rows 0.5 and 0, averaged
    u = np.full((4, 256), 1 / 256)
    assert Q.music_share(u, u[:, ::-1]) == pytest.approx(0.0)
    with pytest.raises(ValueError, match="probabilities"):
        Q.music_share([[0.6, 0.6]], [[0.5, 0.5]])
    with pytest.raises(ValueError, match=r"\(N, M\)"):
        Q.music_share(p, q[:1])
