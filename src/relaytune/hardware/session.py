"""An acquisition session: run a relay test on a rig until it converges, and keep every sample.

:func:`acquire` opens a :class:`~relaytune.hardware.Backend`, configures and starts the run,
streams the samples to disk as they arrive (:class:`~relaytune.hardware.recorder.ExperimentStream`),
measures the limit cycle with :func:`relaytune.signals.measure_limit_cycle` as it grows, and
stops when it has converged, when the rig ends the run (a limit, the maximum time), on Ctrl-C,
on a lost link or an error. Whatever ends it, the rig is put in its safe state and the file is
finished (data and sidecar), readable by :func:`relaytune.io.read_experiment`.
"""

from __future__ import annotations

import math
import time
import warnings
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from relaytune._validation import check_int, check_positive
from relaytune.exceptions import HardwareError, InvalidParameterError, LimitCycleNotFoundError
from relaytune.hardware.backend import Backend, RigConfig, RigInfo, RigRead, RigSetup
from relaytune.hardware.protocol import REASONS
from relaytune.hardware.recorder import ExperimentStream
from relaytune.signals import measure_limit_cycle

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = ["STOP_REASONS", "Acquisition", "AcquisitionStatus", "acquire"]

#: why an acquisition ended -> what it means
STOP_REASONS: dict[str, str] = {
    "converged": "the limit cycle converged",
    "max_time": "the maximum test time ran out before the limit cycle converged",
    "limit": "a limit of the rig tripped",
    "interrupted": "interrupted (Ctrl-C)",
    "stopped": "stopped by the caller",
    "link_lost": "the link to the rig was lost",
    "error": "the rig or its instrument reported an error",
}


@dataclass(frozen=True, slots=True)
class AcquisitionStatus:
    """The live view of a running acquisition.

    Attributes
    ----------
    elapsed : float
        Sample time of the newest sample, seconds.
    samples, switches : int
        Samples recorded and relay switches seen.
    cycles, settled : int
        Complete cycles measured, and how many of them count as settled.
    period, period_std, amplitude, amplitude_std : float
        Mean and spread over the settled cycles (NaN until measured).
    progress : float
        Settled cycles over the cycles asked for (0..1).
    converged : bool
    lost : int
        Samples the link lost for good.
    target : int
        Settled cycles that end the test (0: it runs to the maximum time).
    """

    elapsed: float = 0.0
    samples: int = 0
    switches: int = 0
    cycles: int = 0
    settled: int = 0
    period: float = math.nan
    period_std: float = math.nan
    amplitude: float = math.nan
    amplitude_std: float = math.nan
    progress: float = 0.0
    converged: bool = False
    lost: int = 0
    target: int = 0

    def line(self) -> str:
        """One line for a terminal: cycles seen, the limit cycle with its spread, convergence.

        Examples
        --------
        >>> print(AcquisitionStatus(elapsed=30.0, samples=6000, switches=17, cycles=7, settled=6,
        ...                         period=3.6663, period_std=0.0012, amplitude=0.18127,
        ...                         amplitude_std=2e-5, progress=0.75, target=8).line())
        t    30.00 s  6000 samples  17 switches  7 cycles (6 settled)  period 3.6663 ± 0.0012 s,
        amplitude 0.18127 ± 2e-05  converging 6/8 [ 75 %]
        """
        if math.isfinite(self.period):
            cyc = (f"period {self.period:.5g} ± {self.period_std:.2g} s, amplitude "
                   f"{self.amplitude:.5g} ± {self.amplitude_std:.2g}")
        else:
            cyc = "waiting for two cycles"
        lost = f", {self.lost} lost" if self.lost else ""
        if self.converged:
            goal = f"converged {min(self.settled, self.target)}/{self.target} [100 %]"
        elif self.target:
            goal = f"converging {self.settled}/{self.target} [{100 * self.progress:3.0f} %]"
        else:
            goal = "until the maximum time (--cycles 0)"
        return (f"t {self.elapsed:8.2f} s  {self.samples} samples{lost}  {self.switches} switches  "
                f"{self.cycles} cycles ({self.settled} settled)  {cyc}  {goal}")

    def to_dict(self) -> dict[str, Any]:
        return {k: getattr(self, k) for k in self.__slots__}


@dataclass(frozen=True, slots=True)
class Acquisition:
    """A finished acquisition (result of :func:`acquire`).

    Attributes
    ----------
    path, sidecar : Path
        The experiment file and its JSON sidecar.
    samples : int
    duration : float
        Sample time of the last sample, seconds.
    stop_reason : str
        A key of :data:`STOP_REASONS`.
    limit : str or None
        The rig's reason when a limit tripped (see :data:`relaytune.hardware.protocol.REASONS`).
    message : str
        One sentence: how it ended.
    safe_state : str
        How the safe state was confirmed.
    converged : bool
    status : AcquisitionStatus
        The last live view (the limit cycle at the end).
    lost_samples : int
    info : RigInfo
    setup : RigSetup
    cycles : int
        Settled cycles asked for (0: no convergence test).
    """

    path: Path
    sidecar: Path
    samples: int
    duration: float
    stop_reason: str
    limit: str | None
    message: str
    safe_state: str
    converged: bool
    status: AcquisitionStatus
    lost_samples: int
    info: RigInfo
    setup: RigSetup
    cycles: int = 0

    @property
    def ok(self) -> bool:
        """True when the run converged, or ran its full time when no convergence was asked."""
        return self.converged or (self.stop_reason == "max_time" and self.cycles == 0)

    def to_dict(self) -> dict[str, Any]:
        return {"out": str(self.path), "sidecar": str(self.sidecar), "samples": self.samples,
                "duration": self.duration, "stop_reason": self.stop_reason, "limit": self.limit,
                "message": self.message, "safe_state": self.safe_state,
                "converged": self.converged, "lost_samples": self.lost_samples,
                "status": self.status.to_dict()}

    def plot(self, ax: Any = None) -> Figure:
        """Plot u and y of the file, the switches and where it stopped; returns the Figure."""
        from relaytune.hardware._plot import plot_acquisition

        return plot_acquisition(self, ax=ax)


#: wall seconds without a new sample, past the maximum time, before the host ends the run
_STALL = 5.0
#: the same bound before the maximum time (a recoverable gap comes back within ~2 s)
_STALL_RUNNING = 30.0


class _Window:
    """The newest samples, in a fixed amount of memory."""

    def __init__(self, capacity: int) -> None:
        self.cap = capacity
        # written once now, so the memory is taken at the start and not page by page later
        self.t = np.full(capacity, np.nan)
        self.u = np.full(capacity, np.nan)
        self.y = np.full(capacity, np.nan)
        self.n = 0  # samples ever appended

    def append(self, t: np.ndarray, u: np.ndarray, y: np.ndarray) -> None:
        k = t.size
        if k >= self.cap:
            t, u, y = t[-self.cap:], u[-self.cap:], y[-self.cap:]
            self.n += k - self.cap
            k = self.cap
        i = self.n % self.cap
        first = min(k, self.cap - i)
        for dst, src in ((self.t, t), (self.u, u), (self.y, y)):
            dst[i:i + first] = src[:first]
            dst[:k - first] = src[first:]
        self.n += k

    def last(self, k: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        k = min(k, self.n, self.cap)
        end = self.n % self.cap
        idx = (np.arange(end - k, end)) % self.cap
        return self.t[idx], self.u[idx], self.y[idx]


def acquire(backend: Backend, config: RigConfig | Callable[[RigInfo], RigConfig], out: str | Path, *,
            cycles: int = 10,
            settle_tolerance: float = 0.02, on_status: Callable[[AcquisitionStatus], object] | None = None,
            status_interval: float = 0.5, should_stop: Callable[[], bool] | None = None,
            clock: Callable[[], float] = time.monotonic, window: int = 400_000) -> Acquisition:
    """Run a relay test on `backend` and record it to `out` until it converges or must stop.

    Parameters
    ----------
    backend : Backend
        The rig (:class:`~relaytune.hardware.SerialBackend`, :class:`~relaytune.hardware.HostRelayBackend`, ...).
    config : RigConfig or callable
        Mode, sample period, relay, limits; or ``config(info)`` -> RigConfig, to choose them
        from the rig's :class:`RigInfo` (its output range, say).
    out : path
        ``.csv`` or ``.parquet``; the sidecar records the rig, its firmware and protocol
        versions, the mode, the switching (``"sample"`` for the rig's relay), every limit and
        how the run ended.
    cycles : int
        Settled cycles that make the limit cycle converged (0: run until the maximum time or a
        limit).
    settle_tolerance : float
        Relative change of period and amplitude below which a cycle counts as settled
        (:func:`relaytune.signals.measure_limit_cycle`).
    on_status : callable, optional
        Called with an :class:`AcquisitionStatus` every `status_interval` wall seconds.
    status_interval : float
        Wall seconds between two calls of `on_status`.
    should_stop : callable, optional
        Polled; returning True ends the run ('stopped').
    clock : callable
        Wall clock, seconds (the status interval).
    window : int
        Newest samples kept in memory for the measurement (the file keeps all).

    Returns
    -------
    Acquisition

    Raises
    ------
    HardwareError
        When the rig cannot be opened or configured (nothing is written then). Once the run
        has started, every ending is reported in the result instead, with the file finished.
    InvalidParameterError
        For a bad option.
    """
    cycles = check_int("cycles", cycles, minimum=0)
    settle_tolerance = check_positive("settle_tolerance", settle_tolerance)
    window = check_int("window", window, minimum=1000)
    if not isinstance(config, RigConfig) and not callable(config):
        raise InvalidParameterError(f"`config` must be a RigConfig; got {type(config).__name__}.")
    if Path(out).suffix.lower() not in (".csv", ".parquet"):
        raise InvalidParameterError(f"`out` must end in .csv or .parquet; got {Path(out).name!r}.")
    info = backend.open()
    try:
        if not isinstance(config, RigConfig):
            config = config(info)
            if not isinstance(config, RigConfig):
                raise InvalidParameterError("`config(info)` must return a RigConfig.")
        setup = backend.configure(config)
        meta = _metadata(info, setup)
        stream = ExperimentStream(out, meta, clock=clock)
    except BaseException:
        _quietly(backend.safe_state)
        _quietly(backend.close)
        raise
    run = _Run(backend, setup, stream, cycles, settle_tolerance, window, clock)
    try:
        backend.start()
        run.loop(on_status, status_interval, should_stop)
    except KeyboardInterrupt:
        run.end("interrupted", "interrupted (Ctrl-C)")
    except HardwareError as err:
        run.end("link_lost" if backend_lost(err) else "error", str(err), link_down=True)
    finally:
        result = run.finish(info, meta)
    return result


def backend_lost(err: HardwareError) -> bool:
    text = str(err)
    return "lost" in text or "no data" in text or "not open" in text


def _quietly(fn: Callable[[], object]) -> object:
    try:
        return fn()
    except Exception as err:  # noqa: BLE001 - clean-up must not hide the first error
        return f"not confirmed: {type(err).__name__}: {err}"


class _Run:
    """The mutable state of one acquisition (private to :func:`acquire`)."""

    def __init__(self, backend: Backend, setup: RigSetup, stream: ExperimentStream, cycles: int,
                 tol: float, window: int, clock: Callable[[], float]) -> None:
        self.backend, self.setup, self.stream = backend, setup, stream
        self.cycles, self.tol, self.clock = cycles, tol, clock
        self.win = _Window(window)
        self.status = AcquisitionStatus(target=cycles)
        self.switch_samples: list[int] = []
        self.samples = 0
        self.last_t = 0.0
        self.lost = 0
        self.reason: str | None = None
        self.message = ""
        self.limit: str | None = None
        self.safe_note = ""
        self.done = False
        self.link_down = False
        self.setpoint = setup.setpoint
        self.rest_n = math.ceil(setup.config.rest / setup.config.sample_period - 1e-9)
        self.rest: list[tuple[float, float]] = []
        c = setup.config
        # the level between the two relay outputs (None: online mode, whose u also has the PID)
        if c.mode == "relay":
            self.level: float | None = setup.bias
        elif c.mode in ("logger", "host"):
            self.level = setup.u_threshold
        else:
            self.level = None
        self.was_high: bool | None = None

    def loop(self, on_status: Callable[[AcquisitionStatus], object] | None, interval: float,
             should_stop: Callable[[], bool] | None) -> None:
        period = self.setup.config.sample_period
        max_time = self.setup.config.limits.max_time
        last_status = last_measure = -math.inf
        measured_at = -1
        progress_at = self.clock()
        while True:
            r = self.backend.read(0.05)
            self.take(r)
            if r.state == "done":
                self.rig_ended(r)
                return
            now = self.clock()
            if r.t.size or r.events:
                progress_at = now
            elif self.last_t >= max_time and now - progress_at > _STALL:
                # past the maximum time and nothing new although the link is up (status replies):
                # the board has ended, the host missed how; stop rather than wait for ever
                self.end("max_time", f"no new samples for {_STALL:g} s after the maximum time; "
                         "stopped by the host")
                return
            elif now - progress_at > max(_STALL_RUNNING, 20 * period):
                # frames arrive (so the link timeout never fires) but no sample is released
                self.end("error", f"no new samples for {now - progress_at:.0f} s although the "
                         "board answers; stopped by the host (check the link and the board)")
                return
            # the limit cycle is measured from two cycles on (the live view's period and
            # amplitude), at most once per new switch and twice per status interval
            if len(self.switch_samples) >= 4 and len(self.switch_samples) != measured_at and \
                    now - last_measure >= interval / 2:
                measured_at, last_measure = len(self.switch_samples), now
                self.measure()
                if self.status.converged:
                    self.end("converged", f"converged: {self.status.settled} settled cycles")
                    return
            if on_status is not None and now - last_status >= interval:
                last_status = now
                self.status = replace(self.status, elapsed=self.last_t, samples=self.samples,
                                      switches=len(self.switch_samples), lost=self.lost)
                on_status(self.status)
            if should_stop is not None and should_stop():
                self.end("stopped", "stopped by the caller")
                return
            if self.last_t > max_time + max(1.0, 10 * period):
                # the rig should have ended the run itself: make it safe from here
                self.end("max_time", "the rig kept running past the maximum time; stopped by the host")
                return

    def take(self, r: RigRead) -> None:
        if r.t.size:
            self.stream.append(r.t, r.u, r.y)
            self.win.append(r.t, r.u, r.y)
            if len(self.rest) < self.rest_n:
                k = self.rest_n - len(self.rest)
                self.rest += list(zip(r.u[:k].tolist(), r.y[:k].tolist(), strict=True))
            self.samples += r.t.size
            self.last_t = float(r.t[-1])
        self.lost = r.lost
        if self.level is not None and r.u.size:
            # switches from the data: the rig's events can be lost with a damaged frame
            high = r.u > self.level
            before = high[:-1] if self.was_high is None else np.concatenate(([self.was_high], high[:-1]))
            after = high[1:] if self.was_high is None else high
            changed = np.flatnonzero(after != before) + (1 if self.was_high is None else 0)
            self.switch_samples += r.index[changed].tolist()
            self.was_high = bool(high[-1])
        for ev in r.events:
            if ev.kind == "switch" and self.level is None:
                self.switch_samples.append(ev.sample)
            elif ev.kind == "started" and self.setpoint is None and ev.value is not None:
                self.setpoint = ev.value
            elif ev.kind == "limit":
                self.limit = ev.reason

    def measure(self) -> None:
        k = 2 * (self.cycles + 4)
        sw = self.switch_samples
        start = sw[-k] if len(sw) >= k else 0
        n = max(self.samples - start, 64)
        t, u, y = self.win.last(n)
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                lc = measure_limit_cycle(t, y, u, settle_tolerance=self.tol, min_cycles=1)
        except (LimitCycleNotFoundError, ValueError, ArithmeticError):
            self.status = replace(self.status, elapsed=self.last_t, samples=self.samples,
                                  switches=len(sw), lost=self.lost)
            return
        used = int(lc.cycles_used)
        self.status = AcquisitionStatus(
            elapsed=self.last_t, samples=self.samples, switches=len(sw), cycles=int(lc.cycles_total),
            settled=used, period=float(lc.period), period_std=float(lc.period_std),
            amplitude=float(lc.amplitude), amplitude_std=float(lc.amplitude_std),
            progress=min(used / self.cycles, 1.0) if self.cycles else 0.0,
            converged=bool(self.cycles) and used >= self.cycles, lost=self.lost, target=self.cycles)

    def rig_ended(self, r: RigRead) -> None:
        self.done = True
        why = r.reason or "unknown"
        if r.message:
            self.reason, self.message = "error", r.message
        elif why == "max_time":
            self.reason, self.message = "max_time", REASONS[2][1]
        elif why == "host_stop" and self.reason is not None:
            pass  # the stop we asked for
        else:
            text = next((m for name, m in REASONS.values() if name == why), why)
            self.limit = why
            self.reason, self.message = "limit", f"limit {why}: {text}"

    def end(self, reason: str, message: str, *, link_down: bool = False) -> None:
        if self.reason is None:
            self.reason, self.message = reason, message
        self.link_down = self.link_down or link_down

    def finish(self, info: RigInfo, meta: dict[str, Any]) -> Acquisition:
        """Safe state, the tail of the stream, the final file. Survives a second Ctrl-C."""
        for _ in range(3):
            try:
                return self._finish(info, meta)
            except KeyboardInterrupt:
                self.end("interrupted", "interrupted (Ctrl-C)")
        return self._finish(info, meta)

    def _finish(self, info: RigInfo, meta: dict[str, Any]) -> Acquisition:
        if self.reason is None:
            self.end("error", "the acquisition ended unexpectedly")
        if not self.safe_note:
            self.safe_note = str(_quietly(self.backend.safe_state))
        if not self.done and not self.link_down:
            end = self.clock() + 3.0
            while self.clock() < end:
                try:
                    r = self.backend.read(0.05)
                except HardwareError:
                    break
                self.take(r)
                if r.state == "done":
                    if self.reason in ("stopped", "interrupted", "converged", "max_time"):
                        self.done = True
                    else:
                        self.rig_ended(r)
                    break
        _quietly(self.backend.close)
        # what the file holds is what was recorded (an interrupt can fall between a write and its count)
        self.samples = self.stream.seal()
        if not self.status.converged and self.samples > 0:
            self.measure()
        self.status = replace(self.status, elapsed=self.last_t, samples=self.samples,
                              switches=len(self.switch_samples), lost=self.lost)
        if self.reason == "max_time" and self.status.converged:
            self.reason = "converged"
        final = dict(meta)
        final["setpoint"] = self.setpoint
        final["settings"] = {**meta["settings"], "setpoint": self.setpoint,
                             "operating_point": self._operating_point()}
        final["stop"] = {"reason": self.reason, "limit": self.limit, "message": self.message,
                         "safe_state": self.safe_note, "at": self.last_t}
        final["samples"] = self.samples
        final["lost_samples"] = self.lost
        final["limit_cycle"] = self.status.to_dict()
        path, side = self.stream.finish(final)
        assert self.reason is not None  # set by end() above at the latest
        return Acquisition(path=path, sidecar=side, samples=self.samples, duration=self.last_t,
                           stop_reason=self.reason, limit=self.limit, message=self.message,
                           safe_state=self.safe_note, converged=self.status.converged,
                           status=self.status, lost_samples=self.lost, info=info, setup=self.setup,
                           cycles=self.cycles)

    def _operating_point(self) -> list[float] | None:
        """(u0, y0) from the rest phase, when there was one and y sat still in it."""
        if self.rest_n < 10 or len(self.rest) < self.rest_n:
            return None
        u, y = np.array(self.rest).T
        half = y.size // 2
        drift = abs(y[half:].mean() - y[:half].mean())
        spread = y.std() / math.sqrt(half) * 4 + 1e-12
        if drift > spread and drift > 1e-9 * max(abs(y.mean()), 1.0):
            return None  # not at rest: say nothing rather than something wrong
        return [float(u.mean()), float(y.mean())]


def _metadata(info: RigInfo, setup: RigSetup) -> dict[str, Any]:
    from relaytune import __version__

    c = setup.config
    pid = None
    if c.pid is not None:
        pid = {"kp": c.pid.kp, "ki": c.pid.ki, "kd": c.pid.kd, "tf": c.pid.tf,
               "tracking_time": c.pid.effective_tracking_time, "setpoint_weight": 1.0,
               "derivative_weight": 0.0}
    return {
        "source": "relaytune.acquire",
        "relaytune_version": __version__,
        "rig": info.to_dict(),
        "firmware_version": info.firmware_version,
        "protocol_version": info.protocol_version,
        "mode": c.mode,
        "switching": setup.switching,
        "relay": {"amplitude": setup.amplitude, "hysteresis": setup.hysteresis,
                  "bias": setup.bias, "high": setup.high, "low": setup.low,
                  "switching": setup.switching, "output_limits": list(setup.output),
                  "reverse": c.reverse,
                  "requested": {"amplitude": c.relay.amplitude, "bias": c.relay.bias,
                                "hysteresis": c.relay.hysteresis}},
        "pid": pid,
        "setpoint": setup.setpoint,
        "limits": setup.limits,
        "settings": {"dt": c.sample_period, "scheme": "online" if c.mode == "online" else "offline",
                     "setpoint": setup.setpoint, "operating_point": None, "rest": c.rest},
        "wire": setup.wire,
    }

