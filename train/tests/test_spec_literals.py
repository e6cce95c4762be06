"""spec/ holds the shared numbers once: train/nonstop reads them from nonstop.spec (and the joint count from
nonstop.skeleton), and TypeScript from the spec JSON. Two checks:

1. The AST of every train/nonstop module (spec.py, which reads them, aside) holds no literal equal to one of spec's
   characteristic numbers where it would be a dimension:
   - the motion and music sizes (dim 219, rotation_dims 216, the trans y/z columns 217/218, music_frames 240, the
     feature dim 35, the music input 43) anywhere: no other number of the code has these values;
   - the frame counts and the joint count that other numbers share (fps 60, past_frames / window 120,
     future_frames 20, freezing_window 60, 24 joints) where they size or index an array: in a subscript, as an
     argument of a shape-taking call (reshape, zeros, ...) or inside a tuple passed to any call (a `size`), as the
     default or keyword value of a parameter named like a spec number (fps=60), assigned to such a name (FPS = 60),
     and as the divisor or factor of a frame count (np.arange(n) / 60, shift_frames / 60).
   A 60 of seconds per minute (bpm = 60 * FPS / period) or a count that happens to be 20 is not a dimension.
2. No `FPS = 60` / `fps = 60` / `fps: 60` in the Python or TypeScript sources outside the spec readers.
"""

import ast
import re
from pathlib import Path

import pytest

from nonstop import spec
from nonstop.skeleton import NUM_JOINTS

ROOT = Path(__file__).resolve().parents[2]
NONSTOP = ROOT / "train" / "nonstop"

# Python modules left out of both checks (none: train.py, once left out, reads spec's numbers like the rest).
KNOWN_PY: set[Path] = set()

ANYWHERE = {spec.DIM, spec.ROT, spec.ROT + 1, spec.ROT + 2, spec.MUSIC, spec.FEAT, spec.MUSIC_DIM}
AS_DIMENSION = {spec.FPS, spec.PAST, spec.WINDOW, spec.FUTURE, spec.FREEZING_WINDOW, NUM_JOINTS}
SHAPE_CALLS = {
    "reshape", "view", "zeros", "ones", "empty", "full", "tile", "repeat", "expand", "randn", "rand",
    "broadcast_to", "new_zeros", "new_ones", "new_empty", "new_full", "Tensor",
}  # fmt: skip
SPEC_NAMES = {"fps", "past", "past_frames", "future", "future_frames", "music", "music_frames", "window", "k", "joints"}
SPEC_NAMES |= {"dim", "rot", "feat", "music_dim", "win"}


def _number(node) -> int | float | None:
    # an int or float literal (not a bool) -> its value; else None
    if isinstance(node, ast.Constant) and type(node.value) in (int, float):
        return node.value
    return None


def _constants(node):
    # every int/float literal inside node
    return [n for n in ast.walk(node) if _number(n) is not None]


def _frame_count(node) -> bool:
    # an expression that counts frames: np.arange(...), range(...), len(...), a name/attribute/key with "frame" in it
    # (through abs(), subscripts and attributes)
    if isinstance(node, ast.Call):
        f = node.func
        name = f.attr if isinstance(f, ast.Attribute) else getattr(f, "id", "")
        if name in ("arange", "range", "len"):
            return True
        return name == "abs" and len(node.args) == 1 and _frame_count(node.args[0])
    if isinstance(node, ast.Subscript):
        key = node.slice
        if isinstance(key, ast.Constant) and isinstance(key.value, str) and "frame" in key.value.lower():
            return True
        return _frame_count(node.value)
    if isinstance(node, ast.Attribute):
        return "frame" in node.attr.lower() or _frame_count(node.value)
    return isinstance(node, ast.Name) and "frame" in node.id.lower()


def spec_literals(source: str) -> list[tuple[int, int | float, str]]:
    """Python source -> [(line, value, where)] of the literals the module docstring describes."""
    found = []

    def flag(node, where):
        found.append((node.lineno, node.value, where))

    for node in ast.walk(ast.parse(source)):
        v = _number(node)
        if v is not None and isinstance(v, int) and v in ANYWHERE:
            flag(node, "a motion or music size")
        if isinstance(node, ast.Subscript):
            for c in _constants(node.slice):
                if c.value in AS_DIMENSION:
                    flag(c, "an index or slice")
        elif isinstance(node, ast.Call):
            f = node.func
            name = f.attr if isinstance(f, ast.Attribute) else getattr(f, "id", "")
            args = list(node.args) + [k.value for k in node.keywords if k.arg in ("size", "shape")]
            for a in args:
                direct = [a] if name in SHAPE_CALLS else []
                inside = list(a.elts) if isinstance(a, (ast.Tuple, ast.List)) else []
                for c in direct + inside:
                    if _number(c) in AS_DIMENSION:
                        flag(c, f"a shape ({name})")
            for k in node.keywords:
                if k.arg and k.arg.lower() in SPEC_NAMES and _number(k.value) in AS_DIMENSION:
                    flag(k.value, f"keyword {k.arg}=")
        elif isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda)):
            a = node.args
            pos = a.posonlyargs + a.args
            pairs = list(zip(pos[len(pos) - len(a.defaults) :], a.defaults)) + list(zip(a.kwonlyargs, a.kw_defaults))
            for arg, d in pairs:
                if d is not None and arg.arg.lower() in SPEC_NAMES and _number(d) in AS_DIMENSION:
                    flag(d, f"default of {arg.arg}")
        elif isinstance(node, (ast.Assign, ast.AnnAssign)):
            targets = node.targets if isinstance(node, ast.Assign) else [node.target]
            names = [t.id for t in targets if isinstance(t, ast.Name)]
            if any(n.lower() in SPEC_NAMES for n in names) and _number(node.value) in AS_DIMENSION:
                flag(node.value, f"assigned to {names[0]}")
        elif isinstance(node, ast.BinOp) and isinstance(node.op, (ast.Div, ast.FloorDiv, ast.Mult)):
            for c, other in ((node.left, node.right), (node.right, node.left)):
                if _number(c) == spec.FPS and _frame_count(other):
                    flag(c, "a frame count over fps")
    return sorted(set(found))


def modules() -> list[Path]:
    return sorted(p for p in NONSTOP.rglob("*.py") if p.name != "spec.py" and p not in KNOWN_PY)


def test_train_nonstop_reads_spec_numbers_from_spec():
    bad = [
        f"{p.relative_to(ROOT)}:{line}: {value} as {where}"
        for p in modules()
        for line, value, where in spec_literals(p.read_text())
    ]
    assert not bad, "spec's numbers written again (import them from nonstop.spec / nonstop.skeleton):\n" + "\n".join(
        bad
    )


@pytest.mark.parametrize(
    "snippet",
    [
        "x = m[:, :216]",
        "x = m[:, 218] - m[0, 218]",
        "y = np.zeros((2, 240, 43))",
        "r = m.reshape(-1, 24, 3, 3)",
        "w = f[60 * i : 60 * (i + 1)]",
        "p = past[-120:]",
        "z = torch.zeros(2, 120, DIM)",
        "a = rng.uniform(0, 1, (24, 3))",
        "g = load(x, fps=60)",
        "def f(x, fps=60): pass",
        "FPS = 60",
        "t = np.arange(n) / 60.0",
        "s = abs(p['shift_frames']) / 60",
        "f = features[:, :35]",
        "k = fut[:, :20]",
    ],
)
def test_the_check_finds_an_injected_literal(snippet):
    assert spec_literals(snippet), snippet


@pytest.mark.parametrize(
    "snippet",
    [
        "bpm = 60.0 * FPS / period",
        "minutes = len(q) * sec / 60",
        "per = 60 * FPS // FREEZING_WINDOW",
        "x = m[:, ROT:DIM].reshape(-1, NUM_JOINTS, 3, 3)",
        "s = music_share(pred, max_pairs=60)",
        "cases = {'one_beat': (60, [30])}",
        "SEG = 20 * FPS",
    ],
)
def test_the_check_leaves_other_numbers(snippet):
    assert not spec_literals(snippet), snippet


FPS_PY = re.compile(r"\b(?:FPS|fps)\s*=\s*60(?:\.0*)?\b")
FPS_TS = re.compile(r"\b(?:FPS|fps)\s*[:=]\s*60\b")


def _grep(paths, pattern) -> list[str]:
    return [
        f"{p.relative_to(ROOT)}:{i}: {line.strip()}"
        for p in paths
        for i, line in enumerate(p.read_text().splitlines(), 1)
        if pattern.search(line)
    ]


def test_no_fps_60_outside_the_spec_readers():
    py = [
        p
        for d in ("train/nonstop", "train/tests", "tools", "bench")
        for p in sorted((ROOT / d).rglob("*.py"))
        if p not in KNOWN_PY and p.name != "spec.py" and p != Path(__file__).resolve()
    ]
    ts = [p for d in ("src", "tests", "bench") for p in sorted((ROOT / d).rglob("*.ts"))]
    bad = _grep(py, FPS_PY) + _grep(ts, FPS_TS)
    assert not bad, "fps written as 60 (read it from spec: nonstop.spec.FPS, src/motion/motion.ts FPS):\n" + "\n".join(
        bad
    )
