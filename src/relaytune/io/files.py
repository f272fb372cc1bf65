"""Experiment files: CSV or Parquet with columns ``t, u, y[, y_true, r]`` plus a JSON sidecar.

:func:`write_experiment` writes them (atomically); :func:`read_experiment` reads them back,
and any other CSV/Parquet with a header row, validating everything a measurement relies on.
"""

from __future__ import annotations

import io as _io
import json
import os
import re
import warnings
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from numpy.typing import NDArray

from relaytune.exceptions import DataWarning, InvalidDataError, InvalidParameterError
from relaytune.io._text import (
    PARQUET_MAGIC,
    RowLabels,
    check_finite,
    existing_file,
    parse_columns,
    read_text,
    sniff_delimiter,
    split_fields,
)
from relaytune.io.atomic import atomic_path, atomic_write_text
from relaytune.signals import Recording
from relaytune.signals.quality import check_sampling, detect_clipping, resample_uniform

__all__ = ["TIME_UNITS", "read_experiment", "sidecar_path", "write_experiment"]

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


#: time units accepted by `time_unit`, in seconds
TIME_UNITS: dict[str, float] = {
    "s": 1.0, "ms": 1e-3, "us": 1e-6, "µs": 1e-6, "ns": 1e-9, "min": 60.0, "h": 3600.0,
}
#: header names recognised per column when `columns` does not say (case-insensitive,
#: a trailing unit such as ``(s)`` or ``[V]`` ignored)
ALIASES: dict[str, tuple[str, ...]] = {
    "t": ("t", "time", "times", "time_s", "seconds"),
    "y": ("y", "pv", "output", "process_output", "process_value"),
    "u": ("u", "mv", "relay", "relay_output", "input", "control"),
    "y_true": ("y_true",),
    "r": ("r", "setpoint", "sp"),
}
_UNIT = re.compile(r"^(?P<name>.*?)\s*(?:[(\[](?P<unit>[^)\]]*)[)\]]|/\s*(?P<unit2>\w+))\s*$")
#: (column names, getter of the float columns by role, row labels, unit per column)
_Table = tuple[
    list[str], Callable[[dict[str, str]], dict[str, NDArray[np.float64]]], Sequence[str],
    dict[str, str | None],
]
_UNIT_SPELLINGS = {"sec": "s", "second": "s", "seconds": "s", "msec": "ms", "usec": "us",
                   "μs": "µs", "nsec": "ns"}


def read_experiment(path: str | os.PathLike[str], *, columns: Mapping[str, str] | None = None,
                    time_unit: str = "s", resample: bool = True, check_clipping: bool = True,
                    encoding: str | None = None) -> Recording:
    """Read a recorded experiment (CSV or Parquet, plus its JSON sidecar) and validate it.

    Parameters
    ----------
    path : path-like
        A CSV file with one header row (comment lines starting with ``#`` may precede it;
        delimiter ``,``, ``;``, tab or whitespace; with ``;`` or tab a decimal comma is
        accepted) or a Parquet file (recognised by its content, whatever the suffix). A sidecar ``<name>.json`` next to it is merged into
        the metadata.
    columns : mapping, optional
        Which file column holds which signal, e.g. ``{'t': 'time', 'y': 'T_oven', 'u': 'P'}``;
        keys among ``t, y, u, y_true, r``. Unmapped signals are found by name (``t``/``time``,
        ``y``/``pv``/``output``, ``u``/``mv``/``relay``, ``y_true``, ``r``/``setpoint``;
        case-insensitive, a unit suffix like ``(s)`` ignored). ``t`` and ``y`` are required.
    time_unit : {'s', 'ms', 'us', 'µs', 'ns', 'min', 'h'}, default 's'
        Unit of the time column; times are converted to seconds.
    resample : bool, default True
        Resample irregularly sampled data onto a uniform grid (with a :class:`DataWarning`);
        with False, irregular sampling is an error.
    check_clipping : bool, default True
        Refuse a clipped (flat-topped) `y`, warn when mildly clipped (see
        :func:`relaytune.signals.quality.detect_clipping`). Turn off for a process that really
        settles flat between switches (strongly dead-time dominant) recorded coarsely.
    encoding : str, optional
        Text encoding of a CSV; default UTF-8 (UTF-16/32 recognised by their byte-order mark).

    Returns
    -------
    Recording
        With ``metadata`` = the sidecar's content plus ``'read'``: file, format, column
        mapping, resampling.

    Raises
    ------
    InvalidParameterError
        If the file does not exist or an option is invalid.
    InvalidDataError
        On an empty, binary or wrongly encoded file; a missing column (the message lists
        the columns present); a non-numeric, empty, NaN or infinite cell (named by column
        and row); unsorted or duplicated time; a gap over 10 sample intervals; fewer than
        20 samples; irregular sampling with ``resample=False``; a clipped `y`; an invalid
        sidecar.

    Warns
    -----
    DataWarning
        When the data were resampled, or `y` is mildly clipped.

    Examples
    --------
    >>> import tempfile, pathlib, numpy as np
    >>> from relaytune.signals import Recording
    >>> d = pathlib.Path(tempfile.mkdtemp())
    >>> t = np.arange(200) * 0.01
    >>> rec = Recording(t=t, y=np.sin(3 * t), u=np.sign(np.cos(3 * t)), metadata={"rig": "A"})
    >>> _ = write_experiment(rec, d / "run.csv")
    >>> back = read_experiment(d / "run.csv")
    >>> bool(np.array_equal(back.y, rec.y)), back.metadata["rig"]
    (True, 'A')
    """
    p = existing_file(path)
    if not isinstance(time_unit, str) or time_unit not in TIME_UNITS:
        listed = ", ".join(repr(u) for u in TIME_UNITS)
        raise InvalidParameterError(f"`time_unit` must be one of {listed}; got {time_unit!r}.")
    mapping = _check_mapping(columns)
    source = f"`path` {p.name!r}"
    with open(p, "rb") as fh:
        magic = fh.read(4)
    if magic == PARQUET_MAGIC:
        fmt = "parquet"
        names, getter, labels, header_units = _read_parquet_table(p, source)
    else:
        fmt = "csv"
        names, getter, labels, header_units = _read_csv_table(p, source, encoding)
    roles = _resolve_columns(names, mapping, source)
    arrays = getter(roles)
    check_finite({r: arrays[r] for r in roles}, labels, source)
    _check_time_unit(roles["t"], header_units.get(roles["t"]), time_unit, source)
    t = arrays["t"] if time_unit == "s" else arrays["t"] * TIME_UNITS[time_unit]
    signals = {r: arrays[r] for r in roles if r != "t"}
    read_info: dict[str, Any] = {
        "file": str(p), "format": fmt, "columns": dict(roles), "time_unit": time_unit,
    }
    return validated_recording(t, signals, labels, source=source, name=p.name,
                               resample=resample, check_clipping=check_clipping,
                               metadata=_read_sidecar(p), read_info=read_info)


def validated_recording(t: NDArray[np.float64], signals: dict[str, NDArray[np.float64]],
                        labels: Sequence[str], *, source: str, name: str, resample: bool,
                        check_clipping: bool, metadata: dict[str, Any],
                        read_info: dict[str, Any]) -> Recording:
    """Shared final checks of every reader: sampling (resampling), clipping, the Recording."""
    rep = check_sampling(t, name="t", row_labels=labels)
    read_info.update(samples=rep.n, resampled=False)
    if not rep.uniform:
        if not resample:
            raise InvalidDataError(
                f"{source}: the sampling is irregular (interval {rep.dt_min:.6g} to "
                f"{rep.dt_max:.6g} s, jitter {100 * rep.jitter:.3g} % of the median "
                f"{rep.dt:.6g} s); pass resample=True to interpolate onto a uniform grid."
            )
        order = list(signals)
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", DataWarning)
            t, *vals = resample_uniform(t, *(signals[r] for r in order))
        signals = dict(zip(order, vals, strict=True))
        for w in caught:
            warnings.warn(f"{name}: {w.message}", DataWarning, stacklevel=3)
        read_info.update(resampled=True, samples=int(t.size), original_samples=rep.n,
                         original_dt_min=rep.dt_min, original_dt_max=rep.dt_max)
    if check_clipping:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", DataWarning)
            try:
                clip = detect_clipping(signals["y"], name="y")
            except InvalidDataError as err:
                raise InvalidDataError(
                    f"{source}: {err} If the process truly settles flat between switches, "
                    "turn the clipping check off (check_clipping=False, --no-clip-check)."
                ) from None
        for w in caught:
            warnings.warn(f"{name}: {w.message}", DataWarning, stacklevel=3)
        read_info["clipping"] = clip.to_dict()
    meta = dict(metadata)
    meta["read"] = read_info
    return Recording(t=t, y=signals["y"], u=signals.get("u"), r=signals.get("r"),
                     y_true=signals.get("y_true"), metadata=meta)


def _check_mapping(columns: Mapping[str, str] | None) -> dict[str, str]:
    if columns is None:
        return {}
    if not isinstance(columns, Mapping):
        raise InvalidParameterError(
            f"`columns` must be a mapping like {{'t': 'time', 'y': 'CH2'}}; got {columns!r}."
        )
    out = {}
    for role, name in columns.items():
        if role not in ALIASES:
            raise InvalidParameterError(
                f"`columns` key {role!r} is not a signal; use the keys {', '.join(ALIASES)}."
            )
        if not isinstance(name, str) or not name:
            raise InvalidParameterError(
                f"`columns[{role!r}]` must be a column name (str); got {name!r}."
            )
        out[role] = name
    names = list(out.values())
    dup = next((n for n in names if names.count(n) > 1), None)
    if dup is not None:
        raise InvalidParameterError(
            f"`columns` maps more than one signal to the column {dup!r}; give each its own."
        )
    return out


def _split_unit(header: str) -> tuple[str, str | None]:
    m = _UNIT.match(header)
    if not m:
        return header.strip(), None
    unit = (m.group("unit") or m.group("unit2") or "").strip()
    return m.group("name").strip(), unit or None


def _resolve_columns(names: list[str], mapping: dict[str, str], source: str) -> dict[str, str]:
    """Map each signal role to one file column name."""
    present = ", ".join(repr(n) for n in names)
    roles: dict[str, str] = {}
    for role, wanted in mapping.items():
        hit = [n for n in names if n == wanted] or [
            n for n in names if n.strip().lower() == wanted.strip().lower()
            or _split_unit(n)[0].lower() == wanted.strip().lower()
        ]
        if not hit:
            raise InvalidDataError(
                f"{source}: `columns[{role!r}]` names the column {wanted!r}, which the file "
                f"does not have; its columns are {present}."
            )
        roles[role] = hit[0]
    for role, aliases in ALIASES.items():
        if role in roles:
            continue
        for n in names:
            if n in roles.values():
                continue
            base = _split_unit(n)[0].lower()
            if n.lower() in aliases or base in aliases:
                roles[role] = n
                break
    for role in ("t", "y"):
        if role not in roles:
            raise InvalidDataError(
                f"{source}: no column for `{role}` ({'time in s' if role == 't' else 'the process output'}"
                f"); the file has the columns {present}. Name it {ALIASES[role][0]!r} in the header "
                f"or pass columns={{{role!r}: '<column name>'}}."
            )
    return roles


def _check_time_unit(column: str, unit: str | None, time_unit: str, source: str) -> None:
    if unit is None:
        return
    u = _UNIT_SPELLINGS.get(unit.strip().lower(), unit.strip())
    if u in TIME_UNITS and TIME_UNITS[u] != TIME_UNITS[time_unit]:
        raise InvalidDataError(
            f"{source}: the time column {column!r} is in {unit!r} but `time_unit` is "
            f"{time_unit!r}; pass time_unit={u!r}."
        )


def _read_csv_table(p: Path, source: str, encoding: str | None) -> _Table:
    text = read_text(p, encoding=encoding)
    lines = text.splitlines()
    k = 0
    while k < len(lines) and (not lines[k].strip() or lines[k].lstrip().startswith("#")):
        k += 1
    if k == len(lines):
        raise InvalidDataError(f"{source} has only comments and blank lines, no header row.")
    delim = sniff_delimiter(lines[k])
    names = split_fields(lines[k], delim)
    header_line = k + 1
    _check_header(names, header_line, source)
    while lines and not lines[-1].strip():
        lines.pop()
    body = lines[k + 1:]
    numbers = range(header_line + 1, header_line + 1 + len(body))
    header_units = {n: _split_unit(n)[1] for n in names}
    labels = RowLabels(numbers)

    def getter(roles: dict[str, str]) -> dict[str, NDArray[np.float64]]:
        wanted = {r: names.index(c) for r, c in roles.items()}
        cols, _ = parse_columns(body, numbers, delim, len(names), wanted, source)
        return cols

    if len(body) == 0:
        raise InvalidDataError(f"{source}: the header (line {header_line}) has no data rows after it.")
    return names, getter, labels, header_units


def _check_header(names: list[str], line: int, source: str) -> None:
    numeric = 0
    for n in names:
        try:
            float(n)
            numeric += 1
        except ValueError:
            pass
    if numeric == len(names):
        raise InvalidDataError(
            f"{source}: line {line} is numbers, not a header; add a header row such as 't,u,y'."
        )
    seen: set[str] = set()
    for n in names:
        if n and n in seen:
            raise InvalidDataError(f"{source}: the header (line {line}) repeats the column {n!r}.")
        seen.add(n)


def _read_parquet_table(p: Path, source: str) -> _Table:
    try:
        frame = pd.read_parquet(p)
    except Exception as err:  # noqa: BLE001 - pyarrow raises many types for a corrupt file
        raise InvalidDataError(
            f"{source} is not a readable Parquet file ({type(err).__name__}: {err}); "
            "write it again."
        ) from None
    names = [str(c) for c in frame.columns]
    labels = RowLabels(None, len(frame))

    def getter(roles: dict[str, str]) -> dict[str, NDArray[np.float64]]:
        out = {}
        for role, name in roles.items():
            col = frame[frame.columns[names.index(name)]]
            if col.dtype.kind in "fiub":
                out[role] = col.to_numpy(dtype=np.float64)
                continue
            values = pd.to_numeric(col, errors="coerce")
            bad = np.flatnonzero(values.isna().to_numpy() & col.notna().to_numpy())
            if bad.size:
                raise InvalidDataError(
                    f"{source}: column {name!r} (`{role}`) has the non-numeric value "
                    f"{col.iloc[bad[0]]!r} at {labels[bad[0]]} ({bad.size} in all); store numbers."
                )
            out[role] = values.to_numpy(dtype=np.float64, na_value=np.nan)
        return out

    if len(frame) == 0:
        raise InvalidDataError(f"{source} has no rows.")
    return names, getter, labels, {n: _split_unit(n)[1] for n in names}


def _read_sidecar(p: Path) -> dict[str, Any]:
    side = sidecar_path(p)
    if side == p or not side.is_file():
        return {}
    try:
        meta = json.loads(side.read_text(encoding="utf-8"))
    except UnicodeDecodeError:
        raise InvalidDataError(f"the sidecar {side.name!r} is not UTF-8 text; fix or delete it.") from None
    except json.JSONDecodeError as err:
        raise InvalidDataError(
            f"the sidecar {side.name!r} is not valid JSON ({err.msg} at line {err.lineno}, "
            f"column {err.colno}); fix or delete it."
        ) from None
    if not isinstance(meta, dict):
        raise InvalidDataError(
            f"the sidecar {side.name!r} must hold a JSON object; got {type(meta).__name__}."
        )
    return meta
