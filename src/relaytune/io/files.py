"""Experiment files: CSV or Parquet with columns ``t, u, y[, y_true, r]`` plus a JSON sidecar.

:func:`write_experiment` writes them (atomically, as a set); :func:`read_experiment` reads
them back, and any other CSV/Parquet with a header row, validating everything a
measurement relies on. The sidecar of ``run.csv`` is ``run.csv.json``
(:mod:`relaytune.io.sidecar`); times are converted to seconds from the unit the header
states, the caller's `time_unit`, or date-times (:mod:`relaytune.io._time`).
"""

from __future__ import annotations

import io as _io
import json
import os
import warnings
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any, cast

import numpy as np
import pandas as pd
from numpy.typing import NDArray

from relaytune.exceptions import DataWarning, InvalidDataError, InvalidParameterError
from relaytune.io._csv import read_csv_table
from relaytune.io._text import (
    PARQUET_MAGIC,
    RowLabels,
    check_finite,
    existing_file,
)
from relaytune.io._time import (
    TIME_UNITS,
    check_time_unit,
    datetime_seconds,
    looks_like_datetime,
    split_unit,
    time_factor,
)
from relaytune.io.atomic import atomic_paths, check_output
from relaytune.io.sidecar import ExperimentFiles, fingerprint, read_sidecar, sidecar_path
from relaytune.signals import Recording
from relaytune.signals.quality import (
    check_sampling,
    check_spikes,
    detect_clipping,
    resample_uniform,
)

__all__ = ["TIME_UNITS", "read_experiment", "sidecar_path", "write_experiment"]

#: column order of written experiment files (the first three are the interface)
COLUMNS = ("t", "u", "y", "y_true", "r")
FORMATS = ("csv", "parquet")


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
                     *, metadata: dict[str, Any] | None = None) -> ExperimentFiles:
    """Write `recording` to CSV or Parquet (by suffix) and its metadata to a JSON sidecar.

    The two files are one set: both are written to temporaries first and renamed into
    place only when both are complete, the sidecar first and the data file last, so a
    data file is never seen beside a sidecar of another run (an interruption between
    the two renames, microseconds apart, leaves the new sidecar beside the old data; its
    fingerprint of the data, ``data_file``, makes readers ignore it). A failure leaves
    both old files as they were and no temporary behind.

    Parameters
    ----------
    recording : Recording
    path : path-like
        ``.csv`` or ``.parquet``; the sidecar is ``<path>.json`` (:func:`sidecar_path`).
    metadata : dict, optional
        Extra metadata merged over ``recording.metadata`` in the sidecar.

    Returns
    -------
    ExperimentFiles
        ``(data, sidecar)``: the two paths written (a tuple).

    Raises
    ------
    InvalidParameterError
        If `path` is not a writable file path (named ``out`` in the message).

    Examples
    --------
    >>> import tempfile, pathlib
    >>> from relaytune.signals import Recording
    >>> d = pathlib.Path(tempfile.mkdtemp())
    >>> data, side = write_experiment(Recording(t=[0, 1], y=[0, 1], u=[1, -1]), d / "run.csv")
    >>> data.read_text().splitlines()[0], side.name
    ('t,u,y', 'run.csv.json')
    """
    target = check_output(path, name="out")
    fmt = _format_of(target)
    cols: dict[str, np.ndarray] = {"t": np.asarray(recording.t)}
    for name in COLUMNS[1:]:
        val = getattr(recording, name)
        if val is not None:
            cols[name] = np.asarray(val)
    frame = pd.DataFrame(cols)
    meta = dict(recording.metadata)
    meta.update(metadata or {})
    meta["columns"] = list(cols)
    meta["time_unit"] = "s"
    side = sidecar_path(target)
    with atomic_paths(side, target) as (side_tmp, data_tmp):
        if fmt == "csv":
            buf = _io.StringIO()
            # repr-exact floats so a written experiment reads back bit for bit
            frame.to_csv(buf, index=False, float_format="%.17g", lineterminator="\n")
            data = buf.getvalue().encode("utf-8")
            data_tmp.write_bytes(data)
            meta["data_file"] = fingerprint(target.name, data)
        else:
            frame.to_parquet(data_tmp, index=False)
            meta["data_file"] = fingerprint(target.name, path=data_tmp)
        text = json.dumps(meta, indent=2, sort_keys=True, default=_json_default)
        side_tmp.write_text(text + "\n", encoding="utf-8")
    return ExperimentFiles(target, side)


def _json_default(obj: Any) -> Any:
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, tuple):
        return list(obj)
    raise TypeError(f"cannot store {type(obj).__name__} in the JSON sidecar")


#: header names recognised per column when `columns` does not say (case-insensitive,
#: a trailing unit such as ``(s)``, ``[V]``, ``/ms`` or ``_ms`` ignored)
ALIASES: dict[str, tuple[str, ...]] = {
    "t": ("t", "time", "times", "time_s", "seconds", "millis", "micros"),
    "y": ("y", "pv", "output", "process_output", "process_value"),
    "u": ("u", "mv", "relay", "relay_output", "input", "control"),
    "y_true": ("y_true",),
    "r": ("r", "setpoint", "sp"),
}
#: (column names, getter of the columns by role, row labels)
_Table = tuple[list[str], Callable[[dict[str, str]], dict[str, Any]], Sequence[str]]


def read_experiment(path: str | os.PathLike[str], *, columns: Mapping[str, str] | None = None,
                    time_unit: str | None = None, resample: bool = True,
                    check_clipping: bool = True, encoding: str | None = None) -> Recording:
    """Read a recorded experiment (CSV or Parquet, plus its JSON sidecar) and validate it.

    Parameters
    ----------
    path : path-like
        A CSV file with one header row (comment lines starting with ``#`` may precede it;
        delimiter ``,``, ``;``, tab or whitespace; with ``;`` or tab a decimal comma is
        accepted) or a Parquet file (recognised by its content, whatever the suffix). Its
        sidecar ``<name>.json`` (e.g. ``run.csv.json``; the older ``run.json`` when fitting,
        see :mod:`relaytune.io.sidecar`) is merged into the metadata.
    columns : mapping, optional
        Which file column holds which signal, e.g. ``{'t': 'time', 'y': 'T_oven', 'u': 'P'}``
        (CLI: ``--columns t=time,y=T_oven,u=P``); keys among ``t, y, u, y_true, r``.
        Unmapped signals are found by name (``t``/``time``/``millis``/``micros``,
        ``y``/``pv``/``output``, ``u``/``mv``/``relay``, ``y_true``, ``r``/``setpoint``;
        case-insensitive, a unit like ``(s)``, ``[ms]``, ``/us`` or ``_ms`` ignored).
        ``t`` and ``y`` are required.
    time_unit : {'s', 'ms', 'us', 'µs', 'ns', 'min', 'h'}, optional
        Unit of a numeric time column (CLI: ``--time-unit``). Default None: the unit the
        header states (``t (ms)``, ``time[s]``, ``Time/us``, ``t_ms``, ``millis``), else
        seconds. A unit that contradicts the header is an error. Date-time columns (ISO
        8601 text in a CSV, a timestamp type in Parquet) become seconds since the first
        sample; timedelta columns become seconds.
    resample : bool, default True
        Resample irregularly sampled data onto a uniform grid (with a :class:`DataWarning`);
        with False, irregular sampling is an error.
    check_clipping : bool, default True
        Refuse a clipped (flat-topped) `y`, warn when mildly clipped (see
        :func:`relaytune.signals.quality.detect_clipping`), and refuse isolated one-sample
        spikes (:func:`relaytune.signals.quality.check_spikes`). Turn off for a process that
        really settles flat between switches (strongly dead-time dominant) recorded coarsely.
    encoding : str, optional
        Text encoding of a CSV; default UTF-8 (UTF-16/32 recognised by their byte-order
        mark; a file that is not UTF-8 is read as cp1252 with a DataWarning).

    Returns
    -------
    Recording
        With ``metadata`` = the sidecar's content plus ``'read'``: file, format, column
        mapping, time unit and where it came from, sidecar used, resampling.

    Raises
    ------
    InvalidParameterError
        If the file does not exist or an option is invalid.
    InvalidDataError
        On an empty, binary or wrongly encoded file; a missing column (the message lists
        the columns present and names ``--columns``); a non-numeric, empty, NaN or
        infinite cell (named by column and row); a `time_unit` contradicting the header;
        unsorted or duplicated time; a gap over 10 sample intervals; fewer than 20
        samples; irregular sampling with ``resample=False``; a clipped `y`; an invalid
        sidecar.

    Warns
    -----
    DataWarning
        When the data were resampled, `y` is mildly clipped, the file is not UTF-8, or a
        sidecar was ignored or found under its old name.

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
    >>> _ = (d / "log.csv").write_text("t (ms),y\\n" + "".join(f"{10 * i},{i % 7}\\n" for i in range(30)))
    >>> round(float(read_experiment(d / "log.csv", check_clipping=False).dt), 12)
    0.01
    """
    p = existing_file(path)
    unit = check_time_unit(time_unit)
    mapping = _check_mapping(columns)
    source = f"`path` {p.name!r}"
    with open(p, "rb") as fh:
        magic = fh.read(4)
    raw: bytes | None = None
    if magic == PARQUET_MAGIC:
        fmt = "parquet"
        names, getter, labels = _read_parquet_table(p, source)
        _check_rows(len(labels), source)
    else:
        fmt = "csv"
        raw = p.read_bytes()
        _check_rows(raw.count(b"\n") - 1, source)  # lines after the header, before parsing
        names, getter, labels = read_csv_table(raw, p.name, source, encoding)
    roles = _resolve_columns(names, mapping, source)
    arrays = getter(roles)
    t, time_info = _seconds(arrays.pop("t"), roles["t"], unit, labels, source)
    check_finite({"t": t, **arrays}, labels, source)
    metadata, side_info = read_sidecar(p, names, data=raw)
    read_info: dict[str, Any] = {
        "file": str(p), "format": fmt, "columns": dict(roles), **time_info, **side_info,
    }
    return validated_recording(t, arrays, labels, source=source, name=p.name,
                               resample=resample, check_clipping=check_clipping,
                               metadata=metadata, read_info=read_info)


#: most rows a record may have (as many as the simulator writes; about 2 GB of float columns)
MAX_ROWS = 50_000_000


def _check_rows(rows: int, source: str) -> None:
    if rows > MAX_ROWS + 2:  # a header and a last line without its newline
        raise InvalidDataError(
            f"{source} has {rows:,} rows, more than the {MAX_ROWS:,} a record may have; keep the "
            "relay test itself (its last few dozen cycles) or every k-th sample."
        )


def _seconds(values: Any, column: str, unit: str | None, labels: Sequence[str], source: str,
             ) -> tuple[NDArray[np.float64], dict[str, Any]]:
    """The time column in seconds and how it was read (unit, where the unit came from)."""
    kind = getattr(values, "dtype", np.dtype(object)).kind
    if kind in "mMO":
        if unit is not None:
            raise InvalidDataError(
                f"{source}: the time column {column!r} holds "
                f"{'durations' if kind == 'm' else 'date-times'}, which carry their own unit; "
                f"leave out --time-unit (time_unit={unit!r})."
            )
        if kind == "m":
            td = np.asarray(values, dtype="timedelta64[ns]")
            t = td.astype(np.int64).astype(np.float64) * 1e-9
            t[np.isnat(td)] = np.nan
            return t, {"time_unit": "timedelta", "time_unit_from": "data"}
        t, t0 = datetime_seconds(values, column, labels, source)
        return t, {"time_unit": "datetime", "time_unit_from": "data", "t0": t0}
    factor, used, where = time_factor(column, unit, source)
    t = np.asarray(values, dtype=np.float64)
    if factor != 1.0:
        with np.errstate(over="ignore"):
            seconds = t * factor
        over = np.flatnonzero(np.isfinite(t) & ~np.isfinite(seconds))
        if over.size:
            raise InvalidDataError(
                f"{source}: the time column {column!r} holds {float(t[over[0]])!r} {used} at "
                f"{labels[over[0]]}, beyond the range of double precision in seconds; check the "
                "time column and its unit (--time-unit)."
            )
        t = seconds
    if where == "default":
        _hint_milliseconds(t, column, source)
    return t, {"time_unit": used, "time_unit_from": where}


#: whole-number time stamps this far apart (read as seconds) look like millis() counts, and
#: already from a tenth of it when the record would last longer than a day
_MS_LIKE_STEP = 100.0
_DAY = 86400.0


def _hint_milliseconds(t: NDArray[np.float64], column: str, source: str) -> None:
    """Warn when a time column without a unit looks like milliseconds read as seconds."""
    finite = t[np.isfinite(t)]
    if finite.size < 3 or not np.all(finite == np.round(finite)):
        return
    step = float(np.median(np.diff(finite)))
    span = float(finite[-1] - finite[0])
    if step >= _MS_LIKE_STEP or (step >= 0.1 * _MS_LIKE_STEP and span > _DAY):
        warnings.warn(
            f"{source}: the time column {column!r} holds whole numbers {step:g} apart, read as "
            f"seconds (a sample every {step / 60:.3g} min); if they are milliseconds (Arduino's "
            "millis()), give --time-unit ms (time_unit='ms') or name the column 't (ms)'.",
            DataWarning, stacklevel=4,
        )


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
                f"{rep.dt:.6g} s); resample it onto a uniform grid (resample=True; for "
                "import-scope, leave out --no-resample)."
            )
        order = list(signals)
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", DataWarning)
            # every signal here is an array, so none comes back None
            t, *vals = cast("list[NDArray[np.float64]]",
                            resample_uniform(t, *(signals[r] for r in order)))
        signals = dict(zip(order, vals, strict=True))
        for w in caught:
            warnings.warn(f"{name}: {w.message}", DataWarning, stacklevel=3)
        read_info.update(resampled=True, samples=int(t.size), original_samples=rep.n,
                         original_dt_min=rep.dt_min, original_dt_max=rep.dt_max)
    if check_clipping:
        try:
            check_spikes(signals["y"], name="y", row_labels=None if read_info.get("resampled") else labels)
        except InvalidDataError as err:
            raise InvalidDataError(f"{source}: {err} (--no-clip-check, check_clipping=False, reads it as "
                                   "it is)") from None
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", DataWarning)
            try:
                clip = detect_clipping(signals["y"], name="y")
            except InvalidDataError as err:
                raise InvalidDataError(
                    f"{source}: {err} If the process truly settles flat between switches, "
                    "turn the clipping check off (--no-clip-check, check_clipping=False)."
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


def _resolve_columns(names: list[str], mapping: dict[str, str], source: str) -> dict[str, str]:
    """Map each signal role to one file column name."""
    present = ", ".join(repr(n) for n in names)
    roles: dict[str, str] = {}
    for role, wanted in mapping.items():
        key = wanted.strip().lower()
        hit = [n for n in names if n == wanted] or [
            n for n in names if n.strip().lower() == key or split_unit(n)[0].lower() == key
        ]
        if not hit:
            raise InvalidDataError(
                f"{source}: --columns {role}={wanted} (columns={{{role!r}: {wanted!r}}}) names a "
                f"column the file does not have; its columns are {present}."
            )
        roles[role] = hit[0]
    for role, aliases in ALIASES.items():
        if role in roles:
            continue
        free = [n for n in names if n not in roles.values()]
        # an exact name beats a name with a unit ('y' before 'y (V)' wherever they stand)
        found = next((n for n in free if n.strip().lower() in aliases), None) or next(
            (n for n in free if split_unit(n)[0].lower() in aliases), None)
        if found is not None:
            roles[role] = found
    for role in ("t", "y"):
        if role not in roles:
            what = "time" if role == "t" else "the process output"
            raise InvalidDataError(
                f"{source}: no column for `{role}` ({what}); the file has the columns {present}. "
                f"Pass --columns {role}=NAME (columns={{{role!r}: NAME}}) or name it "
                f"{ALIASES[role][0]!r} in the header."
            )
    return roles


def _unreadable_parquet(source: str, err: Exception) -> InvalidDataError:
    first = str(err).strip().splitlines()[0][:200] if str(err).strip() else ""
    return InvalidDataError(
        f"{source} is not a readable Parquet file ({type(err).__name__}: {first}); write it again."
    )


def _is_plain_number(kind: Any) -> bool:
    """An Arrow integer, float or boolean type (converted to float64 without pandas)."""
    import pyarrow.types as pat

    return bool(pat.is_integer(kind) or pat.is_floating(kind) or pat.is_boolean(kind))


def _read_parquet_table(p: Path, source: str) -> _Table:
    import pyarrow.parquet as pq

    try:
        parquet = pq.ParquetFile(p)
        index = (parquet.schema_arrow.pandas_metadata or {}).get("index_columns", [])
        # a pandas index stored as a column is the frame's index, not one of its columns
        names = [str(c) for c in parquet.schema_arrow.names if c not in index]
        n_rows = int(parquet.metadata.num_rows)
    except Exception as err:  # noqa: BLE001 - pyarrow raises many types for a corrupt file
        raise _unreadable_parquet(source, err) from None
    if len(set(names)) != len(names):
        dup = next(n for n in names if names.count(n) > 1)
        raise InvalidDataError(f"{source} has the column {dup!r} more than once.")
    labels = RowLabels(None, n_rows)

    def columns(wanted: list[str]) -> Any:
        # only the columns the roles use: a record's other columns never reach memory, and
        # each column is converted on its own (peak: the Arrow column plus its array)
        try:
            table = parquet.read(columns=wanted)
        except Exception as err:  # noqa: BLE001
            raise _unreadable_parquet(source, err) from None
        for name in wanted:
            col = table.column(name)
            table = table.drop_columns([name])
            yield name, col

    def getter(roles: dict[str, str]) -> dict[str, Any]:
        out: dict[str, Any] = {}
        role_of = {name: role for role, name in roles.items()}
        for name, arrow_col in columns(list(role_of)):
            role = role_of[name]
            if arrow_col.null_count == 0 and _is_plain_number(arrow_col.type):
                out[role] = arrow_col.to_numpy().astype(np.float64, copy=False)
                del arrow_col
                continue
            col = arrow_col.to_pandas()
            del arrow_col
            if col.dtype.kind in "fiub":
                out[role] = col.to_numpy(dtype=np.float64)
                continue
            if role == "t" and col.dtype.kind in "mM":
                out[role] = col  # date-times and durations: converted by _seconds
                continue
            values = pd.to_numeric(col, errors="coerce")
            bad = np.flatnonzero(values.isna().to_numpy() & col.notna().to_numpy())
            if role == "t" and bad.size and looks_like_datetime(str(col.iloc[bad[0]])):
                out[role] = col.to_numpy(dtype=object)
                continue
            if bad.size:
                raise InvalidDataError(
                    f"{source}: column {name!r} (`{role}`) has the non-numeric value "
                    f"{col.iloc[bad[0]]!r} at {labels[bad[0]]} ({bad.size} in all); store numbers."
                )
            out[role] = values.to_numpy(dtype=np.float64, na_value=np.nan)
        return out

    if n_rows == 0:
        raise InvalidDataError(f"{source} has no rows.")
    return names, getter, labels
