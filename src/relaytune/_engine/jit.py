"""The two ways the engine compiles a function: an entry Python calls, or an inner kernel.

Both are cached on disk. numba gives every compiled function a CPython wrapper (to
unbox its arguments from Python objects) and a C wrapper; for the engine's inner
functions, which only other kernels call, those wrappers were about a fifth of the
compile time of a first run (a wrapper for 50 arguments is large), so `inner`
leaves them out.

numba's cache saves a new specialisation by reading a function's index, adding the
entry, writing the index and then the data file. Two processes saving *different*
specialisations of one function at once (two test workers, or a parallel warm-up,
compiling different variants) can leave the index naming a data file that holds the
other's code, which a later process would load and call with the wrong types. The
engine's functions therefore save and load under a lock file beside the cache.

Examples
--------
>>> from relaytune._engine.propagate import propagate1, zoh1_batch
>>> propagate1.targetoptions["no_cpython_wrapper"], "no_cpython_wrapper" in zoh1_batch.targetoptions
(True, False)
"""

from __future__ import annotations

import contextlib
import os
import threading
from collections.abc import Callable, Iterator
from typing import Any

from numba import njit
from numba.core.caching import FunctionCache

from relaytune._engine.cache import check_sources

__all__ = ["entry", "inner"]

#: the lock file, in each cache folder
LOCK = "relaytune-engine.lock"
_held = threading.local()


@contextlib.contextmanager
def _cache_lock(folder: str) -> Iterator[None]:
    """An exclusive lock across processes on `folder`'s lock file (re-entrant in a thread)."""
    depth = getattr(_held, "depth", 0)
    if depth:
        _held.depth = depth + 1
        try:
            yield
        finally:
            _held.depth -= 1
        return
    try:
        import fcntl
    except ImportError:  # no POSIX locks (Windows): numba's own behaviour
        yield
        return
    try:
        os.makedirs(folder, exist_ok=True)
        fd = os.open(os.path.join(folder, LOCK), os.O_RDWR | os.O_CREAT, 0o666)
    except OSError:  # an unwritable cache: numba compiles in memory, nothing is saved
        yield
        return
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)
        _held.depth = 1
        try:
            yield
        finally:
            _held.depth = 0
            fcntl.flock(fd, fcntl.LOCK_UN)
    finally:
        os.close(fd)


class _LockedCache(FunctionCache):
    """numba's per-function cache, its index and data read and written under `_cache_lock`."""

    def load_overload(self, sig: Any, target_context: Any) -> Any:
        with _cache_lock(self._cache_path):
            return super().load_overload(sig, target_context)

    def save_overload(self, sig: Any, data: Any) -> None:
        with _cache_lock(self._cache_path):
            super().save_overload(sig, data)


def _cached(options: dict[str, Any]) -> Callable[[Callable[..., Any]], Any]:
    def decorate(func: Callable[..., Any]) -> Any:
        dispatcher = njit(cache=True, **options)(func)
        dispatcher._cache = _LockedCache(func)
        return dispatcher

    return decorate


def entry(**options: Any) -> Callable[[Callable[..., Any]], Any]:
    """Decorator of a kernel that Python calls: compiled on first call, cached on disk."""
    return _cached(options)


def inner(**options: Any) -> Callable[[Callable[..., Any]], Any]:
    """Decorator of a kernel only other kernels call (no CPython or C wrapper)."""
    return _cached({"no_cpython_wrapper": True, "no_cfunc_wrapper": True, **options})


# every kernel module imports this one before it defines a kernel. numba invalidates a
# cached function only when its own file changes; the engine's functions call each other
# across files, so a change anywhere clears them all, before any is loaded
check_sources()
