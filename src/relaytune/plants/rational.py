"""Any rational transfer function with a pure dead time."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import ClassVar

import numpy as np
from numpy.typing import NDArray

from relaytune._validation import as_float
from relaytune.exceptions import InvalidParameterError
from relaytune.plants import _common as c
from relaytune.plants.base import Plant

__all__ = ["TransferFunctionPlant"]


@dataclass(frozen=True, slots=True)
class TransferFunctionPlant(Plant):
    """A rational transfer function with dead time ``num(s)/den(s) e^{-D s}``.

    Parameters
    ----------
    num, den : sequence of float
        Polynomial coefficients in ``s``, highest power first. The plant must
        be proper (``deg num <= deg den``) with a non-zero leading ``den``.
    dead_time : float
        ``D`` in seconds; >= 0.

    Examples
    --------
    >>> from relaytune.plants import TransferFunctionPlant
    >>> g = TransferFunctionPlant(num=[2.0, 1.0], den=[1.0, 3.0, 1.0], dead_time=0.5)
    >>> g.spec
    'tf:num=2;1,den=1;3;1,D=0.5'
    >>> g.static_gain
    1.0
    """

    num: tuple[float, ...] = (1.0,)
    den: tuple[float, ...] = (1.0, 1.0)
    dead_time: float = 0.0
    kind: ClassVar[str] = "tf"

    def __post_init__(self) -> None:
        num = self._coeffs("num", self.num)
        den = self._coeffs("den", self.den)
        if len(den) < 2:
            raise InvalidParameterError(
                f"`den` must have degree >= 1 (a dynamic plant); got {list(den)}."
            )
        if len(num) > len(den):
            raise InvalidParameterError(
                f"the plant must be proper: deg `num` ({len(num) - 1}) > deg `den` ({len(den) - 1})."
            )
        if not any(num):
            raise InvalidParameterError("`num` must not be all zeros.")
        object.__setattr__(self, "num", num)
        object.__setattr__(self, "den", den)
        object.__setattr__(self, "dead_time", c.dead_time(self.dead_time))

    @staticmethod
    def _coeffs(name: str, values: Sequence[float] | float) -> tuple[float, ...]:
        seq: Sequence[object]
        if isinstance(values, float) or np.isscalar(values):  # a number, or a string as_float rejects
            seq = [values]
        else:
            seq = values
        out = [as_float(f"{name}[{i}]", v) for i, v in enumerate(seq)]
        while out and out[0] == 0.0:
            out.pop(0)
        if not out:
            raise InvalidParameterError(f"`{name}` must have a non-zero coefficient; got {values!r}.")
        return tuple(out)

    def _polynomials(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        return np.array(self.num), np.array(self.den)

    def _realization(self) -> c.Realization:
        from scipy.signal import tf2ss

        A, B, C, D = tf2ss(self.num, self.den)
        return A, B.ravel(), C.ravel(), float(D.ravel()[0]) if D.size else 0.0

    def _time_constants(self) -> tuple[float, ...]:
        poles = np.roots(self.den)
        zeros = np.roots(self.num) if len(self.num) > 1 else np.array([])
        mags = np.abs(np.concatenate([poles, zeros]))
        mags = mags[mags > 0]
        return tuple(float(1.0 / m) for m in mags) if mags.size else (1.0,)

    def _spec_items(self) -> list[tuple[str, str]]:
        return [
            ("num", ";".join(c.fmt(v) for v in self.num)),
            ("den", ";".join(c.fmt(v) for v in self.den)),
            ("D", c.fmt(self.dead_time)),
        ]
