"""An emulated rig: the real firmware core on a pseudo-terminal, driving a relaytune plant.

:class:`Emulator` opens a pty pair; the host (``relaytune acquire --port PTY``, or any serial
program) talks to the slave side exactly as to a USB-serial board. Behind it the firmware core
(:class:`~relaytune.hardware.firmware.FirmwareCore`, the C code a board runs) ticks at its
configured sample period against the emulator's own clock; each tick it reads the process
value through an emulated ADC and its output drives the plant through an emulated DAC, the
plant advancing exactly (zero-order hold, dead time split exactly: :class:`PlantStepper`).
A pty ignores the baud rate, so the emulator paces the bytes itself: a tick carries at most
``baud / 10 * period`` bytes each way.

``speed`` sets emulated seconds per wall second; ``math.inf`` runs as fast as the host reads
(the emulator advances only while the host has read what was sent and has spoken within the
last 0.4 emulated seconds, so timing seen by the board's watchdog stays true), for tests. With ``external_relay`` the plant is driven by an
analog comparator switching at the exact crossing instant, like the reference rig, and the
board (in logger mode) only samples u and y. Faults (:class:`Fault`) break the link, the sensor
or the actuator at a chosen emulated time.
"""

from __future__ import annotations

import contextlib
import errno
import math
import os
import struct
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Self

import numpy as np
from scipy.optimize import brentq

from relaytune._validation import as_float, as_rng, check_choice, check_nonnegative, check_positive
from relaytune.exceptions import InvalidParameterError
from relaytune.hardware.backend import check_pair
from relaytune.hardware.firmware import FirmwareCore, FirmwareLibrary
from relaytune.plants import Plant, PlantStepper
from relaytune.relay import Relay

__all__ = ["FAULT_KINDS", "Emulator", "Fault"]

#: fault kind -> what it does
FAULT_KINDS: dict[str, str] = {
    "drop": "bytes on the link are lost (each with probability `rate`)",
    "corrupt": "bytes on the link are changed (each with probability `rate`)",
    "disconnect": "the cable is pulled: the port disappears (the board keeps running)",
    "host-silent": "nothing the host sends reaches the board any more",
    "stuck": "the sensor reading freezes at its value",
    "saturate": "the sensor reads the top of its range (an open thermistor)",
    "runaway": "the actuator sticks on: the plant input goes to the top of its range",
}
_DIRECTIONS = ("both", "to-host", "to-board")
#: emulated seconds the board idles at before any configuration
_IDLE_PERIOD = 0.01
#: bytes the host may leave unread before a fast emulator waits for it
_MAX_UNREAD = 256
#: emulated seconds a fast emulator runs on without a byte from the host; past it, it keeps
#: real time until the host speaks (the pty's own buffers can hide from FIONREAD what the host
#: has not read yet, and a busy machine would let the board's watchdog outrun a live host)
_HOST_LEAD = 0.4


@dataclass(frozen=True, slots=True)
class Fault:
    """One injected fault, active over ``[start, end)`` of emulated time.

    Parameters
    ----------
    kind : str
        A key of :data:`FAULT_KINDS`.
    start, end : float
        Emulated seconds since the emulator started.
    rate : float
        For 'drop' and 'corrupt': probability per byte (0..1).
    direction : {'both', 'to-host', 'to-board'}
        For 'drop' and 'corrupt': which way.

    Examples
    --------
    >>> Fault.parse("drop@2:rate=0.01,direction=to-host")
    Fault(kind='drop', start=2.0, end=inf, rate=0.01, direction='to-host')
    """

    kind: str
    start: float = 0.0
    end: float = math.inf
    rate: float = 0.0
    direction: str = "both"

    def __post_init__(self) -> None:
        check_choice("fault kind", self.kind, FAULT_KINDS)
        check_nonnegative("fault start", self.start, unit="seconds")
        if not self.end > self.start:
            raise InvalidParameterError(f"a fault's `end` must exceed its `start`; got {self.end!r}.")
        rate = as_float("fault rate", self.rate)
        if not 0.0 <= rate <= 1.0:
            raise InvalidParameterError(f"a fault's `rate` must lie in 0..1; got {rate!r}.")
        check_choice("fault direction", self.direction, _DIRECTIONS)

    @classmethod
    def parse(cls, text: str) -> Fault:
        """Parse ``KIND[@START][:key=value,...]`` (keys end, rate, direction)."""
        head, _, opts = text.partition(":")
        kind, _, at = head.partition("@")
        kw: dict[str, Any] = {"kind": kind.strip()}
        try:
            if at:
                kw["start"] = float(at)
            for item in filter(None, (o.strip() for o in opts.split(","))):
                key, sep, value = item.partition("=")
                if not sep or key not in ("end", "rate", "direction"):
                    raise InvalidParameterError(item)  # said in full below
                kw[key] = value if key == "direction" else float(value)
        except ValueError:
            raise InvalidParameterError(
                f"`--fault` must look like KIND[@START][:rate=R,end=S,direction=D], e.g. "
                f"'drop@2:rate=0.01'; got {text!r}.") from None
        return cls(**kw)


class _Channel:
    """A linear ADC/DAC: code <-> value with the board's float32 calibration."""

    __slots__ = ("full", "offset", "scale")

    def __init__(self, lo: float, hi: float, full: int) -> None:
        # the board reports scale and offset as float32: use exactly those numbers
        self.scale = _f32((hi - lo) / full)
        self.offset = _f32(lo)
        self.full = full

    def code(self, value: float) -> int:
        q = round((value - self.offset) / self.scale)
        return 0 if q < 0 else self.full if q > self.full else int(q)

    def value(self, code: int) -> float:
        return self.offset + self.scale * code


def _f32(x: float) -> float:
    return struct.unpack("<f", struct.pack("<f", x))[0]


class Emulator:
    """A rig on a pseudo-terminal: the firmware core, an ADC, a DAC and a plant.

    Parameters
    ----------
    plant : Plant
        The process.
    y_range, u_range : (float, float)
        Process values and plant inputs that codes 0 and full scale stand for (the ADC and
        DAC ranges, in plant units); values outside clip.
    adc_bits : int
        Resolution of the ADC and DAC (1..16); default 16.
    noise_std : float
        Standard deviation of the measurement noise added before the ADC.
    operating_point : (float, float)
        ``(u0, y0)``: the plant rests at output `y0` under input `u0`; the board's safe output
        is the code nearest `u0`.
    external_relay : Relay, optional
        An analog comparator driving the plant instead of the board (the reference rig; run
        the board in logger mode). Its levels are added to `u0`.
    setpoint : float
        Setpoint of `external_relay`.
    baud : int
        Link rate in baud (10 bits per byte); default 500 000.
    speed : float
        Emulated seconds per wall second; ``math.inf``: as fast as the host reads.
    faults : sequence of Fault
    fault_origin : {'emulator', 'run'}
        Where the faults' times count from: the emulator's start (default), or sample 0 of
        the current test ('run': a fault waits for a test to start, however long the host
        takes to connect).
    rng : None, int, SeedSequence or Generator
        Source of the noise and of the link faults.
    library : FirmwareLibrary, optional
        A firmware build (default: the checkout's, built if needed).
    link : path-like, optional
        Also make the port reachable as this symbolic link (removed on close).
    name : str
        Board name reported to the host.
    clock, sleep : callables
        Wall clock (seconds) and sleep, for pacing.

    Examples
    --------
    >>> from relaytune.plants import FOPDT
    >>> emu = Emulator(FOPDT(1.0, 5.0, 1.0), y_range=(-2, 2), u_range=(-2, 2))  # doctest: +SKIP
    >>> with emu:                                                                # doctest: +SKIP
    ...     print(emu.port)       # give this to relaytune acquire --port
    /dev/pts/7
    """

    def __init__(self, plant: Plant, *, y_range: tuple[float, float] = (-10.0, 10.0),
                 u_range: tuple[float, float] = (-10.0, 10.0), adc_bits: int = 16,
                 noise_std: float = 0.0, operating_point: tuple[float, float] = (0.0, 0.0),
                 external_relay: Relay | None = None, setpoint: float = 0.0,
                 baud: int = 500_000, speed: float = 1.0, faults: Sequence[Fault] = (),
                 fault_origin: str = "emulator", rng: Any = None, library: FirmwareLibrary | None = None,
                 link: str | os.PathLike[str] | None = None, name: str = "emulator",
                 clock: Callable[[], float] = time.monotonic,
                 sleep: Callable[[float], None] = time.sleep) -> None:
        if not isinstance(plant, Plant):
            raise InvalidParameterError(f"`plant` must be a relaytune Plant; got {type(plant).__name__}.")
        if external_relay is not None and not isinstance(external_relay, Relay):
            raise InvalidParameterError("`external_relay` must be a relaytune Relay or None.")
        if isinstance(adc_bits, bool) or not isinstance(adc_bits, int) or not 1 <= adc_bits <= 16:
            raise InvalidParameterError(f"`adc_bits` must be an integer in 1..16; got {adc_bits!r}.")
        ylo, yhi = check_pair("y_range", y_range)
        ulo, uhi = check_pair("u_range", u_range)
        self.speed = math.inf if speed == math.inf else check_positive("speed", speed)
        self.baud = int(check_positive("baud", baud))
        self.noise_std = check_nonnegative("noise_std", noise_std)
        for f in faults:
            if not isinstance(f, Fault):
                raise InvalidParameterError(f"`faults` must hold Fault objects; got {f!r}.")
        self.faults = tuple(faults)
        self.fault_origin = check_choice("fault_origin", fault_origin, ("emulator", "run"))
        full = (1 << adc_bits) - 1
        self._y = _Channel(ylo, yhi, full)
        self._u = _Channel(ulo, uhi, full)
        u0, y0 = check_pair("operating_point", operating_point, ordered=False)
        self._safe_code = self._u.code(u0)
        self.u0 = self._u.value(self._safe_code)  # the rest input the DAC can really make
        self.y0 = y0
        self.plant = plant
        self.external_relay = external_relay
        self.setpoint = as_float("setpoint", setpoint)
        self._rng = as_rng(rng)
        self.library = library if library is not None else FirmwareLibrary.load()
        self.core = FirmwareCore(
            self.library, name=name, y_max=full, u_adc_max=full, out_max=full,
            safe_default=self._safe_code, calibration=(self._y.scale, self._y.offset,
                                                       self._u.scale, self._u.offset,
                                                       self._u.scale, self._u.offset))
        self._stepper = PlantStepper(plant, _IDLE_PERIOD, operating_point=(self.u0, y0))
        self._clock, self._sleep = clock, sleep
        self._high = external_relay is not None and self.setpoint - y0 >= 0.0
        self.time = 0.0
        self.ticks = 0
        self.run_started: float | None = None
        self._heard_at = 0.0  # emulated time of the newest byte from the host
        self.plant_input = self.u0
        self.bytes_to_host = 0
        self.bytes_to_board = 0
        self.link_path = Path(link) if link is not None else None
        import tty  # POSIX only: the emulator needs a pseudo-terminal

        self._master, self._slave = os.openpty()
        tty.setraw(self._slave)
        os.set_blocking(self._master, False)
        self.port = os.ttyname(self._slave)
        if self.link_path is not None:
            with contextlib.suppress(FileNotFoundError):
                self.link_path.unlink()
            self.link_path.symlink_to(self.port)
        self.connected = True
        self._rx = bytearray()      # from the host, not yet delivered to the board
        self._wbuf = bytearray()    # for the host, not yet taken by the pty
        self._budget = 0.0
        self._frozen_code: int | None = None
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._ran = False

    # ---- life cycle -----------------------------------------------------------------------
    def __enter__(self) -> Self:
        self.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def start(self) -> None:
        """Run the emulator in a background thread."""
        if self._thread is None:
            self._thread = threading.Thread(target=self.run, name="relaytune-emulator", daemon=True)
            self._thread.start()

    def close(self) -> None:
        """Stop the clock and remove the port."""
        self._stop.set()
        if self._thread is not None and self._thread is not threading.current_thread():
            self._thread.join(timeout=10.0)
        self._disconnect()

    def run(self, *, once: bool = False) -> None:
        """Run in this thread until :meth:`close` (or, with `once`, shortly after a test ends)."""
        wall0 = self._clock()
        was_fast = False
        ended_at: float | None = None
        while not self._stop.is_set():
            running = self.core.state == 2
            fast = (math.isinf(self.speed) and running and self.connected
                    and self.time - self._heard_at < _HOST_LEAD)
            speed = 1.0 if math.isinf(self.speed) else self.speed
            if fast != was_fast:
                wall0 = self._clock() - self.time / speed  # re-base the clock on a change of pace
                was_fast = fast
            if fast:
                self._flush()
                if self._unread() > _MAX_UNREAD:
                    self._sleep(0.0005)  # the host is behind: let it read
                    continue
            else:
                ahead = self.time / speed - (self._clock() - wall0)
                if ahead > 0.002:
                    self._sleep(min(ahead, 0.05))
                    continue
                if ahead < -1.0:
                    wall0 = self._clock() - self.time / speed  # a stall: do not race to catch up
            self._tick()
            if once and self._ran and not running:
                ended_at = ended_at if ended_at is not None else self._clock()
                if self._clock() - ended_at > 1.0:
                    return
            self._ran = self._ran or running

    # ---- one sample period ------------------------------------------------------------------
    def _tick(self) -> None:
        period = self.core.period or _IDLE_PERIOD
        if period != self._stepper.dt:
            self._stepper.retime(period)
        t = self.time
        self._link_in(period)
        y_code = self._sense(t)
        u_code = self._u.code(self.plant_input)
        if self.core.state == 2 and self.core.samples == 0:
            self.run_started = t  # this tick makes sample 0 of a run
        out = self.core.tick(y_code, u_code)
        if self.external_relay is not None:
            self._analog_interval(t, self.external_relay)
        else:
            u = self._u.value(out)
            if self._active("runaway"):
                u = self._u.value(self._u.full)
            self.plant_input = u
            self._stepper.step(u)
        self._link_out(period)
        self.ticks += 1
        self.time = t + period

    def _sense(self, t: float) -> int:
        y = self._stepper.output
        if self.noise_std > 0.0:
            y += self.noise_std * float(self._rng.standard_normal())
        code = self._y.code(y)
        if self._active("saturate"):
            return self._y.full
        if self._active("stuck"):
            if self._frozen_code is None:
                self._frozen_code = code
            return self._frozen_code
        return code

    def _analog_interval(self, t: float, relay: Relay) -> None:
        """The comparator switches at the exact crossing inside the interval."""
        s = self._stepper
        r, eps = self.setpoint, relay.hysteresis
        level = (lambda high: self.u0 + (relay.high if high else relay.low))
        if self._active("runaway"):
            s.step(self._u.value(self._u.full))
            self.plant_input = self._u.value(self._u.full)
            return
        s.change_input(level(self._high), 0.0)
        pos = 0.0
        for _ in range(16):
            thr = r + eps if self._high else r - eps
            sign = 1.0 if self._high else -1.0

            def past(q: float, thr: float = thr, sign: float = sign) -> float:
                return sign * ((s.output if q == 0.0 else s.output_at(q)) - thr)

            if pos == 0.0 and past(0.0) > 0.0:
                at = 0.0  # already beyond the threshold at the sample instant
            elif past(1.0) > 0.0:
                lo = pos + 1e-9 if pos > 0.0 else 0.0
                at = lo if past(lo) > 0.0 else brentq(past, lo, 1.0, xtol=1e-14)
            else:
                break
            if at >= 1.0:
                break  # exactly at the next instant: that interval switches
            self._high = not self._high
            s.change_input(level(self._high), at)
            pos = at if at > 0.0 else 1e-12
        self.plant_input = level(self._high)
        s.step()

    def _fault_time(self) -> float:
        """The time the faults' `start` and `end` are compared with (-inf: none is due)."""
        if self.fault_origin == "emulator":
            return self.time
        return -math.inf if self.run_started is None else self.time - self.run_started

    def _active(self, kind: str) -> Fault | None:
        t = self._fault_time()
        for f in self.faults:
            if f.kind == kind and f.start <= t < f.end:
                return f
        return None

    # ---- the link ---------------------------------------------------------------------------
    def _link_in(self, period: float) -> None:
        self._budget = min(self._budget + self.baud / 10.0 * period, 4096.0)
        if not self.connected:
            return
        if self._active("disconnect"):
            self._disconnect()
            return
        try:
            data = os.read(self._master, 65536)
        except BlockingIOError:
            data = b""
        except OSError as err:
            if err.errno != errno.EIO:  # EIO: no host has the port open
                raise
            data = b""
        if data:
            self._rx += data
            self._heard_at = self.time
        n = min(len(self._rx), int(self._budget))
        if n:
            chunk = self._faulty(bytes(self._rx[:n]), "to-board")
            del self._rx[:n]
            if not self._active("host-silent"):
                self.core.receive(chunk)
                self.bytes_to_board += len(chunk)

    def _link_out(self, period: float) -> None:
        data = self.core.transmit(int(self.baud / 10.0 * period) + 1)
        if not self.connected:
            return
        if data:
            self.bytes_to_host += len(data)
            self._wbuf += self._faulty(data, "to-host")
        self._flush()
        if len(self._wbuf) > 1 << 16:
            del self._wbuf[:-(1 << 16)]  # a host that reads nothing: the UART drops bytes

    def _flush(self) -> None:
        """Hand what is waiting for the host to the pty, as much as it takes."""
        if self._wbuf and self.connected:
            try:
                n = os.write(self._master, self._wbuf)
                del self._wbuf[:n]
            except BlockingIOError:
                pass

    def _faulty(self, data: bytes, direction: str) -> bytes:
        t = self._fault_time()
        out = data
        for f in self.faults:
            if f.kind not in ("drop", "corrupt") or not f.start <= t < f.end:
                continue
            if f.direction not in ("both", direction) or f.rate == 0.0:
                continue
            hits = self._rng.random(len(out)) < f.rate
            if not hits.any():
                continue
            arr = np.frombuffer(out, dtype=np.uint8).copy()
            if f.kind == "drop":
                arr = arr[~hits]
            else:
                arr[hits] ^= self._rng.integers(1, 256, int(hits.sum()), dtype=np.uint8)
            out = arr.tobytes()
        return out

    def _unread(self) -> int:
        """Bytes sent to the host that it has not read yet."""
        import fcntl
        import termios

        try:
            buf = fcntl.ioctl(self._slave, termios.FIONREAD, b"\0\0\0\0")
            return struct.unpack("i", buf)[0] + len(self._wbuf)
        except OSError:
            return 0

    def _disconnect(self) -> None:
        if not self.connected:
            return
        self.connected = False
        for fd in (self._master, self._slave):
            with contextlib.suppress(OSError):
                os.close(fd)
        if self.link_path is not None:
            with contextlib.suppress(FileNotFoundError):
                self.link_path.unlink()

    # ---- what a test can observe ------------------------------------------------------------
    @property
    def safe_output(self) -> float:
        """The plant input the board's safe state gives (the operating point's input)."""
        return self.u0

    @property
    def board_output(self) -> float:
        """The board's output now, in plant units (what the DAC makes of its code)."""
        return self._u.value(self.core.output)

    @property
    def board_state(self) -> str:
        """'idle', 'ready', 'running' or 'done'."""
        return ("idle", "ready", "running", "done")[self.core.state]

    @property
    def board_reason(self) -> int:
        """Why the board's last run ended (:data:`relaytune.hardware.protocol.REASONS`)."""
        return self.core.reason

    def wait_until(self, condition: Callable[[Emulator], bool], timeout: float = 10.0) -> bool:
        """Wait (wall seconds) until `condition(self)` holds; returns whether it did."""
        end = self._clock() + timeout
        while self._clock() < end:
            if condition(self):
                return True
            self._sleep(0.01)
        return condition(self)
