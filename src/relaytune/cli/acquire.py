"""``relaytune acquire``: run a relay test on a real rig (or the emulator) and record it."""

from __future__ import annotations

import argparse
import math
import sys
from typing import Any

from relaytune.cli._common import (
    emit_json,
    nonnegative_float,
    parse_floats,
    parse_pair,
    positive_float,
)
from relaytune.cli._registry import summary

__all__ = ["register", "run"]

#: exit status when the run did not end converged (limit, lost link, error, no convergence)
EXIT_NOT_CONVERGED = 2
EXIT_INTERRUPTED = 130
SCHEMA_VERSION = 1


def register(sub: Any) -> argparse.ArgumentParser:
    """Add the ``acquire`` parser to the sub-command set."""
    p = sub.add_parser(
        "acquire", help=summary("acquire"),
        description="Run a relay-feedback test on a board with the relaytune firmware (or the "
        "emulator: 'relaytune emulate') and record t,u,y to FILE as the samples arrive, with a "
        "live view on stderr. Stops when the limit cycle has converged (--cycles settled "
        "cycles), when a limit trips, at --max-time, on Ctrl-C or when the link is lost, and "
        "always leaves the rig in its safe state; the file and its sidecar are complete after "
        "any stop. Exit status 0 when converged, 2 otherwise, 130 on Ctrl-C. Levels and limits "
        "are in process units: the board's value (volts on the ATmega328P) calibrated by "
        "--y-calibration and --u-calibration.",
    )
    p.add_argument("--port", required=True, metavar="PORT",
                   help="serial device, e.g. /dev/ttyACM0, COM3, or the pty 'relaytune emulate' prints")
    p.add_argument("--baud", type=int, default=500_000, metavar="BAUD",
                   help="link rate; default 500000 (the firmware's)")
    p.add_argument("--out", required=True, metavar="FILE",
                   help=".csv or .parquet; streams to FILE's .partial.csv until the run ends")
    p.add_argument("--mode", choices=("relay", "online", "logger"), default="relay",
                   help="relay: the board runs the relay; online: relay plus a PID (--pid); "
                   "logger: an external relay drives the process, the board samples u and y; "
                   "default relay")
    p.add_argument("--sample-period", type=positive_float, default=0.01, metavar="S",
                   help="seconds between samples (the relay decides at each); default 0.01")
    p.add_argument("--relay-height", type=positive_float, default=None, metavar="H",
                   help="relay amplitude h: outputs bias +/- h; default half the output range")
    p.add_argument("--bias", type=float, default=None, metavar="B",
                   help="centre of the two relay outputs (absolute plant input); default the "
                   "middle of the output range")
    p.add_argument("--hysteresis", type=nonnegative_float, default=0.0, metavar="EPS",
                   help="relay hysteresis half-width in process units; default 0")
    p.add_argument("--setpoint", type=float, default=None, metavar="R",
                   help="relay setpoint; default the process value at the first relay sample")
    p.add_argument("--reverse", action="store_true",
                   help="reverse-acting process (more input lowers y): relay on above the setpoint")
    p.add_argument("--pid", default=None, metavar="KP,KI,KD",
                   help="parallel PID gains for --mode online (process units, seconds)")
    p.add_argument("--pid-tf", type=nonnegative_float, default=None, metavar="TF",
                   help="derivative filter time constant, s; default kd/kp/10")
    p.add_argument("--cycles", type=int, default=10, metavar="N",
                   help="settled cycles that end the test (0: run to --max-time); default 10")
    p.add_argument("--max-time", type=positive_float, default=600.0, metavar="S",
                   help="longest test in seconds, enforced by the board; default 600")
    p.add_argument("--rest", type=nonnegative_float, default=0.0, metavar="S",
                   help="seconds at the safe output before the relay starts (records the "
                   "operating point); default 0")
    p.add_argument("--output-limits", default=None, metavar="LO,HI",
                   help="bounds of the plant input (relay levels and PID); default the board's range")
    p.add_argument("--safe-output", type=float, default=None, metavar="U",
                   help="output of the safe state; default the board's (0 on the ATmega328P)")
    p.add_argument("--pv-limits", default=None, metavar="LO,HI",
                   help="the test stops at once when y leaves this range")
    p.add_argument("--watchdog", type=nonnegative_float, default=2.0, metavar="S",
                   help="the board goes safe when it hears nothing from the host this long; "
                   "default 2 (0: off)")
    p.add_argument("--watch", default=None, metavar="PERIOD,DELTA",
                   help="after every switch y must move the commanded way by DELTA within "
                   "PERIOD seconds, else the test stops as stuck or runaway; default off")
    p.add_argument("--cycle-timeout", type=positive_float, default=None, metavar="S",
                   help="stop when the relay has not switched for S seconds; default off")
    p.add_argument("--saturation", type=positive_float, default=0.5, metavar="S",
                   help="stop when y sits at the end of the sensor range for S seconds; default 0.5")
    p.add_argument("--frozen", type=positive_float, default=None, metavar="S",
                   help="stop when the reading repeats exactly for S seconds (a hung sensor); "
                   "default off")
    p.add_argument("--y-calibration", default="1,0", metavar="SCALE,OFFSET",
                   help="process value = OFFSET + SCALE * the board's reading; default 1,0")
    p.add_argument("--u-calibration", default="1,0", metavar="SCALE,OFFSET",
                   help="plant input = OFFSET + SCALE * the board's output; default 1,0")
    p.add_argument("--connect-timeout", type=positive_float, default=3.0, metavar="S",
                   help="seconds to wait for the board's handshake; default 3")
    p.add_argument("--identify", action="store_true", help="after a converged test, run 'relaytune identify FILE'")
    p.add_argument("--tune", action="store_true", help="then run 'relaytune tune FILE'")
    p.add_argument("--report", action="store_true",
                   help="then run 'relaytune report FILE' (writes FILE's stem + .html)")
    p.add_argument("--model", choices=("fopdt", "sopdt"), default=None,
                   help="model structure for --identify/--tune/--report")
    p.add_argument("--gain", type=positive_float, default=None, metavar="K",
                   help="known static gain, passed to --identify/--tune/--report")
    p.add_argument("--no-progress", action="store_true", help="no live view on stderr")
    p.add_argument("--json", action="store_true",
                   help="print the acquisition summary as one JSON object (docs/hardware.md)")
    p.set_defaults(func=run)
    return p


def _config(args: argparse.Namespace, info: Any) -> Any:
    from relaytune.exceptions import InvalidParameterError
    from relaytune.hardware import Limits, RigConfig
    from relaytune.relay import PID, Relay

    lo, hi = info.output_range
    if args.output_limits is not None:
        lo, hi = parse_pair("--output-limits", args.output_limits)
    h = args.relay_height if args.relay_height is not None else (hi - lo) / 2
    bias = args.bias if args.bias is not None else (lo + hi) / 2
    pid = None
    if args.mode == "online":
        if args.pid is None:
            raise InvalidParameterError("`--mode online` needs `--pid KP,KI,KD`.")
        kp, ki, kd = parse_floats("--pid", args.pid, 3)
        pid = PID(kp=kp, ki=ki, kd=kd, tf=args.pid_tf)
    elif args.pid is not None:
        raise InvalidParameterError("`--pid` applies to `--mode online` only.")
    limits = Limits(
        output=parse_pair("--output-limits", args.output_limits) if args.output_limits else None,
        safe_output=args.safe_output,
        process_value=parse_pair("--pv-limits", args.pv_limits) if args.pv_limits else None,
        max_time=args.max_time, watchdog=args.watchdog,
        watch=parse_pair("--watch", args.watch) if args.watch else None,
        cycle_timeout=args.cycle_timeout, saturation=args.saturation, frozen=args.frozen,
    )
    return RigConfig(mode=args.mode, sample_period=args.sample_period,
                     relay=Relay(amplitude=h, hysteresis=args.hysteresis, bias=bias),
                     setpoint=args.setpoint, reverse=args.reverse, pid=pid, limits=limits,
                     rest=args.rest)


class _Progress:
    """The live view on stderr: one line rewritten in place on a terminal; elsewhere (a log
    file, a pipe) a line every 5 s, and the last view when the run ends."""

    def __init__(self, enabled: bool) -> None:
        self.enabled = enabled
        self.tty = sys.stderr.isatty()
        self.last = -math.inf
        self.width = 0
        self.pending = ""

    def __call__(self, status: Any) -> None:
        if not self.enabled:
            return
        import time

        text = status.line()
        if self.tty:
            sys.stderr.write("\r" + text.ljust(self.width))
            self.width = len(text)
            sys.stderr.flush()
        elif time.monotonic() - self.last >= 5.0:
            self.last = time.monotonic()
            self.pending = ""
            print(text, file=sys.stderr, flush=True)
        else:
            self.pending = text

    def close(self, status: Any = None) -> None:
        """End the view with `status` (the final one) when it was not shown yet."""
        if not self.enabled:
            return
        if status is not None and self.tty:
            self(status)
        elif status is not None:
            print(status.line(), file=sys.stderr)
        elif self.pending:
            print(self.pending, file=sys.stderr)
        if self.tty and self.width:
            sys.stderr.write("\n")
        sys.stderr.flush()


def run(args: argparse.Namespace) -> int:
    """Execute ``relaytune acquire``."""
    from relaytune.exceptions import InvalidParameterError
    from relaytune.hardware import SerialBackend, acquire

    if args.cycles < 0:
        raise InvalidParameterError(f"`--cycles` must be >= 0; got {args.cycles}.")
    if args.baud <= 0:
        raise InvalidParameterError(f"`--baud` must be > 0; got {args.baud}.")
    backend = SerialBackend(
        args.port, baudrate=args.baud,
        y_calibration=parse_pair("--y-calibration", args.y_calibration),
        u_calibration=parse_pair("--u-calibration", args.u_calibration),
        connect_timeout=args.connect_timeout)
    progress = _Progress(not args.no_progress and not args.json)
    acq = None
    try:
        acq = acquire(backend, lambda info: _config(args, info), args.out, cycles=args.cycles,
                      on_status=progress)
    finally:
        progress.close(None if acq is None else acq.status)
    summary = {"schema_version": SCHEMA_VERSION, **acq.to_dict(),
               "rig": {"board": acq.info.board, "firmware_version": acq.info.firmware_version,
                       "protocol_version": acq.info.protocol_version, "port": args.port}}
    if args.json:
        emit_json(summary)
    else:
        print(f"wrote {acq.path} ({acq.samples} samples, {acq.duration:.6g} s) and {acq.sidecar}")
        print(f"stopped: {acq.message}; safe state {acq.safe_state}")
        if acq.status.settled:
            s = acq.status
            print(f"limit cycle: period {s.period:.6g} ± {s.period_std:.2g} s, amplitude "
                  f"{s.amplitude:.6g} ± {s.amplitude_std:.2g}, {s.settled} settled cycles")
    status = 0 if acq.ok else (EXIT_INTERRUPTED if acq.stop_reason == "interrupted" else EXIT_NOT_CONVERGED)
    if status:
        print(f"relaytune acquire: stopped before convergence: {acq.message} "
              f"(the file {acq.path} is complete)", file=sys.stderr)
        return status
    return _then(args, acq)


def _then(args: argparse.Namespace, acq: Any) -> int:
    """--identify, --tune, --report: the same commands, run on the new file in this order.

    Each gets the model structure, the known gain and (online mode) the PID that ran, so
    that it separates the relay's part of u from the controller's; the exit status is the
    worst of theirs.
    """
    from relaytune.cli.main import main

    common: list[str] = []
    if args.model is not None:
        common += ["--model", args.model]
    if args.gain is not None:
        common += ["--gain", repr(args.gain)]
    if args.mode == "online" and args.pid:
        common += ["--pid", args.pid]
    status = 0
    if args.identify:
        status = max(status, main(["identify", str(acq.path), *common]))
    if args.tune:
        status = max(status, main(["tune", str(acq.path), *common]))
    if args.report:
        html = acq.path.with_suffix(".html")
        status = max(status, main(["report", str(acq.path), "--out", str(html), *common]))
    return status
