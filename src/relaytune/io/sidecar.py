"""The JSON sidecar of an experiment file: its name, its fingerprint of the data, reading it back.

Naming. The sidecar of ``run.csv`` is ``run.csv.json`` and that of ``exp.parquet`` is
``exp.parquet.json``: the data file's whole name plus ``.json``, so two data files never
share a sidecar (``run.csv`` and ``run.parquet`` side by side, or ``old.txt`` beside
``old.csv``) and a sidecar never overwrites an unrelated ``old.json``.
:func:`sidecar_path` is the one place that says so.

Fingerprint. A sidecar written by relaytune records the size and SHA-256 of its data
file (``data_file``). A reader ignores, with a :class:`~relaytune.exceptions.DataWarning`,
a sidecar whose fingerprint does not match the data beside it (the data were edited,
or replaced by a run whose sidecar could not be written), so the relay settings of one
run are never applied to another.

Old name. Files written before this scheme have ``run.json``. It is read when
``run.csv.json`` is absent, with a DataWarning asking to rename it, and only if it fits:
its ``columns`` are those of the data file and no other data file (``run.parquet``,
``run.txt``) shares the name, which would make it ambiguous. Otherwise it is ignored,
with a DataWarning saying why.
"""

from __future__ import annotations

import hashlib
import json
import os
import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import Any, NamedTuple

from relaytune.exceptions import DataWarning, InvalidDataError, InvalidParameterError

__all__ = [
    "DATA_SUFFIXES", "ExperimentFiles", "fingerprint", "legacy_sidecar_path", "read_sidecar",
    "sidecar_path",
]



class ExperimentFiles(NamedTuple):
    """The two files of one written experiment: the data and its JSON sidecar."""

    data: Path
    sidecar: Path


#: suffixes of experiment data files (lower case)
DATA_SUFFIXES = (".csv", ".txt", ".parquet", ".pq")
#: a sidecar larger than this is not metadata (bytes)
MAX_SIDECAR_BYTES = 16 * 1024 * 1024


def sidecar_path(path: str | os.PathLike[str]) -> Path:
    """The JSON sidecar of a data file: its whole name plus ``.json``.

    Examples
    --------
    >>> sidecar_path("run.csv").name, sidecar_path("exp.parquet").name
    ('run.csv.json', 'exp.parquet.json')
    """
    p = Path(path)
    if not p.name:
        raise InvalidParameterError(f"`out` must name a file; got {str(path)!r}.")
    return p.with_name(p.name + ".json")


def legacy_sidecar_path(path: str | os.PathLike[str]) -> Path:
    """The sidecar name of earlier versions: ``run.csv -> run.json``.

    Examples
    --------
    >>> legacy_sidecar_path("run.csv").name
    'run.json'
    """
    return Path(path).with_suffix(".json")


def fingerprint(name: str, data: bytes | None = None, path: Path | None = None) -> dict[str, Any]:
    """Name, size and SHA-256 of a data file's content (given as bytes or read from `path`).

    Examples
    --------
    >>> fingerprint("run.csv", b"t,y\\n")["bytes"]
    4
    """
    h = hashlib.sha256()
    size = 0
    if data is not None:
        h.update(data)
        size = len(data)
    elif path is not None:
        with open(path, "rb") as fh:
            for block in iter(lambda: fh.read(1 << 20), b""):
                h.update(block)
                size += len(block)
    return {"name": name, "bytes": size, "sha256": h.hexdigest()}


def _load(side: Path) -> dict[str, Any]:
    size = side.stat().st_size
    if size > MAX_SIDECAR_BYTES:
        raise InvalidDataError(
            f"the sidecar {side.name!r} is {size} bytes, more than metadata can be "
            f"({MAX_SIDECAR_BYTES} bytes); delete or move it."
        )
    try:
        meta = json.loads(side.read_bytes().decode("utf-8"))
    except UnicodeDecodeError:
        raise InvalidDataError(f"the sidecar {side.name!r} is not UTF-8 text; fix or delete it.") from None
    except json.JSONDecodeError as err:
        raise InvalidDataError(
            f"the sidecar {side.name!r} is not valid JSON ({err.msg} at line {err.lineno}, "
            f"column {err.colno}); fix or delete it."
        ) from None
    except RecursionError:
        raise InvalidDataError(
            f"the sidecar {side.name!r} is nested too deeply to be metadata; fix or delete it."
        ) from None
    if not isinstance(meta, dict):
        raise InvalidDataError(
            f"the sidecar {side.name!r} must hold a JSON object; got {type(meta).__name__}."
        )
    return meta


def _matches(recorded: Any, data_path: Path, data: bytes | None) -> bool | None:
    """Whether a recorded fingerprint fits the data file (None: no usable fingerprint)."""
    if not isinstance(recorded, dict):
        return None
    size, digest = recorded.get("bytes"), recorded.get("sha256")
    if not isinstance(size, int) or not isinstance(digest, str):
        return None
    actual = len(data) if data is not None else data_path.stat().st_size
    if actual != size:
        return False
    return fingerprint(data_path.name, data, None if data is not None else data_path)["sha256"] == digest


def read_sidecar(data_path: Path, columns: Sequence[str], *, data: bytes | None = None,
                 ) -> tuple[dict[str, Any], dict[str, Any]]:
    """The sidecar of `data_path` that belongs to it: (metadata, how it was found).

    Parameters
    ----------
    data_path : Path
        The data file.
    columns : sequence of str
        The data file's column names (to check a sidecar under the old name).
    data : bytes, optional
        The data file's content, when the caller has read it already (saves a read).

    Returns
    -------
    metadata, info
        `metadata` is the sidecar's object without its ``data_file`` fingerprint (empty
        when there is no fitting sidecar); `info` says which file was used and why one
        was ignored.
    """
    side = sidecar_path(data_path)
    if side.is_file():
        meta = _load(side)
        fits = _matches(meta.get("data_file"), data_path, data)
        if fits is False:
            warnings.warn(
                f"{data_path.name}: the sidecar {side.name!r} was written for other data (its "
                "recorded size and SHA-256 differ from the file's): it is ignored, so no relay "
                "settings or operating point come from it. If the data were edited on purpose, "
                "delete the sidecar's \"data_file\" entry to use it anyway.",
                DataWarning, stacklevel=3,
            )
            return {}, {"sidecar": None, "sidecar_ignored": side.name}
        meta.pop("data_file", None)
        return meta, {"sidecar": side.name}
    old = legacy_sidecar_path(data_path)
    if old == data_path or not old.is_file():
        return {}, {"sidecar": None}
    why = _legacy_conflict(data_path)
    if why is not None:
        warnings.warn(
            f"{data_path.name}: the sidecar {old.name!r} (the old naming) is ignored because "
            f"{why}. If it belongs to this file, rename it {side.name!r}.",
            DataWarning, stacklevel=3,
        )
        return {}, {"sidecar": None, "sidecar_ignored": old.name}
    # the old name is any X.json beside X.csv (a tune --json > X.json, say): only a file that
    # reads as a relaytune sidecar is one
    why_not: str | None
    try:
        meta = _load(old)
    except InvalidDataError as err:
        meta, why_not = {}, str(err).rstrip(".")
    else:
        why_not = None if isinstance(meta, dict) and set(meta) & _SIDECAR_KEYS else (
            "it has no columns, relay, settings or relaytune_version entry")
    if why_not is not None:
        warnings.warn(
            f"{data_path.name}: {old.name!r} beside it is not its sidecar ({why_not}): it is "
            "ignored, so no relay settings or operating point come from it.",
            DataWarning, stacklevel=3,
        )
        return {}, {"sidecar": None, "sidecar_ignored": old.name}
    listed = meta.get("columns")
    if listed is not None and (not isinstance(listed, list) or list(listed) != list(columns)):
        warnings.warn(
            f"{data_path.name}: the sidecar {old.name!r} (the old naming) lists the columns "
            f"{listed!r} but the file has {list(columns)!r}: it belongs to another file and is "
            f"ignored. Rename the right sidecar {side.name!r}.",
            DataWarning, stacklevel=3,
        )
        return {}, {"sidecar": None, "sidecar_ignored": old.name}
    warnings.warn(
        f"{data_path.name}: read the sidecar under its old name {old.name!r}; rename it "
        f"{side.name!r} (the name relaytune writes), so that no other file's sidecar can take "
        "its place.",
        DataWarning, stacklevel=3,
    )
    meta.pop("data_file", None)
    return meta, {"sidecar": old.name, "sidecar_legacy": True}


#: entries every sidecar relaytune writes has at least one of (old and new naming alike)
_SIDECAR_KEYS = frozenset({"columns", "relay", "settings", "relaytune_version"})


def _legacy_conflict(data_path: Path) -> str | None:
    others = sorted(
        q.name for q in data_path.parent.glob(f"{_glob_escape(data_path.stem)}.*")
        if q != data_path and q.suffix.lower() in DATA_SUFFIXES and q.is_file()
    )
    if others:
        return (f"{', '.join(repr(o) for o in others)} share{'s' if len(others) == 1 else ''} "
                "its name, so it may belong to either")
    return None


def _glob_escape(text: str) -> str:
    return "".join(f"[{c}]" if c in "*?[" else c for c in text)
