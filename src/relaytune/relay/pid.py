"""The practical PID of the online relay scheme and of closed-loop validation."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from relaytune._validation import as_float, check_nonnegative
from relaytune.exceptions import InvalidParameterError

__all__ = ["PID"]


@dataclass(frozen=True, slots=True)
class PID:
    """A practical PID in parallel form ``C(s) = kp + ki/s + kd s/(tf s + 1)``.

    Simulated as a discrete controller at the loop's sample interval: the
    derivative acts on ``derivative_weight * r - y`` through a first-order
    filter (backward Euler), the proportional part on
    ``setpoint_weight * r - y``, and the integrator has back-calculation
    anti-windup with tracking time `tracking_time` whenever the output is
    limited.

    Parameters
    ----------
    kp : float
        Proportional gain (plant-input units per plant-output unit).
    ki : float
        Integral gain, per second; >= 0 for a positive-gain loop.
    kd : float
        Derivative gain, seconds.
    tf : float or None
        Derivative filter time constant in seconds (>= 0). None: ``kd/(10 kp)``
        (derivative gain limited to 10), or 0 without derivative action.
    setpoint_weight : float
        Weight ``b`` of the setpoint in the proportional term (0..1).
    derivative_weight : float
        Weight ``c`` of the setpoint in the derivative term (0: derivative on
        measurement only, the default, which avoids derivative kick).
    tracking_time : float or None
        Anti-windup tracking time in seconds; None: ``sqrt(Ti Td)`` for a PID,
        ``Ti/2`` for a PI (Åström & Hägglund), where ``Ti = kp/ki``, ``Td = kd/kp``.
    output_limits : (float, float) or None
        Limits of the controller output (absolute plant-input units).

    Examples
    --------
    >>> from relaytune.relay import PID
    >>> pid = PID(kp=2.0, ki=0.5, kd=1.0)
    >>> pid.tf
    0.05
    >>> complex(pid.frequency_response(1.0)).real
    1.9975062344139651
    """

    kp: float
    ki: float = 0.0
    kd: float = 0.0
    tf: float | None = None
    setpoint_weight: float = 1.0
    derivative_weight: float = 0.0
    tracking_time: float | None = None
    output_limits: tuple[float, float] | None = None

    def __post_init__(self) -> None:
        kp = as_float("kp", self.kp)
        ki = as_float("ki", self.ki)
        kd = as_float("kd", self.kd)
        object.__setattr__(self, "kp", kp)
        object.__setattr__(self, "ki", ki)
        object.__setattr__(self, "kd", kd)
        if kp == 0.0 and ki == 0.0 and kd == 0.0:
            raise InvalidParameterError("a `PID` needs at least one non-zero gain; got kp=ki=kd=0.")
        if self.tf is None:
            tf = abs(kd / (10.0 * kp)) if (kd and kp) else 0.0
        else:
            tf = check_nonnegative("tf", self.tf, unit="seconds")
        object.__setattr__(self, "tf", tf)
        object.__setattr__(self, "setpoint_weight", as_float("setpoint_weight", self.setpoint_weight))
        object.__setattr__(
            self, "derivative_weight", as_float("derivative_weight", self.derivative_weight)
        )
        if self.tracking_time is not None:
            object.__setattr__(
                self, "tracking_time", check_nonnegative("tracking_time", self.tracking_time, unit="seconds")
            )
        if self.output_limits is not None:
            lo, hi = (as_float("output_limits[0]", self.output_limits[0]),
                      as_float("output_limits[1]", self.output_limits[1]))
            if not lo < hi:
                raise InvalidParameterError(f"`output_limits` must satisfy low < high; got ({lo}, {hi}).")
            object.__setattr__(self, "output_limits", (lo, hi))

    @property
    def effective_tracking_time(self) -> float:
        """The anti-windup tracking time actually used (seconds; 0 disables it)."""
        if self.tracking_time is not None:
            return float(self.tracking_time)
        if self.ki == 0.0 or self.kp == 0.0:
            return 0.0
        ti = abs(self.kp / self.ki)
        td = abs(self.kd / self.kp)
        return float(np.sqrt(ti * td)) if td > 0 else ti / 2.0

    def frequency_response(self, omega: ArrayLike) -> NDArray[np.complex128]:
        """``C(j w)`` of the continuous-time controller (filter included)."""
        s = 1j * np.asarray(omega, dtype=np.float64)
        return self.kp + self.ki / s + self.kd * s / (self.tf * s + 1.0)
