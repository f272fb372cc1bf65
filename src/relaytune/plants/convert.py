"""Conversion from python-control transfer functions to relaytune plants."""

from __future__ import annotations

from typing import Any

import numpy as np

from relaytune._validation import check_nonnegative
from relaytune.exceptions import InvalidParameterError
from relaytune.plants.rational import TransferFunctionPlant

__all__ = ["plant_from_control"]


def plant_from_control(sys: Any, *, dead_time: float | None = None) -> TransferFunctionPlant:
    """Build a plant from a SISO python-control ``TransferFunction``.

    Parameters
    ----------
    sys : control.TransferFunction
        A continuous-time SISO transfer function.
    dead_time : float, optional
        Dead time in seconds. Defaults to ``sys.dead_time`` if that attribute
        exists (as set by :meth:`Plant.to_control`), else 0.

    Returns
    -------
    TransferFunctionPlant

    Raises
    ------
    InvalidParameterError
        If `sys` is not a continuous SISO transfer function.

    Examples
    --------
    >>> import control
    >>> from relaytune.plants import FOPDT, plant_from_control
    >>> tf = FOPDT(gain=2.0, time_constant=10.0, dead_time=1.0).to_control()
    >>> plant_from_control(tf).spec
    'tf:num=2,den=10;1,D=1'
    """
    import control

    if not isinstance(sys, control.TransferFunction):
        raise InvalidParameterError(
            f"`sys` must be a control.TransferFunction; got {type(sys).__name__}."
        )
    if sys.ninputs != 1 or sys.noutputs != 1:
        raise InvalidParameterError(f"`sys` must be SISO; got {sys.noutputs}x{sys.ninputs}.")
    if sys.dt not in (0, None):
        raise InvalidParameterError(f"`sys` must be continuous-time; got dt={sys.dt}.")
    delay = getattr(sys, "dead_time", 0.0) if dead_time is None else dead_time
    delay = check_nonnegative("dead_time", delay, unit="seconds")
    num = np.atleast_1d(np.squeeze(sys.num[0][0])).astype(float)
    den = np.atleast_1d(np.squeeze(sys.den[0][0])).astype(float)
    scale = den[np.flatnonzero(den)[0]]
    return TransferFunctionPlant(num=tuple(num / scale), den=tuple(den / scale), dead_time=delay)
