"""Benchmark: does the recommended ('auto') tuning come close to the best PID on the true plant?

For every plant: the best PID is found by direct Ms-constrained IAE optimisation on the
TRUE plant (Ms <= 1.6, the baseline "best"). Each tuning rule is then applied to a model
identified from the plant, and its load-step IAE and Ms are evaluated on the TRUE plant by
exact closed-loop simulation. Claim checked: the 'auto' PID tuned from the SOPDT model (IPDT for
an integrating plant; the structure relaytune recommends for PID tuning) stays within 1.3x
of the best IAE with Ms <= 1.8 on the true plant, for every plant. Rows from FOPDT models
are shown too; on second-order plants an FOPDT model hides the lag that derivative action
exploits, so those rows are reported, not claimed.
Ziegler-Nichols from the relay estimate Ku = 4h/(pi a) is printed beside it as the
baseline users have today.

Identification: until `relaytune.identification.identify` exists, the models are reference
fits of FOPDT / SOPDT (IPDT for integrating plants) to the true frequency response between
0.01 w180 and w180 ('fit-fopdt', 'fit-sopdt'). When the identification module is present,
its identify() on a simulated relay experiment is added ('ident-fopdt', 'ident-sopdt').

Run:  PYTHONPATH=src python benchmarks/autotune.py [--quick] [--out docs/benchmarks.md]
"""

from __future__ import annotations

import os

# one BLAS thread: the matrix exponentials of the discretisation are tiny, and on a shared
# 2-core machine threaded BLAS makes them 20x slower
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np
from scipy.optimize import least_squares

from relaytune.io import atomic_write_text
from relaytune.plants import FOPDT, IPDT, SOPDT, Plant, parse_plant_spec
from relaytune.relay import Relay, simulate_relay_experiment
from relaytune.tuning import (
    evaluate_closed_loop,
    optimize_pid,
    robustness,
    tune_from_ultimate,
    tune_pid,
    ultimate_from_relay,
)

PLANTS = [
    "fopdt:K=1,T1=0.9,D=0.1",
    "fopdt:K=1,T1=0.7,D=0.3",
    "fopdt:K=1,T1=0.5,D=0.5",
    "fopdt:K=1,T1=0.3,D=0.7",
    "fopdt:K=1,T1=0.1,D=0.9",
    "sopdt:K=1,T1=2,T2=0.5,D=0.3",
    "sopdt:K=2,T1=5,T2=1,D=1",
    "lags:K=1,T=1x4,D=0.2",
    "circuit:R=10k,C=10u",
    "ipdt:K=1,D=1",
]
QUICK = ["fopdt:K=1,T1=0.5,D=0.5", "lags:K=1,T=1x4,D=0.2", "ipdt:K=1,D=1"]
RULES = ["auto", "simc", "simc-improved", "amigo", "imc", "zn", "tl"]
IAE_RATIO_MAX = 1.3
MS_MAX_TRUE = 1.8
MS_BEST = 1.6


def fit_reference(plant: Plant, structure: str) -> Plant:
    """Least-squares fit of a model to G(jw) on [0.01 w180, w180] (relative complex error)."""
    w180 = plant.phase_crossover()
    w = np.geomspace(0.01 * w180, w180, 60)
    g = plant.frequency_response(w)
    if plant.integrating:
        k0 = float(np.abs(g[0]) * w[0])

        def make(p):
            return IPDT(gain=math.exp(p[0]), dead_time=math.exp(p[1]))

        p0 = [math.log(k0), math.log(max(plant.dead_time, 0.1 / w180))]
    else:
        k0 = plant.static_gain
        if structure == "fopdt":
            def make(p):
                return FOPDT(gain=k0, time_constant=math.exp(p[0]), dead_time=math.exp(p[1]))

            p0 = [math.log(1.0 / w180), math.log(0.5 / w180)]
        else:
            def make(p):
                return SOPDT(gain=k0, time_constant=math.exp(p[0]),
                             time_constant2=math.exp(p[1]), dead_time=math.exp(p[2]))

            p0 = [math.log(1.0 / w180), math.log(0.3 / w180), math.log(0.3 / w180)]

    def resid(p):
        e = make(p).frequency_response(w) / g - 1.0
        return np.concatenate([e.real, e.imag])

    best = None
    for shift in (0.0, 1.0, -1.0):
        lo = math.log(1e-4 / w180)
        hi = math.log(1e3 / w180)
        r = least_squares(resid, np.clip(np.asarray(p0) + shift, lo + 1, hi - 1),
                          bounds=(lo, hi))
        if best is None or r.cost < best.cost:
            best = r
    return make(best.x)


def identified_models(plant: Plant) -> dict[str, Plant]:
    """Models per identification method (reference fits; identify() when available)."""
    out: dict[str, Plant] = {}
    structures = ("ipdt",) if plant.integrating else ("fopdt", "sopdt")
    for s in structures:
        out[f"fit-{s}"] = fit_reference(plant, s)
    try:
        from relaytune.identification import identify  # type: ignore[attr-defined]
    except ImportError:
        return out
    exp = simulate_relay_experiment(plant, Relay(amplitude=1.0, bias=0.3))
    for s in structures:
        try:
            out[f"ident-{s}"] = identify(exp.to_recording(), model=s).model
        except Exception as err:  # noqa: BLE001 - a failed method is reported, not fatal
            print(f"  identify({s}) failed on {plant.spec}: {err}", file=sys.stderr)
    return out


def _short(model: Plant) -> str:
    """The model spec with 3 significant digits (the table stays readable)."""
    kind, _, items = model.spec.partition(":")
    parts = []
    for item in items.split(","):
        key, _, val = item.partition("=")
        try:
            parts.append(f"{key}={float(val):.3g}")
        except ValueError:
            parts.append(item)
    return f"{kind}:" + ",".join(parts)


def relay_ultimate(plant: Plant) -> tuple[float, float]:
    """Classic relay estimate Ku = 4h/(pi a), Pu = period, from a simulated experiment."""
    exp = simulate_relay_experiment(plant, Relay(amplitude=1.0))
    sw = exp.switch_times
    last = sw[len(sw) // 2:]
    period = 2.0 * float(np.mean(np.diff(last)))
    keep = exp.t >= last[0]
    a = (float(exp.y[keep].max()) - float(exp.y[keep].min())) / 2.0
    return ultimate_from_relay(a, period, 1.0)


def true_metrics(plant: Plant, pid) -> tuple[float, float]:
    m = robustness(plant, pid)
    iae = evaluate_closed_loop(plant, pid).iae_load if m.stable else math.inf
    return iae, m.ms


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="three plants only")
    ap.add_argument("--plants", default=None, help="';'-separated plant specs to run instead")
    ap.add_argument("--out", default=None, help="write the table into this markdown file's "
                    "'## autotune' section")
    args = ap.parse_args(argv)
    plants = QUICK if args.quick else PLANTS
    if args.plants:
        plants = args.plants.split(";")
    lines: list[str] = []
    failures: list[str] = []
    fopdt_auto: list[float] = []
    t_start = time.perf_counter()

    def emit(text: str = "") -> None:
        print(text)
        lines.append(text)

    emit(f"Best = Ms-constrained IAE optimum on the TRUE plant (PID, Ms <= {MS_BEST}). Cells: "
         "load-step IAE ratio to best / Ms on the true plant.")
    emit(f"Claim: 'auto' within {IAE_RATIO_MAX}x of best with Ms <= {MS_MAX_TRUE} on every "
         "plant, tuned from the SOPDT (IPDT) model; FOPDT-model rows are shown, not claimed. "
         "zn = ZN PID with the model's exact (Ku, Pu); zn-relay = ZN PID from Ku = 4h/(pi a) "
         "of a simulated relay test on the true plant. n/a: rule not defined for the model.")
    emit()
    header = "| plant | model | best IAE | " + " | ".join(RULES) + " | zn-relay |"
    emit(header)
    emit("|" + "---|" * (header.count("|") - 1))
    for spec in plants:
        plant = parse_plant_spec(spec)
        best = optimize_pid(plant, ms_max=MS_BEST, controller="pid")
        best_iae, _ = true_metrics(plant, best.pid())
        ku, pu = relay_ultimate(plant)
        zn = tune_from_ultimate(ku, pu, "zn", "pid")
        zr_iae, zr_ms = true_metrics(plant, zn.pid)
        for method, model in identified_models(plant).items():
            cells = []
            for rule in RULES:
                try:
                    tun = tune_pid(model, rule, controller="pid", evaluate=False)
                except Exception as err:  # noqa: BLE001 - rule not applicable: shown as n/a
                    cells.append("n/a")
                    del err
                    continue
                iae, ms = true_metrics(plant, tun.pid)
                ratio = iae / best_iae
                cells.append(f"{ratio:.2f} / {ms:.2f}")
                if rule == "auto" and method.endswith("fopdt"):
                    fopdt_auto.append(ratio)
                claimed = not method.endswith("fopdt")
                if rule == "auto" and claimed and not (ratio <= IAE_RATIO_MAX
                                                       and ms <= MS_MAX_TRUE):
                    failures.append(f"{spec} [{method}]: auto IAE ratio {ratio:.3f}, Ms {ms:.3f}")
            emit(f"| {spec} | {method} `{_short(model)}` | {best_iae:.4g} | " + " | ".join(cells)
                 + f" | {zr_iae / best_iae:.2f} / {zr_ms:.2f} |")
    emit()
    verdict = "PASS" if not failures else "FAIL"
    auto_fopdt = fopdt_auto
    emit(f"auto from FOPDT models (not claimed): IAE ratio up to {max(auto_fopdt):.2f}"
         if auto_fopdt else "")
    emit(f"claim ('auto' from the SOPDT/IPDT model <= {IAE_RATIO_MAX}x best IAE and Ms <= "
         f"{MS_MAX_TRUE} on the true plant): {verdict}" + ("" if not failures else ": " + "; ".join(failures)))
    emit(f"runtime {time.perf_counter() - t_start:.0f} s")
    if args.out:
        write_section(Path(args.out), "autotune", lines)
    return 0 if not failures else 1


def write_section(path: Path, name: str, lines: list[str]) -> None:
    """Replace (or append) the ``## name`` section of a markdown file, atomically."""
    body = "\n".join([f"## {name}", "", ("Command: `PYTHONPATH=src python benchmarks/autotune.py "
                      "--out docs/benchmarks.md`"), "", *lines, ""])
    text = path.read_text() if path.exists() else "# Benchmarks\n\n"
    head, sep, rest = text.partition(f"## {name}\n")
    if sep:
        nxt = rest.find("\n## ")
        tail = rest[nxt + 1:] if nxt >= 0 else ""
        text = head + body + ("\n" + tail if tail else "")
    else:
        text = text.rstrip("\n") + "\n\n" + body
    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_text(path, text)


if __name__ == "__main__":
    sys.exit(main())
