"""``relaytune train``: train the six families (direct and residual), evaluate on held-out plants, save."""

from __future__ import annotations

import argparse
import time
from pathlib import Path
from typing import Any

from relaytune.cli._registry import summary
from relaytune.exceptions import InvalidDataError, InvalidParameterError

__all__ = ["register", "run"]


def register(sub: Any) -> argparse.ArgumentParser:
    """Add the ``train`` parser."""
    p = sub.add_parser(
        "train", help=summary("train"),
        description="Train decision tree, random forest, SVR, XGBoost, gradient boosting and KNN models "
        "(each direct and as a residual to the best closed form) with plant-grouped cross-validation, "
        "print the held-out leaderboard and save the models (skops / XGBoost JSON + manifest).",
    )
    p.add_argument(
        "data",
        metavar="DATA",
        help="dataset from `relaytune dataset` (.parquet/.csv), or a table "
        "in the reference format (columns H, A_p, T, T_1, D)",
    )
    p.add_argument("--out", required=True, metavar="DIR", help="model directory to write")
    p.add_argument(
        "--models",
        default="all",
        metavar="LIST",
        help="'all' or comma-separated from dt,rf,svr,xgb,gb,knn",
    )
    p.add_argument(
        "--target",
        choices=("fopdt", "sopdt"),
        default="fopdt",
        help="structure to learn; default fopdt",
    )
    p.add_argument(
        "--seed", type=int, default=0, metavar="S", help="seed of the split and learners; default 0"
    )
    p.add_argument(
        "--cv", type=int, default=3, metavar="K", help="GroupKFold splits (0: no search); default 3"
    )
    p.add_argument(
        "--jobs", type=int, default=1, metavar="J", help="threads for the learners; default 1"
    )
    p.set_defaults(func=run)
    return p


def _read(path: Path, args_target: str) -> Any:
    import pandas as pd

    if not path.is_file():
        raise InvalidParameterError(
            f"`DATA` {str(path)!r} does not exist; create it with `relaytune dataset`."
        )
    if path.suffix.lower() == ".parquet":
        try:
            return pd.read_parquet(path), False
        except Exception as err:
            raise InvalidDataError(f"{path} is not a readable Parquet file ({err}).") from err
    head = pd.read_csv(path, nrows=1)
    if {"H", "A_p", "T"} <= set(head.columns):
        from relaytune.ml.dataset import read_measured_table

        return read_measured_table(path, structure=args_target), True
    return pd.read_csv(path), False


def run(args: argparse.Namespace) -> int:
    """Train, evaluate, print the leaderboard, save."""
    from relaytune.io import atomic_write_text
    from relaytune.ml.evaluate import compare_methods, make_leaderboard, split_by_plant
    from relaytune.ml.models import MODEL_NAMES, RelayModelRegressor
    from relaytune.ml.persistence import save_models

    names = (
        MODEL_NAMES
        if args.models == "all"
        else tuple(m.strip() for m in args.models.split(",") if m.strip())
    )
    bad = [m for m in names if m not in MODEL_NAMES]
    if bad or not names:
        raise InvalidParameterError(
            f"`--models` must be 'all' or names from {MODEL_NAMES}; got {args.models!r}."
        )
    df, measured = _read(Path(args.data), args.target)
    targets = [f"{args.target}_T1", f"{args.target}_D"]
    missing = [c for c in [*targets, "plant_id"] if c not in df.columns]
    if missing:
        raise InvalidDataError(
            f"`DATA` lacks the columns {missing}; generate it with `relaytune dataset`."
        )
    train, test = split_by_plant(df, rng=args.seed)
    if len(train) < 4 or test.empty:
        raise InvalidDataError(
            f"`DATA` has too few plants ({df.plant_id.nunique()}) to train and evaluate."
        )
    models = {}
    variants = (False,) if measured else (False, True)
    for name in names:
        for residual in variants:
            key = f"{args.target}-{name}" + ("-residual" if residual else "")
            t0 = time.perf_counter()
            est = RelayModelRegressor(
                name,
                structure=args.target,
                features="thesis" if measured else None,
                residual=residual,
                cv=args.cv,
                random_state=args.seed,
                n_jobs=args.jobs,
            )
            est.fit(train, train[targets], groups=train.plant_id)
            models[key] = est
            print(f"trained {key} in {time.perf_counter() - t0:.1f} s", flush=True)
    board = make_leaderboard(models, test, structure=args.target)
    pivot = board.pivot(index="model", columns="target", values=["R2", "MSE", "rms_log_error"])
    print(pivot.to_string(float_format=lambda v: f"{v:.4g}"))
    best = board.groupby("model").rms_log_error.mean().idxmin()
    meta: dict[str, Any] = {
        "default": {args.target: best},
        "dataset": {"path": str(args.data), "rows": len(df), "plants": int(df.plant_id.nunique())},
        "leaderboard": board.to_dict(orient="records"),
        "seed": args.seed,
    }
    out = Path(args.out)
    save_models(models, out, metadata=meta)
    atomic_write_text(out / "leaderboard.csv", board.to_csv(index=False))
    if not measured:
        table = compare_methods(test, models, structure=args.target)
        atomic_write_text(out / "comparison.csv", table.to_csv())
    print(f"best held-out model: {best}; saved {len(models)} models to {out}")
    return 0
