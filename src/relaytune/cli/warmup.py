"""``relaytune warmup``: compile the simulation kernels ahead, once per install, with progress.

relaytune's simulation loops are compiled by numba on first use and kept in its
on-disk cache. Without this command the first ``simulate`` (or ``dataset``,
``demo`` ...) after an install compiles what it needs on the way; with it, every
later command starts at once. Kernels already compiled only load.
"""

from __future__ import annotations

import argparse
import sys
from typing import Any

from relaytune.cli._common import emit_json

__all__ = ["register", "run"]


def register(sub: Any) -> argparse.ArgumentParser:
    """Add the ``warmup`` parser to the sub-command set."""
    p = sub.add_parser(
        "warmup", help="compile the simulation kernels ahead (once per install)",
        description="Compile relaytune's simulation kernels now, with progress, so that later "
        "commands start at once. They stay in numba's on-disk cache (NUMBA_CACHE_DIR if set) "
        "until relaytune or numba changes; kernels already compiled only load.",
    )
    p.add_argument("--kernels", nargs="+", default=None, metavar="NAME",
                   help="compile only these kernels (default: all; see --list)")
    p.add_argument("--list", action="store_true",
                   help="list the kernels, whether each is compiled, and exit")
    p.add_argument("--json", action="store_true",
                   help="print a JSON summary (kernels, seconds) on stdout")
    p.set_defaults(func=run)
    return p


def run(args: argparse.Namespace) -> int:
    """Execute ``relaytune warmup``."""
    from relaytune.relay import KERNELS, compile_kernels, kernel_status

    status = kernel_status(args.kernels)
    cold = status.cold
    if args.list:
        rows = {name: {"serves": KERNELS[name], "compiled": None if cold is None else name not in cold}
                for name in status.kernels}
        if args.json:
            emit_json({"kernels": rows})
            return 0
        for name, row in rows.items():
            state = {True: "compiled", False: "not compiled", None: "unknown"}[row["compiled"]]
            print(f"{name:<17} {state:<13} {row['serves']}")
        return 0
    todo = status.kernels
    if cold is not None:
        print(f"compiling {len(cold)} of {len(todo)} simulation kernels, once per install, about "
              f"{max(1, round(status.compile_seconds)) if cold else 0} s", file=sys.stderr,
              flush=True)

    def progress(name: str, index: int, count: int) -> None:
        print(f"  [{index + 1}/{count}] {name}: {KERNELS[name]}", file=sys.stderr, flush=True)

    done = compile_kernels(todo, progress=progress)
    summary = {"kernels": list(done.kernels), "seconds": [round(s, 3) for s in done.seconds],
               "total_seconds": round(done.total_seconds, 3),
               "compiled": list(cold) if cold is not None else None}
    if args.json:
        emit_json(summary)
    else:
        print(f"{len(done.kernels)} simulation kernels ready in {done.total_seconds:.1f} s")
    return 0
