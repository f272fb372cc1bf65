"""The two ways the engine compiles a function: an entry Python calls, or an inner kernel.

Both are cached on disk. numba gives every compiled function a CPython wrapper (to
unbox its arguments from Python objects) and a C wrapper; for the engine's inner
functions, which only other kernels call, those wrappers were about a fifth of the
compile time of a first run (a wrapper for 50 arguments is large), so `inner`
leaves them out.

Examples
--------
>>> from relaytune._engine.propagate import propagate1, zoh1_batch
>>> propagate1.targetoptions["no_cpython_wrapper"], "no_cpython_wrapper" in zoh1_batch.targetoptions
(True, False)
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from numba import njit

__all__ = ["entry", "inner"]


def entry(**options: Any) -> Callable[[Callable[..., Any]], Any]:
    """Decorator of a kernel that Python calls: compiled on first call, cached on disk."""
    return njit(cache=True, **options)  # type: ignore[no-any-return]


def inner(**options: Any) -> Callable[[Callable[..., Any]], Any]:
    """Decorator of a kernel only other kernels call (no CPython or C wrapper)."""
    return njit(cache=True, no_cpython_wrapper=True, no_cfunc_wrapper=True,  # type: ignore[no-any-return]
                **options)
