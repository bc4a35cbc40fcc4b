"""The one way a learnt model is stored: plain arrays in `.npz`, metadata in `.json`.

A model file is data a user may hand us, so loading one never runs code: the arrays
are read with `allow_pickle=False` and the metadata is JSON. `NAME.npz` holds the
fitted numbers, `NAME.json` beside it says what they are:

    {"kind": "posture", "format": 5, "classes": [...], "params": {...}, "requires": {...},
     "meta": {...training data summary...}, "fitted": {...fitted scalars...},
     "arrays": ["svm.support_vectors", ...],
     "written_by": "gesturearm 0.1.0"}

A model path may name either file or their common stem. A file of another kind or
format version, a missing half, or a corrupt file is a `ModelFileError` that names the
file and says how to make a new one.
"""

from __future__ import annotations

import json
import os
import zipfile
from pathlib import Path
from typing import Any

import numpy as np

from perception.errors import PerceptionError

SUFFIXES = (".npz", ".json")
RETRAIN = {
    "posture": "gesturearm train posture --data DIR --out FILE",
    "gestures": "gesturearm train gestures --data DIR --out FILE",
}
DEFAULT_RETRAIN = "gesturearm models --retrain"


class ModelFileError(PerceptionError):
    """A model file that cannot be used; the message names the file and the remedy."""


def stem(path: str | os.PathLike) -> Path:
    """`model.npz`, `model.json` or `model` -> `model` (the two files' common stem)."""
    p = Path(path)
    return p.with_suffix("") if p.suffix in SUFFIXES else p


def files(path: str | os.PathLike) -> tuple[Path, Path]:
    """The (.npz, .json) pair a model path names."""
    s = stem(path)
    return s.with_name(s.name + ".npz"), s.with_name(s.name + ".json")


def exists(path: str | os.PathLike) -> bool:
    """Whether both files of the model at `path` are there."""
    return all(f.is_file() for f in files(path))


def remedy(kind: str) -> str:
    """How to make a new model of `kind` (the end of every error message here)."""
    return f"make a new one with `{RETRAIN.get(kind, DEFAULT_RETRAIN)}`"


def save(path: str | os.PathLike, kind: str, format_version: int, arrays: dict[str, np.ndarray],
         meta: dict[str, Any] | None = None, params: dict[str, Any] | None = None,
         classes: list[str] | None = None, requires: dict[str, int] | None = None,
         fitted: dict[str, Any] | None = None) -> Path:
    """Write the model `kind` (of `format_version`) at `path`; returns the .npz path.

    Both files are written aside and then renamed, the metadata last: a reader never
    sees half a model. `arrays` must be numeric or fixed-width string arrays (nothing
    that needs pickle); `meta`, `params`, `classes` and `fitted` (fitted scalars, such
    as thresholds) must be JSON.
    """
    npz, js = files(path)
    npz.parent.mkdir(parents=True, exist_ok=True)
    arrs = {k: np.asarray(v) for k, v in arrays.items()}
    for k, v in arrs.items():
        if v.dtype == object:
            raise ModelFileError(f"array {k!r} of the {kind} model holds Python objects; "
                                 "store numbers or strings")
    header = {"kind": kind, "format": int(format_version), "classes": classes, "requires": requires or {},
              "params": params or {}, "meta": meta or {}, "fitted": fitted or {}, "arrays": sorted(arrs),
              "written_by": _version()}
    text = json.dumps(header, indent=1, sort_keys=True, default=_jsonable)
    tmp = npz.with_name(f".{npz.name}.{os.getpid()}.tmp")
    with open(tmp, "wb") as f:
        np.savez_compressed(f, **arrs)
    os.replace(tmp, npz)
    tmp = js.with_name(f".{js.name}.{os.getpid()}.tmp")
    tmp.write_text(text)
    os.replace(tmp, js)
    return npz


def load(path: str | os.PathLike, kind: str, format_version: int,
         ) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
    """(arrays, header) of the model `kind` at `path`, of exactly `format_version`."""
    npz, js = files(path)
    given = Path(path)
    if given.is_file() and given.suffix not in SUFFIXES:
        raise ModelFileError(f"{given} is not a gesturearm model file: models are NAME.npz + NAME.json "
                             f"(pickled models such as .joblib files are not read, since loading one can "
                             f"run any code it holds); {remedy(kind)}")
    for f in (js, npz):
        if not f.is_file():
            raise ModelFileError(f"no {kind} model at {stem(path)}: {f} is missing; {remedy(kind)}")
    try:
        header = json.loads(js.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ModelFileError(f"{js} is not a readable model description ({exc}); {remedy(kind)}"
                             ) from exc
    if not isinstance(header, dict) or header.get("kind") != kind:
        got = header.get("kind") if isinstance(header, dict) else type(header).__name__
        raise ModelFileError(f"{js} holds a {got!r} model, not a {kind} model")
    if header.get("format") != format_version:
        raise ModelFileError(f"{js} is a {kind} model of format {header.get('format')}; this "
                             f"build reads format {format_version}: {remedy(kind)}")
    try:
        with np.load(npz, allow_pickle=False) as z:
            arrays = {k: z[k] for k in z.files}
    except (OSError, ValueError, zipfile.BadZipFile, EOFError) as exc:
        raise ModelFileError(f"{npz} is not a readable model ({exc}); {remedy(kind)}") from exc
    missing = sorted(set(header.get("arrays", [])) - set(arrays))
    if missing:
        raise ModelFileError(f"{npz} lacks the arrays {missing} its description lists; {remedy(kind)}")
    return arrays, header


def _version() -> str:
    try:
        from importlib.metadata import version

        return f"gesturearm {version('gesturearm')}"
    except Exception:  # noqa: BLE001 - not installed (a source tree): still a valid file
        return "gesturearm (source tree)"


def _jsonable(o: Any) -> Any:
    """Numpy scalars and arrays, tuples and paths as JSON."""
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, Path):
        return str(o)
    raise TypeError(f"{type(o).__name__} is not JSON")
