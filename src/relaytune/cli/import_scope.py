"""``relaytune import-scope``: an oscilloscope CSV export -> the experiment format (CSV + JSON sidecar)."""

from __future__ import annotations

import argparse
import math
from typing import Any

from relaytune.cli._common import emit_json
from relaytune.cli._registry import summary

__all__ = ["register", "run"]


def _scale(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not math.isfinite(value) or value == 0.0:
        raise argparse.ArgumentTypeError(f"must be a finite non-zero number, got {text!r}")
    return value


def register(sub: Any) -> argparse.ArgumentParser:
    """Add the ``import-scope`` parser to the sub-command set."""
    from relaytune.io.scope import STYLES  # numpy: only when this command runs

    p = sub.add_parser(
        "import-scope", help=summary("import-scope"),
        description="Read a two-channel oscilloscope export (relay output and process output) "
        "from a Rigol DS1000Z, a Tektronix (TBS/TDS or MDO/MSO), a Keysight InfiniiVision or "
        "a generic time,ch1,ch2 CSV with a preamble, validate it (finite, sorted, uniform "
        "sampling, not clipped) and write the experiment format: a CSV with columns t,u,y "
        "(t in seconds) plus a JSON sidecar with the scope preamble, channel mapping, units "
        "and scale. The result goes straight to 'relaytune identify'.",
    )
    p.add_argument("scope", nargs="+", metavar="SCOPE.csv",
                   help="the export; Tektronix TBS/TDS scopes write one file per channel: "
                   "give them all")
    p.add_argument("--style", choices=STYLES, default="auto",
                   help="vendor layout; default auto (recognised from the first lines)")
    p.add_argument("--u", default="CH1", metavar="CH",
                   help="channel of the relay output u (e.g. CH1, 1, or a column name); "
                   "'none' for no u; default CH1")
    p.add_argument("--y", default="CH2", metavar="CH",
                   help="channel of the process output y; default CH2")
    p.add_argument("--u-scale", type=_scale, default=1.0, metavar="S",
                   help="multiply u by S (e.g. 10 for a 10:1 probe the scope was not told of)")
    p.add_argument("--y-scale", type=_scale, default=1.0, metavar="S", help="multiply y by S")
    p.add_argument("--no-resample", action="store_true",
                   help="refuse irregular sampling instead of resampling it")
    p.add_argument("--no-clip-check", action="store_true",
                   help="accept a flat-topped y (a process that truly settles between switches) and one-sample spikes in it")
    p.add_argument("--encoding", default=None, metavar="ENC",
                   help="text encoding of the export; default UTF-8 (e.g. cp1252)")
    p.add_argument("--out", required=True, metavar="FILE",
                   help="output file, .csv or .parquet; the sidecar is FILE.json (e.g. run.csv.json)")
    p.add_argument("--json", action="store_true", help="print a JSON summary on stdout")
    p.set_defaults(func=run)
    return p


def run(args: argparse.Namespace) -> int:
    """Execute ``relaytune import-scope``."""
    from relaytune.io import check_output, sidecar_path, write_experiment
    from relaytune.io.scope import read_scope

    # the raw export is the one copy of the measurement: never write over it
    out = check_output(args.out, name="--out")
    check_output(out, name="--out", inputs=args.scope, companions=[sidecar_path(out)])
    u = None if args.u.strip().lower() in ("none", "") else args.u
    rec = read_scope(
        args.scope if len(args.scope) > 1 else args.scope[0], style=args.style,
        channels={"u": u, "y": args.y}, scale={"u": args.u_scale, "y": args.y_scale},
        resample=not args.no_resample, check_clipping=not args.no_clip_check,
        encoding=args.encoding,
    )
    data_path, side = write_experiment(rec, out)
    summary = {
        "out": str(data_path), "sidecar": str(side), "style": rec.metadata["scope_style"],
        "samples": rec.n, "dt": rec.dt, "duration": rec.duration, "t0": float(rec.t[0]),
        "channels": rec.metadata["channels"], "units": rec.metadata["units"],
        "time_base": rec.metadata["time_base"], "resampled": rec.metadata["read"]["resampled"],
    }
    if args.json:
        emit_json(summary)
    else:
        print(f"wrote {data_path} ({rec.n} samples, dt = {rec.dt:.6g} s, {summary['style']} "
              f"export, u = {summary['channels']['u']}, y = {summary['channels']['y']}) and {side}")
    return 0
