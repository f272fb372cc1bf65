"""The physical units of a recording's signals, for axis labels and tables.

Time is always seconds (:func:`relaytune.io.read_experiment` converts it). The units of
``y`` and ``u`` come, first found first, from

1. what the caller says (``relaytune report --units y=degC,u=%``, :func:`parse_units`);
2. the recording's metadata ``units`` mapping (the JSON sidecar's ``"units":
   {"y": "°C", "u": "%"}``; ``relaytune import-scope`` writes the oscilloscope's units);
3. a unit in the column headers read from the file (``T_oven [°C]``, ``power (%)``).

A unit that is not known anywhere stays None; figures then label it ``a.u.``.

Examples
--------
>>> from relaytune.signals import Recording
>>> rec = Recording(t=[0, 1, 2], y=[0, 1, 0], metadata={"units": {"y": "°C"}})
>>> signal_units(rec)
{'t': 's', 'y': '°C', 'u': None}
>>> signal_units(rec, parse_units("u=%"))
{'t': 's', 'y': '°C', 'u': '%'}
"""

from __future__ import annotations

import dataclasses
import re
from collections.abc import Mapping
from typing import Any

from relaytune.exceptions import InvalidParameterError
from relaytune.signals import Recording

__all__ = ["UNIT_SIGNALS", "parse_units", "signal_units", "with_units"]

#: signals whose unit can be given (time is always seconds)
UNIT_SIGNALS = ("y", "u")
_HEADER_UNIT = re.compile(r"[(\[]\s*([^()\[\]]+?)\s*[)\]]\s*$")
_MAX_UNIT = 24


def _check_unit(name: str, unit: Any) -> str:
    text = str(unit).strip()
    if not text or len(text) > _MAX_UNIT or any(c in text for c in "\n\r\t,=<>&$\"'"):
        raise InvalidParameterError(
            f"`units` for {name!r} must be a short unit such as '°C', 'V' or '%' (1 to {_MAX_UNIT} "
            f"characters, no comma, '=', '$', quotes or angle brackets); got {unit!r}."
        )
    return text


def parse_units(text: str) -> dict[str, str]:
    """Parse ``'y=°C,u=%'`` into ``{'y': '°C', 'u': '%'}``.

    Raises
    ------
    InvalidParameterError
        For a signal other than ``y`` or ``u``, a missing ``=``, or an unusable unit.

    Examples
    --------
    >>> parse_units("y=degC, u=%")
    {'y': 'degC', 'u': '%'}
    """
    out: dict[str, str] = {}
    for part in str(text).split(","):
        if not part.strip():
            continue
        name, sep, unit = part.partition("=")
        name = name.strip()
        if not sep or name not in UNIT_SIGNALS:
            raise InvalidParameterError(
                f"`--units` must be like 'y=°C,u=%' (signals {', '.join(UNIT_SIGNALS)}; time is "
                f"always s); got {text!r}."
            )
        out[name] = _check_unit(name, unit)
    return out


def _header_units(meta: Mapping[str, Any]) -> dict[str, str]:
    read = meta.get("read")
    cols = read.get("columns") if isinstance(read, Mapping) else None
    out: dict[str, str] = {}
    if isinstance(cols, Mapping):
        for role, header in cols.items():
            m = _HEADER_UNIT.search(str(header))
            if m and role in UNIT_SIGNALS:
                out[str(role)] = m.group(1)
    return out


def signal_units(recording: Recording, overrides: Mapping[str, str] | None = None
                 ) -> dict[str, str | None]:
    """``{'t': 's', 'y': unit or None, 'u': unit or None}`` of `recording` (see the module notes)."""
    meta = dict(recording.metadata)
    given = meta.get("units")
    stored = given if isinstance(given, Mapping) else {}
    out: dict[str, str | None] = {"t": "s"}
    headers = _header_units(meta)
    for name in UNIT_SIGNALS:
        for source in (overrides or {}, stored, headers):
            value = source.get(name)
            if value:
                try:
                    out[name] = _check_unit(name, value)
                except InvalidParameterError:
                    continue  # an unusable stored unit is ignored, not fatal
                break
        else:
            out[name] = None
    return out


def with_units(recording: Recording, units: Mapping[str, str]) -> Recording:
    """`recording` with ``metadata['units']`` updated by `units` (a :func:`parse_units` mapping).

    Examples
    --------
    >>> from relaytune.signals import Recording
    >>> rec = with_units(Recording(t=[0, 1], y=[0, 1]), {"y": "V"})
    >>> dict(rec.metadata)["units"]
    {'y': 'V'}
    """
    meta = dict(recording.metadata)
    stored = dict(meta.get("units") or {}) if isinstance(meta.get("units"), Mapping) else {}
    stored.update({k: _check_unit(k, v) for k, v in units.items()})
    meta["units"] = stored
    return dataclasses.replace(recording, metadata=meta)
