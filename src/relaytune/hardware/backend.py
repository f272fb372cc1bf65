"""What a rig is to relaytune: the :class:`Backend` protocol and the data it exchanges.

A backend connects :func:`relaytune.hardware.acquire` to one rig. Two ship with relaytune:
:class:`~relaytune.hardware.serial.SerialBackend` (a board running the relaytune firmware, or
the emulator) and :class:`~relaytune.hardware.host_loop.HostRelayBackend` (any instrument
you can read and write from Python -- a DAQ card, a PLC over Modbus -- with the relay decided
on the host). Anything with the seven methods below is a backend too.

Units: everything here is in process units (the plant input ``u`` and output ``y`` as the
user calibrated them); a backend converts to whatever its hardware speaks.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Protocol, runtime_checkable

import numpy as np
from numpy.typing import NDArray

from relaytune._validation import as_float, check_choice, check_nonnegative, check_positive
from relaytune.exceptions import InvalidParameterError
from relaytune.relay import PID, Relay

__all__ = ["MODES", "Backend", "Limits", "RigConfig", "RigEvent", "RigInfo", "RigRead", "RigSetup"]

#: acquisition modes -> what the rig does
MODES: dict[str, str] = {
    "relay": "the rig runs the relay (with hysteresis and bias) at its sample period",
    "online": "the rig runs the relay plus a PID in parallel (the online scheme)",
    "logger": "an external relay (e.g. an analog comparator) drives the process; the rig "
              "only samples u and y",
    "host": "the host decides the output each sample and writes it",
}


def check_pair(name: str, value: Any, *, ordered: bool = True) -> tuple[float, float]:
    """`value` as a pair of finite floats (``low < high`` when `ordered`)."""
    try:
        lo, hi = value
    except (TypeError, ValueError):
        raise InvalidParameterError(f"`{name}` must be a pair of numbers; got {value!r}.") from None
    lo, hi = as_float(f"{name}[0]", lo), as_float(f"{name}[1]", hi)
    if ordered and not lo < hi:
        raise InvalidParameterError(f"`{name}` must satisfy low < high; got ({lo}, {hi}).")
    return lo, hi


def _opt_pair(name: str, value: Any) -> tuple[float, float] | None:
    return None if value is None else check_pair(name, value)


@dataclass(frozen=True, slots=True)
class Limits:
    """The limits that end a run in the safe state (every one is recorded in the sidecar).

    Parameters
    ----------
    output : (float, float), optional
        Bounds of the plant input; relay levels must lie inside, the PID is clamped to them.
        Default: the rig's whole output range.
    safe_output : float, optional
        The output of the safe state (heater off, valve closed, ...). Default: the rig's.
    process_value : (float, float), optional
        The run ends at once when y leaves this range.
    max_time : float
        Longest test, seconds (> 0); the rig ends the run by itself.
    watchdog : float
        The rig ends the run when it hears nothing from the host for this long, seconds
        (0: off; a host-decided loop has none).
    watch : (float, float), optional
        ``(period, delta)``: after every switch y must move the commanded way by `delta`
        within `period` seconds, else the run ends as 'stuck' or 'runaway', and once it has
        it must not turn back against the output by `delta` before the next switch
        ('runaway': Marlin's thermal runaway check). Off by default: choose a period above
        the dead time plus the rise time and a delta above the noise.
    cycle_timeout : float, optional
        The run ends when the relay has not switched for this long, seconds.
    saturation : float, optional
        The run ends when y sits at the end of the sensor's range this long, seconds.
    frozen : float, optional
        The run ends when the reading repeats exactly this long, seconds (a hung digital
        sensor; choose it above the longest time the process can stay within one ADC step).
    """

    output: tuple[float, float] | None = None
    safe_output: float | None = None
    process_value: tuple[float, float] | None = None
    max_time: float = 3600.0
    watchdog: float = 2.0
    watch: tuple[float, float] | None = None
    cycle_timeout: float | None = None
    saturation: float | None = 0.5
    frozen: float | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "output", _opt_pair("output", self.output))
        object.__setattr__(self, "process_value", _opt_pair("process_value", self.process_value))
        if self.safe_output is not None:
            object.__setattr__(self, "safe_output", as_float("safe_output", self.safe_output))
        object.__setattr__(self, "max_time", check_positive("max_time", self.max_time, unit="seconds"))
        object.__setattr__(self, "watchdog", check_nonnegative("watchdog", self.watchdog, unit="seconds"))
        if self.watch is not None:
            try:
                period, delta = self.watch
            except (TypeError, ValueError):
                raise InvalidParameterError(
                    f"`watch` must be a pair (period_s, delta) or None; got {self.watch!r}.") from None
            object.__setattr__(self, "watch", (check_positive("watch[0]", period, unit="seconds"),
                                               check_positive("watch[1]", delta)))
        for name in ("cycle_timeout", "saturation", "frozen"):
            v = getattr(self, name)
            if v is not None:
                object.__setattr__(self, name, check_positive(name, v, unit="seconds"))

    def to_dict(self) -> dict[str, Any]:
        return {"output": _l(self.output), "safe_output": self.safe_output,
                "process_value": _l(self.process_value), "max_time": self.max_time,
                "watchdog": self.watchdog, "watch": _l(self.watch),
                "cycle_timeout": self.cycle_timeout, "saturation": self.saturation,
                "frozen": self.frozen}


def _l(v: tuple[float, float] | None) -> list[float] | None:
    return None if v is None else list(v)


@dataclass(frozen=True, slots=True)
class RigConfig:
    """What to run, in process units.

    Parameters
    ----------
    mode : {'relay', 'online', 'logger', 'host'}
        See :data:`MODES`.
    sample_period : float
        Seconds between samples (the relay decides at each sample).
    relay : Relay
        Levels ``bias ± amplitude`` (absolute plant inputs) and hysteresis (output units).
        Its `switching` is ignored: a sampled relay switches at samples.
    setpoint : float, optional
        Setpoint of the relay; None: the process value at the first relay sample.
    reverse : bool
        Reverse-acting process (more input lowers y): the relay is on above the setpoint.
    pid : PID, optional
        The PID of mode 'online'.
    limits : Limits
    rest : float
        Seconds at the safe output before the relay starts (records the operating point).
    u_threshold : float, optional
        Modes 'logger' and 'host': the input level between "low" and "high" (for the
        switch count and the watch); default the middle of the output range.
    """

    mode: str = "relay"
    sample_period: float = 0.01
    relay: Relay = field(default_factory=Relay)
    setpoint: float | None = None
    reverse: bool = False
    pid: PID | None = None
    limits: Limits = field(default_factory=Limits)
    rest: float = 0.0
    u_threshold: float | None = None

    def __post_init__(self) -> None:
        check_choice("mode", self.mode, MODES)
        object.__setattr__(self, "sample_period",
                           check_positive("sample_period", self.sample_period, unit="seconds"))
        if not isinstance(self.relay, Relay):
            raise InvalidParameterError(f"`relay` must be a relaytune Relay; got {type(self.relay).__name__}.")
        if self.pid is not None and not isinstance(self.pid, PID):
            raise InvalidParameterError(f"`pid` must be a relaytune PID; got {type(self.pid).__name__}.")
        if self.mode == "online" and self.pid is None:
            raise InvalidParameterError("mode 'online' needs `pid` (the gains of the PID in "
                                        "parallel with the relay; --pid KP,KI,KD).")
        if self.mode != "online" and self.pid is not None:
            raise InvalidParameterError(f"`pid` is used by mode 'online' only; got mode {self.mode!r}.")
        if not isinstance(self.limits, Limits):
            raise InvalidParameterError(f"`limits` must be a Limits; got {type(self.limits).__name__}.")
        if self.setpoint is not None:
            object.__setattr__(self, "setpoint", as_float("setpoint", self.setpoint))
        object.__setattr__(self, "rest", check_nonnegative("rest", self.rest, unit="seconds"))
        if self.u_threshold is not None:
            object.__setattr__(self, "u_threshold", as_float("u_threshold", self.u_threshold))
        if self.rest >= self.limits.max_time:
            raise InvalidParameterError(
                f"`rest` ({self.rest} s) must be shorter than `max_time` ({self.limits.max_time} s).")


@dataclass(frozen=True, slots=True)
class RigInfo:
    """Who the rig is and what it can do (from the handshake)."""

    rig: str
    board: str
    firmware_version: str
    protocol_version: int
    features: frozenset[str]
    output_range: tuple[float, float]
    y_range: tuple[float, float]
    min_period: float
    max_period: float
    safe_output: float
    history: int = 0
    extra: dict[str, Any] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        return {"rig": self.rig, "board": self.board, "firmware_version": self.firmware_version,
                "protocol_version": self.protocol_version, "features": sorted(self.features),
                "output_range": list(self.output_range), "y_range": list(self.y_range),
                "min_period": self.min_period, "max_period": self.max_period,
                "safe_output": self.safe_output, "history": self.history, **self.extra}


@dataclass(frozen=True, slots=True)
class RigSetup:
    """The run as the rig will make it: levels and limits after its own rounding.

    Attributes
    ----------
    config : RigConfig
        What was asked.
    high, low : float
        The relay's output levels as the rig realises them (NaN in logger and host modes).
    hysteresis : float
        As realised (output units).
    setpoint : float or None
        As realised; None when the rig takes the first relay sample.
    safe_output : float
        The output of the safe state.
    output : (float, float)
        Output bounds applied.
    switching : {'sample', 'exact'}
        Where the relay switches: at samples (the rig's relay) or anywhere (an external,
        analog relay in logger mode).
    limits : dict
        Every limit as applied, in seconds and process units.
    wire : dict
        What the backend sent (counts, samples), for the record.
    u_threshold : float
        The input level between "low" and "high" the rig counts switches at (modes 'logger'
        and 'host'), as applied.
    """

    config: RigConfig
    high: float
    low: float
    hysteresis: float
    setpoint: float | None
    safe_output: float
    output: tuple[float, float]
    switching: str
    limits: dict[str, Any]
    wire: dict[str, Any] = field(default_factory=dict)
    u_threshold: float = math.nan

    @property
    def amplitude(self) -> float:
        """Relay height ``h = (high - low) / 2``."""
        return (self.high - self.low) / 2.0

    @property
    def bias(self) -> float:
        """Relay centre ``(high + low) / 2``."""
        return (self.high + self.low) / 2.0


@dataclass(frozen=True, slots=True)
class RigEvent:
    """Something the rig reported: 'started', 'switch', 'limit' or 'done'.

    Attributes
    ----------
    kind : str
    sample : int
        Index of the sample it happened at.
    reason : str or None
        For 'limit' and 'done': a key of :data:`relaytune.hardware.protocol.REASONS`
        ('host_stop', 'max_time', 'pv_high', ...).
    value : float or None
        The value involved (y at a switch or a trip, in process units).
    """

    kind: str
    sample: int
    reason: str | None = None
    value: float | None = None


@dataclass(frozen=True, slots=True, eq=False)
class RigRead:
    """What one :meth:`Backend.read` returns: new samples in order, events, the rig's state.

    Attributes
    ----------
    index : ndarray of int
        Sample indices (consecutive unless samples were lost).
    t, u, y : ndarray
        Sample times (s, from the start of the run), plant input and process value.
    events : tuple of RigEvent
    state : {'running', 'done'}
        'done' once the rig has ended the run and every sample of it has been returned.
    reason : str or None
        Why the run ended (when 'done').
    lost : int
        Samples given up as lost so far (the link dropped them and they could not be sent
        again).
    message : str or None
        A sentence about how the run ended, when the backend has one (an error).
    """

    index: NDArray[np.int64]
    t: NDArray[np.float64]
    u: NDArray[np.float64]
    y: NDArray[np.float64]
    events: tuple[RigEvent, ...] = ()
    state: str = "running"
    reason: str | None = None
    lost: int = 0
    message: str | None = None

    @classmethod
    def empty(cls, *, state: str = "running", reason: str | None = None, lost: int = 0,
              events: tuple[RigEvent, ...] = ()) -> RigRead:
        z = np.zeros(0)
        return cls(np.zeros(0, dtype=np.int64), z, z, z, events, state, reason, lost)


@runtime_checkable
class Backend(Protocol):
    """A rig: open it, configure a run, start it, read samples, write outputs, make it safe.

    The session (:func:`relaytune.hardware.acquire`) calls ``open``, ``configure``,
    ``start``, then ``read`` until the run ends, and always ``safe_state`` and ``close`` at
    the end, whatever happened. Errors are :class:`relaytune.exceptions.HardwareError`.
    """

    def open(self) -> RigInfo:
        """Connect and identify the rig; raise HardwareError if it cannot be used."""
        ...

    def configure(self, config: RigConfig) -> RigSetup:
        """Check and apply a configuration; return the run as the rig will make it."""
        ...

    def start(self) -> None:
        """Start the run (sample 0 is the next sample)."""
        ...

    def read(self, timeout: float) -> RigRead:
        """New samples and events, waiting up to `timeout` seconds for some."""
        ...

    def write(self, u: float) -> None:
        """Set the output (mode 'host'; the rig clamps it to the output bounds)."""
        ...

    def safe_state(self) -> str:
        """End any run and drive the output to the safe value; return how that was confirmed."""
        ...

    def close(self) -> None:
        """Release the rig (after :meth:`safe_state`)."""
        ...


def ceil_samples(seconds: float | None, period: float, *, cap: int) -> int:
    """Whole samples covering `seconds` (0 for None), at most `cap`."""
    if seconds is None or seconds == 0:
        return 0
    return min(int(math.ceil(seconds / period - 1e-9)), cap)
