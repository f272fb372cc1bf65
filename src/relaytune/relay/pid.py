"""The practical PID of the online relay scheme and of closed-loop validation."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

from relaytune._validation import as_float, check_nonnegative, check_positive
from relaytune.exceptions import InvalidParameterError

if TYPE_CHECKING:
    import control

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
    2.0498753117206983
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
    def filter_time(self) -> float:
        """The derivative filter's time constant as used (seconds; ``tf=None`` resolves to
        ``|kd / (10 kp)|``, or 0 without derivative action)."""
        return float(self.tf or 0.0)  # resolved to a float when constructed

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
        tf = self.filter_time
        return np.asarray(self.kp + self.ki / s + self.kd * s / (tf * s + 1.0), dtype=np.complex128)

    def to_control(self, *, sample_time: float | None = None) -> control.TransferFunction:
        """The controller as a python-control ``TransferFunction`` from error to output.

        Continuous (default): the parallel form with the derivative filter,
        ``kp + ki/s + kd s/(tf s + 1)`` over the common denominator ``s (tf s + 1)``
        (improper ``kp + ki/s + kd s`` when ``tf = 0``). With `sample_time` ``h``: the
        discrete controller this class simulates at that period, ``kp + ki h/(z - 1) +
        kd (z - 1)/((tf + h) z - tf)`` (integral of past errors, backward-Euler filtered
        derivative). Setpoint weights, anti-windup and limits are not part of a transfer
        function; for ``setpoint_weight = 1`` and ``derivative_weight = 1`` this is the
        whole controller, otherwise it is its feedback path from ``-y``.

        Parameters
        ----------
        sample_time : float, optional
            Controller period in seconds for the discrete form.

        Returns
        -------
        control.TransferFunction

        Examples
        --------
        >>> from relaytune.relay import PID
        >>> c = PID(kp=2.0, ki=0.5, kd=1.0, tf=0.1).to_control()
        >>> [round(float(v), 6) for v in c.num[0][0]], [float(v) for v in c.den[0][0]]
        ([1.2, 2.05, 0.5], [0.1, 1.0, 0.0])
        >>> PID(kp=1.0, ki=1.0).to_control(sample_time=0.5).dt
        0.5
        """
        import control

        kp, ki, kd, tf = self.kp, self.ki, self.kd, self.filter_time
        if sample_time is not None:
            h = check_positive("sample_time", sample_time, unit="seconds")
            P = np.polynomial.polynomial
            one = P.polyfromroots([1.0])  # z - 1, coefficients in ascending powers
            filt = np.array([-tf, tf + h])  # (tf + h) z - tf
            num, den = np.array([kp]), np.array([1.0])
            if ki:
                num, den = P.polyadd(P.polymul(num, one), [ki * h]), one
            if kd:
                num = P.polyadd(P.polymul(num, filt), kd * P.polymul(den, one))
                den = P.polymul(den, filt)
            return control.tf(num[::-1].tolist(), den[::-1].tolist(), h)
        if kd == 0.0:
            return control.tf([kp, ki], [1.0, 0.0]) if ki else control.tf([kp], [1.0])
        if tf == 0.0:
            return control.tf([kd, kp, ki], [1.0, 0.0]) if ki else control.tf([kd, kp], [1.0])
        # (kp s + ki)(tf s + 1) + kd s^2 over s (tf s + 1)
        if ki == 0.0:
            return control.tf([kp * tf + kd, kp], [tf, 1.0])
        return control.tf([kp * tf + kd, kp + ki * tf, ki], [tf, 1.0, 0.0])
