"""Benchmark of `measure_limit_cycle`: accuracy under noise and time, against naive peak picking.

Baseline ("naive"): what most autotuners do (Marlin, ESPHome, the Arduino
AutoTune family): cycles between raw level changes of ``u``, amplitude = median
over cycles of (max - min)/2 of the raw ``y``, period = median interval between
raw switches of the same direction.

Truth: the simulator's noise-free output ``y_true`` (median per-cycle
(max - min)/2 over the same cycles) and its exact switching instants, so the
errors are those of the estimators on the oscillation that actually happened;
for the noise-free rows the closed-form amplitude (the sampled ``y_true`` misses
the corner of the FOPDT peak by up to a sample's slope).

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
from relaytune.signals import Recording, measure_limit_cycle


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


def closed_form_amplitude(plant, period: float) -> float:
    """Ideal relay, h = 1: FOPDT a = K (1 - e^{-D/T1}); SOPDT (notes 1.4) from the period."""
    k, t1, d = plant.gain, plant.time_constant, plant.dead_time
    if isinstance(plant, FOPDT):
        return k * (1 - math.exp(-d / t1))
    p = period / 2 / t1
    q = math.exp(-p)
    return k * (2 * math.exp(-p * q / (1 + q)) / (1 + q) - 1)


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
                if noise == 0.0:  # the sampled y_true misses the FOPDT corner: closed form
                    a_true = closed_form_amplitude(plant, p_true)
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
    print(f"\n{rec.n} samples, {int(duration / period)} cycles, best of {repeats} "
          "(CPU time of this process; wall time in brackets, the machine is shared):")
    base_cpu, _ = _timed(lambda: naive(rec.t, rec.y, rec.u), repeats)
    yonly = Recording(t=rec.t, y=rec.y)
    for name, fn in (("measure_limit_cycle(t, y, u)", lambda: measure_limit_cycle(rec)),
                     ("measure_limit_cycle(t, y) (y only)", lambda: measure_limit_cycle(yonly))):
        cpu, wall = _timed(fn, repeats)
        print(f"- {name}: {cpu * 1e3:.1f} ms ({wall * 1e3:.1f} ms); naive peak picking "
              f"{base_cpu * 1e3:.2f} ms; ratio {cpu / base_cpu:.0f}x")


def _timed(fn, repeats: int) -> tuple[float, float]:
    cpu, wall = [], []
    for _ in range(repeats):
        c0, w0 = time.process_time(), time.perf_counter()
        fn()
        cpu.append(time.process_time() - c0)
        wall.append(time.perf_counter() - w0)
    return min(cpu), min(wall)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer seeds, smaller record")
    args = parser.parse_args()
    accuracy(seeds=3 if args.quick else 10)
    timing(n=20_000 if args.quick else 200_000, repeats=3 if args.quick else 5)


if __name__ == "__main__":
    main()
