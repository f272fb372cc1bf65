"""The time column of a recording: its unit (from the header or the caller) and date-times.

Loggers name time columns in many ways: ``t (ms)``, ``time[s]``, ``Time/us``, ``t_ms``,
Arduino's ``millis`` and ``micros``; data loggers and historians write ISO 8601 date-times
(``2024-05-01T12:00:00.250``) or, in Parquet, a timestamp type. This module turns each
into seconds, and refuses a unit given by the caller that contradicts the header.
"""

from __future__ import annotations

import re
import warnings
from collections.abc import Sequence

import numpy as np
import pandas as pd
from numpy.typing import NDArray

from relaytune.exceptions import DataWarning, InvalidDataError, InvalidParameterError

__all__ = ["TIME_UNITS", "check_time_unit", "datetime_seconds", "looks_like_datetime",
           "split_unit", "time_factor", "unit_of_name"]

#: time units accepted by `time_unit`, in seconds
TIME_UNITS: dict[str, float] = {
    "s": 1.0, "ms": 1e-3, "us": 1e-6, "µs": 1e-6, "ns": 1e-9, "min": 60.0, "h": 3600.0,
}
#: other spellings of those units in headers (compared lower-case)
_SPELLINGS = {
    "sec": "s", "secs": "s", "second": "s", "seconds": "s",
    "msec": "ms", "msecs": "ms", "millis": "ms", "millisecond": "ms", "milliseconds": "ms",
    "usec": "us", "usecs": "us", "micros": "us", "microsecond": "us", "microseconds": "us",
    "μs": "us", "µs": "us",
    "nsec": "ns", "nanos": "ns", "nanosecond": "ns", "nanoseconds": "ns",
    "mins": "min", "minute": "min", "minutes": "min",
    "hr": "h", "hrs": "h", "hour": "h", "hours": "h",
}
#: column names that are a unit by themselves (Arduino's millis() and micros())
_UNIT_NAMES = {"millis": "ms", "micros": "us", "seconds": "s", "msec": "ms", "usec": "us"}
# 't (ms)', 'time[s]', 'Time/us', 'T_oven (°C)'
_BRACKET = re.compile(r"^(?P<name>.*?)\s*(?:[(\[](?P<unit>[^)\]]*)[)\]]|/\s*(?P<unit2>[^/\s]+))\s*$")
# 't_ms', 'time_us', 'Time-s' (time units only, so 'T_oven' keeps its name)
_SUFFIX = re.compile(r"^(?P<name>.*[^_\-\s])[_\-\s]+(?P<unit>s|sec|ms|msec|us|µs|μs|usec|ns|min|h)$",
                     re.IGNORECASE)
_ISO = re.compile(r"^\d{4}-\d{2}-\d{2}[T ]\d{2}:\d{2}(?::\d{2}(?:[.,]\d+)?)?"
                  r"(?:Z|[+-]\d{2}(?::?\d{2})?)?$")


def normal_unit(text: str | None) -> str | None:
    """The key of :data:`TIME_UNITS` that `text` spells, or None.

    Examples
    --------
    >>> normal_unit("Sec"), normal_unit("µs"), normal_unit("V")
    ('s', 'us', None)
    """
    if text is None:
        return None
    word = text.strip()
    if word in TIME_UNITS:
        return "us" if word == "µs" else word
    low = word.lower()
    if low in TIME_UNITS:
        return low
    return _SPELLINGS.get(low)


def split_unit(header: str) -> tuple[str, str | None]:
    """Split a header into its name and unit text: ``'t (ms)' -> ('t', 'ms')``.

    Examples
    --------
    >>> split_unit("time[s]"), split_unit("Time/us"), split_unit("t_ms"), split_unit("T_oven")
    (('time', 's'), ('Time', 'us'), ('t', 'ms'), ('T_oven', None))
    """
    text = header.strip()
    m = _BRACKET.match(text)
    if m:
        unit = (m.group("unit") or m.group("unit2") or "").strip()
        if m.group("name").strip():
            return m.group("name").strip(), unit or None
    m = _SUFFIX.match(text)
    if m:
        return m.group("name").strip(), m.group("unit")
    return text, None


def unit_of_name(header: str) -> tuple[str | None, str | None]:
    """The time unit a column name states: (recognised unit or None, unit text as written).

    Examples
    --------
    >>> unit_of_name("t (ms)"), unit_of_name("millis"), unit_of_name("t (V)"), unit_of_name("t")
    (('ms', 'ms'), ('ms', 'millis'), (None, 'V'), (None, None))
    """
    bare = header.strip()
    bare = bare.removesuffix("()")
    named = _UNIT_NAMES.get(bare.lower())
    if named is not None:
        return named, bare
    _, text = split_unit(bare)
    return normal_unit(text), text


def check_time_unit(time_unit: str | None) -> str | None:
    """Validate the `time_unit` option (None: the header's, else seconds)."""
    if time_unit is None:
        return None
    if not isinstance(time_unit, str) or normal_unit(time_unit) is None:
        listed = ", ".join(repr(u) for u in TIME_UNITS)
        raise InvalidParameterError(
            f"`time_unit` (--time-unit) must be one of {listed} or None (the header's unit, else "
            f"seconds); got {time_unit!r}."
        )
    return normal_unit(time_unit)


def time_factor(column: str, requested: str | None, source: str) -> tuple[float, str, str]:
    """Seconds per unit of a numeric time column: (factor, unit, where the unit came from).

    `requested` is the caller's `time_unit` (already checked); it must agree with a unit
    the header states. Without either the times are seconds; a header unit that is not
    a time unit is reported in a DataWarning.
    """
    header, text = unit_of_name(column)
    if requested is not None:
        if header is not None and TIME_UNITS[header] != TIME_UNITS[requested]:
            raise InvalidDataError(
                f"{source}: the time column {column!r} is in {header!r} but --time-unit "
                f"{requested} (time_unit={requested!r}) was given; leave the option out to use "
                f"the header's unit, or pass --time-unit {header}."
            )
        return TIME_UNITS[requested], requested, "option"
    if header is not None:
        return TIME_UNITS[header], header, "header"
    if text is not None:
        warnings.warn(
            f"{source}: the time column {column!r} states the unit {text!r}, which is not a time "
            "unit; the times are read as seconds (pass --time-unit s|ms|us|min|h, "
            "time_unit=..., if they are not).",
            DataWarning, stacklevel=4,
        )
    return 1.0, "s", "default"


def looks_like_datetime(cell: str) -> bool:
    """Whether a cell is an ISO 8601 date-time (``2024-05-01T12:00:00.5``, ``... 12:00Z``).

    Examples
    --------
    >>> looks_like_datetime("2024-05-01 12:00:00.250"), looks_like_datetime("12.5")
    (True, False)
    """
    return bool(_ISO.match(cell.strip()))


def datetime_seconds(values: Sequence[object] | pd.Series, column: str, labels: Sequence[str],
                     source: str) -> tuple[NDArray[np.float64], str]:
    """Date-times (strings or timestamps) as seconds since the first sample, and that sample.

    Time-zone-aware values are compared in UTC; naive ones as written. A value that is
    not a date-time is refused by row.

    Examples
    --------
    >>> t, t0 = datetime_seconds(["2024-05-01T12:00:00", "2024-05-01T12:00:00.5"], "time",
    ...                          ["row 1", "row 2"], "demo")
    >>> t.tolist(), t0
    ([0.0, 0.5], '2024-05-01T12:00:00')
    """
    series = pd.Series(values)
    if series.dtype.kind != "M":
        text = series.astype(str).str.strip().str.replace(",", ".", regex=False)
        aware = text.str.contains(r"(?:Z|[+-]\d{2}(?::?\d{2})?)$", regex=True)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # pandas' format-inference chatter
            series = pd.to_datetime(text, format="ISO8601", errors="coerce", utc=bool(aware.any()))
        bad = np.flatnonzero(series.isna().to_numpy() & ~text.isin(["", "nan", "NaT"]).to_numpy())
        if bad.size:
            raise InvalidDataError(
                f"{source}: the time column {column!r} holds date-times, but {labels[bad[0]]} has "
                f"{str(values[bad[0]])!r}, which is not one ({bad.size} such rows); write every "
                "time as an ISO 8601 date-time like the first row, or as a number."
            )
    if getattr(series.dt, "tz", None) is not None:
        series = series.dt.tz_convert("UTC")
    ns = series.to_numpy(dtype="datetime64[ns]")
    missing = np.isnat(ns)
    ints = ns.astype(np.int64)
    first = int(np.flatnonzero(~missing)[0]) if (~missing).any() else 0
    t = (ints - ints[first]).astype(np.float64) * 1e-9
    t[missing] = np.nan
    stamp = pd.Timestamp(ns[first]).isoformat() if not missing[first] else "NaT"
    return t, stamp
