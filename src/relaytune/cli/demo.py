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
    import sys

    from relaytune.reports.demo import run_demo

    notice = _compile_notice()
    if notice:
        print(notice, file=sys.stderr, flush=True)
    run_demo(args.out, seed=args.seed, progress=not args.no_progress)
    return 0


def _compile_notice() -> str | None:
    """One line when the kernels the demo runs are not compiled yet, else None."""
    from relaytune.plants import ReferenceCircuit
    from relaytune.relay import PID, Relay, kernel_status, simulation_kernels

    # the relay experiment on the rig, and the closed loops that check each tuning on it
    rig = ReferenceCircuit()
    names = dict.fromkeys(simulation_kernels(rig, Relay())
                          + simulation_kernels(rig, None, pid=PID(kp=1.0, ki=0.1, kd=0.0)))
    status = kernel_status(tuple(names))
    if not status.cold:  # compiled (or a numba whose cache cannot be read: say nothing)
        return None
    return (f"relaytune demo: compiling {len(status.cold)} simulation kernels first, once per "
            f"install, about {max(1, round(status.compile_seconds))} s ('relaytune warmup' "
            "does it ahead)")
