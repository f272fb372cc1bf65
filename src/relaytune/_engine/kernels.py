"""The engine's compiled variants: which are in numba's on-disk cache, what compiling costs.

A *variant* is one compiled specialisation of an entry kernel (numba compiles one
per argument types): the relay loop of first-order plants storing signals, the
general loop of n-state plants, a batch with lanes, ... Each is defined here by
*probe calls*: the kernel with tiny arguments built by the very code of
`relaytune._engine.runs` that builds the real ones, so a probe has exactly the types
of a real call. That gives, without compiling anything, whether a variant is cached
(:func:`cold`), and compiles it ahead on request (:func:`compile_variant`, which
runs the probe: a few samples of a trivial experiment).

Their names, descriptions and compile costs are plain data in
:mod:`relaytune._engine.catalog` (importable without numba).

Examples
--------
>>> from relaytune._engine import kernels
>>> "relay-1-signals" in kernels.VARIANTS
True
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import numpy as np

from relaytune._engine import runs
from relaytune._engine.catalog import SECONDS, STARTUP_SECONDS, WHAT, estimate
from relaytune._engine.lanes import lane_groups
from relaytune._engine.layout import N_FST, N_IST

__all__ = ["SECONDS", "STARTUP_SECONDS", "VARIANTS", "cold", "compile_variant", "estimate"]

Call = tuple[Any, tuple[Any, ...]]


def _mats(n: int) -> runs.Mats:
    """Matrices of a stable n-state cascade (the probes' plant; no kernel computes them)."""
    A = -np.eye(n) + np.eye(n, k=-1)
    B = np.eye(n)[0].copy()
    C = np.eye(n)[-1].copy()
    return runs.as_mats((A, B, C, 0.9 * np.eye(n) + 0.05 * np.eye(n, k=-1), 0.05 * B, 0.05 * B))


def _probe_zoh(n: int) -> list[Call]:
    A = (-np.eye(n) + np.eye(n, k=-1))[None]
    B = np.eye(n)[:1]
    out = (np.empty((1, n, n)), np.empty((1, n)), np.empty((1, n)))
    return [runs.zoh_call(A, B, np.array([2.0]), np.array([0.1]), np.array([0.5]), *out)]


def _probe_run(n: int, *, general: bool, signals: bool = True) -> list[Call]:
    n_steps = 8
    ipar, fpar = runs.loop_params(m=2, f=0.5, dt=0.1, norm_a=2.0, n_steps=n_steps,
                                  relay_on=True, exact=True, high=1.0, low=-1.0)
    empty = np.zeros(0)
    ext = (empty, np.array([0.3]), np.array([0.1])) if general else None
    run = runs.Run(_mats(n), ipar, fpar, general=general, max_switches=n_steps, ext=ext,
                   sw=(np.empty(n_steps), np.empty(n_steps), np.empty(n_steps)))
    sig = (np.empty(n_steps), np.empty(n_steps), np.empty(n_steps)) if signals else None
    return [run.init_call(empty), run.chunk_call(n_steps, empty, sig)]


def _probe_lanes() -> list[Call]:
    n_steps, count = 8, 5
    mats = tuple(np.ascontiguousarray(np.stack([a] * count)) for a in _mats(1))
    ipar, fpar = runs.loop_params(m=np.arange(2, 2 + count), f=0.5, dt=0.1, norm_a=2.0,
                                  n_steps=n_steps, relay_on=True, exact=True, high=1.0,
                                  low=-1.0, count=count)
    ist = np.zeros((count, N_IST), dtype=np.int64)
    fst = np.zeros((count, N_FST))
    sw = tuple(np.empty((count, n_steps)) for _ in range(3))
    return [(lane_groups, (mats, ipar, fpar, ist, fst, sw, 0, 2))]


#: probe calls of each variant
_PROBES: dict[str, Callable[[], list[Call]]] = {
    "zoh-1": lambda: _probe_zoh(1),
    "zoh-n": lambda: _probe_zoh(2),
    "relay-1-signals": lambda: _probe_run(1, general=False),
    "relay-n-signals": lambda: _probe_run(2, general=False),
    "loop-1": lambda: _probe_run(1, general=True),
    "loop-n": lambda: _probe_run(2, general=True),
    "relay-1": lambda: _probe_run(1, general=False, signals=False),
    "relay-n": lambda: _probe_run(2, general=False, signals=False),
    "lanes": _probe_lanes,
}
#: variant name -> (what it serves, its probe calls)
VARIANTS: dict[str, tuple[str, Callable[[], list[Call]]]] = {
    name: (WHAT[name], probe) for name, probe in _PROBES.items()}


def _cached(kernel: Any, args: tuple[Any, ...]) -> bool | None:
    """Whether `kernel` has a compiled or on-disk specialisation for `args` (None: unknown)."""
    try:
        sig = tuple(kernel.typeof_pyval(a) for a in args)
        if sig in kernel.overloads:
            return True
        cache = kernel._cache
        key = cache._index_key(sig, kernel.targetctx.codegen())
        return key in cache._cache_file._load_index()
    except Exception:  # noqa: BLE001 (numba cache internals are no public API: "unknown")
        return None


def cold(names: tuple[str, ...] | list[str]) -> tuple[str, ...] | None:
    """The variants among `names` that would be compiled on their first call.

    Returns None when numba's cache cannot be inspected (a numba version whose cache
    internals differ): the answer is then unknown, not "all cold".
    """
    out = []
    for name in names:
        states = [_cached(k, a) for k, a in VARIANTS[name][1]()]
        if any(s is None for s in states):
            return None
        if not all(states):
            out.append(name)
    return tuple(out)


def compile_variant(name: str, *, clock: Callable[[], float] = time.perf_counter) -> float:
    """Compile (or load from numba's cache) variant `name`; return the seconds it took."""
    t0 = clock()
    for kernel, args in VARIANTS[name][1]():
        kernel(*args)
    return clock() - t0
