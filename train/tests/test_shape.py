"""The shape of train/ (issue 27): small folders, imports at the top, no import cycle, short functions, one manifest
writer. Each check parses the real tree with ast; each failure names the file and line to change."""

import ast
from pathlib import Path

TRAIN = Path(__file__).resolve().parents[1]
PACKAGE = TRAIN / "nonstop"
MAX_FILES = 12  # per folder of train/nonstop
MAX_LINES = 120  # per function, from its def line to its last line
MANIFEST_OWNER = PACKAGE / "ship" / "manifest.py"


def python_files(*roots: Path) -> list[Path]:
    return sorted(p for r in roots for p in r.rglob("*.py") if "__pycache__" not in p.parts)


def parse(path: Path) -> ast.Module:
    return ast.parse(path.read_text(), str(path))


def module_name(path: Path) -> str:
    parts = path.relative_to(TRAIN).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def functions(tree: ast.AST):
    return [n for n in ast.walk(tree) if isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef))]


def imports_inside_functions(path: Path, tree: ast.Module) -> list[tuple[int, str]]:
    """(line, source) of each import inside a function without a reason written beside it (a comment on its line)."""
    lines = path.read_text().split("\n")
    found = []
    for fn in functions(tree):
        for node in ast.walk(fn):
            if isinstance(node, (ast.Import, ast.ImportFrom)):
                text = lines[node.lineno - 1]
                if "#" not in text.split("import", 1)[1]:
                    found.append((node.lineno, text.strip()))
    return sorted(set(found))


def imported_modules(tree: ast.Module, known: set[str]) -> set[str]:
    """the nonstop modules this module imports anywhere (module level or inside functions)."""
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out |= {a.name for a in node.names if a.name in known}
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            if node.module in known:
                out.add(node.module)
            out |= {f"{node.module}.{a.name}" for a in node.names if f"{node.module}.{a.name}" in known}
    return out


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """strongly connected components with more than one module (or a module importing itself), Tarjan's algorithm."""
    index, low, stack, on, out, counter = {}, {}, [], set(), [], [0]

    def visit(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in graph[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1 or v in graph[v]:
                out.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def test_folders_hold_at_most_twelve_files():
    folders = [PACKAGE, *[p for p in PACKAGE.rglob("*") if p.is_dir() and p.name != "__pycache__"]]
    crowded = {}
    for folder in folders:
        files = [p for p in folder.iterdir() if p.is_file() and p.suffix != ".pyc"]
        if len(files) > MAX_FILES:
            crowded[str(folder.relative_to(TRAIN))] = len(files)
    assert not crowded, f"folders of train/nonstop with more than {MAX_FILES} files: {crowded}"


def test_no_import_inside_a_function_without_a_reason():
    found = []
    for path in python_files(PACKAGE, TRAIN / "research"):
        for line, text in imports_inside_functions(path, parse(path)):
            found.append(f"{path.relative_to(TRAIN)}:{line}: {text}")
    assert not found, "imports inside functions with no reason beside them:\n" + "\n".join(found)


def test_no_import_cycle():
    paths = python_files(PACKAGE)
    names = {module_name(p): p for p in paths}
    graph = {n: imported_modules(parse(p), set(names)) - {n.rsplit(".", 1)[0]} for n, p in names.items()}
    found = cycles(graph)
    assert not found, f"import cycles in train/nonstop: {found}"


def test_the_cycle_check_finds_a_cycle():
    assert cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]
    assert cycles({"a": {"b"}, "b": set()}) == []


def test_no_function_longer_than_120_lines():
    long = []
    for path in python_files(TRAIN / "nonstop", TRAIN / "research", TRAIN / "tests"):
        for fn in functions(parse(path)):
            n = fn.end_lineno - fn.lineno + 1
            if n > MAX_LINES:
                long.append(f"{path.relative_to(TRAIN)}:{fn.lineno} {fn.name}: {n} lines")
    assert not long, f"functions longer than {MAX_LINES} lines:\n" + "\n".join(long)


def test_manifest_json_is_named_by_one_module():
    """manifest.json is built, written and read by ship/manifest.py alone: no other module names the file in code."""
    others = []
    for path in python_files(PACKAGE):
        if path == MANIFEST_OWNER:
            continue
        tree = parse(path)
        docstrings = {
            id(n.body[0].value)
            for n in ast.walk(tree)
            if isinstance(n, (ast.Module, ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef))
            and n.body
            and isinstance(n.body[0], ast.Expr)
            and isinstance(n.body[0].value, ast.Constant)
        }
        for node in ast.walk(tree):
            if isinstance(node, ast.Constant) and isinstance(node.value, str) and id(node) not in docstrings:
                if node.value == "manifest.json":  # a path to the file, not a message that names it
                    others.append(f"{path.relative_to(TRAIN)}:{node.lineno}")
    assert MANIFEST_OWNER.exists(), "train/nonstop/ship/manifest.py (the manifest's one owner) is missing"
    assert not others, f"manifest.json named outside ship/manifest.py: {others}"
