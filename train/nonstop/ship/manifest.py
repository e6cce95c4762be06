"""manifest.json's one owner: what builds it, writes it and reads it (models/, models/fact/, spec/vectors/*/).

The Python twin of src/model/manifest.ts: read() checks a manifest as parseManifest does, strictly (a missing or bad
key is a ManifestError naming the file and the field; the keys manifest.ts reads as optional stay optional here, with
its defaults: app_variant(), beat_files()), and returns the parsed dict itself, so a caller reads its keys as written.

    man = read(models)                     # models dir (or the manifest.json itself) -> dict, checked
    write(models, man)                     # json, indent 1, one trailing newline
    write(models, man, newline=False)      # the first write of ship.export and ship.vectors (no trailing newline)

Builders: model_entries (the entries that describe the graphs), models_manifest (ship.export's whole manifest) and
beat_time_entry (the "beat_time" entry of the beat-time dance, beat.export and ship.vectors --beat).
"""

import json
import math
from pathlib import Path

from nonstop.spec import DIM, FEAT, FPS, FUTURE, MUSIC, MUSIC_DIM, PAST, PHASE_CYCLES
from nonstop.train.checkpoint import VARIANTS, uses_rb, uses_tb

FILE = "manifest.json"
OPSET = 18  # the ONNX opset of every exported graph (manifest "opset")
TABLE_COLUMNS = ["tag", "genre", "beats", "bar", "period", "offset", "frames"]  # beat_time.table's rows
# what the Python readers need beyond manifest.ts: the version, the motion's normalisation and the bank's latents
NEED = ("version", "dims", "bank", "genres", "variants", "feature_norm", "motion_norm", "freezing")
# the one-letter keys earlier exporters wrote at the top level -> where each lives now (manifest.ts OLD_KEYS)
OLD_KEYS = {
    "K": '"dims.future"',
    "l": '"bank.window"',
    "n": '"bank.latents"',
    "N": '"bank.codes"',
    "Z": '"bank.latent_width"',
    "P": '"dims.prior_tokens"',
    "D": '"dims.prior_d"',
}
# a "beat_time" that holds only the beat-time dance's banks: models/ between `nonstop.beat.chooser --banks` and
# `--export` (tools/train-beat.sh), before the chooser is exported beside them
BANKS_ONLY = {"rb", "tb", "banks", "banks_data_hash"}


class ManifestError(ValueError):
    """A manifest that does not parse: the file and the bad field (manifest.ts ManifestError)."""

    def __init__(self, source, problem: str):
        super().__init__(f"{source}: {problem}")


def path_of(where) -> Path:
    """a models folder or a manifest.json -> the manifest file's path."""
    p = Path(where)
    return p if p.suffix == ".json" else p / FILE


def write(where, man: dict, newline: bool = True) -> Path:
    """manifest dict -> <where>/manifest.json as json.dumps(indent=1), with one trailing newline unless `newline` is
    False (ship.export's and ship.vectors' first write; store rewrites it with the newline); -> its path."""
    path = path_of(where)
    path.write_text(json.dumps(man, indent=1) + ("\n" if newline else ""))
    return path


def read(where) -> dict:
    """a models folder or its manifest.json -> the manifest dict, checked as parse() does."""
    path = path_of(where)
    try:
        m = json.loads(path.read_text())
    except Exception as e:
        raise ManifestError(path, f"corrupt or unreadable manifest ({e})") from e
    return parse(m, path)


def parse(m, source="models/manifest.json") -> dict:
    """a parsed manifest.json -> itself, or a ManifestError naming `source` and the first bad field (manifest.ts
    parseManifest's checks, and the keys the Python readers need: NEED, bank.latents)."""
    if not isinstance(m, dict):
        raise ManifestError(source, '"(root)" must be an object')
    old = [k for k in OLD_KEYS if k in m]
    if old:
        now = ", ".join(f'"{k}" (now {OLD_KEYS[k]})' for k in old)
        raise ManifestError(source, f"one-letter keys of an older exporter: {now}; export the models again")
    lacks = [k for k in NEED if k not in m]
    if lacks:
        raise ManifestError(source, f"manifest lacks {lacks}")
    for block, keys in (
        ("dims", ("motion", "music", "past", "music_frames", "future", "prior_tokens", "prior_d")),
        ("bank", ("window", "latents", "codes", "latent_width")),
    ):
        lacks = [f"{block}.{k}" for k in keys if not isinstance(m[block], dict) or k not in m[block]]
        if lacks:
            raise ManifestError(source, f"manifest lacks {lacks}")
    fps = _dims(source, m)
    for k in ("rb", "tb"):
        _file(source, k, m.get(k))
    if app_variant(m) not in VARIANTS:
        raise ManifestError(source, f'"app_variant" must be one of {", ".join(VARIANTS)}, got {m["app_variant"]}')
    _variants(source, m)
    _genres(source, m)
    _freezing(source, m, fps)
    if m.get("beat_time") is not None:
        _beat_time(source, m["beat_time"])
    if m.get("anchors") is not None:
        _anchors(source, m["anchors"])
    if m.get("packs") is not None:
        _packs(source, m["packs"])
    return m


def app_variant(m: dict) -> str:
    """manifest -> the variant the app's Nonstop mode and the CLI run (absent: "full", as manifest.ts reads it)."""
    return m.get("app_variant", "full")


def beat_files(m: dict) -> tuple[str, str, dict]:
    """manifest -> (rb, tb, {genre: bank file}) of the beat-time dance: its own where "beat_time" names them, else
    the top-level ones (manifest.ts beatTime)."""
    bt = m.get("beat_time") or {}
    banks = {g: e["banks"] for g, e in m["genres"].items()}
    return bt.get("rb", m["rb"]), bt.get("tb", m["tb"]), {**banks, **bt.get("banks", {})}


def model_entries(c) -> dict:
    """model config (model.Config) -> the manifest entries that describe the graphs (the shipped models' and the
    test vector's): dims (the graphs' sizes, the prior [B, prior_tokens, prior_d] among them), the beat-phase cycles,
    fps, the bank's shape, opset, the noise input, the graph files and the variants."""
    return {
        "dims": {
            "motion": DIM,
            "music": FEAT,
            "music_input": MUSIC_DIM,
            "past": PAST,
            "music_frames": MUSIC,
            "future": FUTURE,
            "prior_tokens": c.prior,
            "prior_d": c.d,
        },
        # the cycles of the beat-phase channels after the features (spec/features.json)
        "beat_phase": list(PHASE_CYCLES),
        "fps": FPS,
        # RefineBank's window, the latents it encodes a window into, and the banks' [codes, latent_width] matrices
        "bank": {"window": PAST, "latents": c.n, "codes": c.bank, "latent_width": c.z},
        "opset": OPSET,
        "noise": c.noise,  # size of the predictors' per-step random input (spec/README.md "Takes"); 0: none
        "rb": "rb.onnx",
        "tb": "tb.onnx",
        "variants": {v: {"predictor": f"predictor_{v}.onnx", "rb": uses_rb(v), "tb": uses_tb(v)} for v in VARIANTS},
    }


def models_manifest(version: str, app: str, created: str, c, genres: dict, stats: dict, **rest) -> dict:
    """what ship.export writes: version, the app variant, when, model_entries(c), the genres' files, the feature
    and motion normalisation (`stats`: feat_mean, feat_std, motion_mean, motion_std arrays), then `rest` in order
    (freezing, data_hash, training, config)."""
    return {
        "version": version,
        "app_variant": app,  # what the page's Nonstop mode and the CLI run
        "created": created,
        **model_entries(c),
        "genres": genres,
        "feature_norm": {"mean": stats["feat_mean"].tolist(), "std": stats["feat_std"].tolist()},
        "motion_norm": {"mean": stats["motion_mean"].tolist(), "std": stats["motion_std"].tolist()},
        **rest,
    }


def beat_time_entry(
    rows: list, units_dtype: dict, temperature: float, echo: float, genre_bpm: dict, meter: dict, **extra
) -> dict:
    """the beat-time dance's files and units -> the manifest's "beat_time" entry: chooser.onnx, units.bin as
    `units_dtype` stores it, the table (one TABLE_COLUMNS row per unit), the draw temperature, the bar echo's weight,
    each genre's tempo and meter; `extra` (e.g. the run's "weights") goes between the echo and the tempi."""
    return {
        "chooser": "chooser.onnx",
        "units": "units.bin",
        "units_dtype": units_dtype,
        "table": rows,
        "table_columns": list(TABLE_COLUMNS),
        "count": len(rows),
        "temperature": temperature,
        "echo": echo,
        **extra,
        "genre_bpm": genre_bpm,
        "meter": meter,
    }


# ---------------------------------------------------------------------------------------------------------------
# the checks of parse(), field by field as manifest.ts makes them


def _int(source, field: str, v) -> int:
    if isinstance(v, bool) or not isinstance(v, int) or v <= 0:
        raise ManifestError(source, f'"{field}" must be a positive integer, got {json.dumps(v)}')
    return v


def _count(source, field: str, v) -> int:
    if v is None:
        return 0
    if isinstance(v, bool) or not isinstance(v, int) or v < 0:
        raise ManifestError(
            source, f'"{field}" must be a non-negative integer (0 or absent: none), got {json.dumps(v)}'
        )
    return v


def _num(source, field: str, v) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise ManifestError(source, f'"{field}" must be a finite number, got {json.dumps(v)}')
    return v


def _file(source, field: str, v) -> str:
    if not isinstance(v, str) or v == "" or v.startswith("/") or ".." in v or "\\" in v:
        raise ManifestError(source, f'"{field}" must be a relative file name inside models/, got {json.dumps(v)}')
    return v


def _obj(source, field: str, v) -> dict:
    if not isinstance(v, dict):
        raise ManifestError(source, f'"{field}" must be an object')
    return v


def _dims(source, m: dict) -> int:
    dims, bank = _obj(source, "dims", m["dims"]), _obj(source, "bank", m["bank"])
    fps = _int(source, "fps", m.get("fps"))
    dim, feat = _int(source, "dims.motion", dims["motion"]), _int(source, "dims.music", dims["music"])
    past, music = _int(source, "dims.past", dims["past"]), _int(source, "dims.music_frames", dims["music_frames"])
    future = _int(source, "dims.future", dims["future"])
    for k in ("prior_tokens", "prior_d"):
        _int(source, f"dims.{k}", dims[k])
    window = _int(source, "bank.window", bank["window"])
    for k in ("latents", "codes", "latent_width"):
        _int(source, f"bank.{k}", bank[k])
    _count(source, "noise", m.get("noise"))
    cycles = m.get("beat_phase") or []
    if not isinstance(cycles, list) or not all(
        isinstance(c, int) and not isinstance(c, bool) and c > 0 for c in cycles
    ):
        raise ManifestError(source, f'"beat_phase" must be a list of positive integers (beats per cycle), got {cycles}')
    music_in = feat if dims.get("music_input") is None else _int(source, "dims.music_input", dims["music_input"])
    if music_in != feat + 2 * len(cycles):
        raise ManifestError(
            source,
            f'"dims.music_input" must be "dims.music" + 2 x the {len(cycles)} beat-phase cycles = '
            f"{feat + 2 * len(cycles)}, got {music_in}",
        )
    if dim != DIM:
        raise ManifestError(source, f'"dims.motion" must be {DIM} (spec/motion.json), got {dim}')
    if window != past or future >= window:
        raise ManifestError(
            source,
            f"window sizes do not fit the generation step: dims.past {past}, bank.window {window}, dims.future {future}",
        )
    if music != 2 * past:
        raise ManifestError(
            source, f'"dims.music_frames" must be twice "dims.past" (frames [t-{past}, t+{past})), got {music}'
        )
    mean = _obj(source, "feature_norm", m["feature_norm"]).get("mean")
    if not isinstance(mean, list) or len(mean) != music_in:
        raise ManifestError(source, f'"feature_norm.mean" must be {music_in} numbers')
    for i, x in enumerate(mean):
        _num(source, f"feature_norm.mean[{i}]", x)
    return fps


def _variants(source, m: dict) -> None:
    raw, app = _obj(source, "variants", m["variants"]), app_variant(m)
    beat = m.get("beat_time") is not None
    for v in VARIANTS:
        if v not in raw and beat and v == app:
            continue  # the app variant danced in beat time never runs a frame-time predictor
        if v not in raw:
            raise ManifestError(
                source,
                f'"variants.{v}" is missing: every variant needs its predictor, except the app variant '
                f'("app_variant": {app}) where "beat_time" is present',
            )
        e = _obj(source, f"variants.{v}", raw[v])
        _file(source, f"variants.{v}.predictor", e.get("predictor"))
        for mod, want in (("rb", uses_rb(v)), ("tb", uses_tb(v))):
            if mod in e and e[mod] != want:
                raise ManifestError(source, f'"variants.{v}.{mod}" is {e[mod]}, but spec/README.md says {want}')


def _genres(source, m: dict) -> None:
    for g, e in _obj(source, "genres", m["genres"]).items():
        e = _obj(source, f"genres.{g}", e)
        _file(source, f"genres.{g}.banks", e.get("banks"))
        _file(source, f"genres.{g}.seed", e.get("seed"))
    if "all" not in m["genres"]:
        raise ManifestError(source, 'genres must include "all" (the all-genre bank pair)')


def _freezing(source, m: dict, fps: int) -> None:
    fz = _obj(source, "freezing", m["freezing"])
    _num(source, "freezing.pose_threshold", fz.get("pose_threshold"))
    _num(source, "freezing.trans_threshold", fz.get("trans_threshold"))
    if fz.get("ground_truth_rate") is not None:
        _num(source, "freezing.ground_truth_rate", fz["ground_truth_rate"])
    if "window" in fz and fz["window"] != fps:
        raise ManifestError(source, f'"freezing.window" must be {fps} frames (spec), got {fz["window"]}')


def _beat_time(source, v) -> None:
    b = _obj(source, "beat_time", v)
    for k in ("rb", "tb"):
        if k in b:
            _file(source, f"beat_time.{k}", b[k])
    for g, f in _obj(source, "beat_time.banks", b.get("banks", {})).items():
        _file(source, f"beat_time.banks.{g}", f)
    if set(b) <= BANKS_ONLY:
        return  # the beat-time dance's banks alone, before its chooser is exported
    _file(source, "beat_time.chooser", b.get("chooser"))
    _file(source, "beat_time.units", b.get("units"))
    if b.get("units_dtype") is not None:
        d = _obj(source, "beat_time.units_dtype", b["units_dtype"])
        for k in ("rotations", "translation"):
            if d.get(k) not in ("float16", "float32"):
                raise ManifestError(
                    source, f'"beat_time.units_dtype.{k}" must be "float16" or "float32", got {d.get(k)}'
                )
    rows = b.get("table")
    if not isinstance(rows, list) or not rows:
        raise ManifestError(source, '"beat_time.table" must be a non-empty list of units')
    for i, r in enumerate(rows):
        if not isinstance(r, list) or len(r) != len(TABLE_COLUMNS):
            raise ManifestError(source, f'"beat_time.table[{i}]" must be [{", ".join(TABLE_COLUMNS)}]')
        if not isinstance(r[0], str) or not isinstance(r[1], str):
            raise ManifestError(source, f'"beat_time.table[{i}]": tag and genre must be strings')
        _int(source, f"beat_time.table[{i}].beats", r[2])
        _count(source, f"beat_time.table[{i}].bar", r[3])
        _num(source, f"beat_time.table[{i}].period", r[4])
        _count(source, f"beat_time.table[{i}].offset", r[5])
        _int(source, f"beat_time.table[{i}].frames", r[6])
    _num(source, "beat_time.temperature", b.get("temperature"))
    _num(source, "beat_time.echo", b.get("echo"))
    for field in ("genre_bpm", "meter"):
        for k, x in _obj(source, f"beat_time.{field}", b.get(field)).items():
            _num(source, f"beat_time.{field}.{k}", x)


PACK_COLUMNS = ["tag", "beats", "bar", "period", "offset", "stored", "phase", "frames", "energy"]  # ship.aist_units


def _packs(source, v) -> None:
    p = _obj(source, "packs", v)
    _int(source, "packs.step", p.get("step"))
    _int(source, "packs.frame", p.get("frame"))
    if p.get("dtype") != "float16":
        raise ManifestError(source, f'"packs.dtype" must be "float16", got {json.dumps(p.get("dtype"))}')
    if p.get("columns") != PACK_COLUMNS:
        raise ManifestError(source, f'"packs.columns" must be {PACK_COLUMNS}')
    for g, e in _obj(source, "packs.genres", p.get("genres")).items():
        e = _obj(source, f"packs.genres.{g}", e)
        for k in ("units", "seed"):
            _file(source, f"packs.genres.{g}.{k}", e.get(k))
        _num(source, f"packs.genres.{g}.bpm", e.get("bpm"))
        _int(source, f"packs.genres.{g}.meter", e.get("meter"))
        rows = e.get("table")
        if not isinstance(rows, list) or not rows:
            raise ManifestError(
                source, f'"packs.genres.{g}.table" must be a non-empty list of units: the genre has none'
            )
        for i, r in enumerate(rows):
            if not isinstance(r, list) or len(r) != len(PACK_COLUMNS) or not isinstance(r[0], str):
                raise ManifestError(source, f'"packs.genres.{g}.table[{i}]" must be [{", ".join(PACK_COLUMNS)}]')


def _anchors(source, v) -> None:
    a = _obj(source, "anchors", v)
    if a.get("dtype") != "float32":
        raise ManifestError(source, f'"anchors.dtype" must be "float32", got {json.dumps(a.get("dtype"))}')
    if not isinstance(a.get("graphs"), list) or not a["graphs"]:
        raise ManifestError(source, '"anchors.graphs" must be a non-empty list of graph files')
    if not isinstance(a.get("tensors"), list) or not a["tensors"]:
        raise ManifestError(source, '"anchors.tensors" must be a non-empty list of {name, shape, offset}')
    size = 0
    for i, t in enumerate(a["tensors"]):
        e = _obj(source, f"anchors.tensors[{i}]", t)
        if not isinstance(e.get("name"), str) or not isinstance(e.get("shape"), list):
            raise ManifestError(source, f'"anchors.tensors[{i}]" must have a name and a shape')
        offset = _count(source, f"anchors.tensors[{i}].offset", e.get("offset"))
        if offset != size:
            raise ManifestError(
                source, f'"anchors.tensors[{i}].offset" must be {size} (the tensors follow one another), got {offset}'
            )
        n = 4
        for k, d in enumerate(e["shape"]):
            n *= _int(source, f"anchors.tensors[{i}].shape[{k}]", d)
        size += n
    _file(source, "anchors.file", a.get("file"))
    for i, g in enumerate(a["graphs"]):
        _file(source, f"anchors.graphs[{i}]", g)
