"""Compiled variants: what a call needs, the cache state, compiling ahead, stale caches, budgets."""

from __future__ import annotations

import contextlib
import os
import subprocess
import sys
import time

import numpy as np
import pytest

from relaytune._engine import cache, kernels
from relaytune.exceptions import InvalidParameterError, SimulationError
from relaytune.plants import FOPDT, SOPDT, ReferenceCircuit, parse_plant_spec, simulate_response
from relaytune.relay import (
    KERNELS,
    PID,
    Relay,
    compile_kernels,
    kernel_status,
    simulate_limit_cycles,
    simulate_relay_batch,
    simulate_relay_experiment,
    simulation_kernels,
)


def test_simulation_kernels_name_what_a_call_runs():
    fopdt, circuit = FOPDT(1.0, 10.0, 1.0), ReferenceCircuit()
    assert simulation_kernels(fopdt, Relay()) == ("zoh-1", "relay-1-signals")
    assert simulation_kernels(circuit, Relay()) == ("zoh-n", "relay-n-signals")
    assert simulation_kernels(fopdt, Relay(), pid=PID(kp=1, ki=0, kd=0)) == ("zoh-1", "loop-1")
    assert simulation_kernels(circuit, Relay(), load_disturbance=(1.0, 0.1)) == ("zoh-n", "loop-n")
    # a sweep keeping only limit cycles: the switches are segmented in numpy, nothing compiled
    assert simulation_kernels(fopdt, signals=False) == ("zoh-1", "lanes", "relay-1")
    assert simulation_kernels(circuit, signals=False) == ("zoh-n", "relay-n")
    with pytest.raises(InvalidParameterError, match="unknown kernel"):
        kernel_status(["relay-2"])
    assert set(KERNELS) == set(kernels.VARIANTS) == set(kernels.SECONDS)


def _typed(kernel, args):
    return tuple(kernel.typeof_pyval(a) for a in args)


def test_probes_have_the_types_of_real_calls():
    # the cache check is only right if each probe is typed exactly as the real call
    fopdt, sopdt = FOPDT(1.0, 2.0, 0.5), SOPDT(1.0, 2.0, 0.5, 0.3)
    for plant in (fopdt, sopdt):
        simulate_relay_experiment(plant, Relay(), dt=0.01, duration=5.0)
        simulate_relay_experiment(plant, None, pid=PID(kp=1.0, ki=0.2, kd=0.0), dt=0.01,
                                  duration=5.0, load_disturbance=(1.0, 0.2))
        simulate_response(plant, np.linspace(0, 5, 101), np.ones(101))
        simulate_relay_batch([plant] * 3, Relay(), dt=0.01, duration=5.0)
        simulate_limit_cycles([plant] * 5, Relay(), dt=0.01, duration=5.0)
        simulate_limit_cycles([plant] * 3, Relay(), dt=0.01, duration=5.0, noise_std=0.01, rng=1)
    for name, (_, probe) in kernels.VARIANTS.items():
        for kernel, args in probe():
            assert _typed(kernel, args) in kernel.signatures, (name, kernel.py_func.__name__)


def _run(code: str, cache_dir: str) -> str:
    env = dict(os.environ, NUMBA_CACHE_DIR=cache_dir)
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                         timeout=600, check=True)
    return out.stdout.strip()


def test_kernel_status_reads_the_on_disk_cache(tmp_path):
    code = ("from relaytune.relay import compile_kernels, kernel_status\n"
            "s = kernel_status(['zoh-1'])\n"
            "print(s.cold, s.compile_seconds > 0, s.cached)\n"
            "if s.cold:\n"
            "    done = compile_kernels(['zoh-1'])\n"
            "    print(done.kernels, done.total_seconds > 0)\n")
    first = _run(code, str(tmp_path))
    assert first.splitlines() == ["('zoh-1',) True False", "('zoh-1',) True"]
    # a new process finds it in the cache and compiles nothing
    assert _run(code, str(tmp_path)) == "() False True"


def test_a_changed_engine_source_clears_its_caches(tmp_path):
    (tmp_path / "x.nbi").write_bytes(b"stale")
    (tmp_path / "x.1.nbc").write_bytes(b"stale")
    (tmp_path / cache.STAMP).write_text("0" * 64 + "\n")
    assert cache.check_sources(tmp_path) is True  # a different digest: cleared
    assert not list(tmp_path.glob("*.nb[ic]"))
    assert (tmp_path / cache.STAMP).read_text().strip() == cache.sources_digest()
    (tmp_path / "y.nbi").write_bytes(b"fresh")
    assert cache.check_sources(tmp_path) is False  # same digest: kept
    assert (tmp_path / "y.nbi").exists()


def test_compile_kernels_reports_each_and_progress():
    seen = []
    done = compile_kernels(["zoh-1", "zoh-n"], progress=lambda *a: seen.append(a))
    assert done.kernels == ("zoh-1", "zoh-n")
    assert len(done.seconds) == 2
    assert seen == [("zoh-1", 0, 2), ("zoh-n", 1, 2)]
    assert kernel_status(["zoh-1", "zoh-n"]).cached


@pytest.mark.parametrize(("spec", "period"), [("circuit:R=10u,C=10u", 1.517e-9),
                                               ("lags:K=1,T=1e-9x3", 3.628e-9),
                                               ("fopdt:K=1,T1=1,D=0", None)])
def test_runs_faster_than_their_samples_end_within_the_work_budget(spec, period):
    # before the budget these ran for minutes; a single run with a relay period under two
    # samples is refused before it starts, the others (no crossover) stop at the budget
    plant = parse_plant_spec(spec)
    if period is not None:
        with pytest.raises(InvalidParameterError,
                           match=rf"period of about {period:.3g} s, shorter than two samples"):
            simulate_relay_experiment(plant, Relay(), dt=0.01, duration=20.0)
    else:
        with contextlib.suppress(SimulationError):  # compiled, not timed
            simulate_relay_experiment(plant, Relay(), dt=0.01, duration=0.05)
        t0 = time.perf_counter()
        with pytest.raises(SimulationError, match="far faster than `dt`"):
            simulate_relay_experiment(plant, Relay(), dt=0.01, duration=20.0)
        assert time.perf_counter() - t0 < 30.0  # a bound on a hang, not a speed claim
    # in a sweep the experiment is marked, not fatal
    res = simulate_limit_cycles([plant, FOPDT(1.0, 1.0, 1.0)], Relay(), dt=0.01, duration=20.0)
    assert bool(res.truncated[0])
    assert np.isnan(res.period[0])
    assert np.isfinite(res.period[1])
