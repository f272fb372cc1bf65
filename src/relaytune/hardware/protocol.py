"""The relaytune serial protocol, version 1: framing and every message (docs/protocol.md).

A frame is ``COBS(payload + CRC16_LE(payload)) + b"\\x00"``; the CRC is CRC-16/CCITT-FALSE
(:func:`binascii.crc_hqx` with initial value 0xFFFF). The firmware's ``core/rt_frame.c`` and
``core/rt_wire.h`` are the C side of this module; both test suites read the same vectors
(``firmware/tests/protocol_vectors.txt``), so the two stay byte-compatible.

Examples
--------
>>> frame = encode_frame(Hello(tag=7).payload())
>>> frame.hex()
'060107011a7200'
>>> dec = FrameDecoder()
>>> [decode_message(p) for p in dec.feed(frame)]
[Hello(tag=7, host_version=1)]
"""

from __future__ import annotations

import binascii
import struct
from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import ClassVar

from relaytune.exceptions import HardwareError, InvalidParameterError

__all__ = [
    "CONFIG_FIELDS",
    "ERRORS",
    "EVENTS",
    "FEATURES",
    "MAX_BATCH",
    "MAX_PAYLOAD",
    "MODES",
    "PROTOCOL_VERSION",
    "REASONS",
    "STATES",
    "Ack",
    "Configure",
    "Event",
    "FrameDecoder",
    "Hello",
    "HelloAck",
    "Nak",
    "PidGains",
    "Resend",
    "Samples",
    "SetOutput",
    "SimpleCommand",
    "StatusReply",
    "cobs_decode",
    "cobs_encode",
    "crc16",
    "decode_message",
    "encode_frame",
]

PROTOCOL_VERSION = 1
MAX_PAYLOAD = 64
MAX_FRAME = MAX_PAYLOAD + 4
MAX_BATCH = 8

#: mode name -> code (CONFIGURE)
MODES: dict[str, int] = {"relay": 0, "online": 1, "logger": 2, "host": 3}
FLAG_SETPOINT_FROM_FIRST = 0x01
FLAG_REVERSE = 0x02
#: state code -> name (STATUS)
STATES: dict[int, str] = {0: "idle", 1: "ready", 2: "running", 3: "done"}
#: reason code -> (name, what it means); why a run ended
REASONS: dict[int, tuple[str, str]] = {
    0: ("none", "still running"),
    1: ("host_stop", "stopped by the host"),
    2: ("max_time", "the maximum test time was reached"),
    3: ("pv_high", "the process value rose above its upper limit"),
    4: ("pv_low", "the process value fell below its lower limit"),
    5: ("host_lost", "the board heard nothing from the host for longer than its watchdog"),
    6: ("stuck", ("the process value did not respond to a switch of the output (sensor stuck, "
                 "disconnected, or actuator failed)")),
    7: ("runaway", ("the process value kept moving against the output after a switch "
                   "(runaway, or a reversed sensor or actuator)")),
    8: ("saturated", "the sensor reading sat at the end of its range (open or shorted sensor)"),
    9: ("no_switch", ("the relay did not switch for longer than the cycle timeout (the process "
                     "cannot reach the setpoint with these relay levels)")),
    10: ("overrun", "the board missed a sample tick (sample period too short for the board)"),
    11: ("frozen", ("the sensor reading did not change at all for longer than the frozen limit "
                   "(a hung or disconnected digital sensor)")),
}
#: event kind code -> name
EVENTS: dict[int, str] = {1: "started", 2: "switch", 3: "limit", 4: "done"}
#: NAK error code -> (name, what it means)
ERRORS: dict[int, tuple[str, str]] = {
    1: ("length", "the message had the wrong length"),
    2: ("mode", "the board does not support this mode"),
    3: ("period", "the board cannot sample at exactly this period"),
    4: ("levels", "a relay level lies outside the output bounds"),
    5: ("limits", "the output or process-value bounds are inconsistent or out of range"),
    6: ("busy", "a test is running"),
    7: ("not_configured", "the board has no configuration (or no PID gains) for this"),
    8: ("unknown", "unknown command"),
    9: ("gone", "the requested samples are no longer in the board's history"),
    10: ("value", "a value is out of range"),
    11: ("state", "the command does not apply in the current mode or state"),
}
#: feature bit -> name (HELLO_ACK)
FEATURES: dict[int, str] = {0x01: "pid", 0x02: "logger", 0x04: "host", 0x08: "resend"}

T_HELLO, T_CONFIGURE, T_START, T_STOP, T_STATUS, T_SET_OUTPUT, T_RESEND, T_PID = range(1, 9)
T_HELLO_ACK, T_ACK, T_NAK, T_SAMPLES, T_EVENT, T_STATUS_REPLY = range(0x81, 0x87)
COMMAND_NAMES: dict[int, str] = {
    T_HELLO: "HELLO", T_CONFIGURE: "CONFIGURE", T_START: "START", T_STOP: "STOP",
    T_STATUS: "STATUS", T_SET_OUTPUT: "SET_OUTPUT", T_RESEND: "RESEND", T_PID: "PID",
}


def crc16(data: bytes) -> int:
    """CRC-16/CCITT-FALSE of `data` (check value 0x29B1 for ``b"123456789"``)."""
    return binascii.crc_hqx(data, 0xFFFF)


def cobs_encode(data: bytes) -> bytes:
    """Consistent-overhead byte stuffing of `data` (no trailing delimiter)."""
    out = bytearray()
    for block in data.split(b"\x00"):
        # blocks longer than 254 bytes need extra code bytes; frames here never are that long
        while len(block) >= 254:
            out.append(0xFF)
            out += block[:254]
            block = block[254:]
        out.append(len(block) + 1)
        out += block
    return bytes(out)


def cobs_decode(data: bytes) -> bytes | None:
    """Inverse of :func:`cobs_encode`; None if `data` is not valid COBS."""
    out = bytearray()
    i, n = 0, len(data)
    while i < n:
        code = data[i]
        if code == 0 or i + code > n:
            return None
        out += data[i + 1:i + code]
        i += code
        if code != 0xFF and i < n:
            out.append(0)
    return bytes(out)


def encode_frame(payload: bytes) -> bytes:
    """One frame on the wire: COBS of payload + CRC (little-endian), then ``0x00``."""
    if not 0 < len(payload) <= MAX_PAYLOAD:
        raise InvalidParameterError(f"`payload` of {len(payload)} bytes; a frame holds 1..{MAX_PAYLOAD}.")
    crc = crc16(payload)
    return cobs_encode(payload + bytes((crc & 0xFF, crc >> 8))) + b"\x00"


class FrameDecoder:
    """Split a byte stream into verified payloads; a bad frame is counted and skipped.

    After a lost or corrupted byte the decoder resynchronises at the next ``0x00``.
    """

    __slots__ = ("_buf", "_overflow", "errors", "frames")

    def __init__(self) -> None:
        self._buf = bytearray()
        self._overflow = False
        self.errors = 0
        self.frames = 0

    def feed(self, data: bytes) -> Iterator[bytes]:
        """Yield the payload of every complete, valid frame in `data` (CRC removed)."""
        start = 0
        while True:
            end = data.find(b"\x00", start)
            if end < 0:
                self._buf += data[start:]
                if len(self._buf) > MAX_FRAME:
                    # longer than any frame: garbage until the next delimiter
                    self._buf.clear()
                    self._overflow = True
                return
            chunk = bytes(self._buf) + data[start:end] if self._buf else data[start:end]
            self._buf.clear()
            start = end + 1
            if self._overflow:
                self._overflow = False
                self.errors += 1
                continue
            if not chunk:
                continue
            payload = _check_frame(chunk)
            if payload is None:
                self.errors += 1
            else:
                self.frames += 1
                yield payload


def _check_frame(chunk: bytes) -> bytes | None:
    if len(chunk) > MAX_FRAME:
        return None
    raw = cobs_decode(chunk)
    if raw is None or len(raw) < 3:
        return None
    payload, crc = raw[:-2], raw[-2] | (raw[-1] << 8)
    return payload if crc16(payload) == crc else None


# ---------------------------------------------------------------------------------------------
# messages: host -> board


@dataclass(frozen=True, slots=True)
class Hello:
    """HELLO: the host asks for the board's identity and protocol version."""

    tag: int
    host_version: int = PROTOCOL_VERSION
    type: ClassVar[int] = T_HELLO

    def payload(self) -> bytes:
        return struct.pack("<BBB", self.type, self.tag, self.host_version)


@dataclass(frozen=True, slots=True)
class SimpleCommand:
    """START, STOP or STATUS (type and tag only)."""

    type: int
    tag: int

    def payload(self) -> bytes:
        return struct.pack("<BB", self.type, self.tag)


@dataclass(frozen=True, slots=True)
class SetOutput:
    """SET_OUTPUT (mode host): the output code to apply from the next sample."""

    tag: int
    output: int
    type: ClassVar[int] = T_SET_OUTPUT

    def payload(self) -> bytes:
        return struct.pack("<BBH", self.type, self.tag, self.output)


@dataclass(frozen=True, slots=True)
class Resend:
    """RESEND: send samples ``first .. first + count - 1`` again from the history."""

    tag: int
    first: int
    count: int
    type: ClassVar[int] = T_RESEND

    def payload(self) -> bytes:
        return struct.pack("<BBIH", self.type, self.tag, self.first, self.count)


@dataclass(frozen=True, slots=True)
class PidGains:
    """PID: gains of the online PID in counts and seconds (kp, ki per s, kd in s, tf, tt)."""

    tag: int
    kp: float
    ki: float
    kd: float
    tf: float
    tt: float
    type: ClassVar[int] = T_PID

    def payload(self) -> bytes:
        return struct.pack("<BB5f", self.type, self.tag, self.kp, self.ki, self.kd, self.tf, self.tt)


#: CONFIGURE fields in wire order: (name, struct code); offsets follow from the order
CONFIG_FIELDS: tuple[tuple[str, str], ...] = (
    ("mode", "B"), ("flags", "B"), ("period_us", "I"), ("setpoint_q8", "i"),
    ("hysteresis_q8", "i"), ("out_high", "H"), ("out_low", "H"), ("out_min", "H"),
    ("out_max", "H"), ("safe", "H"), ("pv_min", "H"), ("pv_max", "H"), ("max_samples", "I"),
    ("rest", "I"), ("host_timeout", "I"), ("watch", "I"), ("watch_delta", "H"),
    ("cycle_timeout", "I"), ("saturation", "H"), ("u_mid", "H"), ("samples_per_frame", "B"),
    ("frozen", "H"),
)
_CONFIG_FORMAT = "<BB" + "".join(code for _, code in CONFIG_FIELDS)


def config_offset(name: str) -> int:
    """Byte offset of a CONFIGURE field in its payload (what a NAK's field byte holds)."""
    off = 2
    for n, code in CONFIG_FIELDS:
        if n == name:
            return off
        off += struct.calcsize("<" + code)
    raise InvalidParameterError(f"`name` {name!r} is not a CONFIGURE field; one of "
                                f"{', '.join(n for n, _ in CONFIG_FIELDS)}.")


@dataclass(frozen=True, slots=True)
class Configure:
    """CONFIGURE: everything a run needs, in counts and samples (see docs/protocol.md)."""

    tag: int
    mode: int
    flags: int
    period_us: int
    setpoint_q8: int
    hysteresis_q8: int
    out_high: int
    out_low: int
    out_min: int
    out_max: int
    safe: int
    pv_min: int
    pv_max: int
    max_samples: int
    rest: int
    host_timeout: int
    watch: int
    watch_delta: int
    cycle_timeout: int
    saturation: int
    u_mid: int
    samples_per_frame: int
    frozen: int = 0
    type: ClassVar[int] = T_CONFIGURE

    def payload(self) -> bytes:
        values = [getattr(self, name) for name, _ in CONFIG_FIELDS]
        try:
            return struct.pack(_CONFIG_FORMAT, self.type, self.tag, *values)
        except struct.error as err:
            raise HardwareError(f"a CONFIGURE field is out of its wire range ({err}).") from None


# ---------------------------------------------------------------------------------------------
# messages: board -> host


@dataclass(frozen=True, slots=True)
class HelloAck:
    """HELLO_ACK: who the board is, what it can do and how its codes map to volts."""

    tag: int
    protocol_version: int
    firmware_version: tuple[int, int, int]
    board: str
    y_max: int
    u_adc_max: int
    out_max: int
    safe_default: int
    min_period_us: int
    max_period_us: int
    history: int
    features: frozenset[str]
    y_calibration: tuple[float, float]
    out_calibration: tuple[float, float]
    ua_calibration: tuple[float, float]
    type: ClassVar[int] = T_HELLO_ACK
    _FORMAT: ClassVar[str] = "<BBBBBB12sHHHHIIHB6f"

    def payload(self) -> bytes:
        bits = sum(b for b, n in FEATURES.items() if n in self.features)
        return struct.pack(
            self._FORMAT, self.type, self.tag, self.protocol_version, *self.firmware_version,
            self.board.encode("ascii")[:12], self.y_max, self.u_adc_max, self.out_max,
            self.safe_default, self.min_period_us, self.max_period_us, self.history, bits,
            *self.y_calibration, *self.out_calibration, *self.ua_calibration)

    @classmethod
    def parse(cls, p: bytes) -> HelloAck:
        if len(p) >= 3 and p[2] != PROTOCOL_VERSION:
            # the version byte sits at the same place in every version: check it first
            raise UnknownVersionError(p[2])
        v = struct.unpack(cls._FORMAT, p)
        name = v[6].split(b"\x00", 1)[0].decode("ascii", "replace")
        feats = frozenset(n for b, n in FEATURES.items() if v[14] & b)
        return cls(tag=v[1], protocol_version=v[2], firmware_version=(v[3], v[4], v[5]),
                   board=name, y_max=v[7], u_adc_max=v[8], out_max=v[9], safe_default=v[10],
                   min_period_us=v[11], max_period_us=v[12], history=v[13], features=feats,
                   y_calibration=(v[15], v[16]), out_calibration=(v[17], v[18]),
                   ua_calibration=(v[19], v[20]))


class UnknownVersionError(HardwareError):
    """The board speaks a protocol version this relaytune does not know."""

    def __init__(self, version: int) -> None:
        super().__init__(
            f"the board speaks protocol version {version}; this relaytune speaks version "
            f"{PROTOCOL_VERSION}. Flash the firmware of this relaytune (make -C firmware avr "
            "flash) or install the relaytune that matches the board."
        )
        self.version = version


@dataclass(frozen=True, slots=True)
class Ack:
    """ACK of the command `command` sent with `tag`."""

    tag: int
    command: int
    type: ClassVar[int] = T_ACK

    def payload(self) -> bytes:
        return struct.pack("<BBB", self.type, self.tag, self.command)


@dataclass(frozen=True, slots=True)
class Nak:
    """NAK: the command was refused; `error` is a key of :data:`ERRORS`, `field` an offset."""

    tag: int
    command: int
    error: int
    field: int
    type: ClassVar[int] = T_NAK

    def payload(self) -> bytes:
        return struct.pack("<BBBBB", self.type, self.tag, self.command, self.error, self.field)


@dataclass(frozen=True, slots=True)
class Samples:
    """SAMPLES: consecutive samples from index `first`: output (or u ADC) and y codes."""

    first: int
    codes: tuple[tuple[int, int], ...] = field(default=())
    type: ClassVar[int] = T_SAMPLES

    def payload(self) -> bytes:
        flat = [c for pair in self.codes for c in pair]
        return struct.pack(f"<BIB{2 * len(self.codes)}H", self.type, self.first, len(self.codes), *flat)


@dataclass(frozen=True, slots=True)
class Event:
    """EVENT: `kind` (:data:`EVENTS`) at sample `sample` with two values (see docs)."""

    kind: int
    sample: int
    a: int
    b: int
    type: ClassVar[int] = T_EVENT

    def payload(self) -> bytes:
        return struct.pack("<BBIii", self.type, self.kind, self.sample, self.a, self.b)


@dataclass(frozen=True, slots=True)
class StatusReply:
    """STATUS reply: state, why it ended, samples so far, live readings, link counters."""

    tag: int
    state: int
    reason: int
    samples: int
    output: int
    y: int
    u: int
    setpoint_q8: int
    rx_errors: int
    tx_dropped: int
    mode: int
    type: ClassVar[int] = T_STATUS_REPLY
    _FORMAT: ClassVar[str] = "<BBBBIHHHiHHB"

    def payload(self) -> bytes:
        return struct.pack(self._FORMAT, self.type, self.tag, self.state, self.reason, self.samples,
                           self.output, self.y, self.u, self.setpoint_q8, self.rx_errors,
                           self.tx_dropped, self.mode)


Message = (Hello | SimpleCommand | SetOutput | Resend | PidGains | Configure | HelloAck | Ack | Nak
           | Samples | Event | StatusReply)


def decode_message(p: bytes) -> Message:
    """The message of a verified payload; :class:`HardwareError` if it is malformed.

    Raises
    ------
    UnknownVersionError
        For a HELLO_ACK of another protocol version.
    HardwareError
        For an unknown type or a payload of the wrong length.
    """
    t = p[0]
    try:
        if t == T_SAMPLES:
            first, n = struct.unpack_from("<IB", p, 1)
            if len(p) != 6 + 4 * n or n > MAX_BATCH:
                raise struct.error("length")
            flat = struct.unpack_from(f"<{2 * n}H", p, 6)
            return Samples(first, tuple(zip(flat[::2], flat[1::2], strict=True)))
        if t == T_HELLO_ACK:
            return HelloAck.parse(p)
        if t == T_STATUS_REPLY:
            return StatusReply(*struct.unpack(StatusReply._FORMAT, p)[1:])
        if t == T_EVENT:
            return Event(*struct.unpack("<BBIii", p)[1:])
        if t == T_ACK:
            return Ack(*struct.unpack("<BBB", p)[1:])
        if t == T_NAK:
            return Nak(*struct.unpack("<BBBBB", p)[1:])
        if t == T_HELLO:
            return Hello(*struct.unpack("<BBB", p)[1:])
        if t in (T_START, T_STOP, T_STATUS):
            return SimpleCommand(*struct.unpack("<BB", p))
        if t == T_SET_OUTPUT:
            return SetOutput(*struct.unpack("<BBH", p)[1:])
        if t == T_RESEND:
            return Resend(*struct.unpack("<BBIH", p)[1:])
        if t == T_PID:
            return PidGains(*struct.unpack("<BB5f", p)[1:])
        if t == T_CONFIGURE:
            return Configure(*struct.unpack(_CONFIG_FORMAT, p)[1:])
    except struct.error:
        raise HardwareError(
            f"malformed message of type 0x{t:02x} ({len(p)} bytes) from the board; check that "
            "the port is a relaytune board and the baud rate matches."
        ) from None
    raise HardwareError(f"unknown message type 0x{t:02x} from the board.")
