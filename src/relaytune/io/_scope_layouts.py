"""Vendor layouts of oscilloscope CSV exports (the parsers behind :func:`relaytune.io.read_scope`).

Each parser turns the lines of one export into a :class:`Table`: time, channels by
normalised name ('CH1', 'CH2'), units, preamble, and the sample interval when stated.
"""

from __future__ import annotations

import re
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from relaytune.exceptions import DataWarning, InvalidDataError
from relaytune.io._text import parse_columns, sniff_delimiter, split_fields

__all__ = ["PARSERS", "Table", "channel_key", "style_of"]

_TIME_NAMES = ("time", "t", "x", "x-axis", "xaxis", "second", "seconds", "sec", "s")
_TIME_UNIT_WORDS = {"s": "s", "sec": "s", "second": "s", "seconds": "s", "ms": "ms",
                    "us": "us", "µs": "µs", "μs": "µs", "ns": "ns"}
_UNIT_WORDS = {"s", "sec", "second", "seconds", "ms", "us", "µs", "ns", "v", "volt", "volts",
               "mv", "a", "amp", "ampere", "ma", "div", "sequence", "points", "samples", "w",
               "°c", "degc", "c", "k", "pa", "bar", "%", "hz", "db", "(v)", "(s)", "arb"}
_CHANNEL = re.compile(r"^(?:X\()?(?:CH|CHAN|CHANNEL|C)?\s*(\d+)\)?$")


@dataclass
class Table:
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


def channel_key(name: str) -> str:
    """Normalise a channel name: 'CH1', 'ch1', '1', 'CHAN1', 'X(CH1)', 'CH1 (V)' -> 'CH1'."""
    text = name.strip().strip('"').strip()
    text = re.sub(r"\s*[(\[][^)\]]*[)\]]\s*$", "", text) if not text.upper().startswith("X(") \
        else text
    m = _CHANNEL.match(text.upper())
    return f"CH{int(m.group(1))}" if m else text.upper()


def style_of(lines: list[str]) -> str:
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


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def _unit_of(word: str) -> str:
    w = word.strip().lower()
    return _TIME_UNIT_WORDS.get(w, w)


def _parse_generic(lines: list[str], source: str) -> Table:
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
    candidates: list[tuple[int, list[str]]] = []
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
    names = {j: channel_key(h) for j, h in enumerate(header) if j != t_col and h != ""}
    wanted = {"__t": t_col, **{names[j]: j for j in names}}
    numbers: Sequence[int] = range(start + 1, len(lines) + 1)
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
    table = Table("generic", cols.pop("__t"), cols, labels, time_unit=t_unit, units=ch_units,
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


def _parse_rigol(lines: list[str], source: str) -> Table:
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
    names = {j: channel_key(head[j]) for j in range(1, i_start) if head[j]}
    units = {names[j]: (meta[j] if j < len(meta) else "") for j in names}
    wanted = {"__x": 0, **{names[j]: j for j in names}}
    body = lines[2:]
    numbers: Sequence[int] = range(3, len(lines) + 1)
    while body and not body[-1].strip():
        body.pop()
    numbers = numbers[:len(body)]
    body, numbers, dropped = _trim_empty(body, numbers, delim, wanted)
    cols, labels = parse_columns(body, numbers, delim, len(head), wanted, source)
    x = cols.pop("__x")
    t = start + x * inc
    _warn_dropped(dropped, source)
    return Table("rigol", t, cols, labels, units=units, dt=inc,
                  preamble={"Start": meta[i_start], "Increment": meta[i_inc]},
                  time_base="Start + X * Increment")


def _parse_keysight(lines: list[str], source: str) -> Table:
    if len(lines) < 3:
        raise InvalidDataError(f"{source}: a Keysight export needs 2 header lines and data rows.")
    delim = sniff_delimiter(lines[0])
    head = split_fields(lines[0], delim)
    units_row = split_fields(lines[1], delim)
    if head[0].lower() != "x-axis":
        raise InvalidDataError(f"{source}: line 1 must start with 'x-axis' (Keysight layout).")
    names = {j: channel_key(head[j]) for j in range(1, len(head)) if head[j]}
    wanted = {"__t": 0, **{names[j]: j for j in names}}
    body = lines[2:]
    numbers: Sequence[int] = range(3, len(lines) + 1)
    while body and not body[-1].strip():
        body.pop()
    numbers = numbers[:len(body)]
    body, numbers, dropped = _trim_empty(body, numbers, delim, wanted)
    cols, labels = parse_columns(body, numbers, delim, len(head), wanted, source)
    units = {names[j]: (units_row[j] if j < len(units_row) else "") for j in names}
    _warn_dropped(dropped, source)
    return Table("keysight", cols.pop("__t"), cols, labels,
                  time_unit=_unit_of(units_row[0]) if units_row else "s", units=units)


def _parse_tektronix(lines: list[str], source: str) -> Table:
    first = split_fields(lines[0].lstrip("#"), sniff_delimiter(lines[0]))
    if first and first[0].lower() == "record length" and len(first) >= 5 \
            and _is_number(first[3]) and _is_number(first[4]):
        return _parse_tek_classic(lines, source)
    return _parse_tek_mdo(lines, source)


def _parse_tek_classic(lines: list[str], source: str) -> Table:
    """TDS/TBS1000: key, value, unit/blank, time, value, blank (six columns per channel)."""
    delim = sniff_delimiter(lines[0])
    n_fields = len(split_fields(lines[0], delim))
    blocks = max(1, (n_fields + 1) // 6)
    body = list(lines)
    numbers: Sequence[int] = range(1, len(lines) + 1)
    while body and not body[-1].strip():
        body.pop()
    numbers = numbers[:len(body)]
    preambles: list[dict[str, str]] = [{} for _ in range(blocks)]
    for ln in body[:40]:
        f = split_fields(ln, delim)
        for b in range(blocks):
            if 6 * b + 1 < len(f) and f[6 * b]:
                preambles[b][f[6 * b]] = f[6 * b + 1]
    names = [channel_key(preambles[b].get("Source", f"CH{b + 1}")) for b in range(blocks)]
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
    return Table("tektronix", cols.pop("__t"), cols, labels,
                  time_unit=_unit_of(pre.get("Horizontal Units", "s")), units=units,
                  preamble=flat, dt=dt)


def _parse_tek_mdo(lines: list[str], source: str) -> Table:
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
    names = {j: channel_key(head[j]) for j in range(1, len(head)) if head[j]}
    pre = _preamble(lines[:k])
    vunits = pre.get("Vertical Units", "").split(",")
    units = {names[j]: (vunits[j - 1] if j - 1 < len(vunits) else vunits[0]) for j in names}
    wanted = {"__t": 0, **{names[j]: j for j in names}}
    body = lines[k + 1:]
    numbers: Sequence[int] = range(k + 2, len(lines) + 1)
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
    return Table("tektronix", cols.pop("__t"), cols, labels,
                  time_unit=_unit_of(pre.get("Horizontal Units", "s").split(",")[0]),
                  units=units, preamble=pre, dt=dt)


PARSERS = {
    "generic": _parse_generic,
    "rigol": _parse_rigol,
    "keysight": _parse_keysight,
    "tektronix": _parse_tektronix,
}
