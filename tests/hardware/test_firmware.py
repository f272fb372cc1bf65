"""The firmware core on this computer: its own C tests, and the core against Python's rules."""

from __future__ import annotations

import random
import subprocess

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from relaytune.hardware import HostRelay, Limits
from relaytune.hardware import protocol as P
from relaytune.hardware.firmware import FirmwareCore, build_firmware_library, firmware_dir
from relaytune.relay import Relay
from rig_helpers import FIRMWARE

pytestmark = pytest.mark.cc


def test_core_unit_tests_pass(tmp_path):
    """`make -C firmware test`: the C runner, the shared vectors, every limit."""
    proc = subprocess.run(["make", "-s", "-C", str(FIRMWARE), "test", f"BUILD_DIR={tmp_path}"],
                          capture_output=True, text=True, check=False)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    checks, failures = (int(w) for w in proc.stdout.split()[0:3:2])
    assert failures == 0
    assert checks > 700


def test_firmware_dir_errors(tmp_path):
    from relaytune.exceptions import InvalidParameterError

    with pytest.raises(InvalidParameterError, match="firmware sources are not in"):
        firmware_dir(tmp_path)


@settings(max_examples=25, deadline=None, derandomize=True)
@given(seed=st.integers(0, 2**32 - 1))
def test_core_answers_every_intact_request_after_damage(firmware_lib, seed):
    """The C decoder resynchronises too: each STATUS request that arrives whole is answered."""
    rng = random.Random(seed)
    core = FirmwareCore(firmware_lib)
    wire = bytearray()
    out = bytearray()
    intact = 0
    for k in range(60):
        f = bytearray()
        for b in P.encode_frame(P.SimpleCommand(P.T_STATUS, k).payload()):
            r = rng.random()
            if r < 0.01:
                f.append(b ^ rng.randrange(1, 256))
            elif r >= 0.02:
                f.append(b)
        intact += bytes(f) == P.encode_frame(P.SimpleCommand(P.T_STATUS, k).payload()) and (
            not wire or wire[-1] == 0)
        wire += f
        core.receive(bytes(f))
        out += core.transmit(4096)  # drain as a UART would: the queue holds ~9 replies
    replies = [P.decode_message(p) for p in P.FrameDecoder().feed(bytes(out))]
    tags = [m.tag for m in replies]
    assert all(isinstance(m, P.StatusReply) for m in replies)
    assert len(replies) >= intact
    assert tags == sorted(tags)
    # damaged frames are counted, not answered
    assert replies[-1].rx_errors + len(replies) <= 60 + 1


def _configure(core, **over):
    fields = {"mode": 0, "flags": 0, "period_us": 1000, "setpoint_q8": 500 * 256, "hysteresis_q8": 0,
              "out_high": 200, "out_low": 20, "out_min": 0, "out_max": 255, "safe": 3, "pv_min": 0,
              "pv_max": 65535, "max_samples": 0, "rest": 0, "host_timeout": 0, "watch": 0,
              "watch_delta": 0, "cycle_timeout": 0, "saturation": 0, "u_mid": 0, "samples_per_frame": 8,
              "frozen": 0}
    fields.update(over)
    core.receive(P.encode_frame(P.Configure(tag=1, **fields).payload()))
    core.receive(P.encode_frame(P.SimpleCommand(P.T_START, 2).payload()))
    msgs = [P.decode_message(p) for p in P.FrameDecoder().feed(core.transmit(4096))]
    assert [type(m) for m in msgs] == [P.Ack, P.Ack], msgs


@pytest.mark.parametrize("case", ["relay", "hysteresis", "pv", "watch", "turn-back", "no_switch",
                                  "reverse", "frozen"])
def test_host_relay_decides_as_the_firmware(firmware_lib, case):
    """HostRelay (Python, for DAQs) and the C core give the same outputs and the same trip."""
    rng = np.random.default_rng(7)
    ys = np.clip(np.round(500 + 80 * np.sin(np.arange(3000) / 23.0) + rng.normal(0, 6, 3000)), 0, 1023)
    cfg: dict = {}
    lim: dict = {"watchdog": 0.0, "saturation": None, "max_time": 1e9}
    relay = Relay(amplitude=90.0, bias=110.0)
    if case == "hysteresis":
        relay = Relay(amplitude=90.0, bias=110.0, hysteresis=12.5)
        cfg["hysteresis_q8"] = int(12.5 * 256)
    elif case == "pv":
        ys[1700:] += 150
        ys = np.clip(ys, 0, 1023)
        cfg["pv_max"] = 640
        lim["process_value"] = (0.0, 640.0)
    elif case == "watch":
        # after the switch off at y = 500, y rises on to 560 and the sensor freezes there: no
        # response for 40 samples, y 60 beyond the switch against the output -> runaway
        # (delta 30 is five noise sigmas: noise alone never passes for a response)
        k0 = 1200 + int(np.argmax(ys[1200:] > 560))
        ys[k0:] = ys[k0]
        cfg.update(watch=40, watch_delta=30)
        lim["watch"] = (0.040, 30.0)
    elif case == "turn-back":
        # an actuator stuck on while the relay is off: y turns and rises with the relay off
        k0 = 1500 + int(np.argmax(ys[1500:] < 470))
        ys[k0:] = np.clip(ys[k0] + 0.5 * np.arange(ys.size - k0), 0, 1023)
        cfg.update(watch=40, watch_delta=30)
        lim["watch"] = (0.040, 30.0)
    elif case == "no_switch":
        ys[900:] = 300  # the process never reaches the setpoint again
        cfg["cycle_timeout"] = 250
        lim["cycle_timeout"] = 0.250
    elif case == "reverse":
        cfg["flags"] = P.FLAG_REVERSE
    elif case == "frozen":
        ys[2100:] = ys[2100]  # a hung sensor repeats its reading
        cfg["frozen"] = 120
        lim["frozen"] = 0.120
    core = FirmwareCore(firmware_lib, y_max=1023, out_max=255)
    _configure(core, **cfg)
    host = HostRelay(relay, setpoint=500.0, reverse=case == "reverse",
                     limits=Limits(**lim), safe_output=3.0)
    for k, y in enumerate(ys.astype(int)):
        a = core.tick(int(y), 0)
        b = host(float(y), k * 1e-3)
        assert a == b, f"sample {k}: firmware {a}, host {b}"
        core.transmit(4096)
        if not host.running:
            break
    want = {"relay": None, "hysteresis": None, "reverse": None, "pv": "pv_high", "watch": "runaway", "turn-back": "runaway",
            "no_switch": "no_switch", "frozen": "frozen"}[case]
    assert host.reason == want
    assert P.REASONS[core.reason][0] == (want or "none")


def test_a_board_of_another_protocol_version_is_refused(tmp_path, make_emulator):
    from relaytune.exceptions import HardwareError
    from relaytune.hardware import SerialBackend
    from relaytune.hardware.firmware import FirmwareLibrary
    from relaytune.plants import FOPDT

    lib = FirmwareLibrary.load(build_firmware_library(FIRMWARE, build_dir=tmp_path,
                                                      extra_cflags="-DRT_PROTOCOL_VERSION=2"))
    assert lib.protocol_version == 2
    emu = make_emulator(FOPDT(1.0, 5.0, 1.0), library=lib, speed=1.0)
    backend = SerialBackend(emu.port)
    with pytest.raises(HardwareError, match="speaks protocol version 2; this relaytune speaks version 1"):
        backend.open()
    backend.close()
