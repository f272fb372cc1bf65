"""Speed of the relay-experiment engine against python-control and a plain scipy loop; compile
time of a first run; time and memory of long records.

Same loop everywhere: FOPDT K e^{-Ds}/(T1 s+1) (K=1, T1=2, D=1) under an ideal relay
of height 1, dt = 1 ms. python-control has no dead time in `input_output_response`,
so its loop uses a 5th-order Padé delay (and is then not even exact); the scipy loop
is the textbook per-step simulation (ZOH matrices from `cont2discrete`, a deque as
the delay line, relay decided at samples). relaytune runs the exact analog relay.

``--compile`` measures, in fresh processes with an empty NUMBA_CACHE_DIR, the first
``relaytune simulate`` after an install (compilation included), the same command warm, and
``relaytune warmup`` (every kernel), against ``python -c "import numpy"`` in the same run.
``--records`` measures ``relaytune simulate`` of 1 M and 10 M samples (time and peak
memory of the process) against the in-memory path it replaced
(``simulate_relay_experiment`` + ``write_experiment``) in the same run.

Usage: python benchmarks/simulate.py [--quick] [--compile] [--records] [--engine]
(no section flag: all three)
"""

from __future__ import annotations

import argparse
import collections
import contextlib
import io
import math
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import control
import numpy as np
from scipy.signal import cont2discrete

from relaytune.plants import FOPDT, ReferenceCircuit
from relaytune.relay import (
    Relay,
    simulate_limit_cycles,
    simulate_relay_batch,
    simulate_relay_experiment,
)

K, T1, D, DT = 1.0, 2.0, 1.0, 1e-3


def scipy_loop(n_steps: int) -> np.ndarray:
    ad, bd, cd, _, _ = cont2discrete((np.array([[-1 / T1]]), np.array([[K / T1]]),
                                      np.array([[1.0]]), np.array([[0.0]])), DT, method="zoh")
    a, b, c = float(ad[0, 0]), float(bd[0, 0]), float(cd[0, 0])
    delay = collections.deque([0.0] * int(round(D / DT)))
    x, y = 0.0, np.empty(n_steps)
    u = 1.0
    for k in range(n_steps):
        y[k] = c * x
        u = -1.0 if y[k] > 0.0 else (1.0 if y[k] < 0.0 else u)
        delay.append(u)
        x = a * x + b * delay.popleft()
    return y


def control_loop(n_steps: int) -> np.ndarray:
    num, den = control.pade(D, 5)
    plant = control.tf([K], [T1, 1.0]) * control.tf(num, den)
    ss = control.tf2ss(plant)
    A, B, C = np.asarray(ss.A), np.asarray(ss.B).ravel(), np.asarray(ss.C).ravel()

    def rhs(t, x, u, params):
        y = C @ x
        return A @ x + B * (-1.0 if y > 0 else 1.0)

    sys = control.nlsys(rhs, lambda t, x, u, params: C @ x, states=A.shape[0], inputs=0,
                        outputs=1)
    t = np.arange(n_steps) * DT
    res = control.input_output_response(sys, t, 0, np.zeros(A.shape[0]))
    return np.asarray(res.outputs)


def stolen_cpu_seconds() -> float:
    """CPU time the hypervisor gave to other guests so far (Linux /proc/stat; 0 elsewhere)."""
    try:
        with open("/proc/stat") as fh:
            fields = fh.readline().split()
        return int(fields[8]) / os.sysconf("SC_CLK_TCK")
    except (OSError, IndexError, ValueError):
        return 0.0


class Steal:
    """Share of the machine's CPUs stolen by the hypervisor during a `with` block, and the
    CPU seconds this process used meanwhile (steal does not inflate those)."""

    def __enter__(self):
        self.s0, self.t0, self.c0 = stolen_cpu_seconds(), time.perf_counter(), time.process_time()
        return self

    def __exit__(self, *exc):
        wall = time.perf_counter() - self.t0
        self.share = (stolen_cpu_seconds() - self.s0) / (wall * (os.cpu_count() or 1))
        self.cpu = time.process_time() - self.c0  # this process's CPU seconds, all threads


def timed(fn, *args, repeat=1):
    best = math.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn(*args)
        best = min(best, time.perf_counter() - t0)
    return best


def run_measured(cmd: list[str], *, env: dict[str, str] | None = None,
                 cwd: str | None = None) -> tuple[float, float, float]:
    """Run `cmd`; return its wall seconds, CPU seconds (user + system) and peak RSS in MB."""
    t0 = time.perf_counter()
    proc = subprocess.Popen(cmd, env=env, cwd=cwd, stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, text=True)
    _, status, usage = os.wait4(proc.pid, 0)
    wall = time.perf_counter() - t0
    err = proc.stderr.read() if proc.stderr else ""
    if os.waitstatus_to_exitcode(status) != 0:
        raise RuntimeError(f"{' '.join(cmd)} failed: {err}")
    return wall, usage.ru_utime + usage.ru_stime, usage.ru_maxrss / 1024.0


RELAYTUNE = [sys.executable, "-m", "relaytune.cli.main"]
FIRST_SIMULATE = ["simulate", "--plant", "fopdt:K=1,T1=10,D=1", "--out", "run.csv"]


def compile_section() -> None:
    """Cold and warm first runs, in fresh processes with an empty numba cache."""
    print("\ncompile (fresh processes; an empty NUMBA_CACHE_DIR for the cold runs):")
    base = run_measured([sys.executable, "-c", "import numpy"])
    print(f"  baseline python -c 'import numpy'       {base[0]:6.2f} s wall {base[1]:6.2f} CPU s")
    for _ in range(2):
        with tempfile.TemporaryDirectory() as cache, tempfile.TemporaryDirectory() as work:
            env = dict(os.environ, NUMBA_CACHE_DIR=cache)
            cold = run_measured([*RELAYTUNE, *FIRST_SIMULATE], env=env, cwd=work)
            warm = run_measured([*RELAYTUNE, *FIRST_SIMULATE], env=env, cwd=work)
            print(f"  first simulate after install (cold)    {cold[0]:6.2f} s wall {cold[1]:6.2f} CPU s"
                  f"   (target <= 20 s; {cold[0] / base[0]:.0f}x the baseline)")
            print(f"  the same command again (warm)          {warm[0]:6.2f} s wall {warm[1]:6.2f} CPU s")
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache)
        allk = run_measured([*RELAYTUNE, "warmup"], env=env)
        again = run_measured([*RELAYTUNE, "warmup"], env=env)
    print(f"  relaytune warmup, every kernel (cold)  {allk[0]:6.2f} s wall {allk[1]:6.2f} CPU s")
    print(f"  relaytune warmup again (all cached)    {again[0]:6.2f} s wall {again[1]:6.2f} CPU s")


def records_section(quick: bool) -> None:
    """simulate of 1 M and 10 M samples: streamed CLI against the in-memory path it replaced."""
    print("\nlong records (fopdt:K=1,T1=10,D=1, ideal relay; time and peak memory of the process):")
    sizes = [(1_000_000, 1e-3)] + ([] if quick else [(10_000_000, 1e-4)])
    for n, dt in sizes:
        duration = f"{(n - 1) * dt:.10g}"
        with tempfile.TemporaryDirectory() as work:
            streamed = run_measured([*RELAYTUNE, "simulate", "--plant", "fopdt:K=1,T1=10,D=1",
                                     "--dt", str(dt), "--duration", duration, "--out",
                                     str(Path(work) / "run.csv")])
            size = (Path(work) / "run.csv").stat().st_size / 1e6
            code = ("from relaytune.plants import parse_plant_spec\n"
                    "from relaytune.relay import Relay, simulate_relay_experiment\n"
                    "from relaytune.io import write_experiment\n"
                    f"e = simulate_relay_experiment(parse_plant_spec('fopdt:K=1,T1=10,D=1'), Relay(),"
                    f" dt={dt}, duration={duration})\n"
                    f"write_experiment(e.to_recording(), {str(Path(work) / 'old.csv')!r})\n")
            old = run_measured([sys.executable, "-c", code])
        print(f"  {n / 1e6:4.0f} M samples, relaytune simulate (streamed)   {streamed[0]:7.2f} s"
              f" {streamed[2]:7.0f} MB peak   ({size:.0f} MB of CSV)")
        print(f"  {n / 1e6:4.0f} M samples, in memory + write_experiment  {old[0]:7.2f} s"
              f" {old[2]:7.0f} MB peak   (ratio {old[0] / streamed[0]:.1f}x time,"
              f" {old[2] / streamed[2]:.1f}x memory)")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="small sizes (a smoke run)")
    ap.add_argument("--compile", action="store_true", help="cold and warm first runs only")
    ap.add_argument("--records", action="store_true", help="1 M / 10 M-sample simulate only")
    ap.add_argument("--engine", action="store_true", help="the engine's batch speed only")
    ap.add_argument("--write", action="store_true", help="replace ## simulate in docs/benchmarks.md")
    args = ap.parse_args()
    every = not (args.compile or args.records or args.engine)
    out = _Tee()
    with contextlib.redirect_stdout(out):
        if args.compile or every:
            compile_section()
        if args.records or every:
            records_section(args.quick)
        if args.engine or every:
            engine_section(args.quick)
    if args.write:
        sys.path.insert(0, str(Path(__file__).resolve().parent))
        from _doc import write_section

        flags = " ".join(f"--{f}" for f in ("quick", "compile", "records", "engine") if getattr(args, f))
        write_section("simulate", SECTION.format(command=f"benchmarks/simulate.py {flags}".strip(),
                                                 output=out.text().strip()))


#: the section's text around the printed results
SECTION = """`OPENBLAS_NUM_THREADS=1 PYTHONPATH=src python {command} --write`, one run on this 2-core
machine. Baselines in the same run: python-control's `input_output_response` on the same relay loop
(its delay a 5th-order Padé: it has no dead time) and a plain per-step scipy loop (`cont2discrete`
ZOH, a deque as the delay line); `python -c "import numpy"` for the compile rows; the in-memory path
(`simulate_relay_experiment` + `write_experiment`) for the long records. Both batch paths switch at
the same instants (the script asserts it); every batch result is bit-identical to single runs
(`tests/relay`). Issue targets: at least 1000x python-control per experiment in a batch, 10 000
FOPDT experiments of 50 000 steps in under 2 s and 10 000 eight-lag circuits in under 15 s.

```
{output}
```
"""


class _Tee(io.StringIO):
    """Prints as usual and keeps a copy for the document."""

    def write(self, text: str) -> int:
        sys.__stdout__.write(text)
        sys.__stdout__.flush()
        return super().write(text)

    def text(self) -> str:
        return self.getvalue()


def engine_section(quick: bool) -> None:
    """The engine against python-control and a scipy loop; batches of FOPDT and circuits."""
    n_batch = 1000 if quick else 10_000
    n_steps = 50_000
    plant = FOPDT(K, T1, D)
    print(f"machine: {os.cpu_count()} cores; numba threads: {os.environ.get('NUMBA_NUM_THREADS', 'all')}")
    # warm-up: compile (cached on disk after the first run)
    simulate_relay_batch([plant] * 4, Relay(), dt=DT, duration=(n_steps - 1) * DT, reduce=id)
    simulate_relay_batch([ReferenceCircuit()] * 4, Relay(), dt=DT, duration=(n_steps - 1) * DT, reduce=id)
    simulate_limit_cycles([plant] * 4, Relay(), dt=DT, duration=(n_steps - 1) * DT)
    simulate_limit_cycles([ReferenceCircuit()] * 4, Relay(), dt=DT, duration=(n_steps - 1) * DT)

    one = timed(lambda: simulate_relay_experiment(plant, Relay(), dt=DT, duration=(n_steps - 1) * DT),
                repeat=5)
    sci_steps = 20_000
    sci = timed(scipy_loop, sci_steps) * n_steps / sci_steps
    pc_steps = 2_000 if quick else 5_000
    pc = timed(control_loop, pc_steps) * n_steps / pc_steps

    rng = np.random.default_rng(1)
    fopdts = [FOPDT(1.0, rng.uniform(0.2, 20.0), rng.uniform(0.2, 2.0)) for _ in range(n_batch)]
    circuits = [ReferenceCircuit(resistances=rng.uniform(5e3, 20e3, 8).tolist()) for _ in range(n_batch)]
    duration = (n_steps - 1) * DT
    # limit cycles only (what a sweep keeps): no per-sample output
    with Steal() as st_fopdt:
        t0 = time.perf_counter()
        cyc = simulate_limit_cycles(fopdts, Relay(), dt=DT, duration=duration)
        lc_fopdt = time.perf_counter() - t0
    assert cyc.found.all(), "every batch experiment settles into a limit cycle"
    with Steal() as st_circ:
        t0 = time.perf_counter()
        cyc_c = simulate_limit_cycles(circuits, Relay(), dt=DT, duration=duration)
        lc_circ = time.perf_counter() - t0
    assert cyc_c.found.all()
    # whole signals, reduced one experiment at a time
    t0 = time.perf_counter()
    sw = simulate_relay_batch(fopdts, Relay(), dt=DT, duration=duration,
                              reduce=lambda e: e.switch_times.size)
    batch_fopdt = time.perf_counter() - t0
    assert list(sw) == cyc.n_switches.tolist(), "both batch paths switch at the same instants"
    t0 = time.perf_counter()
    simulate_relay_batch(circuits, Relay(), dt=DT, duration=duration,
                         reduce=lambda e: e.switch_times.size)
    batch_circ = time.perf_counter() - t0

    per = lc_fopdt / n_batch
    print(f"\none FOPDT experiment of {n_steps} steps (dt = {DT} s):")
    print(f"  relaytune single run      {one * 1e3:9.2f} ms")
    print(f"  relaytune in a batch      {per * 1e3:9.3f} ms per experiment (limit cycle kept)")
    print(f"  relaytune in a batch      {batch_fopdt / n_batch * 1e3:9.3f} ms per experiment (signals kept)")
    print(f"  scipy per-step loop       {sci * 1e3:9.1f} ms   (timed on {sci_steps} steps, scaled)")
    print(f"  python-control i/o resp.  {pc * 1e3:9.0f} ms   (timed on {pc_steps} steps, scaled)")
    print(f"  ratio python-control / relaytune batch: {pc / per:9.0f}x   (target >= 1000x)")
    print(f"  ratio python-control / relaytune single: {pc / one:8.0f}x")
    print(f"  ratio scipy loop / relaytune batch:     {sci / per:9.0f}x")
    scale = 10_000 / n_batch
    print(f"\nbatch of {n_batch} FOPDT experiments x {n_steps} steps (target < 2 s per 10 000):")
    print(f"  simulate_limit_cycles      {lc_fopdt:7.2f} s  (-> {lc_fopdt * scale:.2f} s per 10 000;"
          f" {st_fopdt.cpu * scale:.2f} CPU s; {st_fopdt.share:.0%} of the CPUs stolen by the"
          " hypervisor meanwhile)")
    print(f"  simulate_relay_batch       {batch_fopdt:7.2f} s  (-> {batch_fopdt * scale:.2f} s per 10 000)")
    print(f"batch of {n_batch} eight-lag circuits x {n_steps} steps (target < 15 s per 10 000):")
    print(f"  simulate_limit_cycles      {lc_circ:7.2f} s  (-> {lc_circ * scale:.2f} s per 10 000;"
          f" {st_circ.cpu * scale:.2f} CPU s; {st_circ.share:.0%} stolen)")
    print(f"  simulate_relay_batch       {batch_circ:7.2f} s  (-> {batch_circ * scale:.2f} s per 10 000)")


if __name__ == "__main__":
    main()
