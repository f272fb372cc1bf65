"""Benchmark: does `relaytune tune RUN.CSV` come close to the best PID, and does the tuning fit
the loop as it runs?

Part 1, the heater (issue 15). ``fopdt:K=2.5,T1=120,D=15``: 2.5 degC per % of power, a 120 s lag,
15 s of dead time; the firmware reads it every second (0.2 degC noise), drives a 0-100 %
actuator and holds the operating point at 40 % power. Each tuning is evaluated under those
conditions: the discrete PID at 1 s on the exact plant, clipped to 0-100 % with the PID's
anti-windup, for a 50 degC set-point step (a 20 % change of power at steady state) and a 10 %
load step; Ms of the sampled loop; the standard deviation of u caused by the noise (exact for
white noise through the sampled closed loop). Baseline in the same run: the design that
ignores the loop (`tune_pid` with no loop conditions, today's release), shown also as it
predicts itself (continuous, unit steps).

Part 2, the Åström–Hägglund batch (issue 13; `relaytune.tuning.BENCHMARK_BATCH`). For every
plant: the best PID is found by Ms-constrained IAE optimisation on the TRUE plant (Ms <= 1.6,
"best"); a relay experiment of the plant is simulated (a biased relay, +1.3/-0.7, for a
self-regulating plant, which shows the static gain; a symmetric one for an integrating plant;
the relay reversed for a reverse-acting plant) and written as RUN.CSV with its sidecar; the
real command `relaytune tune RUN.CSV --json` is run on it, and its PID is evaluated on the TRUE
plant: load-step IAE as a ratio to the best, and Ms. Claim (issue 13): ratio <= 1.3 and Ms <=
1.8, or a warning that says why not. Beside it, in the same run: 'auto' on the exact model (the
tuning without identification error), and ZN from the classic relay estimate Ku = 4h/(pi a) of
the same experiment (what firmware autotuners do).

Run:  PYTHONPATH=src python benchmarks/autotune.py [--quick] [--out docs/benchmarks.md]
"""

from __future__ import annotations

import os

# one BLAS thread: the matrix exponentials of the discretisation are tiny, and on a shared
# 2-core machine threaded BLAS makes them 20x slower
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse
import json
import math
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np

from relaytune.io import atomic_write_text, write_experiment
from relaytune.plants import FOPDT, Plant, parse_plant_spec
from relaytune.relay import PID, Relay, simulate_relay_experiment
from relaytune.signals import Recording
from relaytune.tuning import (
    BENCHMARK_BATCH,
    LoopConditions,
    evaluate_closed_loop,
    optimize_pid,
    robustness,
    tune_from_ultimate,
    tune_pid,
    u_noise_std,
    ultimate_from_relay,
)
from relaytune.tuning.benchmark_batch import REVERSE_ACTING
from relaytune.tuning.design import mirrored

IAE_RATIO_MAX = 1.3
MS_MAX_TRUE = 1.8
MS_BEST = 1.6
QUICK = ["P2 T=10", "P8 a=2", "IPDT", "reverse FOPDT"]

HEATER = FOPDT(gain=2.5, time_constant=120.0, dead_time=15.0)
HEATER_LOOP = {"sample_time": 1.0, "output_limits": (0.0, 100.0), "operating_input": 40.0,
               "noise_std": 0.2}


def _f(x: float, fmt: str = ".3g") -> str:
    if x is None or math.isnan(x):
        return "n/a"
    return "unstable" if math.isinf(x) else format(x, fmt)


# ---- part 1: the heater ---------------------------------------------------------------
def heater_rows() -> list[str]:
    cond = LoopConditions(**HEATER_LOOP)
    sp, ld = cond.steps(HEATER)
    h, lim, u0, sigma = 1.0, (0.0, 100.0), 40.0, 0.2
    designs = [("before: no loop conditions (today)", tune_pid(HEATER))]
    for goal in ("load", "setpoint", "no-overshoot"):
        designs.append((f"after: --goal {goal}", tune_pid(HEATER, goal=goal, **HEATER_LOOP)))
    naive = designs[0][1].metrics
    rows = [
        ("| tuning | kp | ki (1/s) | kd (s) | tf (s) | b | Ms sampled | overshoot | load IAE / unit "
        "| set-point IAE / degC | u noise std (% of range) | saturates | warnings |"),
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    load_iae: dict[str, float] = {}
    for name, t in designs:
        m = evaluate_closed_loop(HEATER, t.pid, setpoint_step=sp, load_step=ld, sample_time=h,
                                 output_limits=lim, operating_input=u0)
        load_iae[name] = m.iae_load
        ms = robustness(HEATER, t.pid, sample_time=h).ms
        un = u_noise_std(HEATER, t.pid, sample_time=h, noise_std=sigma)
        rows.append(
            f"| {name} | {t.kp:.3g} | {t.ki:.3g} | {t.kd:.3g} | {t.tf:.3g} | "
            f"{t.setpoint_weight:.2g} | {ms:.3f} | {100 * m.overshoot:.1f} % | "
            f"{m.iae_load / abs(ld):.3g} | {m.iae_setpoint / abs(sp):.3g} | {un:.2f} | "
            f"{'yes' if m.saturated else 'no'} | {len(t.warnings)} |")
    rows.append("")
    names = [n for n, _ in designs]
    before = designs[0][1]
    ms_before = robustness(HEATER, before.pid, sample_time=h).ms
    rows.append(f"The 'before' design as it predicts itself (continuous PID, unit steps, no limits): "
                f"overshoot {100 * naive.overshoot:.1f} %, Ms {before.ms:.3f}. Run as the firmware "
                f"runs it, its derivative filter tf = {before.tf:.2f} s is faster than the 1 s "
                f"sampling (it filters nothing) and the sampled loop has Ms {ms_before:.3f}. The "
                "goal decides the trade: 'load' keeps the best disturbance rejection, 'setpoint' "
                "the fastest set-point change within 10 % overshoot, 'no-overshoot' finds the "
                "setpoint weight (and the detuning) that keeps the 50 degC step within 2 %, for "
                f"{100 * (load_iae[names[3]] / load_iae[names[1]] - 1):.0f} % more load IAE than "
                "'load'.")
    return rows


# ---- part 2: the batch through the real command ---------------------------------------
def relay_recording(plant: Plant, reverse: bool) -> tuple[Recording, float, float]:
    """A simulated relay test of `plant` as a user records it, and the classic (Ku, Pu)."""
    # a reverse-acting plant G is tested with a reversed relay: the same loop as the direct
    # relay on -G, with the actuator seeing the relay's output negated
    direct = mirrored(plant) if reverse else plant
    relay = Relay(amplitude=1.0) if plant.integrating else Relay(amplitude=1.0, bias=0.3)
    pu = 2.0 * math.pi / direct.phase_crossover()
    exp = simulate_relay_experiment(direct, relay, dt=pu / 500.0)
    rec = exp.to_recording()
    if reverse:
        rec = Recording(t=rec.t, y=rec.y, u=-np.asarray(rec.u), r=rec.r, y_true=rec.y_true,
                        metadata={"source": "relaytune benchmark: reversed relay"})
    # classic estimate from the settled half of the record
    sw = exp.switch_times
    last = sw[len(sw) // 2:]
    period = 2.0 * float(np.mean(np.diff(last)))
    keep = exp.t >= last[0]
    a = (float(exp.y[keep].max()) - float(exp.y[keep].min())) / 2.0
    ku, pu_r = ultimate_from_relay(oscillation_amplitude=a, period=period, relay_amplitude=1.0)
    return rec, ku, pu_r


def run_cli(path: Path) -> tuple[int, dict | None, str]:
    cmd = [sys.executable, "-m", "relaytune.cli.main", "tune", str(path), "--json"]
    res = subprocess.run(cmd, capture_output=True, text=True, check=False)
    data = None
    if res.returncode == 0:
        try:
            data = json.loads(res.stdout)
        except json.JSONDecodeError:
            data = None
    return res.returncode, data, res.stderr.strip().splitlines()[-1] if res.stderr.strip() else ""


def on_true(plant: Plant, pid: PID, best_iae: float) -> tuple[float, float]:
    m = robustness(plant, pid)
    if not m.stable:
        return math.inf, m.ms
    return evaluate_closed_loop(plant, pid).iae_load / best_iae, m.ms


def batch_rows(names: list[str], workdir: Path, jobs: int) -> tuple[list[str], list[str], dict]:
    prepared = []
    for name in names:
        plant = parse_plant_spec(BENCHMARK_BATCH[name])
        rec, ku, pu = relay_recording(plant, name in REVERSE_ACTING)
        path, _ = write_experiment(rec, workdir / f"{name.replace(' ', '_').replace('=', '')}.csv")
        prepared.append((name, plant, path, ku, pu))
    with ThreadPoolExecutor(max_workers=jobs) as pool:
        cli = list(pool.map(lambda p: run_cli(p[2]), prepared))
    rows = [
        ("| plant | spec | best IAE | `tune RUN.CSV`: model | IAE ratio | Ms true | verdict "
        "| auto on exact model: ratio / Ms | ZN from 4h/(pi a): ratio / Ms |"),
        "|---|---|---|---|---|---|---|---|---|",
    ]
    print("\n".join(rows), flush=True)
    failures: list[str] = []
    stats = {"ok": 0, "warned": 0, "refused": 0, "failed": 0, "ratios": [], "ms": []}
    for (name, plant, _, ku, pu), (code, data, err) in zip(prepared, cli, strict=True):
        best = optimize_pid(plant, ms_max=MS_BEST)
        best_iae = evaluate_closed_loop(plant, best.pid()).iae_load
        auto = tune_pid(plant, evaluate=False)
        a_ratio, a_ms = on_true(plant, auto.pid, best_iae)
        zn = tune_from_ultimate(ku, pu, "zn", "pid")
        sign = -1.0 if name in REVERSE_ACTING else 1.0
        z_ratio, z_ms = on_true(plant, PID(kp=sign * zn.kp, ki=sign * zn.ki, kd=sign * zn.kd,
                                           tf=zn.tf), best_iae)
        if code == 0 and data is not None:
            pid = PID(kp=data["kp"], ki=data["ki"], kd=data["kd"], tf=data["tf"])
            ratio, ms = on_true(plant, pid, best_iae)
            warnings = data.get("warnings") or []
            good = ratio <= IAE_RATIO_MAX and ms <= MS_MAX_TRUE
            verdict = "ok" if good else ("warned" if warnings else "FAIL")
            model = f"`{_short(data.get('model') or '')}`"
            if good:
                stats["ratios"].append(ratio)
                stats["ms"].append(ms)
            ratio_s, ms_s = _f(ratio, ".2f"), _f(ms, ".2f")
        else:
            verdict = "refused, says why" if (code == 2 and err) else "FAIL"
            model = "error: " + err.replace("relaytune tune: error: ", "").replace("|", "/")[:160]
            ratio_s = ms_s = "-"
        key = {"ok": "ok", "warned": "warned", "FAIL": "failed"}.get(verdict, "refused")
        stats[key] += 1
        if verdict != "ok":
            failures.append(name)
        rows.append(f"| {name} | `{plant.spec}` | {best_iae:.4g} | {model} | {ratio_s} | {ms_s} "
                    f"| {verdict} | {_f(a_ratio, '.2f')} / {_f(a_ms, '.2f')} "
                    f"| {_f(z_ratio, '.2f')} / {_f(z_ms, '.2f')} |")
        print(rows[-1], flush=True)
    return rows, failures, stats


def _short(spec: str) -> str:
    """The model spec with 3 significant digits (the table stays readable)."""
    kind, _, items = spec.partition(":")
    parts = []
    for item in items.split(","):
        key, _, val = item.partition("=")
        try:
            parts.append(f"{key}={float(val):.3g}")
        except ValueError:
            parts.append(item)
    return f"{kind}:" + ",".join(parts)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help=f"the batch members {QUICK} only")
    ap.add_argument("--plants", default=None,
                    help="';'-separated names of BENCHMARK_BATCH members to run instead")
    ap.add_argument("--jobs", type=int, default=2, help="CLI runs in parallel (default 2)")
    ap.add_argument("--out", default=None, help="write the tables into this markdown file's "
                    "'## autotune' section")
    args = ap.parse_args(argv)
    names = QUICK if args.quick else list(BENCHMARK_BATCH)
    if args.plants:
        names = args.plants.split(";")
    t0 = time.perf_counter()
    lines: list[str] = []

    def emit(text: str = "") -> None:
        print(text, flush=True)
        lines.append(text)

    emit("### The heater, tuned for the loop as it runs")
    emit()
    emit("Plant `fopdt:K=2.5,T1=120,D=15` (degC per % of power, s), read every 1 s with 0.2 degC "
         "of noise, 0-100 % actuator, operating point at 40 % power. Every row is evaluated "
         "under those conditions: the discrete PID at 1 s on the exact plant with the actuator "
         "limits and anti-windup, a 50 degC set-point step and a 10 % load step. 'before' is "
         "`tune_pid` without loop conditions (today's release); 'after' is `relaytune tune "
         "--sample-time 1 --output-limits 0,100 --noise-std 0.2` (operating input 40) per goal.")
    emit()
    for row in heater_rows():
        emit(row)
    emit()
    emit("### The Åström–Hägglund batch through `relaytune tune RUN.CSV`")
    emit()
    emit(f"Best = Ms-constrained IAE optimum on the TRUE plant (PID, Ms <= {MS_BEST}). The "
         "command's PID is evaluated on the true plant: load-step IAE ratio to best, Ms. "
         f"Verdict 'ok': ratio <= {IAE_RATIO_MAX} and Ms <= {MS_MAX_TRUE}; 'warned': outside "
         "that with a warning in the output; 'refused, says why': exit 2 with a one-line "
         "reason; FAIL otherwise (a silent miss). Relay tests are noise-free, sampled at Pu/500. "
         "The command identifies the model itself (FOPDT and SOPDT, IPDT when the process integrates, the "
         "underdamped SOPDT and the SOPDT with a zero when those miss the cycles; the simplest that reproduces the "
         "cycles best, its PID checked on every model that fits as well); "
         "'auto on exact model' is the same tuning without identification error, and the IAE "
         "ratio 'unstable' means the PID does not stabilise the true plant.")
    emit()
    with tempfile.TemporaryDirectory() as tmp:
        rows, failures, stats = batch_rows(names, Path(tmp), max(1, args.jobs))
    lines.extend(rows)
    emit()
    n = len(names)
    span = ""
    if stats["ratios"]:
        span = (f" (IAE ratio {min(stats['ratios']):.2f} .. {max(stats['ratios']):.2f}, Ms "
                f"{min(stats['ms']):.2f} .. {max(stats['ms']):.2f})")
    emit(f"`tune RUN.CSV` ok on {stats['ok']} of {n} plants{span}; warned {stats['warned']}; "
         f"refused with a reason {stats['refused']}; silent failures {stats['failed']}.")
    emit(f"Not ok: {', '.join(failures) if failures else 'none'}.")
    emit(f"runtime {time.perf_counter() - t0:.0f} s")
    if args.out:
        write_section(Path(args.out), "autotune", lines)
    # the claim of issue 13: no silent failure (refusals and warnings say why)
    return 0 if stats["failed"] == 0 else 1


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
