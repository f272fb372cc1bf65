"""numba's on-disk cache shared by processes: saves and loads under the engine's lock."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
import time

import pytest

from closed_forms import fopdt_ideal

_MODULE = """
from relaytune._engine.jit import entry


@entry()
def plus_one(x):
    return x + 1.0
"""


def _env(cache_dir, tmp_path):
    path = os.pathsep.join([str(tmp_path), os.environ.get("PYTHONPATH", "")])
    return dict(os.environ, NUMBA_CACHE_DIR=str(cache_dir), PYTHONPATH=path)


def _spawn(code, env):
    return subprocess.Popen([sys.executable, "-c", textwrap.dedent(code)], env=env,
                            stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)


def test_a_process_holding_the_lock_keeps_others_from_reading_or_writing_the_cache(tmp_path):
    (tmp_path / "locked_mod.py").write_text(_MODULE)
    env = _env(tmp_path / "cache", tmp_path)
    holder = _spawn("""
        import sys
        from relaytune._engine import jit
        from locked_mod import plus_one
        with jit._cache_lock(plus_one._cache.cache_path):
            print("locked", plus_one._cache.cache_path, flush=True)
            sys.stdin.readline()
        """, env)
    worker = None
    try:
        word, folder = holder.stdout.readline().split(maxsplit=1)
        assert word == "locked", holder.stderr.read()
        worker = _spawn("""
            from numba import njit
            from locked_mod import plus_one
            njit(lambda x: x * 2.0)(1.0)  # numba set up: compiling plus_one takes well under 1 s
            print("ready", flush=True)
            print(plus_one(1.0), flush=True)
            """, env)
        assert worker.stdout.readline().strip() == "ready"
        time.sleep(3.0)
        # blocked in the cache look-up, before compiling: nothing saved, nothing printed
        assert worker.poll() is None
        assert not [p for p in os.listdir(folder.strip()) if p.endswith((".nbi", ".nbc"))]
        holder.stdin.write("\n")
        holder.stdin.flush()
        out, err = worker.communicate(timeout=120)
        assert worker.returncode == 0, err
        assert out.strip() == "2.0"
        assert any(p.startswith("locked_mod.plus_one") and p.endswith(".nbi")
                   for p in os.listdir(folder.strip()))
    finally:
        for proc in (holder, worker):
            if proc is not None:
                if proc.poll() is None:
                    proc.kill()
                proc.communicate()


_COMPILE = """
from relaytune.relay import compile_kernels
compile_kernels({names!r})
"""

_CHECK = """
import json, os
import numpy as np
from relaytune.plants import FOPDT
from relaytune.relay import Relay, kernel_status, simulate_limit_cycles, simulate_relay_experiment

names = ["zoh-1", "relay-1-signals", "relay-1"]
folder = os.environ["NUMBA_CACHE_DIR"]
def files():
    return sorted(os.path.join(r, f) for r, _, fs in os.walk(folder) for f in fs
                  if f.endswith((".nbi", ".nbc")))
before = files()
cold = kernel_status(names).cold
plant, dt = FOPDT(1.0, 2.0, 1.0), 0.01
exp = simulate_relay_experiment(plant, Relay(), dt=dt, duration=60.0)
sw = exp.switch_times
mask = exp.t >= sw[-13]
analog = [(exp.y_true[mask].max() - exp.y_true[mask].min()) / 2, (sw[-1] - sw[-13]) / 6]
sampled = simulate_relay_experiment(plant, Relay(switching="sample"), dt=dt, duration=60.0)
# a digital relay without signals: the single-run kernel without signal arrays (relay-1)
res = simulate_limit_cycles([plant, plant], Relay(switching="sample"), dt=dt, duration=60.0)
# the batch's y_max: the mean over its settled cycles of each cycle's sampled maximum (cycles
# close at a rising switch that another switch follows)
st = sampled.switch_times[:-1]
rising = st[sampled.u[np.minimum(np.searchsorted(sampled.t, st, side="right"), sampled.t.size - 1)] > 0]
edges = np.searchsorted(sampled.t, rising[-int(res.cycles[0]) - 1:], side="left")
peaks = [sampled.y_true[a:b].max() for a, b in zip(edges[:-1], edges[1:])]
print(json.dumps({"cold": list(cold), "new_files": sorted(set(files()) - set(before)),
                  "analog": analog, "sampled_period": list(res.period),
                  "sampled_ymax": list(res.y_max),
                  "sampled_signals_ymax": float(np.mean(peaks)),
                  "sampled_switches": int(sampled.switch_times.size),
                  "batch_switches": [int(n) for n in res.n_switches]}))
"""


def test_two_processes_compiling_variants_of_one_kernel_leave_a_cache_a_third_can_use(tmp_path):
    # relay-1-signals and relay-1 are two specialisations of one kernel (with and without
    # signal arrays); saved at once without the lock, the index could name the other's code
    env = _env(tmp_path / "cache", tmp_path)
    procs = [_spawn(_COMPILE.format(names=names), env)
             for names in (["zoh-1", "relay-1-signals"], ["zoh-1", "relay-1"])]
    for proc in procs:
        _, err = proc.communicate(timeout=600)
        assert proc.returncode == 0, err
    done = subprocess.run([sys.executable, "-c", _CHECK], env=env, capture_output=True,
                          text=True, timeout=600, check=True)
    got = json.loads(done.stdout)
    assert got["cold"] == []  # both found in the cache ...
    assert got["new_files"] == []  # ... and loaded, not compiled again
    a_ref, p_ref = fopdt_ideal(1.0, 2.0, 1.0, 1.0)
    assert got["analog"][0] == pytest.approx(a_ref, rel=1e-3)
    assert got["analog"][1] == pytest.approx(p_ref, rel=1e-6)
    # a relay deciding at samples switches late by up to a step each half period
    for period in got["sampled_period"]:
        assert p_ref < period < p_ref + 4 * 0.01
    assert got["sampled_ymax"] == pytest.approx([got["sampled_signals_ymax"]] * 2, rel=1e-12)
    assert got["batch_switches"] == [got["sampled_switches"]] * 2
