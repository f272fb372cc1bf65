"""Oscilloscope CSV exports (Rigol, Tektronix, Keysight, generic) as relay experiments.

A bench relay test is usually captured on a two-channel oscilloscope: one probe on the
relay (comparator) output ``u``, one on the process output ``y``. Each vendor writes its
own CSV layout; :func:`read_scope` recognises them and returns the same
:class:`~relaytune.signals.Recording` as every other source, validated like
:func:`~relaytune.io.read_experiment` (finite, sorted, long enough, not clipped).

Layouts (see ``examples/scope/README.md`` for the sources):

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
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from relaytune._validation import as_float
from relaytune.exceptions import InvalidDataError, InvalidParameterError
from relaytune.io._scope_layouts import PARSERS, Table, channel_key, style_of
from relaytune.io._text import check_finite, existing_file, read_text
from relaytune.io.files import TIME_UNITS, validated_recording
from relaytune.signals import Recording

__all__ = ["DEFAULT_CHANNELS", "STYLES", "detect_scope_style", "read_scope"]

STYLES = ("auto", "generic", "rigol", "tektronix", "keysight")
#: relay output on channel 1, process output on channel 2 (the reference's bench)
DEFAULT_CHANNELS: Mapping[str, str] = {"u": "CH1", "y": "CH2"}
_ROLES = ("u", "y")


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
    return style_of(read_text(p, encoding=encoding).splitlines())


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
        found = style_of(lines)
        use = found if style == "auto" else style
        if style != "auto" and style != "generic" and found != style:
            raise InvalidDataError(
                f"`path` {p.name!r} does not look like a {style} export (it looks "
                f"{'like a ' + found + ' export' if found != 'generic' else 'generic'}); "
                "pass style='auto' or the right style."
            )
        tables.append(PARSERS[use](lines, f"`path` {p.name!r}"))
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
        key = channel_key(name)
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
        "channels": {r: (None if n is None else channel_key(n)) for r, n in mapping.items()},
        "units": {"t": "s", **{r: table.units.get(channel_key(n), "") for r, n in mapping.items()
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
    y = out.get("y")
    if y is None:
        raise InvalidParameterError("`channels` must name the channel of `y`, the process output.")
    u = out.setdefault("u", None)
    if u is not None and channel_key(u) == channel_key(y):
        raise InvalidParameterError(
            f"`channels` maps `u` and `y` to the same channel {y!r}; they must differ."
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


def _merge(tables: list[Table], paths: list[Path]) -> Table:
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
