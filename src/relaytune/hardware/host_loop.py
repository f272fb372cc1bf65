"""A relay decided on the host, for instruments relaytune has no firmware for (DAQ, PLC, ...).

:class:`HostRelay` is a controller object called once per sample, the pattern of simple-pid::

    relay = HostRelay(Relay(amplitude=50, bias=50), setpoint=60.0, limits=Limits(max_time=1800))
    while relay.running:
        power = relay(read_temperature())   # the decision at this sample
        set_heater(power)
        time.sleep(0.5)

It applies the firmware's rules in Python: the relay with hysteresis on ``e = r - y``, the
output bounds, and the limits that end the run in the safe state (process-value bounds,
maximum time, the watch for stuck or runaway responses, the cycle timeout); a test checks
it decides exactly as the firmware core does. :class:`HostRelayBackend` wraps a read/write
pair of callables into a :class:`~relaytune.hardware.Backend`, so that
:func:`~relaytune.hardware.acquire` records, judges convergence and writes the file.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable

import numpy as np

from relaytune._validation import as_float, check_positive
from relaytune.exceptions import HardwareError, InvalidParameterError
from relaytune.hardware.backend import Limits, RigConfig, RigEvent, RigInfo, RigRead, RigSetup
from relaytune.relay import Relay
from relaytune.signals import Recording

__all__ = ["HostRelay", "HostRelayBackend"]


class HostRelay:
    """A sampled relay with the firmware's limits, called as ``u = relay(y)``.

    Parameters
    ----------
    relay : Relay
        Levels ``bias ± amplitude`` (absolute plant inputs) and the hysteresis.
    setpoint : float, optional
        Default: the first process value after `rest`.
    reverse : bool
        Reverse-acting process: on above the setpoint.
    limits : Limits
        ``watchdog`` and ``saturation`` do not apply on the host.
    rest : float
        Seconds at the safe output first.
    safe_output : float
        Output of the safe state (and during `rest`); default the relay's low level.
    clock : callable
        Seconds; used when a call gives no time `t`.

    Attributes
    ----------
    running : bool
    reason : str or None
        Why the run ended ('max_time', 'pv_high', 'pv_low', 'stuck', 'runaway',
        'no_switch', 'frozen', 'host_stop').
    switches : list of (int, float)
        Sample index and time of every switch.

    Examples
    --------
    >>> from relaytune.relay import Relay
    >>> r = HostRelay(Relay(amplitude=1.0, hysteresis=0.1), setpoint=0.0)
    >>> [r(y, t) for t, y in enumerate([-0.5, 0.05, 0.2, -0.05, -0.2])]
    [1.0, 1.0, -1.0, -1.0, 1.0]
    """

    def __init__(self, relay: Relay, *, setpoint: float | None = None, reverse: bool = False,
                 limits: Limits | None = None, rest: float = 0.0, safe_output: float | None = None,
                 clock: Callable[[], float] = time.monotonic) -> None:
        if not isinstance(relay, Relay):
            raise InvalidParameterError(f"`relay` must be a relaytune Relay; got {type(relay).__name__}.")
        self.relay = relay
        self.limits = limits if limits is not None else Limits(watchdog=0.0)
        if not isinstance(self.limits, Limits):
            raise InvalidParameterError("`limits` must be a Limits.")
        self.setpoint = None if setpoint is None else as_float("setpoint", setpoint)
        self.reverse = bool(reverse)
        self.rest = float(rest)
        out = self.limits.output
        if out is not None and not (out[0] <= relay.low and relay.high <= out[1]):
            raise InvalidParameterError(
                f"the relay levels {relay.low:g} and {relay.high:g} must lie within the output "
                f"bounds {out[0]:g}..{out[1]:g}.")
        self.safe_output = (as_float("safe_output", safe_output) if safe_output is not None else
                            self.limits.safe_output if self.limits.safe_output is not None else relay.low)
        self._clock = clock
        self.running = True
        self.reason: str | None = None
        self.high = False
        self.switches: list[tuple[int, float]] = []
        self.samples = 0
        self._t0: float | None = None
        self._t: list[float] = []
        self._u: list[float] = []
        self._y: list[float] = []
        self._watch_dir = 0
        self._watch_start = 0.0
        self._watch_ref = self._watch_worst = self._watch_best = 0.0
        self._watch_ok = False
        self._last_switch_t = 0.0
        self._prev_y: float | None = None
        self._frozen_since = 0.0

    def __call__(self, y: float, t: float | None = None) -> float:
        """The output for this sample, given the process value `y` (at time `t`, seconds)."""
        y = float(y)
        now = self._clock() if t is None else float(t)
        if self._t0 is None:
            self._t0 = now
        elapsed = now - self._t0
        if not self.running:
            return self.safe_output
        lim = self.limits
        out = self.safe_output
        if elapsed >= self.rest:
            first = not self._started
            if first:
                self._started = True
                if self.setpoint is None:
                    self.setpoint = y
                self._last_switch_t = elapsed
            sp = self.setpoint
            assert sp is not None  # set at the first sample after the rest at the latest
            e = (y - sp) if self.reverse else (sp - y)
            high = self.high
            eps = self.relay.hysteresis
            if first:
                high = e >= 0.0
            elif high and e < -eps:
                high = False
            elif not high and e > eps:
                high = True
            if first or high != self.high:
                self.high = high
                if not first:
                    self.switches.append((self.samples, elapsed))
                self._arm(high, y, elapsed)
            out = self.relay.high if self.high else self.relay.low
        trip = self._check(y, elapsed)
        if trip is not None:
            out = self.safe_output
        self._t.append(elapsed)
        self._u.append(out)
        self._y.append(y)
        self.samples += 1
        if trip is not None:
            self.stop(trip)
        elif elapsed + 1e-12 >= lim.max_time:
            self.stop("max_time")
        return out

    _started = False

    def stop(self, reason: str = "host_stop") -> None:
        """End the run (the output is the safe value from now on)."""
        if self.running:
            self.running = False
            self.reason = reason

    def recording(self) -> Recording:
        """The samples so far as a Recording (``t`` from the first call, ``u``, ``y``)."""
        return Recording(t=np.asarray(self._t), y=np.asarray(self._y), u=np.asarray(self._u),
                         metadata={"source": "relaytune.hardware.HostRelay",
                                   "relay": {"amplitude": self.relay.amplitude,
                                             "hysteresis": self.relay.hysteresis,
                                             "bias": self.relay.bias, "switching": "sample"},
                                   "setpoint": self.setpoint, "stop": self.reason})

    # ---- the firmware's limits, in process units ---------------------------------------------
    def _arm(self, high: bool, y: float, elapsed: float) -> None:
        self._last_switch_t = elapsed
        if self.limits.watch is None:
            return
        d = 1 if high else -1
        self._watch_dir = -d if self.reverse else d
        self._watch_ok = False
        self._watch_start = elapsed
        self._watch_ref = self._watch_worst = y

    def _check(self, y: float, elapsed: float) -> str | None:
        lim = self.limits
        if lim.process_value is not None:
            if y > lim.process_value[1]:
                return "pv_high"
            if y < lim.process_value[0]:
                return "pv_low"
        if lim.frozen is not None:
            if self._prev_y is None or y != self._prev_y:
                self._frozen_since = elapsed
            self._prev_y = y
            if elapsed - self._frozen_since >= lim.frozen - 1e-12:
                return "frozen"
        if (lim.cycle_timeout is not None and self._started
                and elapsed - self._last_switch_t >= lim.cycle_timeout - 1e-12):
            return "no_switch"
        if self._watch_dir == 0 or lim.watch is None:
            return None
        period, delta = lim.watch
        d = self._watch_dir
        if self._watch_ok:
            # responded: turning back against the output by delta is a runaway
            if (y > self._watch_best) if d > 0 else (y < self._watch_best):
                self._watch_best = y
            return "runaway" if d * (self._watch_best - y) >= delta else None
        if (y < self._watch_worst) if d > 0 else (y > self._watch_worst):
            self._watch_worst = y
        if d * (y - self._watch_worst) >= delta:
            self._watch_ok, self._watch_best = True, y
            return None
        if elapsed - self._watch_start < period - 1e-12:
            return None
        return "runaway" if d * (self._watch_ref - self._watch_worst) >= delta else "stuck"


class HostRelayBackend:
    """A :class:`~relaytune.hardware.Backend` over a read/write pair of callables.

    Parameters
    ----------
    read : callable
        ``read() -> float``: the process value now (a DAQ read, a Modbus register, ...).
    write : callable
        ``write(u)``: apply the plant input.
    output_range : (float, float)
        What the actuator accepts (relay levels and safe output must lie inside).
    safe_output : float
        The output of the safe state.
    y_range : (float, float), optional
        The sensor's range, for the record.
    name : str
        Name of the rig, for the record.
    clock, sleep : callables
        Seconds and a sleep, for the sample timing (tests pass a simulated pair).

    Notes
    -----
    Sample times are the clock at each read (relative to the start); the loop keeps its
    deadlines ``k * sample_period``, so jitter does not accumulate. A read or write that
    raises ends the run ('error') and the safe output is written.
    """

    def __init__(self, read: Callable[[], float], write: Callable[[float], object], *,
                 output_range: tuple[float, float], safe_output: float,
                 y_range: tuple[float, float] | None = None, name: str = "host-loop",
                 clock: Callable[[], float] = time.monotonic,
                 sleep: Callable[[float], None] = time.sleep) -> None:
        if not callable(read) or not callable(write):
            raise InvalidParameterError("`read` and `write` must be callables.")
        self._read, self._write = read, write
        lo, hi = (as_float("output_range[0]", output_range[0]), as_float("output_range[1]", output_range[1]))
        if not lo < hi:
            raise InvalidParameterError(f"`output_range` must satisfy low < high; got {output_range!r}.")
        self.output_range = (lo, hi)
        self.safe = as_float("safe_output", safe_output)
        if not lo <= self.safe <= hi:
            raise InvalidParameterError(f"`safe_output` {self.safe:g} lies outside `output_range`.")
        self.y_range = ((float(y_range[0]), float(y_range[1])) if y_range is not None
                        else (-math.inf, math.inf))
        self.name = name
        self._clock, self._sleep = clock, sleep
        self._relay: HostRelay | None = None
        self._setup: RigSetup | None = None
        self._events_seen = 0

    def open(self) -> RigInfo:
        from relaytune import __version__

        return RigInfo(rig=f"host:{self.name}", board=self.name, firmware_version=f"relaytune {__version__}",
                       protocol_version=0, features=frozenset({"relay"}), output_range=self.output_range,
                       y_range=self.y_range, min_period=1e-3, max_period=3600.0, safe_output=self.safe)

    def configure(self, config: RigConfig) -> RigSetup:
        if config.mode != "relay":
            raise InvalidParameterError(
                f"a host-decided loop runs mode 'relay'; got {config.mode!r}.")
        check_positive("sample_period", config.sample_period)
        lim = config.limits
        out = lim.output if lim.output is not None else self.output_range
        safe = lim.safe_output if lim.safe_output is not None else self.safe
        for v, what in ((config.relay.high, "the relay's high level"), (config.relay.low, "the relay's low level"),
                        (safe, "`safe_output`")):
            if not self.output_range[0] <= v <= self.output_range[1]:
                raise InvalidParameterError(
                    f"{what} {v:g} lies outside the output range {self.output_range[0]:g}.."
                    f"{self.output_range[1]:g}.")
        applied = {**lim.to_dict(), "output": list(out), "safe_output": safe, "watchdog": 0.0,
                   "saturation": None}
        self._setup = RigSetup(config=config, high=config.relay.high, low=config.relay.low,
                               hysteresis=config.relay.hysteresis, setpoint=config.setpoint,
                               safe_output=safe, output=(float(out[0]), float(out[1])), switching="sample",
                               limits=applied, u_threshold=(config.relay.high + config.relay.low) / 2)
        return self._setup

    def start(self) -> None:
        setup = self._need()
        c = setup.config
        lim = c.limits
        self._relay = HostRelay(c.relay, setpoint=c.setpoint, reverse=c.reverse,
                                limits=Limits(output=lim.output, safe_output=setup.safe_output,
                                              process_value=lim.process_value, max_time=lim.max_time,
                                              watchdog=0.0, watch=lim.watch,
                                              cycle_timeout=lim.cycle_timeout, saturation=None,
                                              frozen=lim.frozen),
                                rest=c.rest, safe_output=setup.safe_output)
        self._t0 = self._clock()
        self._k = 0
        self._events_seen = 0
        self._error: str | None = None

    def read(self, timeout: float) -> RigRead:
        relay = self._relay
        if relay is None:
            raise HardwareError("start() first.")
        period = self._need().config.sample_period
        end = self._clock() + max(timeout, 0.0)
        idx, ts, us, ys = [], [], [], []
        while relay.running:
            due = self._t0 + self._k * period
            now = self._clock()
            if now < due:
                if due > end:
                    if end > now:
                        self._sleep(end - now)  # the caller's timeout passes in the rig's time
                    break
                self._sleep(due - now)
                continue
            try:
                y = float(self._read())
            except Exception as err:  # noqa: BLE001 - the user's instrument may raise anything
                relay.stop("error")
                self._error = f"the read callable raised {type(err).__name__}: {err}"
                break
            t = self._clock() - self._t0
            u = relay(y, t)
            try:
                self._write(u)
            except Exception as err:  # noqa: BLE001
                relay.stop("error")
                self._error = f"the write callable raised {type(err).__name__}: {err}"
            idx.append(relay.samples - 1)
            ts.append(t)
            us.append(u)
            ys.append(y)
            self._k += 1
            behind = (self._clock() - self._t0) / period - self._k
            if behind > 2:
                relay.stop("overrun")
        events = tuple(RigEvent("switch", k, None, None) for k, _ in relay.switches[self._events_seen:])
        self._events_seen = len(relay.switches)
        if not relay.running and relay.reason not in (None, "host_stop"):
            events += (RigEvent("limit" if relay.reason not in ("max_time",) else "done", relay.samples,
                                relay.reason, None),)
        return RigRead(index=np.asarray(idx, dtype=np.int64), t=np.asarray(ts), u=np.asarray(us),
                       y=np.asarray(ys), events=events,
                       state="running" if relay.running else "done",
                       reason=None if relay.running else relay.reason, message=self._error)

    def write(self, u: float) -> None:
        self._write(float(u))

    def safe_state(self) -> str:
        if self._relay is not None:
            self._relay.stop()
        try:
            self._write(self.safe if self._setup is None else self._setup.safe_output)
        except Exception as err:  # noqa: BLE001
            return f"not confirmed: writing the safe output raised {type(err).__name__}: {err}"
        return "the safe output was written to the actuator"

    def close(self) -> None:
        return None

    def _need(self) -> RigSetup:
        if self._setup is None:
            raise HardwareError("configure() first.")
        return self._setup
