"""Experiment files: CSV or Parquet with columns ``t, u, y[, y_true, r]`` plus a JSON sidecar."""

from __future__ import annotations

import io as _io
import json
import os
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from relaytune.exceptions import InvalidParameterError
from relaytune.io.atomic import atomic_path, atomic_write_text
from relaytune.signals import Recording

__all__ = ["sidecar_path", "write_experiment"]

#: column order of written experiment files (the first three are the interface)
COLUMNS = ("t", "u", "y", "y_true", "r")
FORMATS = ("csv", "parquet")


def sidecar_path(path: str | os.PathLike[str]) -> Path:
    """The JSON sidecar of a data file: ``run.csv`` -> ``run.json``."""
    return Path(path).with_suffix(".json")


def _format_of(path: Path) -> str:
    suffix = path.suffix.lower().lstrip(".")
    if suffix in ("parquet", "pq"):
        return "parquet"
    if suffix in ("csv", "txt"):
        return "csv"
    raise InvalidParameterError(
        f"`out` must end in .csv or .parquet; got {path.name!r}."
    )


def write_experiment(recording: Recording, path: str | os.PathLike[str],
                     *, metadata: dict[str, Any] | None = None) -> tuple[Path, Path]:
    """Write `recording` to CSV or Parquet (by suffix) and its metadata to a JSON sidecar.

    Both files are written atomically (temporary file, then rename).

    Parameters
    ----------
    recording : Recording
    path : path-like
        ``.csv`` or ``.parquet``.
    metadata : dict, optional
        Extra metadata merged over ``recording.metadata`` in the sidecar.

    Returns
    -------
    (data_path, sidecar_path)

    Examples
    --------
    >>> import tempfile, pathlib
    >>> from relaytune.signals import Recording
    >>> d = pathlib.Path(tempfile.mkdtemp())
    >>> paths = write_experiment(Recording(t=[0, 1], y=[0, 1], u=[1, -1]), d / "run.csv")
    >>> (d / "run.csv").read_text().splitlines()[0]
    't,u,y'
    """
    target = Path(path)
    fmt = _format_of(target)
    cols: dict[str, np.ndarray] = {"t": np.asarray(recording.t)}
    for name in COLUMNS[1:]:
        val = getattr(recording, name)
        if val is not None:
            cols[name] = np.asarray(val)
    frame = pd.DataFrame(cols)
    meta = dict(recording.metadata)
    meta.update(metadata or {})
    meta.setdefault("columns", list(cols))
    meta.setdefault("time_unit", "s")
    if fmt == "csv":
        buf = _io.StringIO()
        # repr-exact floats so a written experiment reads back bit for bit
        frame.to_csv(buf, index=False, float_format="%.17g", lineterminator="\n")
        atomic_write_text(target, buf.getvalue())
    else:
        with atomic_path(target) as tmp:
            frame.to_parquet(tmp, index=False)
    side = sidecar_path(target)
    atomic_write_text(side, json.dumps(meta, indent=2, sort_keys=True, default=_json_default) + "\n")
    return target, side


def _json_default(obj: Any) -> Any:
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, tuple):
        return list(obj)
    raise TypeError(f"cannot store {type(obj).__name__} in the JSON sidecar")
