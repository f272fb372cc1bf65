"""The serial backend: a board running the relaytune firmware (or the emulator) on a port.

Speaks :mod:`relaytune.hardware.protocol`: handshake (an unknown protocol version is refused),
configuration in counts converted from process units with the board's calibration, START,
the sample stream put back in order (a lost frame is asked for again from the board's
history; what cannot be recovered is counted as lost), a keep-alive for the board's
watchdog, and STOP. Needs pyserial (``pip install 'relaytune[hardware]'``).
"""

from __future__ import annotations

import contextlib
import math
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from relaytune.exceptions import HardwareError, InvalidParameterError
from relaytune.hardware.backend import RigConfig, RigEvent, RigInfo, RigRead, RigSetup
from relaytune.hardware.configure import plan_configuration
from relaytune.hardware.protocol import (
    CONFIG_FIELDS,
    ERRORS,
    EVENTS,
    REASONS,
    STATES,
    T_CONFIGURE,
    T_START,
    T_STATUS,
    T_STOP,
    Ack,
    Configure,
    Event,
    FrameDecoder,
    Hello,
    HelloAck,
    Nak,
    PidGains,
    Resend,
    Samples,
    SetOutput,
    SimpleCommand,
    StatusReply,
    config_offset,
    decode_message,
    encode_frame,
)

__all__ = ["SerialBackend"]

#: CONFIGURE field -> the option a user sets it with (for a NAK's message)
_FIELD_OPTIONS = {"mode": "--mode", "period_us": "--sample-period", "out_high": "--relay-height/--bias",
                  "out_low": "--relay-height/--bias", "out_max": "--output-limits",
                  "out_min": "--output-limits", "safe": "--safe-output", "pv_max": "--pv-limits",
                  "pv_min": "--pv-limits", "hysteresis_q8": "--hysteresis",
                  "samples_per_frame": "--sample-period", "flags": "--reverse"}
_KEEPALIVE = 0.25   # seconds (sample time, or wall time when no samples come)
_RETRY = 0.3        # seconds before a command is sent again
_TRIES = 5
_GAPS_PER_ROUND = 16  # RESEND requests in one round
_DONE_GRACE = 2.0   # wall seconds after the board reports done to recover what is missing


def _open_pyserial(port: str, baudrate: int) -> Any:
    try:
        import serial
    except ImportError:
        raise HardwareError(
            "the serial backend needs pyserial, which is not installed; install relaytune's "
            "hardware extra: pip install 'relaytune[hardware]'."
        ) from None
    try:
        return serial.Serial(port, baudrate=baudrate, timeout=0, write_timeout=2.0)
    except (serial.SerialException, OSError, ValueError) as err:
        raise HardwareError(
            f"cannot open the port {port!r} ({err}); check the device name (ls /dev/tty*), "
            "that no other program holds it, and that you may use it (group dialout)."
        ) from None


class SerialBackend:
    """A relaytune board on a serial port (see :class:`relaytune.hardware.Backend`).

    Parameters
    ----------
    port : str
        Device, e.g. ``/dev/ttyACM0``, ``COM3`` or the emulator's pty.
    baudrate : int
        Default 500 000 (the firmware's rate; exact on a 16 MHz ATmega328P).
    y_calibration, u_calibration : (float, float)
        ``(scale, offset)``: process units = offset + scale * the board's value (volts on the
        ATmega328P board, plant units on the emulator). Default (1, 0).
    connect_timeout : float
        Seconds to wait for the handshake (an Arduino resets when the port opens and its
        bootloader takes ~1.5 s).
    link_timeout : float
        Seconds without a valid frame during a run before the link counts as lost.
    clock : callable
        Wall clock in seconds.
    open_port : callable, optional
        ``open_port(port, baudrate)`` -> an object with pyserial's ``read``, ``write``,
        ``in_waiting``, ``timeout``, ``reset_input_buffer`` and ``close`` (tests).
    """

    # the state of one run, (re)set by _reset_run
    _next: int
    _pending: dict[int, tuple[int, int]]
    _out_idx: list[int]
    _out_u: list[int]
    _out_y: list[int]
    _events: list[RigEvent]
    _final: int | None
    _done_at: float | None
    _reason: str | None
    _running: bool
    _lost: int
    _resend_at: float
    _resend_first: int
    _resend_highest: int
    _resend_tries: int
    _status_at: float
    _status_at_sample: int
    _last_frame: float
    _highest: int

    def __init__(self, port: str, *, baudrate: int = 500_000,
                 y_calibration: tuple[float, float] = (1.0, 0.0),
                 u_calibration: tuple[float, float] = (1.0, 0.0), connect_timeout: float = 3.0,
                 link_timeout: float = 3.0, clock: Callable[[], float] = time.monotonic,
                 open_port: Callable[[str, int], Any] | None = None) -> None:
        if not isinstance(port, str) or not port:
            raise InvalidParameterError(f"`port` must be a device name; got {port!r}.")
        self.port = port
        self.baudrate = int(baudrate)
        self._ycal = _cal("y_calibration", y_calibration)
        self._ucal = _cal("u_calibration", u_calibration)
        self.connect_timeout = float(connect_timeout)
        self.link_timeout = float(link_timeout)
        self._clock = clock
        self._open_port = open_port or _open_pyserial
        self._ser: Any = None
        self._dec = FrameDecoder()
        self._ctag = 0      # control commands: consecutive ones never share a tag
        self._stag = 0      # STATUS requests
        self._replies: dict[tuple[int, int], Ack | Nak] = {}
        self.info: HelloAck | None = None
        self._setup: RigSetup | None = None
        self._broken: str | None = None
        self._reset_run()

    # ---- Backend ----------------------------------------------------------------------------
    def open(self) -> RigInfo:
        self._ser = self._open_port(self.port, self.baudrate)
        self._broken = None
        end = self._clock() + self.connect_timeout
        tag = self._next_tag()
        ack = None
        while ack is None and self._clock() < end:
            self._send(Hello(tag=tag).payload())
            ack = self._wait(lambda m: isinstance(m, HelloAck) and m.tag == tag, _RETRY)
        if ack is None:
            raise HardwareError(
                f"no answer from {self.port} within {self.connect_timeout:g} s: is it a relaytune "
                f"board with its firmware flashed (make -C firmware avr flash), at {self.baudrate} "
                "baud? An Arduino needs ~2 s after the port opens (--connect-timeout)."
            )
        self.info = ack
        return self._rig_info(ack)

    def configure(self, config: RigConfig) -> RigSetup:
        info = self._need_info()
        wire, setup = plan_configuration(config, info, ycal=self._ycal_total(),
                                         ocal=self._ocal_total(), uacal=self._uacal_total(),
                                         baudrate=self.baudrate)
        msg = Configure(tag=0, **wire)
        reply = self._command(lambda tag: Configure(**{**_fields(msg), "tag": tag}).payload(),
                              T_CONFIGURE)
        if isinstance(reply, Nak) and ERRORS.get(reply.error, ("",))[0] == "busy":
            self._command(lambda tag: SimpleCommand(T_STOP, tag).payload(), T_STOP)  # a stale run
            reply = self._command(lambda tag: Configure(**{**_fields(msg), "tag": tag}).payload(),
                                  T_CONFIGURE)
        self._check(reply, "CONFIGURE")
        pid = config.pid
        if pid is not None:  # mode 'online' (RigConfig requires its PID)
            k = self._ycal_total()[1] / self._ocal_total()[1]  # (u counts per y count) per (u per y)
            gains = (pid.kp * k, pid.ki * k, pid.kd * k, pid.filter_time, pid.effective_tracking_time)
            reply = self._command(lambda tag: PidGains(tag, *gains).payload(), 0x08)
            self._check(reply, "PID")
            setup.wire["pid_counts"] = list(gains)
        self._setup = setup
        return setup

    def start(self) -> None:
        if self._setup is None:
            raise HardwareError("start() before configure(): configure the run first.")
        self._reset_run()
        self._check(self._command(lambda tag: SimpleCommand(T_START, tag).payload(), T_START), "START")
        self._running = True
        self._last_frame = self._clock()

    def read(self, timeout: float) -> RigRead:
        setup = self._need_setup()
        period = setup.config.sample_period
        now = self._clock()
        # keep-alive on the board's clock: the newest sample seen, not the oldest still missing
        seen = self._highest + 1
        if (seen - self._status_at_sample) * period >= _KEEPALIVE or now - self._status_at >= _KEEPALIVE:
            self._request_status()
        self._pump(timeout)
        final = self._final
        if final is not None and self._done_at is None:
            self._done_at = self._clock()
        if (self._running and final is not None and self._done_at is not None
                and self._clock() - self._done_at > _DONE_GRACE):
            # the board has ended and answers, but the gap never came back: it is lost, not late
            self._give_up(max(final, self._highest + 1))
        self._request_missing()
        if self._running and self._clock() - self._last_frame > self.link_timeout:
            raise HardwareError(
                f"no data from the board on {self.port} for {self.link_timeout:g} s: the link "
                "is lost (cable, power, or a board that stopped)."
            )
        return self._release()

    def write(self, u: float) -> None:
        info = self._need_info()
        a, b = self._ocal_total()
        code = int(min(max(round((float(u) - a) / b), 0), info.out_max))
        self._send(SetOutput(self._next_tag(), code).payload())

    def safe_state(self) -> str:
        if self._ser is None or self._broken:
            return (f"not confirmed: the link is down ({self._broken or 'not open'}); the board's "
                    "watchdog drives the output to the safe value")
        try:
            reply = self._command(lambda tag: SimpleCommand(T_STOP, tag).payload(), T_STOP)
            if reply is None:
                return "not confirmed: the board did not answer STOP"
            st = self._status_now()
        except HardwareError as err:
            return f"not confirmed: {err}"
        if st is None:
            return "STOP acknowledged; the status that confirms the output did not arrive"
        self._note_status(st)
        safe = self._setup.wire["safe"] if self._setup else (self.info.safe_default if self.info else None)
        state = STATES.get(st.state, "?")
        if state == "running" or (safe is not None and st.output != safe):
            return f"NOT safe: the board reports state {state}, output code {st.output}"
        return f"confirmed by the board: state {state}, output at the safe value (code {st.output})"

    def close(self) -> None:
        if self._ser is not None:
            with contextlib.suppress(Exception):  # a vanished port cannot be closed twice
                self._ser.close()
            self._ser = None

    # ---- calibration: process units per code ----------------------------------------------------
    def _ycal_total(self) -> tuple[float, float]:
        (bs, bo), (us, uo) = self._need_info().y_calibration, self._ycal
        return uo + us * bo, us * bs

    def _ocal_total(self) -> tuple[float, float]:
        (bs, bo), (us, uo) = self._need_info().out_calibration, self._ucal
        return uo + us * bo, us * bs

    def _uacal_total(self) -> tuple[float, float]:
        (bs, bo), (us, uo) = self._need_info().ua_calibration, self._ucal
        return uo + us * bo, us * bs

    # ---- the stream ---------------------------------------------------------------------------
    def _reset_run(self) -> None:
        self._next = 0
        self._pending = {}
        self._out_idx = []
        self._out_u = []
        self._out_y = []
        self._events = []
        self._final = None
        self._done_at = None
        self._reason = None
        self._running = False
        self._lost = 0
        self._resend_at = -1.0
        self._resend_first = -1
        self._resend_highest = -1
        self._resend_tries = 0
        self._status_at = -1.0
        self._status_at_sample = 0
        self._last_frame = self._clock()
        self._highest = -1

    def _pump(self, timeout: float) -> None:
        """Read what arrives within `timeout` seconds and dispatch every frame."""
        ser = self._ser
        if ser is None:
            raise HardwareError(f"the port {self.port} is not open.")
        try:
            ser.timeout = max(timeout, 0.0)
            data = ser.read(max(1, ser.in_waiting))
            if data:
                more = ser.in_waiting
                if more:
                    data += ser.read(more)
        except Exception as err:  # noqa: BLE001 - pyserial raises SerialException, OSError, ...
            self._broken = f"{type(err).__name__}: {err}"
            raise HardwareError(f"the link to the board on {self.port} was lost ({err}).") from None
        for payload in self._dec.feed(data):
            self._last_frame = self._clock()
            self._dispatch(decode_message(payload))

    def _dispatch(self, m: Any) -> None:
        if isinstance(m, Samples):
            first = m.first
            if first == self._next and not self._pending:
                for j, (u, y) in enumerate(m.codes):
                    self._out_idx.append(first + j)
                    self._out_u.append(u)
                    self._out_y.append(y)
                self._next = first + len(m.codes)
            else:
                for j, pair in enumerate(m.codes):
                    if first + j >= self._next:
                        self._pending[first + j] = pair
                self._drain_pending()
            self._highest = max(self._highest, first + len(m.codes) - 1)
        elif isinstance(m, Event):
            self._on_event(m)
        elif isinstance(m, StatusReply):
            self._note_status(m)
            self._last_status = m
        elif isinstance(m, (Ack, Nak)):
            if isinstance(m, Nak) and ERRORS.get(m.error, ("",))[0] == "gone" and m.command == 7:
                self._give_up()
            self._replies[(m.tag, m.command)] = m
        elif isinstance(m, HelloAck):
            self._replies[(m.tag, -1)] = m  # type: ignore[assignment]
        while len(self._replies) > 64:
            # replies nobody waits for (SET_OUTPUT, RESEND): keep the newest only
            del self._replies[next(iter(self._replies))]

    def _drain_pending(self) -> None:
        p = self._pending
        for i in [i for i in p if i < self._next]:
            del p[i]  # already released or given up: a stale copy must not block the end
        while self._next in p:
            u, y = p.pop(self._next)
            self._out_idx.append(self._next)
            self._out_u.append(u)
            self._out_y.append(y)
            self._next += 1

    def _on_event(self, m: Event) -> None:
        kind = EVENTS.get(m.kind, f"event{m.kind}")
        ya, yb = self._ycal_total()
        reason = value = None
        if kind == "switch":
            value = ya + yb * m.b
        elif kind == "started":
            value = ya + yb * m.a / 256
        elif kind in ("limit", "done"):
            reason = REASONS.get(m.a, (f"reason{m.a}",))[0]
            if reason in ("pv_high", "pv_low", "saturated", "stuck", "runaway", "frozen"):
                value = ya + yb * m.b
            if kind == "done":
                self._final, self._reason = m.sample, reason
        self._events.append(RigEvent(kind=kind, sample=m.sample, reason=reason, value=value))

    def _note_status(self, st: StatusReply) -> None:
        if STATES.get(st.state) == "done" and self._running and self._final is None:
            self._final = st.samples
            self._reason = REASONS.get(st.reason, (f"reason{st.reason}",))[0]

    def _request_status(self) -> None:
        self._stag = (self._stag + 1) & 0xFF
        self._send(SimpleCommand(T_STATUS, self._stag).payload())
        self._status_at = self._clock()
        self._status_at_sample = self._highest + 1

    def _request_missing(self) -> None:
        """Ask the board again for the gaps in the stream; give up on what it no longer has."""
        if not self._running:
            return
        end = min(self._pending) if self._pending else (
            self._final if self._final is not None else self._highest + 1)
        if end <= self._next:
            self._resend_tries = 0
            return
        hist = self.info.history if self.info else 0
        if hist and self._next < self._highest + 1 - hist:
            self._give_up(self._highest + 1 - hist)
            return
        now = self._clock()
        # again after 0.1 wall s, or sooner in sample time: a board faster than real time (the
        # emulator) must not outrun its history while the host waits on the wall clock
        period = self._need_setup().config.sample_period
        if now - self._resend_at < 0.1 and (self._highest - self._resend_highest) * period < _KEEPALIVE:
            return
        if self._resend_first == self._next:
            self._resend_tries += 1
            if self._resend_tries > 10:
                self._give_up()
                return
        else:
            self._resend_tries = 0
        self._resend_first, self._resend_at, self._resend_highest = self._next, now, self._highest
        # every gap in one round, not only the first: one round trip per gap let a fast board
        # run further ahead than its history on a noisy link, and those samples were lost
        for first, count in self._gaps()[:_GAPS_PER_ROUND]:
            self._send(Resend(tag=self._next_tag(), first=first, count=count).payload())

    def _gaps(self) -> list[tuple[int, int]]:
        """(first, count) of each missing span from the oldest missing sample on."""
        stop = max(self._final if self._final is not None else 0, self._highest + 1)
        have = sorted(self._pending)
        gaps: list[tuple[int, int]] = []
        at = self._next
        for i in [*have, stop]:
            while i > at:
                count = min(i - at, 512)
                gaps.append((at, count))
                at += count
            at = max(at, i + 1)
        return gaps

    def _give_up(self, to: int | None = None) -> None:
        end = to if to is not None else (min(self._pending) if self._pending else (
            self._final if self._final is not None else self._highest + 1))
        # received samples inside the skipped span are released, only the missing ones are lost
        # (a skip past a pending sample once left it behind _next, and the run never ended)
        if end > self._next and not self._pending:
            self._lost += end - self._next
            self._next = end
        while self._next < end:
            pair = self._pending.pop(self._next, None)
            if pair is None:
                self._lost += 1
            else:
                self._out_idx.append(self._next)
                self._out_u.append(pair[0])
                self._out_y.append(pair[1])
            self._next += 1
        self._drain_pending()
        self._resend_tries = 0

    def _release(self) -> RigRead:
        setup = self._need_setup()
        period = setup.config.sample_period
        idx = np.asarray(self._out_idx, dtype=np.int64)
        if setup.config.mode == "logger":
            ua, ub = self._uacal_total()
        else:
            ua, ub = self._ocal_total()
        ya, yb = self._ycal_total()
        u = ua + ub * np.asarray(self._out_u, dtype=np.float64)
        y = ya + yb * np.asarray(self._out_y, dtype=np.float64)
        self._out_idx, self._out_u, self._out_y = [], [], []
        events, self._events = tuple(self._events), []
        done = self._final is not None and self._next >= self._final and not self._pending
        if done:
            self._running = False
        return RigRead(index=idx, t=idx.astype(np.float64) * period, u=u, y=y, events=events,
                       state="done" if done else "running", reason=self._reason if done else None,
                       lost=self._lost)

    # ---- commands -----------------------------------------------------------------------------
    def _next_tag(self) -> int:
        self._ctag = self._ctag % 255 + 1
        return self._ctag

    def _send(self, payload: bytes) -> None:
        if self._ser is None:
            raise HardwareError(f"the port {self.port} is not open.")
        try:
            self._ser.write(encode_frame(payload))
        except Exception as err:  # noqa: BLE001
            self._broken = f"{type(err).__name__}: {err}"
            raise HardwareError(f"the link to the board on {self.port} was lost ({err}).") from None

    def _wait(self, match: Callable[[Any], bool], timeout: float) -> Any:
        end = self._clock() + timeout
        while True:
            for key, m in list(self._replies.items()):
                if match(m):
                    del self._replies[key]
                    return m
            left = end - self._clock()
            if left <= 0:
                return None
            self._pump(min(left, 0.05))

    def _command(self, build: Callable[[int], bytes], command: int) -> Ack | Nak | None:
        tag = self._next_tag()
        for _ in range(_TRIES):
            self._send(build(tag))  # a retry keeps the tag: the board answers, not re-runs
            reply = self._wait(lambda m: isinstance(m, (Ack, Nak)) and m.tag == tag
                               and m.command == command, _RETRY)
            if reply is not None:
                return reply
        return None

    def _status_now(self) -> StatusReply | None:
        self._stag = (self._stag + 1) & 0xFF
        tag = self._stag
        for _ in range(_TRIES):
            self._last_status = None
            self._send(SimpleCommand(T_STATUS, tag).payload())
            end = self._clock() + _RETRY
            while self._clock() < end:
                self._pump(0.05)
                st = self._last_status
                if st is not None and st.tag == tag:
                    return st
        return None

    def _check(self, reply: Ack | Nak | None, what: str) -> None:
        if reply is None:
            raise HardwareError(f"the board on {self.port} did not answer {what} "
                                f"({_TRIES} tries); check the link.")
        if isinstance(reply, Nak):
            _name, meaning = ERRORS.get(reply.error, (f"error {reply.error}", "unknown error"))
            field = _field_name(reply.field) if reply.command == T_CONFIGURE else None
            hint = f" (field {field}; set it with {_FIELD_OPTIONS.get(field, 'its option')})" if field else ""
            raise HardwareError(f"the board refused {what}: {meaning}{hint}.")

    # ---- helpers ------------------------------------------------------------------------------
    def _need_info(self) -> HelloAck:
        if self.info is None:
            raise HardwareError("the backend is not open: call open() first.")
        return self.info

    def _need_setup(self) -> RigSetup:
        if self._setup is None:
            raise HardwareError("no run configured: call configure() and start() first.")
        return self._setup

    def _rig_info(self, a: HelloAck) -> RigInfo:
        oa, ob = self._ocal_total()
        ya, yb = self._ycal_total()
        out_lo, out_hi = sorted((oa, oa + ob * a.out_max))  # a negative scale swaps the ends
        y_lo, y_hi = sorted((ya, ya + yb * a.y_max))
        return RigInfo(
            rig=f"serial:{self.port}", board=a.board,
            firmware_version=".".join(map(str, a.firmware_version)),
            protocol_version=a.protocol_version, features=a.features,
            output_range=(out_lo, out_hi), y_range=(y_lo, y_hi),
            min_period=a.min_period_us * 1e-6, max_period=a.max_period_us * 1e-6,
            safe_output=oa + ob * a.safe_default, history=a.history,
            extra={"port": self.port, "baudrate": self.baudrate,
                   "board_calibration": {"y": list(a.y_calibration), "output": list(a.out_calibration),
                                         "u_adc": list(a.ua_calibration)},
                   "user_calibration": {"y": list(self._ycal), "u": list(self._ucal)},
                   "codes": {"y_max": a.y_max, "u_adc_max": a.u_adc_max, "out_max": a.out_max}},
        )

    _last_status: StatusReply | None = None


def _fields(msg: Configure) -> dict[str, int]:
    return {name: getattr(msg, name) for name, _ in CONFIG_FIELDS}


def _field_name(offset: int) -> str | None:
    for name, _ in CONFIG_FIELDS:
        if config_offset(name) == offset:
            return name
    return None


def _cal(name: str, value: Any) -> tuple[float, float]:
    try:
        scale, offset = (float(v) for v in value)
    except (TypeError, ValueError):
        raise InvalidParameterError(f"`{name}` must be a pair (scale, offset); got {value!r}.") from None
    if not (math.isfinite(scale) and math.isfinite(offset)) or scale == 0.0:
        raise InvalidParameterError(f"`{name}` needs a finite, non-zero scale; got {value!r}.")
    return scale, offset
