"""The ATmega328P firmware: it builds and fits, and the real binary speaks the protocol in simavr.

simavr's command-line tool (Debian package simavr) has no serial port to attach to, so the
test drives the simulated UART through simavr's two file interfaces instead: bytes from the
host are scheduled in a VCD *input* file (signal ``uar0_0``: UART 0's input IRQ), and the ELF's
``.mmcu`` section (boards/avr328p/simavr_meta.c, linked only into the ``-sim.elf``) asks simavr
to trace the UDR0, OCR0A and TCCR0A registers to a VCD *output* file. Both reads and writes of
UDR0 appear in the trace; the host's bytes are recognised by their scheduled times.
"""

from __future__ import annotations

import re
import subprocess

import pytest

from relaytune.hardware import protocol as P
from rig_helpers import FIRMWARE


def _build(tmp_path):
    proc = subprocess.run(["make", "-s", "-C", str(FIRMWARE), "avr", f"BUILD_DIR={tmp_path}"],
                          capture_output=True, text=True, check=False)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    return proc.stdout


@pytest.mark.avr
def test_avr_build_fits_with_sizes_printed(tmp_path):
    out = _build(tmp_path)
    flash = int(re.search(r"Program:\s+(\d+) bytes", out).group(1))
    ram = int(re.search(r"Data:\s+(\d+) bytes", out).group(1))
    assert 2000 < flash <= 32768 - 512       # leaves the 512-byte Optiboot bootloader its room
    assert 500 < ram <= 2048 - 512           # and half a kilobyte of stack
    hexfile = tmp_path / "avr328p" / "relaytune-avr328p.hex"
    assert hexfile.read_text().startswith(":")
    assert (tmp_path / "avr328p" / "relaytune-avr328p-sim.elf").is_file()


def _text(elf, tmp_path, name):
    out = tmp_path / name
    subprocess.run(["avr-objcopy", "-O", "binary", "-j", ".text", "-j", ".data", str(elf), str(out)],
                   check=True)
    return out.read_bytes()


def _vcd_input(frames_at, end_us):
    """A VCD file that feeds `frames_at` [(time_us, frame bytes)] to UART 0, one byte per 100 us."""
    lines = ["$timescale 1us $end", "$var wire 8 ! uar0_0 $end", "$enddefinitions $end"]
    sent = []
    for t0, frame in frames_at:
        for i, b in enumerate(frame):
            t = t0 + 100 * i
            lines += [f"#{t}", f"b{b:08b} !"]
            sent.append((t, b))
    lines += [f"#{end_us}", "b00000000 !"]  # simavr stops when its input ends
    return "\n".join(lines) + "\n", sent


def _vcd_trace(text):
    """{signal name: [(time_us, value), ...]} of simavr's VCD output (time unit 10 ns)."""
    alias, out, t = {}, {}, 0.0
    for line in text.splitlines():
        m = re.match(r"\$var wire \d+ (\S+) (\S+) \$end", line)
        if m:
            alias[m.group(1)] = m.group(2)
            out[m.group(2)] = []
        elif line.startswith("#"):
            t = int(line[1:]) / 100.0
        else:
            m = re.match(r"b([01]+) (\S+)", line)
            if m and m.group(2) in alias:
                out[alias[m.group(2)]].append((t, int(m.group(1), 2)))
    return out


@pytest.mark.simavr
def test_the_real_binary_speaks_the_protocol_in_simavr(tmp_path):
    _build(tmp_path)
    elf = tmp_path / "avr328p" / "relaytune-avr328p.elf"
    sim_elf = tmp_path / "avr328p" / "relaytune-avr328p-sim.elf"
    # the simulated ELF carries the same code as the one that is flashed
    assert _text(sim_elf, tmp_path, "sim.bin") == _text(elf, tmp_path, "real.bin")

    cfg = P.Configure(tag=2, mode=0, flags=0, period_us=2000, setpoint_q8=512 * 256, hysteresis_q8=0,
                      out_high=200, out_low=20, out_min=0, out_max=255, safe=0, pv_min=0, pv_max=1023,
                      max_samples=0, rest=0, host_timeout=0, watch=0, watch_delta=0, cycle_timeout=0,
                      saturation=0, u_mid=0, samples_per_frame=1)
    start_us, stop_us = 20_000, 80_000
    text, sent = _vcd_input([
        (1_000, P.encode_frame(P.Hello(tag=1).payload())),
        (5_000, P.encode_frame(cfg.payload())),
        (start_us, P.encode_frame(P.SimpleCommand(P.T_START, 3).payload())),
        (60_000, P.encode_frame(P.SimpleCommand(P.T_STATUS, 4).payload())),
        (stop_us, P.encode_frame(P.SimpleCommand(P.T_STOP, 5).payload())),
    ], 100_000)
    (tmp_path / "host.vcd").write_text(text)
    # (simavr also echoes the UART to stderr, as text with control bytes blanked: not used)
    proc = subprocess.run(["simavr", "-i", "host.vcd", str(sim_elf)], cwd=tmp_path, capture_output=True,
                          timeout=120, check=False)
    assert proc.returncode == 0, proc.stderr.decode("latin-1")
    trace = _vcd_trace((tmp_path / "relaytune-uart.vcd").read_text())

    # UDR0: the firmware's reads of the host's bytes follow each by one byte time; the rest is
    # what it transmitted
    udr = trace["UDR0"]
    first_read = next(t for t, v in udr if v == sent[0][1] and t >= sent[0][0])
    lag = first_read - sent[0][0]
    tx, k = bytearray(), 0
    for t, v in udr:
        if k < len(sent) and v == sent[k][1] and -5.0 <= t - sent[k][0] - lag <= 30.0:
            k += 1
        else:
            tx.append(v)
    assert k == len(sent), "every host byte reached the firmware"
    msgs = [P.decode_message(p) for p in P.FrameDecoder().feed(bytes(tx))]

    hello = next(m for m in msgs if isinstance(m, P.HelloAck))
    assert (hello.board, hello.protocol_version, hello.y_max, hello.out_max) == ("avr328p", 1, 1023, 255)
    assert hello.history == 128
    acks = [(m.tag, m.command) for m in msgs if isinstance(m, P.Ack)]
    assert acks == [(2, P.T_CONFIGURE), (3, P.T_START), (5, P.T_STOP)]
    samples = [m for m in msgs if isinstance(m, P.Samples)]
    firsts = [s.first for s in samples]
    assert firsts == list(range(len(firsts)))          # every sample, in order
    # one sample every 2 ms between START and STOP: Timer1 runs at the configured period
    assert abs(len(firsts) - (stop_us - start_us) / 2000) <= 2
    # y reads 0 V (no analog input in simavr), below the 2.5 V setpoint: the relay is on
    assert {s.codes[0] for s in samples} == {(200, 0)}
    status = next(m for m in msgs if isinstance(m, P.StatusReply))
    assert P.STATES[status.state] == "running"
    done = [m for m in msgs if isinstance(m, P.Event) and P.EVENTS[m.kind] == "done"]
    assert [P.REASONS[e.a][0] for e in done] == ["host_stop"]

    # the pins: PWM 200 while running; after STOP the output is disconnected from D6 (0 V)
    assert any(v == 200 for _, v in trace["OCR0A"])
    tccr = [(t, v) for t, v in trace["TCCR0A"]]
    assert any(v & 0x80 and start_us < t < stop_us for t, v in tccr)  # COM0A1: PWM on D6
    assert tccr[-1][1] & 0x80 == 0                                    # safe: D6 driven low
