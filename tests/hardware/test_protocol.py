"""The protocol module: known answers, the vectors shared with the C tests, resynchronisation."""

from __future__ import annotations

import importlib.util
import random

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from relaytune.exceptions import HardwareError
from relaytune.hardware import protocol as P
from rig_helpers import VECTORS


def test_crc_check_value():
    # the CRC catalogue's check value of CRC-16/CCITT-FALSE
    assert P.crc16(b"123456789") == 0x29B1


@pytest.mark.parametrize(("raw", "encoded"), [
    # the examples of the COBS paper (Cheshire & Baker 1999) / Wikipedia, without the delimiter
    (b"\x00", b"\x01\x01"),
    (b"\x00\x00", b"\x01\x01\x01"),
    (b"\x11\x22\x00\x33", b"\x03\x11\x22\x02\x33"),
    (b"\x11\x22\x33\x44", b"\x05\x11\x22\x33\x44"),
    (b"\x11\x00\x00\x00", b"\x02\x11\x01\x01\x01"),
    (bytes(range(1, 255)), b"\xff" + bytes(range(1, 255)) + b"\x01"),
])
def test_cobs_known_answers(raw, encoded):
    assert P.cobs_encode(raw) == encoded
    assert P.cobs_decode(encoded) == raw


def _vectors():
    out = []
    for line in VECTORS.read_text().splitlines():
        if line and not line.startswith("#"):
            out.append(line.split())
    return out


def test_vectors_file_is_current():
    spec = importlib.util.spec_from_file_location(
        "make_protocol_vectors", VECTORS.parents[2] / "scripts" / "make_protocol_vectors.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    assert VECTORS.read_text() == mod.build(), "run python scripts/make_protocol_vectors.py"


def test_frame_vectors_encode_and_decode():
    frames = [v for v in _vectors() if v[0] == "frame"]
    assert len(frames) >= 8
    for _, payload, frame in frames:
        p, f = bytes.fromhex(payload), bytes.fromhex(frame)
        assert P.encode_frame(p) == f
        dec = P.FrameDecoder()
        assert list(dec.feed(f)) == [p]
        assert dec.errors == 0


def test_message_vectors_decode_to_what_the_board_sent():
    # HELLO -> HELLO_ACK of the vector board (firmware/tests/test_core.c: test_board)
    hello = next(v for v in _vectors() if v[0] == "exchange" and bytes.fromhex(v[1])[1] == P.T_HELLO)
    (ack,) = [P.decode_message(p) for p in P.FrameDecoder().feed(bytes.fromhex(hello[2]))]
    assert isinstance(ack, P.HelloAck)
    assert (ack.tag, ack.protocol_version, ack.firmware_version) == (7, 1, (1, 0, 0))
    assert ack.board == "vectors"
    assert (ack.y_max, ack.out_max, ack.history) == (1023, 255, 4096)
    assert ack.features == {"pid", "logger", "host", "resend"}
    assert ack.y_calibration == (5 / 1024, 0.0)           # exact in single precision
    assert ack.out_calibration[0] == pytest.approx(5 / 255, rel=1e-7)
    # the relay run: events, samples, status in the order the core sent them
    ticks = next(v for v in _vectors() if v[0] == "ticks" and v[2] == "400,450,600,650")
    msgs = [P.decode_message(p) for p in P.FrameDecoder().feed(bytes.fromhex(ticks[5]))]
    kinds = [type(m).__name__ for m in msgs]
    assert kinds == ["Ack", "Ack", "Event", "Samples", "Event", "Samples", "StatusReply"]
    assert msgs[3].codes == ((200, 400), (200, 450))
    assert (msgs[4].kind, msgs[4].sample, msgs[4].a, msgs[4].b) == (2, 2, 0, 600)
    assert (msgs[6].state, msgs[6].samples, msgs[6].output, msgs[6].y) == (2, 4, 20, 650)


def test_unknown_version_is_refused():
    good = P.HelloAck(tag=1, protocol_version=1, firmware_version=(1, 0, 0), board="x", y_max=1,
                      u_adc_max=1, out_max=1, safe_default=0, min_period_us=1, max_period_us=2,
                      history=0, features=frozenset(), y_calibration=(1.0, 0.0),
                      out_calibration=(1.0, 0.0), ua_calibration=(1.0, 0.0))
    payload = bytearray(good.payload())
    assert P.decode_message(bytes(payload)) == good
    payload[2] = 2
    with pytest.raises(P.UnknownVersionError, match="protocol version 2; this relaytune speaks version 1"):
        P.decode_message(bytes(payload))
    # a later version may change everything after the version byte: still refused, not misread
    with pytest.raises(HardwareError, match="version 9"):
        P.decode_message(bytes((P.T_HELLO_ACK, 1, 9, 0, 0)))


def test_malformed_messages_are_errors_not_crashes():
    with pytest.raises(HardwareError, match="malformed"):
        P.decode_message(bytes((P.T_SAMPLES, 0, 0, 0, 0, 3, 1, 2)))
    with pytest.raises(HardwareError, match="unknown message type 0x7e"):
        P.decode_message(b"\x7e\x00")


def _stream(rng: random.Random, n: int) -> list[bytes]:
    out = []
    for k in range(n):
        kind = rng.randrange(3)
        if kind == 0:
            out.append(P.Samples(k * 8, tuple((rng.randrange(65536), rng.randrange(65536))
                                              for _ in range(rng.randrange(1, 9)))).payload())
        elif kind == 1:
            out.append(P.Event(rng.randrange(1, 5), k, rng.randrange(-9, 9), rng.randrange(1024)).payload())
        else:
            out.append(P.StatusReply(k % 256, 2, 0, k, 0, 0, 0, 0, 0, 0, 0).payload())
    return out


@settings(max_examples=60, deadline=None, derandomize=True)
@given(seed=st.integers(0, 2**32 - 1), rate=st.sampled_from([0.001, 0.01, 0.05]))
def test_resync_under_drops_and_corruption(seed, rate):
    """Every frame the damage spares decodes (unless it lost the delimiter before it); what
    decodes was sent, in order."""
    rng = random.Random(seed)
    payloads = _stream(rng, 200)
    wire = bytearray()
    intact = []
    for p in payloads:
        f = bytearray()
        for b in P.encode_frame(p):
            r = rng.random()
            if r < rate / 2:
                f.append(b ^ rng.randrange(1, 256))  # corrupted
            elif r >= rate:
                f.append(b)                          # else: dropped
        # intact, and the previous delimiter survived (a lost 0x00 merges two frames)
        intact.append(bytes(f) == P.encode_frame(p) and (not wire or wire[-1] == 0))
        wire += f
    dec = P.FrameDecoder()
    got = []
    pos = 0
    while pos < len(wire):  # arbitrary read sizes, as a serial port delivers them
        step = rng.randrange(1, 97)
        got += list(dec.feed(bytes(wire[pos:pos + step])))
        pos += step
    untouched = [p for p, ok in zip(payloads, intact, strict=True) if ok]
    # what decodes is a subsequence of what was sent (a CRC miss is 2^-16 per bad frame)
    it = iter(payloads)
    assert all(any(g == p for p in it) for g in got)
    assert set(untouched) <= set(got)
    assert len(got) >= len(untouched)
