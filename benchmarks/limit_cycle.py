"""Benchmark of `measure_limit_cycle`: accuracy under noise and time, against naive peak picking.

Baseline ("naive"): what most autotuners do (Marlin, ESPHome, the Arduino
AutoTune family): cycles between raw level changes of ``u``, amplitude = median
over cycles of (max - min)/2 of the raw ``y``, period = median interval between
raw switches of the same direction.

Truth: the simulator's noise-free output ``y_true`` (median per-cycle
(max - min)/2 over the same cycles) and its exact switching instants, so the
errors are those of the estimators on the oscillation that actually happened.

Run:  PYTHONPATH=src python benchmarks/limit_cycle.py [--quick]
"""

from __future__ import annotations

import argparse
import math
import time
import warnings

import numpy as np

from relaytune.plants import FOPDT, SOPDT
from relaytune.relay import Relay, simulate_relay_experiment
from relaytune.signals import measure_limit_cycle


def naive(t, y, u):
    """Peak picking between raw relay switches (the baseline)."""
    k = np.flatnonzero(np.diff(u) > 0) + 1  # u goes high
    if k.size < 3:
        return math.nan, math.nan
    amp = np.maximum.reduceat(y, k)[:-1] - np.minimum.reduceat(y, k)[:-1]
    return float(np.median(np.diff(t[k]))), float(np.median(amp) / 2)


def truth(exp, starts):
    m = (exp.t >= starts[0]) & (exp.t < starts[-1])
    cyc = np.searchsorted(starts, exp.t[m], side="right") - 1
    yt = exp.y_true[m]
    amp = np.median([np.ptp(yt[cyc == i]) / 2 for i in range(starts.size - 1)])
    sw = exp.switch_times
    first = sw[np.argmin(np.abs(sw - starts[0]))]
    last = sw[np.argmin(np.abs(sw - starts[-1]))]
    return (last - first) / (starts.size - 1), float(amp)


def accuracy(seeds: int) -> None:
    plants = [FOPDT(1.0, 0.1, 1.0), FOPDT(1.0, 1.0, 1.0), FOPDT(1.0, 10.0, 1.0),
              SOPDT(1.0, 1.0, 1.0)]
    print("| plant | noise | relay | amp err ours mean / max | amp err naive mean / max "
          "| period err ours max | period err naive max |")
    print("|---|---|---|---|---|---|---|")
    for plant in plants:
        period = 2 * math.pi / plant.phase_crossover()
        dt = period / 1000
        clean = simulate_relay_experiment(plant, Relay(1.0), duration=8 * period, dt=dt)
        a_clean = np.ptp(clean.y[clean.t > 4 * period]) / 2
        for noise, relay_kind in ((0.0, "ideal"), (0.02, "hyst 3σ"), (0.05, "hyst 3σ"),
                                  (0.05, "ideal")):
            sigma = noise * a_clean
            relay = Relay(1.0, hysteresis=3 * sigma if relay_kind != "ideal" else 0.0)
            e_a, e_an, e_p, e_pn = [], [], [], []
            for seed in range(seeds):
                exp = simulate_relay_experiment(plant, relay, duration=30 * period, dt=dt,
                                                noise_std=sigma, rng=seed)
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")
                    lc = measure_limit_cycle(exp.to_recording())
                p_true, a_true = truth(exp, lc.cycle_starts)
                m = exp.t >= lc.cycle_starts[0]
                p_n, a_n = naive(exp.t[m], exp.y[m], exp.u[m])
                e_a.append(100 * (lc.amplitude / a_true - 1))
                e_an.append(100 * (a_n / a_true - 1))
                e_p.append(100 * abs(lc.period / p_true - 1))
                e_pn.append(100 * abs(p_n / p_true - 1))
            print(f"| {plant.spec} | {noise:.0%} | {relay_kind} | {np.mean(e_a):+.3f} / "
                  f"{np.max(np.abs(e_a)):.3f} % | {np.mean(e_an):+.2f} / {np.max(np.abs(e_an)):.2f} % "
                  f"| {np.max(e_p):.4f} % | {np.max(e_pn):.2f} % |")


def timing(n: int, repeats: int) -> None:
    plant = FOPDT(1.0, 1.0, 1.0)
    period = 2 * math.pi / plant.phase_crossover()
    duration = 30 * period
    exp = simulate_relay_experiment(plant, Relay(1.0, hysteresis=0.1), dt=duration / (n - 1),
                                    duration=duration, noise_std=0.03, rng=1)
    rec = exp.to_recording()
    measure_limit_cycle(rec)  # warm-up
    best = min(_timed(lambda: measure_limit_cycle(rec)) for _ in range(repeats))
    base = min(_timed(lambda: naive(rec.t, rec.y, rec.u)) for _ in range(repeats))
    print(f"\n{rec.n} samples, {int(duration / period)} cycles: measure_limit_cycle "
          f"{best * 1e3:.1f} ms, naive peak picking {base * 1e3:.1f} ms, ratio {best / base:.1f}x")


def _timed(fn) -> float:
    t0 = time.perf_counter()
    fn()
    return time.perf_counter() - t0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer seeds, smaller record")
    args = parser.parse_args()
    accuracy(seeds=3 if args.quick else 10)
    timing(n=20_000 if args.quick else 200_000, repeats=3 if args.quick else 5)


if __name__ == "__main__":
    main()
