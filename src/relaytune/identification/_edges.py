"""Arithmetic edges of the closed-form relations, turned into errors that name the inputs.

The describing-function and exact formulas are correct for every positive input,
but floating point is not: a relay height of ``1e308`` makes ``pi a/(4h)`` underflow
to zero, a tiny period makes ``2 pi/P`` overflow, and a ratio close to one loses
every digit. :func:`closed_form` wraps a formula so that a division by zero, an
overflow, a math-domain error, a non-finite result, a result above ``1e100`` or a
leading result (time constant or gain) below ``1e-100`` in magnitude (no physical
process, and no headroom left for the frequency grids that follow) becomes one
:class:`~relaytune.exceptions.IdentificationError` listing the inputs, instead of a
``ZeroDivisionError`` or an infinite time constant passed on to the next step.
"""

from __future__ import annotations

import functools
import inspect
import math
from collections.abc import Callable
from typing import Any, TypeVar

from relaytune.exceptions import IdentificationError, RelayTuneError

__all__ = ["closed_form"]

F = TypeVar("F", bound=Callable[..., tuple[float, ...]])
#: largest magnitude (and inverse of the smallest leading one) a result may have: beyond it
#: no process is physical and the later steps (frequency grids spanning 1e-4/T..1e4/T, the
#: response over many periods) would overflow
RESULT_RANGE = 1e100
#: the formulas' short argument names as the callers know them
_PUBLIC_NAMES = {"h": "relay_height", "a": "amplitude"}


def _inputs(sig: inspect.Signature, args: tuple, kwargs: dict) -> str:
    try:
        bound = sig.bind(*args, **kwargs)
    except TypeError:  # the call itself is wrong: let the formula raise its own error
        return ""
    bound.apply_defaults()
    shown = [f"{_PUBLIC_NAMES.get(k, k)}={v!r}" for k, v in bound.arguments.items()
             if k != "pi" and isinstance(v, (int, float)) and not isinstance(v, bool)]
    return ", ".join(shown)


def closed_form(what: str) -> Callable[[F], F]:
    """Decorate a closed-form relation returning a tuple of finite values, the first non-zero.

    Parameters
    ----------
    what : str
        What the formula identifies, for the message (``'DF FOPDT'``).

    Examples
    --------
    >>> @closed_form("demo")
    ... def f(h, a):
    ...     return (a / (1.0 / h),)
    >>> try:
    ...     f(1e-320, 1.0)
    ... except IdentificationError as err:
    ...     print(str(err)[:94])
    the demo relation cannot be evaluated in floating point for relay_height=1e-320, amplitude=1.0
    """

    def decorate(fn: F) -> F:
        sig = inspect.signature(fn)

        @functools.wraps(fn)
        def wrapper(*args: Any, **kwargs: Any) -> tuple[float, ...]:
            reason = ""
            try:
                out = fn(*args, **kwargs)
            except RelayTuneError:
                raise
            except ZeroDivisionError:
                reason = "division by zero"
            except OverflowError:
                reason = "overflow"
            except ValueError as err:  # math domain errors
                reason = str(err)
            else:
                if not all(math.isfinite(v) for v in out):
                    reason = "a non-finite result"
                elif not all(abs(v) <= RESULT_RANGE for v in out):
                    reason = f"a result beyond {RESULT_RANGE:g}"
                elif not abs(out[0]) >= 1.0 / RESULT_RANGE:  # a time constant or gain that underflowed
                    reason = f"a result of {out[0]!r}"
                else:
                    return out
            raise IdentificationError(
                f"the {what} relation cannot be evaluated in floating point for "
                f"{_inputs(sig, args, kwargs)} ({reason}); the inputs span more than the range "
                "of double precision: check their units (e.g. a period in ms read as s)."
            )

        return wrapper  # type: ignore[return-value]

    return decorate
