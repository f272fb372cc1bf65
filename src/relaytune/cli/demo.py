"""``relaytune demo``: the reference's rig end to end on built-in defaults (what ``make demo`` runs)."""

from __future__ import annotations

import argparse
from typing import Any

from relaytune.cli._registry import summary

__all__ = ["register", "run"]


def _seed(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a non-negative integer, got {text!r}") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"must be >= 0, got {text!r}")
    return value


def register(sub: Any) -> argparse.ArgumentParser:
    """Add the ``demo`` parser to the sub-command set."""
    p = sub.add_parser(
        "demo", help=summary("demo"),
        description="Relay experiment on the reference's hardware circuit (eight RC stages, "
        "10 kΩ/10 µF, relay 9 V) with measurement noise -> limit cycle -> identification by every "
        "method (ML included when installed) -> PID tuning by every rule -> report.html, figures "
        "and run.csv in the output directory; a summary table on the terminal.",
    )
    p.add_argument("--out", default="relaytune-demo", metavar="DIR",
                   help="output directory; default ./relaytune-demo")
    p.add_argument("--seed", type=_seed, default=0, metavar="N", help="noise seed; default 0")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=run)
    return p


def run(args: argparse.Namespace) -> int:
    """Execute ``relaytune demo``."""
    from relaytune.reports.demo import run_demo

    run_demo(args.out, seed=args.seed, progress=not args.no_progress)
    return 0
