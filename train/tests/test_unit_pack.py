"""Units stored compactly: the round trip keeps the frames to within millimetres, at a ninth of the bytes."""

import numpy as np
import pytest

from nonstop.beat.units import Unit
from nonstop.rotations import axis_angle_to_matrix
from nonstop.ship import unit_pack as P
from nonstop.spec import FPS


def unit(rng, n: int, tag: str) -> Unit:
    t = np.arange(n)[:, None, None] / FPS
    aa = 0.3 * np.sin(2 * np.pi * (t * rng.uniform(0.3, 1.0, (1, 24, 3)) + rng.uniform(0, 1, (1, 24, 3))))
    R = axis_angle_to_matrix(aa).reshape(n, -1)
    trans = np.concatenate([0.3 * t[:, 0], 0.9 + 0.05 * np.sin(5 * t[:, 0]), -0.2 * t[:, 0]], 1)
    return Unit(tag, "pop", "seq", 8, 0, (n - 3) / 8, np.concatenate([R, trans], 1).astype(np.float32))


def test_round_trip_within_millimetres_and_nine_times_smaller():
    rng = np.random.default_rng(0)
    units = [unit(rng, n, f"u{n}") for n in (243, 244, 180)]  # odd and even frame counts: the last frame is kept
    blob, rows = P.pack(units)
    for u, r in zip(units, rows, strict=True):
        back = P.unpack(blob, r)
        assert back.shape == u.frames.shape
        assert np.abs(back[[0, -1]] - u.frames[[0, -1]]).max() < 2e-3  # stored frames: float16 rounding alone
        assert np.abs(back[::2] - u.frames[::2]).max() < 2e-3
    e = P.error(units)
    assert e["cm"][1] < 0.5 and e["cm"][2] < 1.5
    assert e["bytes_full"] / e["bytes"] > 8.5
    assert [r["offset"] for r in rows] == [0, rows[0]["stored"], rows[0]["stored"] + rows[1]["stored"]]


def test_quaternion_signs_blend_the_short_way():
    R = axis_angle_to_matrix(np.array([[0, 0, 3.1], [0, 0, -3.1], [0, 0, -3.0]]))  # across the half-turn
    frames = np.zeros((3, 219), np.float32)
    frames[:, :216] = np.tile(R.reshape(3, 9), (1, 24))
    back = P.decode(P.encode(frames, step=2), 3, step=2)
    mid = back[1, :9].reshape(3, 3)
    assert np.allclose(mid, axis_angle_to_matrix(np.array([0, 0, (3.1 + 2 * np.pi - 3.0) / 2])), atol=2e-3)  # not via 0


def test_pack_vector_is_what_pack_vector_writes_and_unpacks_to_its_frames():
    """spec/vectors/pack.json (read by tests/model/unit-pack.test.ts) is ship.pack_vector's, and its bits unpack to
    its frames here too: both languages decode the same bytes to the same frames."""
    import json
    from pathlib import Path

    from nonstop.ship import pack_vector

    path = Path(__file__).resolve().parents[2] / "spec" / "vectors" / "pack.json"
    have, want = json.loads(path.read_text()), pack_vector.make_vector()
    for k in ("step", "frame", "columns", "table", "bits"):
        assert have[k] == want[k], (
            f"spec/vectors/pack.json {k} differs: run cd train && ../.venv/bin/python -m nonstop.ship.pack_vector"
        )
    blob = np.asarray(have["bits"], "<u2").tobytes()
    for r, frames in zip(have["table"], have["frames"], strict=True):
        row = dict(zip(have["columns"], r, strict=True))
        np.testing.assert_allclose(P.unpack(blob, row), np.asarray(frames), atol=1e-6)
    assert {r[have["columns"].index("phase")] for r in have["table"]} == {0, 1}


def test_manifest_packs_are_checked_and_name_the_genre():
    """ship.manifest.parse checks "packs" as src/model/manifest.ts does: a genre without units is named."""
    from nonstop.ship import manifest

    good = {
        "step": 2,
        "frame": P.FRAME,
        "dtype": "float16",
        "columns": manifest.PACK_COLUMNS,
        "genres": {
            "house": {
                "units": "packs/house.bin",
                "seed": "packs/house.seed.bin",
                "bpm": 120,
                "meter": 4,
                "table": [["t", 8, 0, 30.0, 0, 10, 0, 19, 1.0]],
            }
        },
    }
    manifest._packs("m.json", good)
    bad = {**good, "genres": {"house": {**good["genres"]["house"], "table": []}}}
    with pytest.raises(manifest.ManifestError, match=r"packs\.genres\.house\.table.*the genre has none"):
        manifest._packs("m.json", bad)
    with pytest.raises(manifest.ManifestError, match=r"packs\.genres\.house\.units"):
        manifest._packs("m.json", {**good, "genres": {"house": {**good["genres"]["house"], "units": "/abs.bin"}}})
