"""``relaytune identify``: a process model from a recorded relay experiment, or from (A, T, h) alone."""

from __future__ import annotations

import argparse
import math
from typing import Any

from relaytune.cli._common import emit_json, nonnegative_float, parse_floats, positive_float
from relaytune.cli._registry import summary
from relaytune.exceptions import InvalidParameterError

__all__ = ["register", "run"]

MODELS = ("fopdt", "sopdt", "ipdt", "ifopdt", "ufopdt")
METHODS = ("auto", "df", "df-thesis", "exact", "harmonic", "fit", "ml")


def register(sub: Any) -> argparse.ArgumentParser:
    """Add the ``identify`` parser to the sub-command set."""
    p = sub.add_parser(
        "identify", help=summary("identify"),
        description="Identify a process model from a recorded relay experiment (CSV/Parquet with "
        "columns t, y and preferably u), or from the limit cycle's values alone "
        "(--amplitude, --period, --relay-height). Prints a table, or one JSON object with --json "
        "(schema: docs/identify-json.md).",
    )
    p.add_argument("file", nargs="?", default=None, help="recorded experiment (CSV or Parquet)")
    p.add_argument("--model", choices=MODELS, default="fopdt", help="model structure; default fopdt")
    p.add_argument("--method", choices=METHODS, default="auto",
                   help="identification method; default auto (the most accurate the data allow; "
                   "the output says which and why)")
    p.add_argument("--gain", type=positive_float, default=None, metavar="K",
                   help="known static gain K (from a steady-state test)")
    p.add_argument("--relay-height", type=positive_float, default=None, metavar="H",
                   help="relay height h (default: measured from u)")
    p.add_argument("--hysteresis", type=nonnegative_float, default=None, metavar="EPS",
                   help="relay hysteresis eps in output units (default: the recording's metadata, "
                   "else measured)")
    p.add_argument("--columns", default=None, metavar="t=COL,y=COL,u=COL",
                   help="map file columns to signals, e.g. 't=time,y=out,u=relay'")
    p.add_argument("--operating-point", default=None, metavar="U0,Y0",
                   help="plant input and output at rest (for K from a biased relay or the fit)")
    p.add_argument("--distinct-poles", action="store_true",
                   help="SOPDT with two lags T1, T2 (harmonic and fit methods)")
    p.add_argument("--pid", default=None, metavar="KP,KI,KD",
                   help="gains of the PID in parallel with the relay (online scheme)")
    p.add_argument("--no-clip-check", action="store_true",
                   help="accept a flat-topped y (strongly dead-time-dominant processes)")
    p.add_argument("--amplitude", type=positive_float, default=None, metavar="A",
                   help="peak amplitude A_p of the oscillation (identify from values, no file)")
    p.add_argument("--period", type=positive_float, default=None, metavar="T",
                   help="oscillation period in seconds (identify from values, no file)")
    p.add_argument("--ml-model", default=None, metavar="DIR", help="model directory for --method ml")
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    p.set_defaults(func=run)
    return p


def _columns(text: str | None) -> dict[str, str] | None:
    if text is None:
        return None
    out: dict[str, str] = {}
    for part in text.split(","):
        key, sep, val = part.partition("=")
        key, val = key.strip(), val.strip()
        if not sep or key not in ("t", "y", "u", "r", "y_true") or not val:
            raise InvalidParameterError(
                f"`--columns` must look like 't=time,y=out,u=relay' (keys t, y, u, r, y_true); got {text!r}."
            )
        out[key] = val
    return out


def _identify_ml(args: argparse.Namespace, data: Any) -> Any:
    try:
        from relaytune.ml import identify_ml
    except ImportError:
        raise InvalidParameterError(
            "`--method ml` needs relaytune.ml.identify_ml, which is not available in this "
            "installation; use another --method (e.g. auto)."
        ) from None
    return identify_ml(data, model=args.model, model_dir=args.ml_model, gain=args.gain,
                       relay_height=args.relay_height, hysteresis=args.hysteresis)


def run(args: argparse.Namespace) -> int:
    """Execute ``relaytune identify``."""
    from relaytune.identification import identify, identify_from_values
    from relaytune.relay import PID

    from_values = args.amplitude is not None or args.period is not None
    if from_values:
        if args.file is not None:
            raise InvalidParameterError("give either a FILE or --amplitude/--period, not both.")
        if args.amplitude is None or args.period is None or args.relay_height is None:
            raise InvalidParameterError(
                "identifying from values needs --amplitude, --period and --relay-height."
            )
        if args.method in ("harmonic", "fit", "ml"):
            raise InvalidParameterError(
                f"`--method {args.method}` needs a recorded waveform; from values use df, "
                "df-thesis, exact or auto."
            )
        res = identify_from_values(args.amplitude, args.period, args.relay_height, gain=args.gain,
                                   model=args.model, method=args.method,
                                   hysteresis=args.hysteresis or 0.0)
    else:
        if args.file is None:
            raise InvalidParameterError(
                "give a recorded experiment FILE, or --amplitude, --period and --relay-height."
            )
        from relaytune.io import read_experiment

        rec = read_experiment(args.file, columns=_columns(args.columns),
                              check_clipping=not args.no_clip_check)
        pid = None
        if args.pid is not None:
            kp, ki, kd = parse_floats("--pid", args.pid, 3)
            pid = PID(kp=kp, ki=ki, kd=kd)
        op = parse_floats("--operating-point", args.operating_point, 2) if args.operating_point else None
        if args.method == "ml":
            res = _identify_ml(args, rec)
        else:
            res = identify(rec, model=args.model, method=args.method, gain=args.gain,
                           relay_height=args.relay_height, hysteresis=args.hysteresis, pid=pid,
                           operating_point=op, distinct_poles=args.distinct_poles)
    if args.json:
        emit_json(res.to_dict())
    else:
        print(_table(res))
    return 0


def _fmt(x: Any) -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "-"
    return f"{x:.6g}"


def _table(res: Any) -> str:
    lines = [f"model      {res.structure}  ({res.model.spec})",
             f"method     {res.method}",
             f"gain from  {res.gain_source}", "",
             f"{'parameter':<10} {'value':>14} {'1-sigma':>12}"]
    for name, val in res.parameters.items():
        lines.append(f"{name:<10} {_fmt(val):>14} {_fmt(res.uncertainty.get(name)):>12}")
    up = res.ultimate
    lines += ["", f"{'ultimate':<10} {'model':>14} {'relay 4h/(pi a)':>16}",
              f"{'Ku':<10} {_fmt(up.ku_model):>14} {_fmt(up.ku_relay):>16}",
              f"{'Pu [s]':<10} {_fmt(up.pu_model):>14} {_fmt(up.pu_relay):>16}"]
    lc = res.to_dict().get("limit_cycle") or {}
    lines += ["", (f"limit cycle: amplitude {_fmt(lc.get('amplitude'))}, period {_fmt(lc.get('period'))} s, "
              f"cycles {lc.get('cycles') if lc.get('cycles') is not None else '-'}"),
              f"residual   {_fmt(res.residual)}", f"reason     {res.reason}"]
    lines += [f"warning    {w}" for w in res.warnings]
    return "\n".join(lines)




