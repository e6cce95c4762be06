"""The shared numbers, read from spec/*.json (the only place they are written; TypeScript reads the same files).

FPS, DIM, ROT, PAST, MUSIC, FUTURE, WINDOW, FREEZING_WINDOW: spec/motion.json; FEAT: spec/features.json; GROUND_JOINTS, GROUND_HEIGHT,
GROUND_BAND: spec/motion.json "ground" (joint indices into spec/skeleton.json's order); JITTER_STEP, JITTER_MIN_CHORD:
spec/motion.json "jitter"; ECHO_BINS, ECHO_FLOOR: spec/motion.json "echo"; WARP_SLOWEST, WARP_FASTEST: spec/motion.json "warp"; GENRES, METER, IN_THREE: spec/genres.json; AISTPP_GENRES, AISTPP_TEST_MUSIC, AISTPP_METER: spec/aistpp.json. The joint count is nonstop.skeleton.NUM_JOINTS (spec/skeleton.json's joint_names).
"""

import json
from pathlib import Path

SPEC_DIR = Path(__file__).resolve().parents[2] / "spec"


def read(name: str) -> dict:
    """spec file name (e.g. "motion.json") -> its parsed contents."""
    return json.loads((SPEC_DIR / name).read_text())


_motion, _features, _skeleton = read("motion.json"), read("features.json"), read("skeleton.json")
_genres = read("genres.json")
_aistpp = read("aistpp.json")

FPS: int = int(_motion["fps"])
DIM: int = int(_motion["dim"])
ROT: int = int(_motion["rotation_dims"])
PAST: int = int(_motion["past_frames"])
MUSIC: int = int(_motion["music_frames"])
FUTURE: int = int(_motion["future_frames"])
WINDOW: int = int(_motion["window"])
FREEZING_WINDOW: int = int(_motion["freezing_window"])
FEAT: int = int(_features["dim"])
GROUND_JOINTS: tuple[int, ...] = tuple(_skeleton["joint_names"].index(n) for n in _motion["ground"]["joints"])
GROUND_HEIGHT: float = float(_motion["ground"]["height_m"])
GROUND_BAND: float = float(_motion["ground"]["band_m"])
JITTER_STEP: int = int(_motion["jitter"]["step"])
JITTER_MIN_CHORD: float = float(_motion["jitter"]["min_chord_m"])
ECHO_BINS: int = int(_motion["echo"]["bins_per_beat"])
ECHO_FLOOR: float = float(_motion["echo"]["repeat_floor"])
WARP_SLOWEST: float = float(_motion["warp"]["slowest"])  # a unit plays at song tempo / its own in this range
WARP_FASTEST: float = float(_motion["warp"]["fastest"])
PHASE_CYCLES: tuple[int, ...] = tuple(int(c) for c in _features["beat_phase"]["cycles"])
MUSIC_DIM: int = int(_features["music_dim"])  # the predictor's music input: FEAT features ++ beat phase
BEAT_COLUMN: int = next(l["start"] for l in _features["layout"] if l["name"] == "beat")
GENRES: dict[str, str] = {k: g["name"] for k, g in _genres["genres"].items()}  # one-letter code -> genre
METER: dict[str, int] = {g["name"]: int(g["meter"]) for g in _genres["genres"].values()}  # genre -> beats a bar
IN_THREE: str = _genres["in_three"]  # the genre "all" dances where the song's grid is in 3/4 (the waltz rule)
AISTPP_GENRES: dict[str, str] = dict(_aistpp["genres"])  # AIST++ genre code (gBR) -> genre name (break)
AISTPP_TEST_MUSIC: tuple[str, ...] = tuple(_aistpp["test_music"])  # the official AIST++ test music IDs
AISTPP_METER: int = int(_aistpp["meter"])  # beats a bar of the AIST++ music
if IN_THREE not in METER:
    raise ValueError("spec/genres.json: in_three must name one of its genres")
if sorted(m[1:3] for m in AISTPP_TEST_MUSIC) != sorted(c[1:] for c in AISTPP_GENRES):
    raise ValueError("spec/aistpp.json: test_music must name one music ID for each genre code")
if MUSIC_DIM != FEAT + 2 * len(PHASE_CYCLES):
    raise ValueError("spec/features.json: music_dim must be dim + 2 * len(beat_phase.cycles)")
if int(_features["fps"]) != FPS:
    raise ValueError("spec/features.json: fps must be spec/motion.json's")
if len(_skeleton["joint_names"]) != int(_motion["joints"]) or ROT != 9 * int(_motion["joints"]):
    raise ValueError("spec/motion.json: joints must be spec/skeleton.json's count and rotation_dims 9 x joints")
if DIM != ROT + int(_motion["translation_dims"]):
    raise ValueError("spec/motion.json: dim must be rotation_dims + translation_dims")
