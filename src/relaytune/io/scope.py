"""Oscilloscope CSV exports (Rigol, Tektronix, Keysight, generic) as relay experiments.

A bench relay test is usually captured on a two-channel oscilloscope: one probe on the
relay (comparator) output ``u``, one on the process output ``y``. Each vendor writes its
own CSV layout; :func:`read_scope` recognises them and returns the same
:class:`~relaytune.signals.Recording` as every other source, validated like
:func:`~relaytune.io.read_experiment` (finite, sorted, long enough, not clipped).

Layouts (see ``tests/data/scope/README.md`` for the sources):

``rigol`` (DS1000Z/MSO1000Z)
    ``X,CH1,CH2,Start,Increment,`` then ``Sequence,Volt,Volt,<start>,<increment>``, then
    rows ``<index>,<ch1>,<ch2>,``. Time is ``start + index * increment``.
``tektronix``
    Either the TDS/TBS1000 layout, six columns per channel: preamble key and value in the
    first two (``Record Length``, ``Sample Interval``, ``Trigger Point``, ``Source``,
    ``Vertical Units``, ...), time and value in the 4th and 5th; one file per channel (pass
    several paths). Or the MDO/MSO/TBS2000 layout: ``key,value`` preamble rows (``Model``,
    ``Sample Interval``, ``Record Length``, ``Vertical Units``, ...), a ``Label`` row, the
    header ``TIME,CH1,CH2`` and the data.
``keysight`` (InfiniiVision)
    ``x-axis,1,2`` then ``second,Volt,Volt`` then rows ``<time>,<ch1>,<ch2>``; rows with
    empty channel cells at the start or end of the record (not yet acquired) are dropped.
``generic``
    Any preamble lines, then a header row (``time,ch1,ch2``, ``Time (s),CH1 (V),...``),
    optionally a row of units, then numeric rows.

Scopes print time with a few digits (8 on a Tektronix MDO, 6 on a Keysight); when the
printed times lie within half a sample of a uniform grid, the grid is used (from the
sample interval when the file states it), so rounding is not mistaken for jitter.
"""

from __future__ import annotations

import os
import re
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from relaytune._validation import as_float
from relaytune.exceptions import DataWarning, InvalidDataError, InvalidParameterError
from relaytune.io._text import (
    check_finite,
    existing_file,
    parse_columns,
    read_text,
    sniff_delimiter,
    split_fields,
)
from relaytune.io.files import TIME_UNITS, validated_recording
from relaytune.signals import Recording

__all__ = ["DEFAULT_CHANNELS", "STYLES", "detect_scope_style", "read_scope"]

STYLES = ("auto", "generic", "rigol", "tektronix", "keysight")
#: relay output on channel 1, process output on channel 2 (the reference's bench)
DEFAULT_CHANNELS: Mapping[str, str] = {"u": "CH1", "y": "CH2"}
_ROLES = ("u", "y")
_TIME_NAMES = ("time", "t", "x", "x-axis", "xaxis", "second", "seconds", "sec", "s")
_TIME_UNIT_WORDS = {"s": "s", "sec": "s", "second": "s", "seconds": "s", "ms": "ms",
                    "us": "us", "µs": "µs", "μs": "µs", "ns": "ns"}
_UNIT_WORDS = {"s", "sec", "second", "seconds", "ms", "us", "µs", "ns", "v", "volt", "volts",
               "mv", "a", "amp", "ampere", "ma", "div", "sequence", "points", "samples", "w",
               "°c", "degc", "c", "k", "pa", "bar", "%", "hz", "db", "(v)", "(s)", "arb"}
_CHANNEL = re.compile(r"^(?:X\()?(?:CH|CHAN|CHANNEL|C)?\s*(\d+)\)?$")


@dataclass
class _Table:
    """One parsed export: time, channels by normalised name, preamble, units."""

    style: str
    t: NDArray[np.float64]
    channels: dict[str, NDArray[np.float64]]
    labels: Sequence[str]
    time_unit: str = "s"
    units: dict[str, str] = field(default_factory=dict)
    preamble: dict[str, str] = field(default_factory=dict)
    dt: float | None = None  # sample interval stated by the file
    time_base: str = "as printed"


def _channel_key(name: str) -> str:
    """Normalise a channel name: 'CH1', 'ch1', '1', 'CHAN1', 'X(CH1)', 'CH1 (V)' -> 'CH1'."""
    text = name.strip().strip('"').strip()
    text = re.sub(r"\s*[(\[][^)\]]*[)\]]\s*$", "", text) if not text.upper().startswith("X(") \
        else text
    m = _CHANNEL.match(text.upper())
    return f"CH{int(m.group(1))}" if m else text.upper()


def detect_scope_style(path: str | os.PathLike[str], *, encoding: str | None = None) -> str:
    """Recognise the vendor layout of an oscilloscope CSV export.

    Parameters
    ----------
    path : path-like
        The exported file.
    encoding : str, optional
        Text encoding; default UTF-8 (or as marked by a byte-order mark).

    Returns
    -------
    str
        ``'rigol'``, ``'tektronix'``, ``'keysight'`` or ``'generic'``.

    Raises
    ------
    InvalidParameterError
        If the file does not exist.
    InvalidDataError
        If it is empty, binary or not text in `encoding`.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> p = pathlib.Path(tempfile.mkdtemp()) / "scope.csv"
    >>> _ = p.write_text("x-axis,1,2\\nsecond,Volt,Volt\\n0.0,1.0,0.1\\n")
    >>> detect_scope_style(p)
    'keysight'
    """
    p = existing_file(path)
    return _style_of(read_text(p, encoding=encoding).splitlines())


def _style_of(lines: list[str]) -> str:
    head = [ln for ln in lines[:60] if ln.strip()]
    if not head:
        return "generic"
    first = [f.lower() for f in split_fields(head[0].lstrip("#"), sniff_delimiter(head[0]))]
    if first and first[0] == "x" and "start" in first and "increment" in first:
        return "rigol"
    if first and first[0] == "x-axis":
        return "keysight"
    keys = {split_fields(ln.lstrip("#"), sniff_delimiter(ln))[0].lower() for ln in head}
    if "record length" in keys and ("sample interval" in keys or "time" in keys):
        return "tektronix"
    return "generic"


def read_scope(path: str | os.PathLike[str] | Sequence[str | os.PathLike[str]], *,
               style: str = "auto", channels: Mapping[str, str | None] | None = None,
               scale: Mapping[str, float] | None = None, resample: bool = True,
               check_clipping: bool = True, encoding: str | None = None) -> Recording:
    """Read an oscilloscope CSV export as a relay experiment (``t`` in s, ``u``, ``y``).

    Parameters
    ----------
    path : path-like or sequence of path-like
        The export. Tektronix TDS/TBS1000 scopes write one file per channel: pass them all.
    style : {'auto', 'generic', 'rigol', 'tektronix', 'keysight'}, default 'auto'
        The vendor layout (module docstring); 'auto' recognises it from the first lines.
    channels : mapping, optional
        Which channel holds the relay output ``u`` and the process output ``y``; default
        ``{'u': 'CH1', 'y': 'CH2'}``. Names are matched loosely (``'CH2'``, ``'2'``,
        ``'chan2'`` are the same); for a generic export any column name works. Map ``u`` to
        None to read ``y`` only.
    scale : mapping, optional
        Factors applied to the channels, e.g. ``{'y': 10.0}`` for a 10:1 probe the scope was
        not told about; default 1.
    resample : bool, default True
        Resample irregular sampling onto a uniform grid (with a DataWarning).
    check_clipping : bool, default True
        Refuse a ``y`` clipped at the screen or ADC limits (see
        :func:`relaytune.signals.quality.detect_clipping`).
    encoding : str, optional
        Text encoding; default UTF-8 (or as marked by a byte-order mark).

    Returns
    -------
    Recording
        ``metadata`` holds ``source='oscilloscope'``, ``scope_style``, the preamble, the
        channel mapping, units, scale and how the time base was obtained.

    Raises
    ------
    InvalidParameterError
        If a file does not exist or an option is invalid.
    InvalidDataError
        If the layout is not the one asked for, a channel is missing (the message lists
        those present), a cell is not a number, the time axis is not in seconds, or the data
        fail the checks of :func:`~relaytune.io.read_experiment`.

    Warns
    -----
    DataWarning
        When rows were dropped or the data resampled, or ``y`` is mildly clipped.

    Examples
    --------
    >>> import tempfile, pathlib, numpy as np
    >>> p = pathlib.Path(tempfile.mkdtemp()) / "DS1Z.csv"
    >>> rows = "".join(f"{i},{(-1) ** (i // 10):.2e},{np.sin(i / 5):.2e},\\n" for i in range(60))
    >>> _ = p.write_text("X,CH1,CH2,Start,Increment,\\nSequence,Volt,Volt,-1.0e-03,2.0e-05\\n" + rows)
    >>> rec = read_scope(p)
    >>> rec.metadata["scope_style"], round(rec.dt, 9), round(float(rec.t[0]), 6)
    ('rigol', 2e-05, -0.001)
    """
    paths = _paths(path)
    if not isinstance(style, str) or style not in STYLES:
        raise InvalidParameterError(
            f"`style` must be one of {', '.join(repr(s) for s in STYLES)}; got {style!r}."
        )
    mapping = _check_channels(channels)
    factors = _check_scale(scale)
    tables = []
    for p in paths:
        lines = read_text(p, encoding=encoding).splitlines()
        found = _style_of(lines)
        use = found if style == "auto" else style
        if style != "auto" and style != "generic" and found != style:
            raise InvalidDataError(
                f"`path` {p.name!r} does not look like a {style} export (it looks "
                f"{'like a ' + found + ' export' if found != 'generic' else 'generic'}); "
                "pass style='auto' or the right style."
            )
        tables.append(_PARSERS[use](lines, f"`path` {p.name!r}"))
    table = _merge(tables, paths)
    source = f"`path` {paths[0].name!r}"
    factor = TIME_UNITS.get(table.time_unit)
    if factor is None:
        raise InvalidDataError(
            f"{source}: the horizontal axis is in {table.time_unit!r}, not a time unit; export "
            "the waveform against time (not an FFT or XY view)."
        )
    t = table.t if factor == 1.0 else table.t * factor
    dt = None if table.dt is None else table.dt * factor
    t, table.time_base = _time_base(t, dt, table.time_base, table.style)
    present = ", ".join(sorted(table.channels)) or "none"
    signals: dict[str, NDArray[np.float64]] = {}
    for role, name in mapping.items():
        if name is None:
            continue
        key = _channel_key(name)
        if key not in table.channels:
            raise InvalidDataError(
                f"{source}: `channels[{role!r}]` asks for {name!r}, which the export does not "
                f"hold; its channels are {present}. Map the channels, e.g. --u CH1 --y CH2."
            )
        values = table.channels[key]
        signals[role] = values * factors[role] if factors[role] != 1.0 else values
    check_finite(signals, table.labels, source)
    meta: dict[str, Any] = {
        "source": "oscilloscope", "scope_style": table.style,
        "scope_files": [str(p) for p in paths],
        "channels": {r: (None if n is None else _channel_key(n)) for r, n in mapping.items()},
        "units": {"t": "s", **{r: table.units.get(_channel_key(n), "") for r, n in mapping.items()
                               if n is not None}},
        "scale": {r: factors[r] for r in _ROLES}, "time_base": table.time_base,
        "preamble": table.preamble, "time_unit": "s",
    }
    if table.dt is not None:
        meta["sample_interval"] = dt
    read_info = {"file": str(paths[0]), "format": f"scope-{table.style}"}
    return validated_recording(t, signals, table.labels, source=source, name=paths[0].name,
                               resample=resample, check_clipping=check_clipping,
                               metadata=meta, read_info=read_info)


def _paths(path: Any) -> list[Path]:
    if isinstance(path, (str, os.PathLike)):
        return [existing_file(path)]
    if isinstance(path, Sequence) and path:
        return [existing_file(p, name=f"path[{i}]") for i, p in enumerate(path)]
    raise InvalidParameterError(f"`path` must be a file path or a list of them; got {path!r}.")


def _check_channels(channels: Mapping[str, str | None] | None) -> dict[str, str | None]:
    if channels is None:
        return dict(DEFAULT_CHANNELS)
    if not isinstance(channels, Mapping):
        raise InvalidParameterError(
            f"`channels` must be a mapping like {{'u': 'CH1', 'y': 'CH2'}}; got {channels!r}."
        )
    out: dict[str, str | None] = {}
    for role, name in channels.items():
        if role not in _ROLES:
            raise InvalidParameterError(f"`channels` keys must be 'u' and 'y'; got {role!r}.")
        if name is not None and (not isinstance(name, str) or not name.strip()):
            raise InvalidParameterError(
                f"`channels[{role!r}]` must be a channel name such as 'CH1'; got {name!r}."
            )
        out[role] = name
    if out.get("y") is None:
        raise InvalidParameterError("`channels` must name the channel of `y`, the process output.")
    out.setdefault("u", None)
    if out["u"] is not None and _channel_key(out["u"]) == _channel_key(out["y"]):
        raise InvalidParameterError(
            f"`channels` maps `u` and `y` to the same channel {out['y']!r}; they must differ."
        )
    return out


def _check_scale(scale: Mapping[str, float] | None) -> dict[str, float]:
    out = dict.fromkeys(_ROLES, 1.0)
    if scale is None:
        return out
    if not isinstance(scale, Mapping):
        raise InvalidParameterError(f"`scale` must be a mapping like {{'y': 10.0}}; got {scale!r}.")
    for role, value in scale.items():
        if role not in _ROLES:
            raise InvalidParameterError(f"`scale` keys must be 'u' and 'y'; got {role!r}.")
        v = as_float(f"scale[{role!r}]", value)
        if v == 0.0:
            raise InvalidParameterError(f"`scale[{role!r}]` must be non-zero; got {v!r}.")
        out[role] = v
    return out


def _time_base(t: NDArray[np.float64], dt: float | None, note: str,
               style: str) -> tuple[NDArray[np.float64], str]:
    """Replace printed (rounded) time stamps by the uniform grid they came from."""
    if style == "rigol" or t.size < 2:
        return t, note
    if dt is None:
        if style == "generic":
            return t, note  # a DAQ's time stamps may truly be irregular: keep them
        dt = float(t[-1] - t[0]) / (t.size - 1)
        how = "uniform grid fitted to the printed times"
    else:
        how = "uniform grid from the stated sample interval"
    if not (np.isfinite(dt) and dt > 0):
        return t, note
    grid = t[0] + dt * np.arange(t.size)
    dev = np.abs(t - grid)
    if np.all(np.isfinite(dev)) and float(dev.max()) <= 0.5 * dt:
        return grid, f"{how} (printed times within {float(dev.max()) / dt:.2g} sample of it)"
    return t, note


def _merge(tables: list[_Table], paths: list[Path]) -> _Table:
    if len(tables) == 1:
        return tables[0]
    base = tables[0]
    for p, tab in zip(paths[1:], tables[1:], strict=True):
        dt = base.dt or float(np.median(np.diff(base.t)))
        if tab.t.size != base.t.size or np.max(np.abs(tab.t - base.t)) > 0.5 * dt:
            raise InvalidDataError(
                f"`path` {p.name!r} has another time base ({tab.t.size} samples from "
                f"{tab.t[0]!r} s) than {paths[0].name!r} ({base.t.size} from {base.t[0]!r} s); "
                "combine only the channel files of one acquisition."
            )
        for name, values in tab.channels.items():
            if name in base.channels:
                raise InvalidDataError(
                    f"`path`: channel {name} appears in more than one file; pass each once."
                )
            base.channels[name] = values
        base.units.update(tab.units)
        base.preamble.update({f"{k} ({p.name})": v for k, v in tab.preamble.items()})
    return base


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def _unit_of(word: str) -> str:
    w = word.strip().lower()
    return _TIME_UNIT_WORDS.get(w, w)


def _parse_generic(lines: list[str], source: str) -> _Table:
    start = None
    for i, ln in enumerate(lines):
        if not ln.strip() or ln.lstrip().startswith("#"):
            continue
        delim = sniff_delimiter(ln)
        fields = [f for f in split_fields(ln, delim) if f != ""]
        if delim != ",":  # a decimal comma ('1,5') where fields are split by ';' or tab
            fields = [f.replace(",", ".") for f in fields]
        if len(fields) >= 2 and all(_is_number(f) for f in fields):
            start = i
            break
    if start is None:
        raise InvalidDataError(
            f"{source}: no rows of numbers found; is this an oscilloscope CSV export?"
        )
    delim = sniff_delimiter(lines[start])
    n_data = len(split_fields(lines[start], delim))
    header: list[str] | None = None
    units: list[str] | None = None
    k = start - 1
    candidates = []
    while k >= 0 and len(candidates) < 2:
        if lines[k].strip():
            candidates.append((k, split_fields(lines[k].lstrip("#"), delim)))
        k -= 1
    pre_end = start
    if candidates:
        k1, f1 = candidates[0]
        if len(candidates) == 2 and _looks_like_units(f1):
            units, (pre_end, header) = f1, candidates[1]
        else:
            header, pre_end = f1, k1
    if header is None or len(header) < 2:
        header = ["time"] + [f"CH{j}" for j in range(1, n_data)]
        pre_end = start
    n_fields = max(len(header), n_data)
    keys = [h.strip().lower() for h in header]
    t_col = next((j for j, key in enumerate(keys)
                  if key in _TIME_NAMES or re.sub(r"\s*[(\[].*$", "", key) in _TIME_NAMES), 0)
    names = {j: _channel_key(h) for j, h in enumerate(header) if j != t_col and h != ""}
    wanted = {"__t": t_col, **{names[j]: j for j in names}}
    numbers = range(start + 1, len(lines) + 1)
    body = lines[start:]
    while body and not body[-1].strip():
        body.pop()
    numbers = numbers[:len(body)]
    body, numbers, dropped = _trim_empty(body, numbers, delim, wanted)
    cols, labels = parse_columns(body, numbers, delim, n_fields, wanted, source)
    t_unit = _header_unit(header[t_col])
    if t_unit is not None:
        t_unit = _unit_of(t_unit)
    elif units is not None and t_col < len(units):
        t_unit = _unit_of(units[t_col])
    else:
        t_unit = "s"
    ch_units = {}
    for j, name in names.items():
        unit = _header_unit(header[j])
        ch_units[name] = unit if unit is not None else (
            units[j] if units and j < len(units) else "")
    table = _Table("generic", cols.pop("__t"), cols, labels, time_unit=t_unit, units=ch_units,
                   preamble=_preamble(lines[:pre_end]))
    _warn_dropped(dropped, source)
    return table


def _header_unit(name: str) -> str | None:
    """'time (s)' -> 's', 'CH1 [V]' -> 'V'; None without one ('X(CH1)' names a channel)."""
    if name.strip().upper().startswith("X("):
        return None
    m = re.search(r"[(\[]\s*([^)\]]+?)\s*[)\]]\s*$", name)
    return m.group(1) if m else None


def _looks_like_units(fields: list[str]) -> bool:
    words = [f.strip().lower() for f in fields if f.strip()]
    return bool(words) and all(w in _UNIT_WORDS for w in words)


def _preamble(lines: list[str]) -> dict[str, str]:
    out: dict[str, str] = {}
    for ln in lines:
        fields = [f for f in split_fields(ln.lstrip("#"), sniff_delimiter(ln)) if f != ""]
        if len(fields) >= 2 and not _is_number(fields[0]):
            out[fields[0]] = ",".join(fields[1:])
        elif len(fields) == 1 and not _is_number(fields[0]):
            out.setdefault(fields[0], "")
    return out


def _trim_empty(body: list[str], numbers: Sequence[int], delim: str | None,
                wanted: dict[str, int]) -> tuple[list[str], Sequence[int], int]:
    """Drop rows with empty channel cells at the start and end of a record (not acquired)."""

    def empty(ln: str) -> bool:
        f = split_fields(ln, delim)
        return any(j >= len(f) or f[j] == "" for j in wanted.values())

    a, b = 0, len(body)
    while a < b and empty(body[a]):
        a += 1
    while b > a and empty(body[b - 1]):
        b -= 1
    return body[a:b], numbers[a:b], a + len(body) - b


def _warn_dropped(dropped: int, source: str) -> None:
    if dropped:
        warnings.warn(
            f"{source}: dropped {dropped} row(s) with empty channel cells at the start or end "
            "of the record (samples the scope had not acquired)",
            DataWarning, stacklevel=4,
        )


def _parse_rigol(lines: list[str], source: str) -> _Table:
    if len(lines) < 3:
        raise InvalidDataError(f"{source}: a Rigol export needs 2 header lines and data rows.")
    delim = sniff_delimiter(lines[0])
    head = split_fields(lines[0], delim)
    meta = split_fields(lines[1], delim)
    low = [h.lower() for h in head]
    try:
        i_start, i_inc = low.index("start"), low.index("increment")
        start, inc = float(meta[i_start]), float(meta[i_inc])
    except (ValueError, IndexError):
        raise InvalidDataError(
            f"{source}: line 2 must give the Start and Increment values under the "
            f"'Start' and 'Increment' headers (a DS1000Z export); got {lines[1]!r}."
        ) from None
    if not (np.isfinite(start) and np.isfinite(inc) and inc > 0):
        raise InvalidDataError(
            f"{source}: the Increment (sample interval) must be a positive number; got {inc!r}."
        )
    names = {j: _channel_key(head[j]) for j in range(1, i_start) if head[j]}
    units = {names[j]: (meta[j] if j < len(meta) else "") for j in names}
    wanted = {"__x": 0, **{names[j]: j for j in names}}
    body = lines[2:]
    numbers = range(3, len(lines) + 1)
    while body and not body[-1].strip():
        body.pop()
    numbers = numbers[:len(body)]
    body, numbers, dropped = _trim_empty(body, numbers, delim, wanted)
    cols, labels = parse_columns(body, numbers, delim, len(head), wanted, source)
    x = cols.pop("__x")
    t = start + x * inc
    _warn_dropped(dropped, source)
    return _Table("rigol", t, cols, labels, units=units, dt=inc,
                  preamble={"Start": meta[i_start], "Increment": meta[i_inc]},
                  time_base="Start + X * Increment")


def _parse_keysight(lines: list[str], source: str) -> _Table:
    if len(lines) < 3:
        raise InvalidDataError(f"{source}: a Keysight export needs 2 header lines and data rows.")
    delim = sniff_delimiter(lines[0])
    head = split_fields(lines[0], delim)
    units_row = split_fields(lines[1], delim)
    if head[0].lower() != "x-axis":
        raise InvalidDataError(f"{source}: line 1 must start with 'x-axis' (Keysight layout).")
    names = {j: _channel_key(head[j]) for j in range(1, len(head)) if head[j]}
    wanted = {"__t": 0, **{names[j]: j for j in names}}
    body = lines[2:]
    numbers = range(3, len(lines) + 1)
    while body and not body[-1].strip():
        body.pop()
    numbers = numbers[:len(body)]
    body, numbers, dropped = _trim_empty(body, numbers, delim, wanted)
    cols, labels = parse_columns(body, numbers, delim, len(head), wanted, source)
    units = {names[j]: (units_row[j] if j < len(units_row) else "") for j in names}
    _warn_dropped(dropped, source)
    return _Table("keysight", cols.pop("__t"), cols, labels,
                  time_unit=_unit_of(units_row[0]) if units_row else "s", units=units)


def _parse_tektronix(lines: list[str], source: str) -> _Table:
    first = split_fields(lines[0].lstrip("#"), sniff_delimiter(lines[0]))
    if first and first[0].lower() == "record length" and len(first) >= 5 \
            and _is_number(first[3]) and _is_number(first[4]):
        return _parse_tek_classic(lines, source)
    return _parse_tek_mdo(lines, source)


def _parse_tek_classic(lines: list[str], source: str) -> _Table:
    """TDS/TBS1000: key, value, unit/blank, time, value, blank (six columns per channel)."""
    delim = sniff_delimiter(lines[0])
    n_fields = len(split_fields(lines[0], delim))
    blocks = max(1, (n_fields + 1) // 6)
    body = list(lines)
    numbers = range(1, len(lines) + 1)
    while body and not body[-1].strip():
        body.pop()
    numbers = numbers[:len(body)]
    preambles: list[dict[str, str]] = [{} for _ in range(blocks)]
    for ln in body[:40]:
        f = split_fields(ln, delim)
        for b in range(blocks):
            if 6 * b + 1 < len(f) and f[6 * b]:
                preambles[b][f[6 * b]] = f[6 * b + 1]
    names = [_channel_key(preambles[b].get("Source", f"CH{b + 1}")) for b in range(blocks)]
    wanted = {"__t": 3}
    for b, name in enumerate(names):
        wanted[name] = 6 * b + 4
    cols, labels = parse_columns(body, numbers, delim, n_fields, wanted, source)
    pre = preambles[0]
    dt = None
    si = pre.get("Sample Interval")
    if si is not None and _is_number(si) and float(si) > 0:
        dt = float(si)
    units = {names[b]: preambles[b].get("Vertical Units", "") for b in range(blocks)}
    flat = {k: v for b in range(blocks) for k, v in
            ((f"{key} ({names[b]})" if blocks > 1 else key, val)
             for key, val in preambles[b].items())}
    return _Table("tektronix", cols.pop("__t"), cols, labels,
                  time_unit=_unit_of(pre.get("Horizontal Units", "s")), units=units,
                  preamble=flat, dt=dt)


def _parse_tek_mdo(lines: list[str], source: str) -> _Table:
    """MDO/MSO/TBS2000: key,value preamble rows, 'Label' row, 'TIME,CH1,CH2' header, data."""
    k = None
    for i, ln in enumerate(lines[:200]):
        f = split_fields(ln.lstrip("#"), sniff_delimiter(ln))
        if f and f[0].upper() == "TIME":
            k = i
            break
    if k is None:
        # other vendors (Siglent, Owon) share the preamble keys but not the header row
        table = _parse_generic(lines, source)
        table.style = "generic"
        return table
    delim = sniff_delimiter(lines[k])
    head = split_fields(lines[k].lstrip("#"), delim)
    names = {j: _channel_key(head[j]) for j in range(1, len(head)) if head[j]}
    pre = _preamble(lines[:k])
    vunits = pre.get("Vertical Units", "").split(",")
    units = {names[j]: (vunits[j - 1] if j - 1 < len(vunits) else vunits[0]) for j in names}
    wanted = {"__t": 0, **{names[j]: j for j in names}}
    body = lines[k + 1:]
    numbers = range(k + 2, len(lines) + 1)
    while body and not body[-1].strip():
        body.pop()
    numbers = numbers[:len(body)]
    body, numbers, dropped = _trim_empty(body, numbers, delim, wanted)
    cols, labels = parse_columns(body, numbers, delim, len(head), wanted, source)
    dt = None
    si = pre.get("Sample Interval", "").split(",")[0]
    if _is_number(si) and float(si) > 0:
        dt = float(si)
    _warn_dropped(dropped, source)
    return _Table("tektronix", cols.pop("__t"), cols, labels,
                  time_unit=_unit_of(pre.get("Horizontal Units", "s").split(",")[0]),
                  units=units, preamble=pre, dt=dt)


_PARSERS = {
    "generic": _parse_generic,
    "rigol": _parse_rigol,
    "keysight": _parse_keysight,
    "tektronix": _parse_tektronix,
}
