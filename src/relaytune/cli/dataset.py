"""``relaytune dataset``: simulated relay experiments with reference labels, to Parquet or CSV."""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path
from typing import Any

from relaytune.cli._registry import summary
from relaytune.exceptions import InvalidDataError, InvalidParameterError

__all__ = ["register", "run"]


def register(sub: Any) -> argparse.ArgumentParser:
    """Add the ``dataset`` parser."""
    from relaytune.ml.dataset import (
        FAMILIES,
        MAX_EXPERIMENTS,
        MAX_SPICE_RUNS,
        SECONDS_PER_EXPERIMENT,
    )

    p = sub.add_parser(
        "dataset", help=summary("dataset"),
        description="Simulate relay experiments over plant families (relay heights 6-12, hysteresis, bias, "
        "noise, sampling) and write features, reference-model targets and the plant spec per row.",
    )
    p.add_argument("--n", type=int, required=True, metavar="N",
                   help=f"number of experiments (rows), at most {MAX_EXPERIMENTS} (about "
                   f"{1e3 * SECONDS_PER_EXPERIMENT:.0f} ms each per worker; --source spice: at most "
                   f"{MAX_SPICE_RUNS}, about 1 s each)")
    p.add_argument(
        "--families",
        default=",".join(FAMILIES),
        metavar="LIST",
        help=f"comma-separated plant families from {', '.join(FAMILIES)}; default all",
    )
    p.add_argument("--seed", type=int, default=0, metavar="S", help="random seed; default 0")
    p.add_argument(
        "--source",
        choices=("sim", "spice"),
        default="sim",
        help="'sim': relaytune's exact simulator; 'spice': the reference rig in ngspice "
        "(circuits drawn like Section 5.1.1, ~1 s per run; --families ignored); default sim",
    )
    p.add_argument(
        "--scheduler",
        default=None,
        metavar="ADDRESS",
        help="dask.distributed scheduler address (tcp://host:8786); default local processes",
    )
    p.add_argument(
        "--jobs",
        type=int,
        default=None,
        metavar="J",
        help="local worker processes; default all cores",
    )
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument(
        "--out", required=True, metavar="FILE", help="output .parquet or .csv (written atomically)"
    )
    p.set_defaults(func=run)
    return p


def _write(df: Any, out: Path) -> None:
    from relaytune.io import atomic_path

    # a temporary beside the target, removed on any failure, Ctrl-C or SIGTERM
    with atomic_path(out) as tmp:
        if out.suffix.lower() == ".parquet":
            df.to_parquet(tmp, index=False)
        else:
            df.to_csv(tmp, index=False)


def run(args: argparse.Namespace) -> int:
    """Generate the dataset and write it."""
    from relaytune.io import check_output
    from relaytune.ml.dataset import (
        MAX_EXPERIMENTS,
        estimate_seconds,
        format_duration,
        generate_dataset,
        generate_spice_dataset,
    )

    if args.n < 1:
        raise InvalidParameterError(f"`--n` must be >= 1; got {args.n}.")
    if args.jobs is not None and args.jobs < 1:
        raise InvalidParameterError(f"`--jobs` must be >= 1; got {args.jobs}.")
    out = check_output(args.out, name="--out")
    if out.suffix.lower() not in (".parquet", ".csv"):
        raise InvalidParameterError(f"`--out` must end in .parquet or .csv; got {str(out)!r}.")
    jobs = args.jobs or os.cpu_count() or 1
    if args.source == "spice":
        df = generate_spice_dataset(args.n, rng=args.seed, n_jobs=args.jobs,
                                    progress=not args.no_progress)
    else:
        families = tuple(f.strip() for f in args.families.split(",") if f.strip())
        seconds = estimate_seconds(args.n, jobs)
        if not args.no_progress and args.n <= MAX_EXPERIMENTS and args.scheduler is None \
                and seconds >= 10:
            print(f"relaytune dataset: {args.n} experiments on {jobs} worker(s), about "
                  f"{format_duration(seconds)}", file=sys.stderr, flush=True)
        df = generate_dataset(
            args.n,
            families=families,
            rng=args.seed,
            scheduler=args.scheduler,
            n_jobs=args.jobs,
            progress=not args.no_progress,
        )
    if df.empty:
        raise InvalidDataError(
            f"none of the {args.n} experiments reached a settled limit cycle, so there is nothing to "
            "write; try other --families or a larger --n."
        )
    _write(df, out)
    print(f"wrote {len(df)} rows ({df.plant_id.nunique()} plants) to {out}")
    return 0
