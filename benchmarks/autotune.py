"""Benchmark: does the recommended ('auto') tuning come close to the best PID on the true plant?

For every plant: the best PID is found by direct Ms-constrained IAE optimisation on the
TRUE plant (Ms <= 1.6, the baseline "best"). Each tuning rule is then applied to a model
identified from the plant, and its load-step IAE and Ms are evaluated on the TRUE plant by
exact closed-loop simulation. Claim checked: the 'auto' PID tuned from the best-fitting model (of
FOPDT and SOPDT, the structure with the smaller residual, per identification family; IPDT
for an integrating plant) stays within 1.3x of the best IAE with Ms <= 1.8 on the true
plant, for every plant. The worse-fitting structure is shown too: an FOPDT model of a
second-order plant hides the lag that derivative action exploits, and a double-pole SOPDT
model of a first-order plant invents a roll-off the plant does not have.
Ziegler-Nichols from the relay estimate Ku = 4h/(pi a) is printed beside it as the
baseline users have today.

Identification: until `relaytune.identification.identify` exists, the models are reference
fits of FOPDT / SOPDT (IPDT for integrating plants) to the true frequency response between
0.01 w180 and w180 ('fit-fopdt', 'fit-sopdt'). When the identification module is present,
its identify() on a simulated relay experiment is added ('ident-fopdt', 'ident-sopdt', default
method) and, for comparison, its describing-function method ('df-fopdt', 'df-sopdt').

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


def fit_reference(plant: Plant, structure: str) -> tuple[Plant, float]:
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
    # relative RMS misfit of G(jw), comparable between structures
    return make(best.x), float(np.sqrt(2.0 * best.cost / w.size))


def identified_models(plant: Plant) -> dict[str, tuple[Plant, float]]:
    """(model, relative residual) per identification method.

    Reference fits always; ``identify()`` on a simulated relay experiment when the
    identification module is installed.
    """
    out: dict[str, tuple[Plant, float]] = {}
    structures = ("ipdt",) if plant.integrating else ("fopdt", "sopdt")
    for s in structures:
        out[f"fit-{s}"] = fit_reference(plant, s)
    try:
        from relaytune.identification import identify  # type: ignore[attr-defined]
    except ImportError:
        return out
    # a biased relay gives the static gain of a self-regulating plant (it would make an
    # integrating plant drift, so that one gets a symmetric relay: K and D both show in the cycle)
    relay = Relay(amplitude=1.0) if plant.integrating else Relay(amplitude=1.0, bias=0.3)
    rec = simulate_relay_experiment(plant, relay).to_recording()
    for s in structures:
        try:
            ident = identify(rec, model=s)
        except Exception as err:  # noqa: BLE001 - a failed method is reported, not fatal
            print(f"  identify({s}) failed on {plant.spec}: {err}", file=sys.stderr)
            continue
        out[f"ident-{s}"] = (ident.model, float(ident.residual))
        try:
            # the reference document's describing-function formulas, for comparison
            ident = identify(rec, model=s, method="df")
        except Exception as err:  # noqa: BLE001
            print(f"  identify({s}, df) failed on {plant.spec}: {err}", file=sys.stderr)
            continue
        out[f"df-{s}"] = (ident.model, float(ident.residual))
    return out


def claimed_methods(models: dict[str, tuple[Plant, float]]) -> set[str]:
    """Per family (fit, ident), the structure with the smallest residual: what a user keeps.

    The describing-function rows ('df-*') are the reference document's baseline and are
    reported, not claimed.
    """
    best: dict[str, tuple[float, str]] = {}
    for method, (_, res) in models.items():
        fam = method.split("-")[0]
        if fam == "df":
            continue
        if fam not in best or res < best[fam][0]:
            best[fam] = (res, method)
    return {m for _, m in best.values()}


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
    other_auto: list[float] = []
    claimed_auto: list[tuple[float, float]] = []
    zn_relay_ms: list[tuple[str, float]] = []
    t_start = time.perf_counter()

    def emit(text: str = "") -> None:
        print(text)
        lines.append(text)

    emit(f"Best = Ms-constrained IAE optimum on the TRUE plant (PID, Ms <= {MS_BEST}). Cells: "
         "load-step IAE ratio to best / Ms on the true plant.")
    emit(f"Claim: 'auto' within {IAE_RATIO_MAX}x of best with Ms <= {MS_MAX_TRUE} on every "
         "plant, tuned from the best-fitting model of each identification family (the "
         "structure with the smaller residual, marked claimed); the other rows are shown. "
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
        zn_relay_ms.append((spec, zr_ms))
        models = identified_models(plant)
        keep = claimed_methods(models)
        for method, (model, residual) in models.items():
            claimed = method in keep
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
                if rule == "auto" and not claimed:
                    other_auto.append(ratio)
                if rule == "auto" and claimed:
                    claimed_auto.append((ratio, ms))
                if rule == "auto" and claimed and not (ratio <= IAE_RATIO_MAX
                                                       and ms <= MS_MAX_TRUE):
                    failures.append(f"{spec} [{method}]: auto IAE ratio {ratio:.3f}, Ms {ms:.3f}")
            mark = " **(claimed)**" if claimed else ""
            emit(f"| {spec} | {method}{mark} `{_short(model)}` res {residual:.2g} | {best_iae:.4g} | " + " | ".join(cells)
                 + f" | {zr_iae / best_iae:.2f} / {zr_ms:.2f} |")
    emit()
    verdict = "PASS" if not failures else "FAIL"
    if claimed_auto:
        emit(f"'auto' from the best-fitting model: IAE ratio {min(r for r, _ in claimed_auto):.2f}"
             f" .. {max(r for r, _ in claimed_auto):.2f}, Ms on the true plant "
             f"{min(m for _, m in claimed_auto):.2f} .. {max(m for _, m in claimed_auto):.2f}")
    finite = [m for _, m in zn_relay_ms if math.isfinite(m) and m < 50]
    worst = max(zn_relay_ms, key=lambda x: x[1])
    emit(f"baseline zn-relay (ZN PID from 4h/(pi a)): Ms on the true plant {min(finite):.2f} .. "
         f"{max(finite):.2f} where stable; worst {worst[1]:.3g} on {worst[0]}")
    if other_auto:
        emit(f"'auto' from the unclaimed rows (worse-fitting structure, df models): IAE ratio "
             f"{min(other_auto):.2f} .. {max(other_auto):.2f}")
    emit(f"claim ('auto' from the best-fitting model <= {IAE_RATIO_MAX}x best IAE and Ms <= "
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
