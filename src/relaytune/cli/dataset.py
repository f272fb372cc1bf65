"""``relaytune dataset``: simulated relay experiments with reference labels, to Parquet or CSV."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from relaytune.cli._registry import summary
from relaytune.exceptions import InvalidParameterError

__all__ = ["register", "run"]


def register(sub: Any) -> argparse.ArgumentParser:
    """Add the ``dataset`` parser."""
    from relaytune.ml.dataset import FAMILIES

    p = sub.add_parser(
        "dataset", help=summary("dataset"),
        description="Simulate relay experiments over plant families (relay heights 6-12, hysteresis, bias, "
        "noise, sampling) and write features, reference-model targets and the plant spec per row.",
    )
    p.add_argument("--n", type=int, required=True, metavar="N", help="number of experiments (rows)")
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

    suffix = out.suffix.lower()
    if suffix not in (".parquet", ".csv"):
        raise InvalidParameterError(f"`--out` must end in .parquet or .csv; got {str(out)!r}.")
    with atomic_path(out) as tmp:
        if suffix == ".parquet":
            df.to_parquet(tmp, index=False)
        else:
            df.to_csv(tmp, index=False)


def _spice(args: argparse.Namespace) -> Any:
    from relaytune.ml.dataset import generate_spice_dataset

    return generate_spice_dataset(
        args.n, rng=args.seed, n_jobs=args.jobs, progress=not args.no_progress
    )


def run(args: argparse.Namespace) -> int:
    """Generate the dataset and write it."""
    from relaytune.ml.dataset import generate_dataset

    if args.n < 1:
        raise InvalidParameterError(f"`--n` must be >= 1; got {args.n}.")
    if args.jobs is not None and args.jobs < 1:
        raise InvalidParameterError(f"`--jobs` must be >= 1; got {args.jobs}.")
    out = Path(args.out)
    if args.source == "spice":
        df = _spice(args)
    else:
        families = tuple(f.strip() for f in args.families.split(",") if f.strip())
        df = generate_dataset(
            args.n,
            families=families,
            rng=args.seed,
            scheduler=args.scheduler,
            n_jobs=args.jobs,
            progress=not args.no_progress,
        )
    _write(df, out)
    print(f"wrote {len(df)} rows ({df.plant_id.nunique()} plants) to {out}")
    return 0
