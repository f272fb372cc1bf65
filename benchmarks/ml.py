"""Benchmark of the ML layer: dataset generation, training of the six families, prediction, accuracy.

    PYTHONPATH=src python benchmarks/ml.py --n 100000 [--data cached.parquet] [--stage all|dataset|train]
                                           [--fit-rows 2000]

Baselines in the same run: the dataset rate is compared with simulating the
same experiments one by one through ``measure_limit_cycle`` (the general
measurement, on a sample), prediction time with the closed form
``identify_from_values(method='df')``, accuracy with the closed forms df / exact /
harmonic on every held-out row and, on ``--fit-rows`` of them, also with the
waveform ``fit`` (which needs the signals, so those rows are re-simulated).
Prints Markdown for the ``## ml`` section of docs/benchmarks.md.
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

import numpy as np
import pandas as pd


def bench_dataset(n: int, jobs: int | None, path: Path | None) -> pd.DataFrame:
    from relaytune.ml.dataset import generate_dataset

    t0 = time.perf_counter()
    df = generate_dataset(n, rng=1, n_jobs=jobs, progress=False)
    wall = time.perf_counter() - t0
    # baseline: the same kind of experiment through the general measurement (sample of 20)
    from relaytune.plants import parse_plant_spec
    from relaytune.relay import Relay, simulate_relay_experiment
    from relaytune.signals.limit_cycle import measure_limit_cycle

    t1 = time.perf_counter()
    for _, r in df.head(20).iterrows():
        exp = simulate_relay_experiment(
            parse_plant_spec(r["plant"]),
            Relay(r["relay_height"], r["relay_hysteresis"], r["relay_bias"], r["switching"]),
            dt=r["dt"], duration=r["duration"], noise_std=r["noise_std"], rng=int(r["seed"]),
        )  # fmt: skip
        measure_limit_cycle(exp.to_recording())
    per_baseline = (time.perf_counter() - t1) / 20
    print("### Dataset generation\n")
    print(
        "| rows | plants | workers | wall (s) | rows/s | ms per row per core | 100k estimate (min) |"
    )
    print("|---|---|---|---|---|---|---|")
    cores = jobs or os.cpu_count()
    print(f"| {len(df)} | {df.plant_id.nunique()} | {cores} | {wall:.1f} | {len(df) / wall:.0f} | "
          f"{1e3 * wall * cores / len(df):.2f} | {1e5 * wall / len(df) / 60:.1f} |")  # fmt: skip
    print(f"\nBaseline: simulate + `measure_limit_cycle` one by one (no labels): {1e3 * per_baseline:.1f} ms "
          f"per experiment, i.e. {per_baseline * cores * len(df) / wall:.1f}x slower per core than the "
          "dataset path (fast cycle summary from the exact switch times, labels included).\n")  # fmt: skip
    if path is not None:
        df.to_parquet(path, index=False)
    return df


def bench_train(df: pd.DataFrame, cv: int, fit_rows: int) -> None:
    from relaytune.ml.evaluate import compare_methods, make_leaderboard, split_by_plant
    from relaytune.ml.models import MODEL_NAMES, RelayModelRegressor

    train, test = split_by_plant(df, rng=0)
    y = ["fopdt_T1", "fopdt_D"]
    models, times = {}, {}
    for name in MODEL_NAMES:
        for residual in (False, True):
            key = name + ("-residual" if residual else "")
            t0 = time.perf_counter()
            models[key] = RelayModelRegressor(name, residual=residual, cv=cv).fit(
                train, train[y], groups=train.plant_id
            )
            times[key] = time.perf_counter() - t0
            print(f"<!-- trained {key} in {times[key]:.1f} s -->", flush=True)
    board = make_leaderboard(models, test)
    print(f"### Training on {len(train)} rows ({train.plant_id.nunique()} plants), held-out {len(test)} rows "
          f"({test.plant_id.nunique()} plants), GroupKFold cv={cv}\n")  # fmt: skip
    print(
        "| model | fit (s) | R² T1 | R² D | MSE T1 (s²) | MSE D (s²) | RMS log err T1 | RMS log err D |"
    )
    print("|---|---|---|---|---|---|---|---|")
    for key in models:
        b = board[board.model == key].set_index("target")
        print(f"| {key} | {times[key]:.1f} | {b.R2['T1']:.4f} | {b.R2['D']:.4f} | {b.MSE['T1']:.4g} | "
              f"{b.MSE['D']:.4g} | {b.rms_log_error['T1']:.4f} | {b.rms_log_error['D']:.4f} |")  # fmt: skip
    # prediction time for one experiment (features -> parameters), against the closed form
    from relaytune.identification import identify_from_values

    one = test.iloc[[0]]
    best = min(models, key=lambda k: board[board.model == k].rms_log_error.mean())
    reps = 50

    def per_call(fn) -> float:
        fn()
        runs = []
        for _ in range(5):
            t0 = time.perf_counter()
            for _ in range(reps):
                fn()
            runs.append((time.perf_counter() - t0) / reps)
        return float(np.median(runs))

    per_cf = per_call(lambda: identify_from_values(
        float(one.A_p.iloc[0]), float(one["T"].iloc[0]), float(one.h.iloc[0]), method="df"))
    print("\n### Prediction time for one experiment (features -> T1, D; median of 5 x 50 calls)\n")
    print(f"Baseline in the same run: closed-form `identify_from_values(method='df')` {1e3 * per_cf:.2f} ms.\n")
    print("| model | ms per prediction | ratio to df | target < 10 ms |")
    print("|---|---|---|---|")
    for key, model in models.items():
        per = per_call(lambda model=model: model.predict(one))
        tag = " (best)" if key == best else ""
        print(f"| {key}{tag} | {1e3 * per:.2f} | {per / per_cf:.1f}x | {'met' if per < 0.01 else 'NOT met'} |")
    from relaytune.ml.evaluate import format_markdown

    shown = {k: models[k] for k in dict.fromkeys((best, "rf", "xgb-residual")) if k in models}
    table = compare_methods(test, shown)
    print("\n### Median relative error (%) per reference T1/D bin, held-out plants\n")
    print(format_markdown(table.T, digits=3))
    if fit_rows:
        t0 = time.perf_counter()
        table = compare_methods(test, shown, fit_rows=fit_rows, rng=0, n_jobs=2)
        took = time.perf_counter() - t0
        print(f"\n### The same, with `fit`: {fit_rows} held-out rows drawn at random (seed 0), every method on "
              f"those rows ({took:.0f} s, the `fit` re-simulations on 2 processes)\n")  # fmt: skip
        print(format_markdown(table.T, digits=3))


def main() -> int:
    p = argparse.ArgumentParser()
    p.add_argument("--n", type=int, default=10000)
    p.add_argument("--jobs", type=int, default=None)
    p.add_argument("--cv", type=int, default=3)
    p.add_argument(
        "--data",
        type=Path,
        default=None,
        help="parquet cache: written by 'dataset', read by 'train'",
    )
    p.add_argument("--stage", choices=("all", "dataset", "train"), default="all")
    p.add_argument("--fit-rows", type=int, default=2000,
                   help="held-out rows also identified with method='fit' (0: skip)")
    args = p.parse_args()
    print("## ml\n")
    if args.stage in ("all", "dataset"):
        df = bench_dataset(args.n, args.jobs, args.data)
    else:
        df = pd.read_parquet(args.data)
    if args.stage in ("all", "train"):
        bench_train(df, args.cv, args.fit_rows)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
