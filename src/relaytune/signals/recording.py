"""The common container of a recorded relay experiment: sampled ``t, y`` (and ``u``)."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from relaytune._validation import as_signal
from relaytune.exceptions import InvalidDataError
from relaytune.signals.info import ExperimentInfo

__all__ = ["Recording", "check_time"]


def _seconds(t: NDArray[Any]) -> NDArray[np.float64]:
    """Times as float seconds; datetimes become seconds since the first sample."""
    if np.issubdtype(t.dtype, np.datetime64):
        ns = t.astype("datetime64[ns]").astype(np.int64)
        return (ns - ns[0]).astype(np.float64) * 1e-9
    return np.asarray(t, dtype=np.float64)


def check_time(t: ArrayLike, *, name: str = "t") -> NDArray[np.float64]:
    """Return `t` as a strictly increasing finite float array.

    Raises
    ------
    InvalidDataError
        If `t` is not finite, has fewer than 2 samples, or is not strictly
        increasing (unsorted or duplicated time stamps are named with their index).
    """
    arr = as_signal(name, t)
    if arr.size < 2:
        raise InvalidDataError(f"`{name}` must have at least 2 samples; got {arr.size}.")
    dt = np.diff(arr)
    if np.any(dt <= 0):
        i = int(np.flatnonzero(dt <= 0)[0])
        what = "duplicated" if dt[i] == 0 else "decreasing (unsorted)"
        raise InvalidDataError(
            f"`{name}` must be strictly increasing; it is {what} at index {i + 1} "
            f"({arr[i]!r} then {arr[i + 1]!r}). Sort the rows and drop duplicate time stamps."
        )
    return arr


@dataclass(frozen=True, slots=True)
class Recording:
    """A recorded (or simulated) experiment: time, process output, relay output.

    Parameters
    ----------
    t : array_like, shape (n,)
        Sample times in seconds, strictly increasing.
    y : array_like, shape (n,)
        Measured process output (plant-output units).
    u : array_like, shape (n,), optional
        Plant input (relay output plus any PID), plant-input units.
    r : array_like, shape (n,), optional
        Setpoint.
    y_true : array_like, shape (n,), optional
        Noise-free output, when known (simulations).
    metadata : mapping
        Provenance: ``source``, units, relay settings, plant spec, ...

    Examples
    --------
    >>> from relaytune.signals import Recording
    >>> rec = Recording(t=[0.0, 0.1, 0.2], y=[0.0, 0.5, 0.2])
    >>> rec.n, round(rec.dt, 3)
    (3, 0.1)
    """

    t: NDArray[np.float64]
    y: NDArray[np.float64]
    u: NDArray[np.float64] | None = None
    r: NDArray[np.float64] | None = None
    y_true: NDArray[np.float64] | None = None
    metadata: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        t = check_time(self.t)
        object.__setattr__(self, "t", t)
        for name in ("y", "u", "r", "y_true"):
            val = getattr(self, name)
            if val is not None:
                arr = as_signal(name, val, n=t.size)
                arr.setflags(write=False)
                object.__setattr__(self, name, arr)
        t.setflags(write=False)
        object.__setattr__(self, "metadata", MappingProxyType(dict(self.metadata)))

    @classmethod
    def from_frame(cls, frame: Any, *, columns: Mapping[str, str] | None = None,
                   metadata: Mapping[str, Any] | None = None) -> Recording:
        """A recording from a pandas DataFrame (or any mapping of column name to array).

        Parameters
        ----------
        frame : DataFrame or mapping
            Columns of equal length. A datetime time column (or a ``DatetimeIndex``
            when no time column is named) becomes seconds since the first sample.
        columns : mapping, optional
            Signal -> column name, keys among ``t, y, u, r, y_true``; by default the
            columns named ``t`` (or ``time``), ``y``, ``u``, ``r`` and ``y_true``
            (case-insensitive).
        metadata : mapping, optional
            Stored as the recording's metadata (e.g. ``{"relay": {"hysteresis": 0.1}}``).

        Examples
        --------
        >>> import pandas as pd
        >>> rec = Recording.from_frame(pd.DataFrame({"time": [0.0, 0.1, 0.2], "y": [0, 1, 0]}))
        >>> rec.n, rec.u is None
        (3, True)
        """
        names = list(frame.keys()) if hasattr(frame, "keys") else []
        lower = {str(n).strip().lower(): n for n in names}
        defaults = {"t": ("t", "time"), "y": ("y",), "u": ("u",), "r": ("r",), "y_true": ("y_true",)}
        roles: dict[str, Any] = {}
        for role, candidates in defaults.items():
            if columns is not None and role in columns:
                if columns[role] not in names:
                    raise InvalidDataError(
                        f"`columns[{role!r}]` names the column {columns[role]!r}, which the frame does "
                        f"not have; its columns are {', '.join(map(repr, names))}."
                    )
                roles[role] = columns[role]
                continue
            hit = next((lower[c] for c in candidates if c in lower), None)
            if hit is not None:
                roles[role] = hit
        if "y" not in roles:
            raise InvalidDataError(
                f"no column for `y` (the process output) among {', '.join(map(repr, names))}; pass "
                "columns={'y': '<column name>'}."
            )
        if "t" in roles:
            t = _seconds(np.asarray(frame[roles["t"]]))
        elif hasattr(frame, "index") and np.issubdtype(np.asarray(frame.index).dtype, np.datetime64):
            t = _seconds(np.asarray(frame.index))
        else:
            raise InvalidDataError(
                f"no time column (`t` or `time`) among {', '.join(map(repr, names))} and no datetime "
                "index; pass columns={'t': '<column name>'}."
            )
        arrays = {role: np.asarray(frame[col], dtype=np.float64) for role, col in roles.items() if role != "t"}
        return cls(t=t, **arrays, metadata=dict(metadata or {}))

    @property
    def info(self) -> ExperimentInfo:
        """What the metadata states about the experiment (relay, operating point, units)."""
        return ExperimentInfo.from_metadata(self.metadata)

    @property
    def n(self) -> int:
        """Number of samples."""
        return int(self.t.size)

    @property
    def dt(self) -> float:
        """Median sample interval in seconds."""
        return float(np.median(np.diff(self.t)))

    @property
    def duration(self) -> float:
        """``t[-1] - t[0]`` in seconds."""
        return float(self.t[-1] - self.t[0])
