"""``relaytune emulate``: a rig without hardware -- the real firmware core on a pseudo-terminal."""

from __future__ import annotations

import argparse
import math
import subprocess
import sys
from typing import Any

from relaytune.cli._common import nonnegative_float, parse_floats, parse_pair, positive_float
from relaytune.cli._registry import summary

__all__ = ["register", "run"]


def _speed(text: str) -> float:
    if text == "max":
        return math.inf
    return positive_float(text)


def register(sub: Any) -> argparse.ArgumentParser:
    """Add the ``emulate`` parser to the sub-command set."""
    p = sub.add_parser(
        "emulate", help=summary("emulate"),
        description="Run the relaytune firmware core (compiled for this computer; needs make and "
        "a C compiler) on a pseudo-terminal, driving a simulated plant through an emulated ADC "
        "and DAC at the configured sample period, paced to the baud rate. Prints the port for "
        "'relaytune acquire --port'. Runs until Ctrl-C (or, with --once, until one test ends).",
    )
    p.add_argument("--plant", required=True, metavar="SPEC",
                   help="the process, e.g. 'fopdt:K=1,T1=5,D=1' (every form of 'relaytune "
                   "simulate --help')")
    p.add_argument("--y-range", default="-10,10", metavar="LO,HI",
                   help="process values the ADC codes 0..full scale stand for; default -10,10")
    p.add_argument("--u-range", default="-10,10", metavar="LO,HI",
                   help="plant inputs the output codes 0..full scale stand for; default -10,10")
    p.add_argument("--adc-bits", type=int, default=16, metavar="N",
                   help="resolution of the ADC and the output (1..16); default 16")
    p.add_argument("--noise", type=nonnegative_float, default=0.0, metavar="STD",
                   help="measurement-noise standard deviation (process units); default 0")
    p.add_argument("--seed", type=int, default=None, metavar="N", help="seed of the noise and faults")
    p.add_argument("--operating-point", default="0,0", metavar="U0,Y0",
                   help="the plant rests at Y0 under the input U0 (the board's safe output); default 0,0")
    p.add_argument("--external-relay", default=None, metavar="H[,EPS[,BIAS]]",
                   help="an analog comparator drives the plant (the reference rig): amplitude, "
                   "hysteresis, bias; record it with 'acquire --mode logger'")
    p.add_argument("--setpoint", type=float, default=0.0, metavar="R",
                   help="setpoint of --external-relay; default 0")
    p.add_argument("--speed", type=_speed, default=1.0, metavar="X",
                   help="emulated seconds per second, or 'max' (as fast as the host reads); default 1")
    p.add_argument("--baud", type=int, default=500_000, metavar="BAUD",
                   help="paced link rate; default 500000")
    p.add_argument("--fault", action="append", default=[], metavar="KIND[@T][:k=v,...]",
                   help="inject a fault at emulated time T: drop, corrupt (rate=P, direction=to-host|"
                   "to-board), disconnect, host-silent, stuck, saturate, runaway; repeatable")
    p.add_argument("--fault-origin", choices=("emulator", "run"), default="emulator",
                   help="what a fault's @T counts from: the emulator's start (default) or the start "
                   "of the test (sample 0; faults wait for a test)")
    p.add_argument("--link", default=None, metavar="PATH",
                   help="also reach the port as this symbolic link (e.g. rig.pty)")
    p.add_argument("--once", action="store_true", help="exit about a second after one test ends")
    p.add_argument("--background", action="store_true",
                   help="print the port and return at once, leaving the emulator running")
    p.add_argument("--firmware", default=None, metavar="DIR",
                   help="firmware source folder; default the checkout's firmware/")
    p.set_defaults(func=run)
    return p


def run(args: argparse.Namespace) -> int:
    """Execute ``relaytune emulate``."""
    from relaytune.exceptions import InvalidParameterError

    if args.background:
        return _background()
    from relaytune.hardware import Emulator, Fault
    from relaytune.hardware.firmware import FirmwareLibrary, build_firmware_library
    from relaytune.plants import parse_plant_spec
    from relaytune.relay import Relay

    if args.baud <= 0:
        raise InvalidParameterError(f"`--baud` must be > 0; got {args.baud}.")
    if not 1 <= args.adc_bits <= 16:
        raise InvalidParameterError(f"`--adc-bits` must be 1..16; got {args.adc_bits}.")
    faults = []
    for text in args.fault:
        try:
            faults.append(Fault.parse(text))
        except InvalidParameterError as err:
            raise InvalidParameterError(f"`--fault {text}`: {err}") from None
    plant = parse_plant_spec(args.plant)
    relay = None
    if args.external_relay is not None:
        parts = [p for p in args.external_relay.split(",") if p.strip()]
        if not 1 <= len(parts) <= 3:
            raise InvalidParameterError(
                f"`--external-relay` must be H[,EPS[,BIAS]]; got {args.external_relay!r}.")
        vals = parse_floats("--external-relay", ",".join(parts), len(parts))
        relay = Relay(amplitude=vals[0], hysteresis=vals[1] if len(vals) > 1 else 0.0,
                      bias=vals[2] if len(vals) > 2 else 0.0)
    library = FirmwareLibrary.load(build_firmware_library(args.firmware))
    emu = Emulator(
        plant, y_range=_pair("--y-range", args.y_range),
        u_range=_pair("--u-range", args.u_range), adc_bits=args.adc_bits,
        noise_std=args.noise, operating_point=_pair("--operating-point", args.operating_point),
        external_relay=relay, setpoint=args.setpoint, baud=args.baud, speed=args.speed,
        faults=faults, fault_origin=args.fault_origin, rng=args.seed, library=library, link=args.link,
    )
    where = f" (link {args.link})" if args.link else ""
    print(f"port {emu.port}{where}", flush=True)
    print(f"relaytune emulate: {plant.spec} on {emu.port}; Ctrl-C to stop", file=sys.stderr, flush=True)
    try:
        emu.run(once=args.once)
    except KeyboardInterrupt:
        pass
    finally:
        emu.close()
    return 0


def _background() -> int:
    """Start the same command in the foreground of a detached process; return once it is ready."""
    import os
    import tempfile
    import warnings

    argv = [a for a in sys.argv[1:] if a != "--background"]
    # the child's errors go to a file: once this process has returned nobody reads a pipe
    with tempfile.NamedTemporaryFile("w+", prefix="relaytune-emulate-", suffix=".log",
                                     delete=False) as log:
        proc = subprocess.Popen([sys.executable, "-m", "relaytune.cli.main", *argv],
                                stdout=subprocess.PIPE, stderr=log, stdin=subprocess.DEVNULL,
                                text=True, start_new_session=True)
        line = proc.stdout.readline() if proc.stdout else ""
        if not line.startswith("port "):
            proc.wait(timeout=30)
            log.seek(0)
            last = (log.read().strip().splitlines() or ["the emulator did not start"])[-1]
            os.unlink(log.name)
            print(last, file=sys.stderr)
            return 2
    os.unlink(log.name)
    pid = proc.pid
    if proc.stdout is not None:
        proc.stdout.close()
    with warnings.catch_warnings():
        # the child is meant to outlive this process: not a leaked subprocess
        warnings.simplefilter("ignore", ResourceWarning)
        del proc
    print(line.rstrip(), flush=True)
    print(f"relaytune emulate: running in the background (pid {pid}); stop it with: kill {pid}",
          file=sys.stderr)
    return 0


def _pair(name: str, text: str) -> tuple[float, float]:
    a, b = parse_pair(name, text)
    return a, b
