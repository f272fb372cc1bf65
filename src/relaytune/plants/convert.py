"""Plants from other types: python-control systems and spec strings.

:func:`plant_from_control` reads a python-control ``TransferFunction`` (or an LTI
``StateSpace``) and returns the *structured* relaytune plant its coefficients describe
whenever there is one (FOPDT, SOPDT with distinct or double poles, IPDT, IFOPDT, unstable
FOPDT, a cascade of real lags), so that the model-based tuning rules and the
well-conditioned series realisations apply; anything else becomes a generic
:class:`~relaytune.plants.TransferFunctionPlant`. :func:`as_plant` is the one coercion
every layer uses to accept "anything that is a plant".
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from relaytune._validation import check_nonnegative
from relaytune.exceptions import InvalidParameterError
from relaytune.plants.base import Plant
from relaytune.plants.fopdt import FOPDT, UnstableFOPDT
from relaytune.plants.integrating import IFOPDT, IPDT
from relaytune.plants.lags import LagCascade
from relaytune.plants.rational import TransferFunctionPlant
from relaytune.plants.sopdt import SOPDT

__all__ = ["as_plant", "plant_from_control"]

#: relative distance under which two computed real poles are one double pole (the roots of
#: a double pole computed from its polynomial are only sqrt(machine epsilon) ~ 1e-8 apart)
_DOUBLE_POLE_RTOL = 1e-6


def _coefficients(sys: Any) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    import control

    if isinstance(sys, control.StateSpace):
        sys = control.ss2tf(sys)
    if not isinstance(sys, control.TransferFunction):
        raise InvalidParameterError(
            f"`sys` must be a python-control TransferFunction or StateSpace; got "
            f"{type(sys).__name__}."
        )
    if sys.ninputs != 1 or sys.noutputs != 1:
        raise InvalidParameterError(f"`sys` must be SISO; got {sys.noutputs}x{sys.ninputs}.")
    # dt = 0: continuous; dt = None: timebase left unspecified (python-control's default for
    # some constructors), read as continuous; True or a number: discrete
    if sys.dt is not None and (sys.dt is True or sys.dt != 0):
        raise InvalidParameterError(
            f"`sys` must be continuous-time (dt = 0 or None); got dt={sys.dt}. Convert it with "
            "control.d2c or build the continuous model."
        )
    num = np.trim_zeros(np.atleast_1d(np.squeeze(sys.num[0][0])).astype(float), "f")
    den = np.trim_zeros(np.atleast_1d(np.squeeze(sys.den[0][0])).astype(float), "f")
    if num.size == 0:
        raise InvalidParameterError("`sys` has a zero numerator: it is not a process model.")
    if den.size < 2:
        raise InvalidParameterError(
            f"`sys` must have dynamics (a denominator of degree >= 1); got den={den.tolist()}."
        )
    if num.size > den.size:
        raise InvalidParameterError(
            f"`sys` must be proper: numerator degree {num.size - 1} > denominator degree "
            f"{den.size - 1}."
        )
    return num, den


def _real_lags(poles: NDArray[np.inexact[Any]]) -> list[float] | None:
    """Time constants ``-1/p`` of stable real poles (near-double complex pairs included)."""
    lags = []
    for p in poles:
        if abs(p.imag) > _DOUBLE_POLE_RTOL * max(abs(p), 1e-300) or p.real >= 0:
            return None
        lags.append(-1.0 / float(p.real))
    return sorted(lags, reverse=True)


def _structured(num: NDArray[np.float64], den: NDArray[np.float64], delay: float) -> Plant | None:
    """The structured plant `num/den e^{-delay s}` describes, or None (constant numerator only).

    Gains and time constants are ratios of the coefficients as given (``K = n0/b``,
    ``T = a/b`` for ``n0/(a s + b)``), so round numbers stay round.
    """
    if num.size != 1:
        return None
    n0 = float(num[0])
    n_origin = 0
    while den.size > 1 and den[-1] == 0.0:
        den = den[:-1]
        n_origin += 1
    if n_origin > 1:
        return None
    c0 = float(den[-1])
    if den.size == 1:  # k/s
        return IPDT(gain=n0 / c0, dead_time=delay)
    if den.size == 2:
        t = float(den[0]) / c0
        if n_origin == 1:  # k/(s (a s + b))
            return IFOPDT(gain=n0 / c0, time_constant=t, dead_time=delay) if t > 0 else None
        if t > 0:
            return FOPDT(gain=n0 / c0, time_constant=t, dead_time=delay)
        # b (1 - |t| s) = -b (|t| s - 1)
        return UnstableFOPDT(gain=-n0 / c0, time_constant=-t, dead_time=delay)
    if n_origin == 1:
        return None
    lags = _real_lags(np.roots(den))
    if lags is None:
        return None
    gain = n0 / c0
    if len(lags) == 2:
        t1, t2 = lags
        if t1 - t2 <= _DOUBLE_POLE_RTOL * t1:
            return SOPDT(gain=gain, time_constant=float(np.sqrt(t1 * t2)), dead_time=delay)
        return SOPDT(gain=gain, time_constant=t1, time_constant2=t2, dead_time=delay)
    return LagCascade(gain=gain, time_constants=tuple(lags), dead_time=delay)


def plant_from_control(sys: Any, *, dead_time: float | None = None) -> Plant:
    """Build a relaytune plant from a SISO python-control system.

    The coefficients are read for a known structure: ``K/(T s + 1)`` is an
    :class:`~relaytune.plants.FOPDT`, ``K/(T s - 1)`` an
    :class:`~relaytune.plants.UnstableFOPDT`, ``K/s`` an
    :class:`~relaytune.plants.IPDT`, ``K/(s (T s + 1))`` an
    :class:`~relaytune.plants.IFOPDT`, two real stable poles an
    :class:`~relaytune.plants.SOPDT` (a double pole when they coincide to 1e-6), more
    real stable poles a :class:`~relaytune.plants.LagCascade`; anything else (zeros,
    complex poles) a :class:`~relaytune.plants.TransferFunctionPlant`.

    Parameters
    ----------
    sys : control.TransferFunction or control.StateSpace
        A continuous-time (``dt`` 0 or None) SISO linear system.
    dead_time : float, optional
        Dead time in seconds. Defaults to ``sys.dead_time`` if that attribute
        exists (as set by :meth:`Plant.to_control`), else 0.

    Returns
    -------
    Plant

    Raises
    ------
    InvalidParameterError
        If `sys` is not a continuous, proper SISO linear system, or the dead time is
        negative.

    Examples
    --------
    >>> import control
    >>> from relaytune.plants import plant_from_control
    >>> plant_from_control(control.tf([2.5], [120, 1]), dead_time=15).spec
    'fopdt:K=2.5,T1=120,D=15'
    >>> plant_from_control(control.tf([1], [1, 2, 1])).spec
    'sopdt:K=1,T1=1,D=0'
    >>> plant_from_control(control.tf([-0.5, 1], [1, 3, 3, 1])).kind
    'tf'
    """
    num, den = _coefficients(sys)
    delay = getattr(sys, "dead_time", 0.0) if dead_time is None else dead_time
    delay = check_nonnegative("dead_time", delay, unit="seconds")
    plant = _structured(num, den, delay)
    if plant is not None:
        return plant
    lead = den[0]
    return TransferFunctionPlant(num=tuple(num / lead), den=tuple(den / lead), dead_time=delay)


def as_plant(obj: Any, *, dead_time: float | None = None, name: str = "plant") -> Plant:
    """Coerce `obj` to a relaytune :class:`~relaytune.plants.Plant`.

    Parameters
    ----------
    obj : Plant, str, control.TransferFunction or control.StateSpace
        A plant (returned as is), a plant spec such as ``'fopdt:K=1,T1=10,D=1'``, or a
        python-control LTI system (converted by :func:`plant_from_control`).
    dead_time : float, optional
        Dead time in seconds for a python-control system (default: its ``dead_time``
        attribute, else 0). A plant or a spec already holds its dead time; giving one
        here too is an error.
    name : str
        The parameter name used in error messages.

    Returns
    -------
    Plant

    Raises
    ------
    InvalidParameterError
        For any other type, naming :func:`plant_from_control`.

    Examples
    --------
    >>> import control
    >>> from relaytune.plants import as_plant
    >>> as_plant(control.tf([1], [2, 1]), dead_time=0.5)
    FOPDT(gain=1.0, time_constant=2.0, dead_time=0.5)
    >>> as_plant("ipdt:K=2,D=1").spec
    'ipdt:K=2,D=1'
    """
    if isinstance(obj, (Plant, str)):
        if dead_time is not None:
            raise InvalidParameterError(
                f"`dead_time` applies to python-control systems only; `{name}` {obj} already "
                "holds its dead time."
            )
        if isinstance(obj, Plant):
            return obj
        from relaytune.plants.spec import parse_plant_spec

        return parse_plant_spec(obj)
    module = type(obj).__module__ or ""
    if module.split(".")[0] == "control":
        return plant_from_control(obj, dead_time=dead_time)
    raise InvalidParameterError(
        f"`{name}` must be a relaytune Plant, a plant spec string or a python-control "
        f"TransferFunction; got {type(obj).__name__}. Convert other models with "
        "relaytune.plants.plant_from_control(tf, dead_time=D)."
    )
