"""What a recording's metadata says about its experiment, as a typed record.

A recording's ``metadata`` is whatever its writer put in the sidecar: relaytune's
simulator, an oscilloscope import, a rig's firmware, or a hand-made JSON.
:class:`ExperimentInfo` reads the parts the analysis relies on (relay settings,
operating point, switching, units) in one place, tolerating absent or malformed
entries (they read as unknown), so that no other module parses metadata by key.

Examples
--------
>>> from relaytune.signals import ExperimentInfo
>>> info = ExperimentInfo.from_metadata({"relay": {"amplitude": 2, "switching": "exact"},
...                                      "settings": {"operating_point": [0.0, 25.0]}})
>>> info.relay.amplitude, info.relay.switching, info.operating_point
(2.0, 'analog', (0.0, 25.0))
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

__all__ = ["SWITCHING", "ExperimentInfo", "RelaySettings", "normalize_switching"]

#: how the relay decided: at the crossing (analog comparator) or at the samples (firmware)
SWITCHING = ("analog", "sample")
_SWITCHING_ALIASES = {
    "analog": "analog", "exact": "analog", "continuous": "analog", "comparator": "analog",
    "sample": "sample", "samples": "sample", "sampled": "sample", "digital": "sample",
}


def normalize_switching(value: Any) -> str | None:
    """``'analog'``, ``'sample'`` or None (unknown) for a switching label of any writer.

    Examples
    --------
    >>> normalize_switching("exact"), normalize_switching("Digital"), normalize_switching(3)
    ('analog', 'sample', None)
    """
    if not isinstance(value, str):
        return None
    return _SWITCHING_ALIASES.get(value.strip().lower())


def _num(value: Any) -> float | None:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return None
    value = float(value)
    return value if math.isfinite(value) else None


def _pair(value: Any) -> tuple[float, float] | None:
    if not isinstance(value, (list, tuple)) or len(value) != 2:
        return None
    a, b = _num(value[0]), _num(value[1])
    return None if a is None or b is None else (a, b)


def _dict(value: Any) -> Mapping[str, Any]:
    return value if isinstance(value, Mapping) else {}


@dataclass(frozen=True, slots=True)
class RelaySettings:
    """The relay as the experiment's writer describes it (None: not stated).

    Attributes
    ----------
    amplitude, hysteresis, bias : float or None
        Relay height ``h`` (input units), hysteresis ``eps`` (output units) and bias.
    high, low : float or None
        The two output levels.
    switching : {'analog', 'sample'} or None
        Whether the relay switched at the crossing or was decided at the samples.
    """

    amplitude: float | None = None
    hysteresis: float | None = None
    bias: float | None = None
    high: float | None = None
    low: float | None = None
    switching: str | None = None


@dataclass(frozen=True, slots=True)
class ExperimentInfo:
    """The experiment described by a recording's metadata (None: not stated).

    Attributes
    ----------
    source : str or None
        Who wrote the record (``'relaytune.simulate'``, ``'oscilloscope'``, a rig name, ...).
    plant : str or None
        Plant spec of a simulated or otherwise known plant.
    relay : RelaySettings
    operating_point : (float, float) or None
        ``(u0, y0)``: plant input and output at rest.
    setpoint : float or None
        The relay's switching centre on ``y``.
    pid : mapping or None
        Gains ``kp, ki, kd`` (and ``tf``) of a PID in parallel with the relay.
    sample_period : float or None
        The recorder's (or controller's) sample period in seconds.
    units : mapping
        Units of the signals (keys ``t``, ``u``, ``y`` where stated).
    file : str or None
        The file the record was read from.
    """

    source: str | None = None
    plant: str | None = None
    relay: RelaySettings = field(default_factory=RelaySettings)
    operating_point: tuple[float, float] | None = None
    setpoint: float | None = None
    pid: Mapping[str, float] | None = None
    sample_period: float | None = None
    units: Mapping[str, str] = field(default_factory=dict)
    file: str | None = None

    @classmethod
    def from_metadata(cls, metadata: Mapping[str, Any]) -> ExperimentInfo:
        """Read what `metadata` states; malformed entries read as unknown."""
        meta = _dict(metadata)
        relay = _dict(meta.get("relay"))
        settings = _dict(meta.get("settings"))
        op = _pair(settings.get("operating_point", meta.get("operating_point")))
        pid_meta = _dict(meta.get("pid"))
        pid = {k: v for k in ("kp", "ki", "kd", "tf") if (v := _num(pid_meta.get(k))) is not None}
        units = {k: str(v) for k, v in _dict(meta.get("units")).items() if isinstance(v, str)}
        time_unit = meta.get("time_unit")
        if isinstance(time_unit, str) and "t" not in units:
            units["t"] = time_unit
        source = meta.get("source")
        plant = meta.get("plant")
        file = _dict(meta.get("read")).get("file", meta.get("path"))
        return cls(
            source=source if isinstance(source, str) else None,
            plant=plant if isinstance(plant, str) and ":" in plant else None,
            relay=RelaySettings(
                amplitude=_num(relay.get("amplitude")), hysteresis=_num(relay.get("hysteresis")),
                bias=_num(relay.get("bias")), high=_num(relay.get("high")), low=_num(relay.get("low")),
                switching=normalize_switching(relay.get("switching", meta.get("switching"))),
            ),
            operating_point=op,
            setpoint=_num(settings.get("setpoint", meta.get("setpoint"))),
            pid=pid if {"kp", "ki", "kd"} <= set(pid) else None,
            sample_period=_num(settings.get("sample_period", settings.get("dt", meta.get("sample_period")))),
            units=units,
            file=file if isinstance(file, str) else None,
        )
