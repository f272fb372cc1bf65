"""The options of identifying a recorded experiment, shared by ``identify``, ``tune`` and ``report``.

One home for the option names, their help and how they map onto
:func:`relaytune.io.read_experiment`, :func:`relaytune.identification.measure_experiment`
and :func:`relaytune.identification.identify`, so that every command that
identifies a recording takes the same options and means the same by them.
"""

from __future__ import annotations

import argparse
import math
from typing import Any

from relaytune.cli._common import nonnegative_float, parse_floats, parse_pair, positive_float
from relaytune.exceptions import InvalidParameterError

__all__ = ["add_identify_options", "add_recording_options", "columns", "identify_kwargs",
           "measure_kwargs", "nonzero_float", "read_recording"]

#: signals a file column can be mapped to
_SIGNALS = ("t", "y", "u", "r", "y_true")
_TIME_UNITS = ("s", "ms", "us", "min", "h")


def nonzero_float(text: str) -> float:
    """argparse type: a finite non-zero number (a gain: negative for a reverse-acting process)."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not math.isfinite(value) or value == 0.0:
        raise argparse.ArgumentTypeError(f"must be a finite non-zero number, got {text!r}")
    return value


def columns(text: str | None) -> dict[str, str] | None:
    """Parse ``--columns t=time,y=out,u=relay`` (None when not given)."""
    if text is None:
        return None
    out: dict[str, str] = {}
    for part in text.split(","):
        key, sep, val = part.partition("=")
        key, val = key.strip(), val.strip()
        if not sep or key not in _SIGNALS or not val:
            raise InvalidParameterError(
                f"`--columns` must look like 't=time,y=out,u=relay' (keys {', '.join(_SIGNALS)}); "
                f"got {text!r}."
            )
        out[key] = val
    return out


def add_recording_options(p: argparse.ArgumentParser) -> None:
    """How to read the file: column mapping, time unit, clipping check."""
    g = p.add_argument_group("reading the file")
    g.add_argument("--columns", default=None, metavar="t=COL,y=COL,u=COL",
                   help="map file columns to signals, e.g. 't=time,y=T_oven,u=heater' (keys t, y, "
                   "u, r, y_true); default: found by name")
    g.add_argument("--time-unit", choices=_TIME_UNITS, default=None,
                   help="unit of the time column; default the header's (e.g. 't (ms)', 'time[s]'), "
                   "else seconds")
    g.add_argument("--no-clip-check", action="store_true",
                   help="accept a flat-topped y (strongly dead-time-dominant processes) and one-sample spikes in it")


def add_identify_options(p: argparse.ArgumentParser, *, model_choices: tuple[str, ...],
                         model_default: str, model_help: str, method: bool = True) -> None:
    """Structure, method (unless `method` is False), the relay and the operating point."""
    from relaytune.identification import method_names

    g = p.add_argument_group("identification")
    g.add_argument("--model", choices=model_choices, default=model_default, help=model_help)
    if method:
        g.add_argument("--method", choices=method_names(), default="auto",
                       help="identification method; default auto (the most accurate the data "
                       "allow; the output says which and why)")
    g.add_argument("--gain", type=nonzero_float, default=None, metavar="K",
                   help="known static gain K from a steady-state test (negative for a "
                   "reverse-acting process, e.g. cooling)")
    g.add_argument("--relay-height", type=positive_float, default=None, metavar="H",
                   help="relay height h, plant-input units (default: measured from u)")
    g.add_argument("--hysteresis", type=nonnegative_float, default=None, metavar="EPS",
                   help="relay hysteresis eps in output units (default: the sidecar's, else measured)")
    g.add_argument("--operating-point", default=None, metavar="U0,Y0",
                   help="plant input and output at rest (for K from a biased relay or the fit); "
                   "default the sidecar's, else the record's rest before the test")
    g.add_argument("--switching", choices=("analog", "sample"), default=None,
                   help="how the relay switched: analog (a comparator, between samples) or sample "
                   "(firmware deciding at the samples); default the sidecar's, else from the data")
    g.add_argument("--distinct-poles", action="store_true",
                   help="SOPDT with two lags T1, T2 (harmonic and fit methods)")
    g.add_argument("--pid", default=None, metavar="KP,KI,KD",
                   help="gains of the PID in parallel with the relay (online scheme)")
    g.add_argument("--min-cycles", type=int, default=3, metavar="N",
                   help="settled cycles required; default 3 (1 is enough for a clean record, with "
                   "a warning)")
    g.add_argument("--settle-tolerance", type=positive_float, default=0.02, metavar="TOL",
                   help="relative cycle-to-cycle change that counts as settled; default 0.02 "
                   "(loosened up to 5x for noisy cycles, with a warning)")
    g.add_argument("--ml-model", default=None, metavar="DIR",
                   help="model directory for --method ml (default: the model shipped with relaytune)")


def read_recording(args: argparse.Namespace, path: str) -> tuple[Any, list[str]]:
    """The recording named by `path`, read with the file options of `args`, and what reading
    it warned of (resampling, mild clipping, units): the command's output carries those, in
    its text and its ``--json`` warnings alike."""
    import warnings

    from relaytune.io import read_experiment

    kwargs: dict[str, Any] = {"columns": columns(args.columns), "check_clipping": not args.no_clip_check}
    if args.time_unit is not None:
        kwargs["time_unit"] = args.time_unit
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        rec = read_experiment(path, **kwargs)
    return rec, [str(w.message) for w in caught]


def _pid(args: argparse.Namespace) -> Any:
    if args.pid is None:
        return None
    from relaytune.relay import PID

    kp, ki, kd = parse_floats("--pid", args.pid, 3)
    return PID(kp=kp, ki=ki, kd=kd)


def measure_kwargs(args: argparse.Namespace) -> dict[str, Any]:
    """Keyword arguments of :func:`relaytune.identification.measure_experiment`."""
    if args.min_cycles < 1:
        raise InvalidParameterError(f"`--min-cycles` must be >= 1; got {args.min_cycles}.")
    op = parse_pair("--operating-point", args.operating_point) if args.operating_point else None
    return {"relay_height": args.relay_height, "hysteresis": args.hysteresis, "operating_point": op,
            "switching": args.switching, "settle_tolerance": args.settle_tolerance,
            "min_cycles": args.min_cycles}


def identify_kwargs(args: argparse.Namespace) -> dict[str, Any]:
    """Keyword arguments of :func:`relaytune.identification.identify` beyond the measurement."""
    if args.distinct_poles and args.model not in ("sopdt", "best"):
        raise InvalidParameterError(
            f"`--distinct-poles` applies to --model sopdt only; got --model {args.model}."
        )
    method = getattr(args, "method", None)
    options = {"model_dir": args.ml_model} if args.ml_model is not None else None
    if args.ml_model is not None and method not in ("ml", None):
        raise InvalidParameterError("`--ml-model` applies to --method ml only.")
    return {"gain": args.gain, "pid": _pid(args), "distinct_poles": args.distinct_poles,
            "method": method, "method_options": options}
