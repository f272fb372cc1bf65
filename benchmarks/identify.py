"""Benchmark: identification accuracy and time of every method, against the reference's DF baseline.

Simulated relay experiments of exact FOPDT and SOPDT (double pole) plants with
T1/D from 0.1 to 50 (D = 1, K = 1 given, h = 1), noise-free with an ideal relay
and with white measurement noise (std 2 % and 5 % of the oscillation
amplitude) with a hysteresis relay (eps = 3 sigma). Every method identifies the
same recording; the table entries are the signed relative error in percent
(median over seeds; the worst |error| in the summary). The baseline is the
reference document's describing-function method ('df'; for SOPDT also its
printed eqs. 3.12-3.13, 'df-thesis'), and the ratio columns divide each
method's error by the baseline's. A second table checks the static gain from a
biased relay. The output is written to the ``## identify`` section of
docs/benchmarks.md.

Run:  PYTHONPATH=src python benchmarks/identify.py [--quick] [--no-write]
"""

from __future__ import annotations

import argparse
import math
import re
import sys
import time
import warnings
from pathlib import Path

import numpy as np

from relaytune.exceptions import RelayTuneError, RelayTuneWarning
from relaytune.identification import identify, predict_limit_cycle
from relaytune.io import atomic_write_text
from relaytune.plants import FOPDT, SOPDT
from relaytune.relay import Relay, simulate_relay_experiment

METHODS = {"fopdt": ("df", "exact", "harmonic", "fit", "auto"),
           "sopdt": ("df-thesis", "df", "exact", "harmonic", "fit", "auto")}
BASELINE = "df"


def experiment(plant, noise: float, seed: int, *, bias: float = 0.0, spp: int = 487, cycles: int = 20):
    lc = predict_limit_cycle(plant)
    sigma = noise * lc.amplitude
    relay = Relay(amplitude=1.0, hysteresis=3.0 * sigma, bias=bias)
    settle = 5.0 * max(plant.time_constant, plant.dead_time)
    return simulate_relay_experiment(plant, relay, dt=lc.period / spp, duration=cycles * lc.period + settle,
                                     noise_std=sigma, rng=seed)


def run_method(rec, structure: str, method: str):
    t0 = time.perf_counter()
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RelayTuneWarning)
            res = identify(rec, model=structure, method=method, gain=1.0)
    except RelayTuneError:
        return None, time.perf_counter() - t0, None
    return res, time.perf_counter() - t0, res.method


def fmt(x: float) -> str:
    if x is None or not math.isfinite(x):
        return "n/a"
    return f"{x:+.2f}" if abs(x) < 1000 else f"{x:+.0f}"


def sweep(ratios, noises, seeds):
    rows = {}  # (structure, noise, ratio, method) -> list of (eT1, eD)
    times: dict[str, list[float]] = {}
    chosen: dict[str, set] = {}
    for structure, cls in (("fopdt", FOPDT), ("sopdt", SOPDT)):
        for noise in noises:
            for ratio in ratios:
                plant = cls(1.0, ratio, 1.0)
                for seed in (seeds if noise > 0 else seeds[:1]):
                    rec = experiment(plant, noise, seed).to_recording()
                    for method in METHODS[structure]:
                        res, dt, used = run_method(rec, structure, method)
                        times.setdefault(method, []).append(dt)
                        if method == "auto" and used:
                            chosen.setdefault(used, set()).add(structure)
                        key = (structure, noise, ratio, method)
                        if res is None:
                            rows.setdefault(key, []).append((math.nan, math.nan))
                        else:
                            rows.setdefault(key, []).append(
                                (100 * (res.parameters["T1"] / ratio - 1), 100 * (res.parameters["D"] - 1)))
                print(f"  {structure} noise={noise:.0%} T1/D={ratio:g} done", file=sys.stderr)
    return rows, times, chosen


def median_err(vals):
    arr = np.array(vals, dtype=float)
    if np.all(np.isnan(arr)):
        return math.nan, math.nan
    return float(np.nanmedian(arr[:, 0])), float(np.nanmedian(arr[:, 1]))


def tables(rows, ratios, noises) -> list[str]:
    out = []
    for structure in ("fopdt", "sopdt"):
        methods = METHODS[structure]
        for noise in noises:
            relay = "ideal relay" if noise == 0 else f"hysteresis relay eps = 3 sigma, noise {noise:.0%} of amplitude"
            out.append(f"\n### {structure.upper()}, {relay}: signed error in % (T1 / D), median over seeds\n")
            head = "| T1/D | " + " | ".join(f"{m} T1 | {m} D" for m in methods) + " |"
            out.append(head)
            out.append("|" + "---|" * (1 + 2 * len(methods)))
            for ratio in ratios:
                cells = []
                for m in methods:
                    t1, d = median_err(rows[(structure, noise, ratio, m)])
                    cells += [fmt(t1), fmt(d)]
                out.append(f"| {ratio:g} | " + " | ".join(cells) + " |")
    return out


def summary(rows, ratios, noises, times, chosen) -> list[str]:
    out = [("\n### Summary: |error| of T1 and D over all T1/D, seeds (median / worst, %), and ratio to the "
           f"'{BASELINE}' baseline\n"),
           "| structure | noise | method | median | worst | median / df median | worst / df worst |",
           "|---|---|---|---|---|---|---|"]
    for structure in ("fopdt", "sopdt"):
        for noise in noises:
            stats = {}
            for m in METHODS[structure]:
                errs = np.abs(np.array([e for r in ratios for pair in rows[(structure, noise, r, m)] for e in pair]))
                stats[m] = (float(np.nanmedian(errs)) if np.any(np.isfinite(errs)) else math.nan,
                            float(np.nanmax(errs)) if np.any(np.isfinite(errs)) else math.nan,
                            int(np.sum(np.isnan(errs)) // 2))
            b_med, b_max, _ = stats[BASELINE]
            for m, (med, mx, fails) in stats.items():
                note = f" ({fails} failed)" if fails else ""
                out.append(f"| {structure} | {noise:.0%} | {m}{note} | {med:.3g} | {mx:.3g} | "
                           f"{med / b_med:.2g} | {mx / b_max:.2g} |")
    out += ["\n### Time per identification (s, median over all runs; baseline 'df')\n",
            "| method | median time | ratio to df |", "|---|---|---|"]
    base = float(np.median(times[BASELINE]))
    for m, ts in times.items():
        out.append(f"| {m} | {np.median(ts):.3g} | {np.median(ts) / base:.2g} |")
    out.append("\n'auto' chose: " + ", ".join(f"{m} ({'/'.join(sorted(s))})" for m, s in sorted(chosen.items())))
    return out


def gain_table(ratios, noises, seeds) -> list[str]:
    out = [("\n### Static gain from a biased relay (u = +1.3/-0.7, K = 1 not given): error of K in % "
           "(mean +- std over seeds)\n"), "| T1/D | " + " | ".join(f"noise {n:.0%}" for n in noises) + " |",
           "|---|" + "---|" * len(noises)]
    for ratio in ratios:
        cells = []
        for noise in noises:
            errs = []
            for seed in (seeds if noise > 0 else seeds[:1]):
                rec = experiment(FOPDT(1.0, ratio, 1.0), noise, seed, bias=0.3).to_recording()
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore", RelayTuneWarning)
                    res = identify(rec, model="fopdt")
                errs.append(100 * (res.parameters["K"] - 1))
            cells.append(f"{np.mean(errs):+.2f} +- {np.std(errs):.2f}")
        out.append(f"| {ratio:g} | " + " | ".join(cells) + " |")
    return out


def write_section(text: str, path: Path) -> None:
    old = path.read_text(encoding="utf-8") if path.exists() else "# Benchmarks\n"
    section = "## identify\n" + text.strip() + "\n"
    pattern = re.compile(r"^## identify\n.*?(?=^## |\Z)", re.DOTALL | re.MULTILINE)
    new = pattern.sub(section + "\n", old) if pattern.search(old) else old.rstrip() + "\n\n" + section
    atomic_write_text(path, new)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="3 ratios, 1 seed (development)")
    ap.add_argument("--no-write", action="store_true", help="do not update docs/benchmarks.md")
    args = ap.parse_args(argv)
    ratios = (0.1, 1.0, 50.0) if args.quick else (0.1, 0.2, 0.5, 1.0, 2.0, 5.0, 10.0, 20.0, 50.0)
    seeds = (1,) if args.quick else (1, 2, 3)
    noises = (0.0, 0.05) if args.quick else (0.0, 0.02, 0.05)
    t0 = time.perf_counter()
    rows, times, chosen = sweep(ratios, noises, seeds)
    lines = [(f"Command: `PYTHONPATH=src python benchmarks/identify.py{' --quick' if args.quick else ''}` "
             f"({len(ratios)} T1/D values, seeds {list(seeds)}, 487 samples per period, 20 cycles after "
             "5 T1 of settling; K = 1 given to every method; n/a = the method cannot produce a model "
             "from these data)."),
             ("Baseline: the reference's describing-function method 'df' (eqs. 3.5-3.6; SOPDT also its "
             "printed eqs. 3.12-3.13 'df-thesis').")]
    lines += tables(rows, ratios, noises)
    lines += summary(rows, ratios, noises, times, chosen)
    lines += gain_table((0.1, 1.0, 5.0, 50.0) if not args.quick else (1.0,), (0.0, 0.05), seeds)
    lines.append(f"\nTotal benchmark time {time.perf_counter() - t0:.0f} s.")
    text = "\n".join(lines)
    print(text)
    if not args.no_write:
        write_section(text, Path(__file__).resolve().parents[1] / "docs" / "benchmarks.md")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
