"""Benchmark: read_experiment / read_scope against a bare pandas.read_csv of the same file.

The baseline parses the numbers only; relaytune also validates (finite, sorted, sampling,
clipping) and keeps row numbers for its messages. Run:
``PYTHONPATH=src python benchmarks/io_read.py [--rows N] [--repeat R]``
"""

from __future__ import annotations

import argparse
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np
import pandas as pd

from relaytune.io import read_experiment, read_scope, write_experiment
from relaytune.signals import Recording


def _best(fn, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--rows", type=int, default=200_000)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    rng = np.random.default_rng(1)
    n = args.rows
    t = np.arange(n) * 1e-3
    y = np.sin(2 * np.pi * t) + rng.normal(0, 0.01, n)
    u = np.sign(np.cos(2 * np.pi * t))
    with tempfile.TemporaryDirectory() as d:
        exp_csv, _ = write_experiment(Recording(t=t, y=y, u=u), Path(d) / "run.csv")
        exp_pq, _ = write_experiment(Recording(t=t, y=y, u=u), Path(d) / "run.parquet")
        scope = Path(d) / "ks.csv"
        scope.write_text("x-axis,1,2\nsecond,Volt,Volt\n" + "\n".join(
            f"{a:.6E},{b:.4E},{c:.4E}" for a, b, c in zip(t - 5, u, y, strict=True)) + "\n")
        rows = []
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            for label, ours, base in (
                ("experiment CSV", lambda: read_experiment(exp_csv), lambda: pd.read_csv(exp_csv)),
                ("experiment Parquet", lambda: read_experiment(exp_pq),
                 lambda: pd.read_parquet(exp_pq)),
                ("Keysight scope CSV", lambda: read_scope(scope),
                 lambda: pd.read_csv(scope, skiprows=[1])),
            ):
                a, b = _best(ours, args.repeat), _best(base, args.repeat)
                rows.append((label, a, b))
    print(f"rows = {n}, best of {args.repeat}")
    print(f"{'file':<22}{'relaytune s':>13}{'pandas s':>11}{'ratio':>8}{'Mrows/s':>9}")
    for label, a, b in rows:
        print(f"{label:<22}{a:>13.3f}{b:>11.3f}{a / b:>8.2f}{n / a / 1e6:>9.2f}")


if __name__ == "__main__":
    main()
