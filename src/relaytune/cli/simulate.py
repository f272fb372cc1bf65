"""``relaytune simulate``: one relay experiment on a simulated plant, written as CSV + JSON sidecar.

The experiment is computed and written window by window (memory flat whatever the
record length) into a temporary file that is renamed into place only when the run
is complete and a limit cycle formed; Ctrl-C (exit 130) or SIGTERM (exit 143)
leaves no partial file and any earlier file of that name untouched.
"""

from __future__ import annotations

import argparse
import contextlib
import re
import signal
import sys
from collections.abc import Iterator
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

PLANT_HELP = """\
plant spec, e.g. 'fopdt:K=1,T1=10,D=1', 'sopdt:K=2,T1=3,D=0.5' (double pole),
'sopdt:K=1,T1=2,T2=0.5,D=0.3', 'lags:K=1,T=0.1x3+0.001x5,D=0.8', 'circuit:R=10k,C=10u',
'circuit:R=10k*5+4.7k*3,C=10u*8', 'ipdt:K=0.5,D=1', 'ifopdt:K=1,T1=2,D=0.5', 'ufopdt:K=1,T1=5,D=1',
'usopdt:K=1,T1=2,zeta=0.3,D=0.5', 'sopdtz:K=1,T1=3,T0=1,D=0.5', 'hopdt:K=1,T1=1,n=3,T0=0.2,D=0.5'
(eq. 3.7) or 'tf:num=2;1,den=1;3;1,D=0.5' (coefficients in
descending powers of s). Times in seconds; R in ohms and C in farads with SI prefixes (k, M, u, n, p)."""

#: library parameter -> the option of this command that sets it (for error messages)
OPTION_NAMES = {
    "`amplitude`": "`--relay-height`", "`hysteresis`": "`--hysteresis`", "`bias`": "`--bias`",
    "`dt`": "`--dt`", "`duration`": "`--duration`", "`plant`": "`--plant`",
    "`setpoint`": "`--setpoint`", "`noise_std`": "`--noise`", "`quantization`": "`--quantization`",
    "`noise_correlation_time`": "`--noise-correlation`", "`load_disturbance`": "`--load-step`",
    "`D`": "`D` (in `--plant`)", "`operating_point[0]`": "U0 of `--operating-point`",
    "`operating_point[1]`": "Y0 of `--operating-point`",
}
#: exit status after SIGTERM
EXIT_TERMINATED = 143


def register(sub: Any) -> argparse.ArgumentParser:
    """Add the ``simulate`` parser to the sub-command set."""
    p = sub.add_parser(
        "simulate", help=summary("simulate"),
        description="Simulate a relay-feedback experiment exactly (ZOH plant, exact dead time, relay "
        "switching at the exact crossing) and write a CSV with columns t,u,y,y_true,r plus a JSON "
        "sidecar (FILE.json, e.g. run.csv.json) holding the plant spec, relay and settings. The first "
        "run after an install compiles the simulation kernels (once; 'relaytune warmup' does it "
        "ahead). No file is written unless a sustained oscillation forms.",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--plant", required=True, metavar="SPEC", help=PLANT_HELP)
    p.add_argument("--relay-height", type=positive_float, default=None, metavar="H",
                   help="relay output amplitude h (plant-input units, e.g. V); default 1")
    p.add_argument("--hysteresis", type=nonnegative_float, default=0.0, metavar="EPS",
                   help="relay hysteresis half-width eps (plant-output units); default 0 (ideal relay)")
    p.add_argument("--bias", type=float, default=None, metavar="B",
                   help="relay bias: the plant input is U0+B+h / U0+B-h (plant-input units); "
                   "default 0")
    p.add_argument("--relay-levels", default=None, metavar="LO,HI",
                   help="the relay's two plant inputs as recorded, e.g. 0,100 for a heater "
                   "switched off/on (instead of --relay-height and --bias: h = (HI-LO)/2, "
                   "B = (HI+LO)/2 - U0)")
    p.add_argument("--operating-point", default=None, metavar="U0,Y0",
                   help="plant input and output at rest, as recorded (e.g. 0,25: heater off at 25 "
                   "degC ambient). The plant model acts on the deviations from them; the recorded "
                   "u and y are U0 + u and Y0 + y, and the sidecar keeps U0,Y0 for 'relaytune "
                   "identify'. Default 0,0")
    p.add_argument("--switching", choices=("exact", "sample"), default="exact",
                   help="'exact': switch at the crossing inside a sample (analog comparator); "
                   "'sample': at sample instants (digital controller); default exact")
    p.add_argument("--noise", type=nonnegative_float, default=0.0, metavar="STD",
                   help="white measurement-noise standard deviation (plant-output units); default 0")
    p.add_argument("--noise-correlation", type=nonnegative_float, default=0.0, metavar="TAU",
                   help="correlation time of coloured noise in seconds; default 0 (white)")
    p.add_argument("--quantization", type=nonnegative_float, default=0.0, metavar="Q",
                   help="sensor quantisation step (plant-output units); default 0")
    p.add_argument("--load-step", default=None, metavar="TIME,SIZE",
                   help="load-disturbance step on the plant input: time in s, size in input units")
    p.add_argument("--setpoint", type=float, default=None, metavar="R",
                   help="setpoint the relay switches around, in recorded output units (with "
                   "--operating-point: absolute, e.g. 125 for 100 above a 25 degC rest); default "
                   "Y0 (0 without --operating-point)")
    p.add_argument("--dt", type=positive_float, default=None, metavar="DT",
                   help="sample interval in seconds; default: estimated period / 250")
    p.add_argument("--duration", type=positive_float, default=None, metavar="S",
                   help="record length in seconds; default: 30 estimated periods plus settling")
    p.add_argument("--scheme", choices=("offline", "online"), default="offline",
                   help="'offline': relay alone (reference Fig. 1.1); 'online': relay in parallel "
                   "with a PID (Fig. 1.2, needs --pid); default offline")
    p.add_argument("--pid", default=None, metavar="KP,KI,KD",
                   help="parallel-form PID gains C(s) = kp + ki/s + kd s for --scheme online")
    p.add_argument("--pid-tf", type=nonnegative_float, default=None, metavar="TF",
                   help="derivative filter time constant in seconds; default kd/kp/10")
    p.add_argument("--seed", type=int, default=None, metavar="N",
                   help="seed of the noise generator (the same seed gives the same file)")
    p.add_argument("--out", required=True, metavar="FILE",
                   help="output file, .csv or .parquet; the sidecar is FILE.json (e.g. run.csv.json)")
    p.add_argument("--json", action="store_true",
                   help="print a JSON summary (files, samples, switches) on stdout")
    p.set_defaults(func=run)
    return p


def run(args: argparse.Namespace) -> int:
    """Execute ``relaytune simulate``."""
    from relaytune.exceptions import RelayTuneError

    try:
        with _sigterm_exits():
            return _simulate(args)
    except RelayTuneError as exc:
        # the library names its parameters; say which option of this command sets each
        raise type(exc)(_cli_names(str(exc), levels=args.relay_levels is not None)) from None


def _relay_height_bias(args: argparse.Namespace, u0: float) -> tuple[float, float]:
    """Relay height h and bias B (about U0) from --relay-levels or --relay-height/--bias."""
    from relaytune.exceptions import InvalidParameterError

    if args.relay_levels is None:
        return (1.0 if args.relay_height is None else args.relay_height,
                0.0 if args.bias is None else args.bias)
    given = [o for o, v in (("--relay-height", args.relay_height), ("--bias", args.bias))
             if v is not None]
    if given:
        raise InvalidParameterError(
            f"`--relay-levels` gives the relay's two inputs; drop {' and '.join(given)} "
            f"(got both --relay-levels {args.relay_levels} and {given[0]}).")
    lo, hi = parse_pair("--relay-levels", args.relay_levels)
    if not hi > lo:
        hint = (f"give the lower level first: --relay-levels {hi:g},{lo:g}" if lo > hi
                else "the two levels must differ")
        raise InvalidParameterError(
            f"`--relay-levels` must be LO,HI with HI > LO; got {args.relay_levels!r}: {hint}.")
    return (hi - lo) / 2.0, (hi + lo) / 2.0 - u0


def _cli_names(message: str, *, levels: bool = False) -> str:
    """`message` with the library's parameter names replaced by this command's options."""
    names = dict(OPTION_NAMES)
    if levels:  # the relay was given by its two levels: that is the option to change
        names.update({"`amplitude`": "`--relay-levels`", "`bias`": "`--relay-levels`"})
    for param, option in names.items():
        message = message.replace(param, option)
    # "`dt` (--dt)" has become "`--dt` (--dt)": say the option once
    return re.sub(r"`(--[a-z-]+)` \(\1\)", r"`\1`", message)


def _simulate(args: argparse.Namespace) -> int:
    from relaytune.exceptions import InvalidParameterError
    from relaytune.io import open_experiment_writer
    from relaytune.plants import parse_plant_spec
    from relaytune.relay import (
        PID,
        Relay,
        kernel_status,
        simulation_kernels,
        stream_relay_experiment,
    )
    from relaytune.relay.oscillation import check_relay_oscillation, check_sustained_oscillation

    plant = parse_plant_spec(args.plant)
    u0, y0 = (parse_pair("--operating-point", args.operating_point)
              if args.operating_point is not None else (0.0, 0.0))
    height, bias = _relay_height_bias(args, u0)
    setpoint = y0 if args.setpoint is None else args.setpoint
    relay = Relay(amplitude=height, hysteresis=args.hysteresis, bias=bias,
                  switching=args.switching)
    pid = None
    if args.scheme == "online":
        if args.pid is None:
            raise InvalidParameterError("`--scheme online` needs `--pid KP,KI,KD` (the PID gains).")
        kp, ki, kd = parse_floats("--pid", args.pid, 3)
        pid = PID(kp=kp, ki=ki, kd=kd, tf=args.pid_tf)
    elif args.pid is not None:
        raise InvalidParameterError("`--pid` is only used with `--scheme online`; add `--scheme online`.")
    load = parse_pair("--load-step", args.load_step) if args.load_step else None
    if pid is None:
        # refuse what cannot oscillate before any work (or a compile)
        check_relay_oscillation(plant, relay, dt=args.dt, setpoint=setpoint,
                                operating_point=(u0, y0))
    stream = stream_relay_experiment(
        plant, relay, pid=pid, dt=args.dt, duration=args.duration, noise_std=args.noise,
        noise_correlation_time=args.noise_correlation, quantization=args.quantization,
        load_disturbance=load, setpoint=setpoint, operating_point=(u0, y0), rng=args.seed,
    )
    settings = stream.settings
    status = kernel_status(simulation_kernels(plant, relay, pid=pid, load_disturbance=load))
    if status.cold:
        print(f"relaytune simulate: compiling simulation kernels, once per install, about "
              f"{max(1, round(status.compile_seconds))} s", file=sys.stderr, flush=True)
    with open_experiment_writer(args.out) as writer:
        for chunk in stream:
            writer.write(chunk.columns())
        if pid is None:
            check_sustained_oscillation(stream.switch_times, dt=settings.dt,
                                        duration=settings.duration)
        data_path, side = writer.commit(stream.metadata())
    summary = {
        "out": str(data_path), "sidecar": str(side), "plant": plant.spec,
        "samples": stream.n_samples, "dt": settings.dt, "duration": settings.duration,
        "switches": int(stream.switch_times.size),
    }
    if args.json:
        emit_json(summary)
    else:
        print(f"wrote {data_path} ({summary['samples']} samples, dt = {summary['dt']:.6g} s, "
              f"{summary['switches']} relay switches) and {side}")
    return 0


class _Terminated(SystemExit):
    """SIGTERM while simulating: unwinds (removing the temporary file), then exits 143."""


@contextlib.contextmanager
def _sigterm_exits() -> Iterator[None]:
    """Make SIGTERM an exception for the duration, unless the program already handles it."""
    try:
        ours = signal.getsignal(signal.SIGTERM) is signal.SIG_DFL
        previous = signal.signal(signal.SIGTERM, _raise_terminated) if ours else None
    except ValueError:  # not the main thread: leave signals to the embedding program
        ours = False
    if not ours:
        yield  # the command line's own handler (or an embedding program's) is in charge
        return
    try:
        yield
    except _Terminated:
        print("relaytune simulate: terminated", file=sys.stderr)
        raise
    finally:
        signal.signal(signal.SIGTERM, previous)


def _raise_terminated(signum: int, frame: Any) -> None:
    raise _Terminated(EXIT_TERMINATED)
