"""``relaytune warmup``: compile the simulation kernels ahead, once per install, with progress.

relaytune's simulation loops are compiled by numba on first use and kept in its
on-disk cache. Without this command the first ``simulate`` (or ``dataset``,
``demo`` ...) after an install compiles what it needs on the way; with it, every
later command starts at once. Kernels already compiled only load.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from typing import Any

from relaytune.cli._common import emit_json
from relaytune.cli._registry import summary

__all__ = ["register", "run"]


def register(sub: Any) -> argparse.ArgumentParser:
    """Add the ``warmup`` parser to the sub-command set."""
    p = sub.add_parser(
        "warmup", help=summary("warmup"),
        description="Compile relaytune's simulation kernels now, with progress, so that later "
        "commands start at once. They stay in numba's on-disk cache (NUMBA_CACHE_DIR if set) "
        "until relaytune or numba changes; kernels already compiled only load.",
    )
    p.add_argument("--kernels", nargs="+", default=None, metavar="NAME",
                   help="compile only these kernels (default: all; see --list)")
    p.add_argument("--list", action="store_true",
                   help="list the kernels, whether each is compiled, and exit")
    p.add_argument("--jobs", type=int, default=None, metavar="N",
                   help="compile in N processes at once (default: 2, or 1 on a single core)")
    p.add_argument("--json", action="store_true",
                   help="print a JSON summary (kernels, seconds) on stdout")
    p.set_defaults(func=run)
    return p


def run(args: argparse.Namespace) -> int:
    """Execute ``relaytune warmup``."""
    from relaytune.exceptions import InvalidParameterError
    from relaytune.relay import KERNEL_SECONDS, KERNELS, kernel_status

    status = kernel_status(args.kernels)
    cold = status.cold
    if args.list:
        compiled = {name: None if cold is None else name not in cold for name in status.kernels}
        if args.json:
            emit_json({"kernels": {name: {"serves": KERNELS[name], "compiled": c}
                                   for name, c in compiled.items()}})
            return 0
        for name, c in compiled.items():
            state = {True: "compiled", False: "not compiled", None: "unknown"}[c]
            print(f"{name:<17} {state:<13} {KERNELS[name]}")
        return 0
    jobs = args.jobs if args.jobs is not None else min(2, os.cpu_count() or 1)
    if jobs < 1:
        raise InvalidParameterError(
            f"`--jobs` must be >= 1; got {jobs}. Use --jobs 1 to compile in this process.")
    # unknown cache state (a numba release whose cache differs): compile all, which loads
    # what is cached
    todo = status.kernels if cold is None else cold
    if not todo:
        result: dict[str, Any] = {"kernels": [], "seconds": [], "total_seconds": 0.0, "jobs": jobs,
                  "compiled": []}
        if args.json:
            emit_json(result)
        else:
            print(f"all {len(status.kernels)} simulation kernels are compiled already")
        return 0
    estimate = status.compile_seconds / min(jobs, len(todo)) if cold else 0.0
    print(f"compiling {len(todo)} simulation kernels, once per install"
          + (f", about {max(1, round(estimate))} s" if estimate else ""),
          file=sys.stderr, flush=True)
    t0 = time.perf_counter()
    names, seconds = _compile(todo, jobs, KERNELS, KERNEL_SECONDS)
    wall = time.perf_counter() - t0
    result = {"kernels": names, "seconds": [round(s, 3) for s in seconds],
              "total_seconds": round(wall, 3), "jobs": jobs,
              "compiled": list(cold) if cold is not None else None}
    if args.json:
        emit_json(result)
    else:
        print(f"{len(names)} simulation kernels compiled in {wall:.0f} s")
    return 0


def _compile(todo: tuple[str, ...], jobs: int, what: dict[str, str],
             cost: dict[str, float]) -> tuple[list[str], list[float]]:
    """Compile `todo`, in `jobs` processes when more than one; report each as it is done."""
    from relaytune.relay import compile_kernels

    count = len(todo)
    if jobs == 1 or count < 2:
        done = compile_kernels(todo, progress=lambda name, i, n: print(
            f"  [{i + 1}/{n}] {name}: {what[name]}", file=sys.stderr, flush=True))
        return list(done.kernels), list(done.seconds)
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor, as_completed

    # the costliest first, so that the processes finish together; each process keeps what it
    # compiled, and numba's cache (saved under a lock) shares the rest
    order = sorted(todo, key=lambda name: -cost.get(name, 0.0))
    names, seconds = [], []
    with ProcessPoolExecutor(max_workers=min(jobs, count),
                             mp_context=multiprocessing.get_context("spawn")) as pool:
        futures = {pool.submit(_compile_one, name): name for name in order}
        for i, fut in enumerate(as_completed(futures)):
            name = futures[fut]
            names.append(name)
            seconds.append(fut.result())
            print(f"  [{i + 1}/{count}] {name}: {what[name]} ({seconds[-1]:.1f} s)",
                  file=sys.stderr, flush=True)
    return names, seconds


def _compile_one(name: str) -> float:
    """Compile one kernel (in a worker process); its seconds."""
    from relaytune.relay import compile_kernels

    return compile_kernels([name]).seconds[0]
