"""``relaytune identify``: a process model from a recorded relay experiment, or from (A, T, h) alone."""

from __future__ import annotations

import argparse
import math
from dataclasses import replace
from typing import Any

from relaytune.cli._common import emit_json, positive_float
from relaytune.cli._identify_options import (
    add_identify_options,
    add_recording_options,
    identify_kwargs,
    measure_kwargs,
    read_recording,
)
from relaytune.cli._registry import summary
from relaytune.exceptions import InvalidParameterError

__all__ = ["register", "run"]


def register(sub: Any) -> argparse.ArgumentParser:
    """Add the ``identify`` parser to the sub-command set."""
    from relaytune.identification import STRUCTURES

    p = sub.add_parser(
        "identify", help=summary("identify"),
        description="Identify a process model from a recorded relay experiment (CSV/Parquet with "
        "columns t, y and preferably u), or from the limit cycle's values alone "
        "(--amplitude, --period, --relay-height). Prints a table, or one JSON object with --json "
        "(schema: docs/identify-json.md).",
    )
    p.add_argument("file", nargs="?", default=None, help="recorded experiment (CSV or Parquet)")
    add_recording_options(p)
    add_identify_options(p, model_choices=tuple(STRUCTURES), model_default="fopdt",
                         model_help="model structure; default fopdt")
    v = p.add_argument_group("from the limit cycle's values alone (no file)")
    v.add_argument("--amplitude", type=positive_float, default=None, metavar="A",
                   help="peak amplitude A_p of the oscillation, output units")
    v.add_argument("--period", type=positive_float, default=None, metavar="T",
                   help="oscillation period in seconds")
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    p.set_defaults(func=run)
    return p


def _from_values(args: argparse.Namespace) -> Any:
    from relaytune.identification import identify_from_values

    if args.file is not None:
        raise InvalidParameterError("give either a FILE or --amplitude/--period, not both.")
    if args.amplitude is None or args.period is None or args.relay_height is None:
        raise InvalidParameterError("identifying from values needs --amplitude, --period and --relay-height.")
    if args.method not in ("auto", "df", "df-thesis", "exact"):
        raise InvalidParameterError(
            f"`--method {args.method}` needs a recorded waveform; from values use df, df-thesis, "
            "exact or auto."
        )
    if args.operating_point is not None:
        raise InvalidParameterError(
            "`--operating-point` needs a recorded waveform (it locates the rest of y and u); from "
            "values it cannot be used: give --gain instead."
        )
    kw = identify_kwargs(args)
    return identify_from_values(args.amplitude, args.period, args.relay_height, gain=args.gain,
                                model=args.model, method=args.method,
                                hysteresis=args.hysteresis or 0.0, pid=kw["pid"])


def run(args: argparse.Namespace) -> int:
    """Execute ``relaytune identify``."""
    if args.amplitude is not None or args.period is not None:
        res = _from_values(args)
    else:
        if args.file is None:
            raise InvalidParameterError(
                "give a recorded experiment FILE, or --amplitude, --period and --relay-height."
            )
        from relaytune.identification import identify

        rec, read_notes = read_recording(args, args.file)
        res = identify(rec, model=args.model, **measure_kwargs(args), **identify_kwargs(args))
        if read_notes:
            res = replace(res, warnings=tuple(dict.fromkeys([*read_notes, *res.warnings])))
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
    lines = [f"model      {res.structure}  ({res.model.label()})",
             f"method     {res.method}",
             f"gain from  {res.gain_source}",
             f"switching  {'at the samples' if res.switching == 'sample' else 'analog (between samples)'}",
             "", f"{'parameter':<10} {'value':>14} {'1-sigma':>12}"]
    for name, val in res.parameters.items():
        lines.append(f"{name:<10} {_fmt(val):>14} {_fmt(res.uncertainty.get(name)):>12}")
    lines.append("1-sigma covers the noise, the structure's misfit to the data and any disagreement "
                 "between methods; '-' where it is unknown (from two numbers alone, or an assumed K)")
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
