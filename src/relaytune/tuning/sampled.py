"""The loop as a digital controller runs it: sampled at ``h``, held between samples.

A controller with period ``h`` reads ``y_k = y(k h)`` and holds its output ``u_k`` until
the next sample. Seen from the controller, the plant is then exactly the discrete system
of its zero-order-hold discretisation with the dead time split ``D = (m + f) h`` (the
modified z-transform, as :mod:`relaytune.plants._discretize` computes it for the
simulator)::

    x[k+1] = Phi x[k] + G1 u[k-m-1] + G2 u[k-m],   y[k] = C x[k] + Dff u[k-m-1]

    G_d(z) = z^-m ( C (z I - Phi)^-1 (G1 z^-1 + G2) + Dff z^-1 )

No approximation is made: the hold's delay (about ``h/2`` at low frequency) and the
aliasing are in ``G_d``. The controller is the one :class:`relaytune.relay.PID` simulates
at that period, ``C_d(z) = kp + ki h/(z - 1) + kd (z - 1)/((tf + h) z - tf)``. Margins,
``Ms`` and stability of the sampled loop then follow from ``L(e^{j w h}) = C_d G_d`` on
``0 < w <= pi/h`` exactly as for a continuous loop on ``0 < w < inf`` (the unit circle's
outside plays the right half-plane's role; open-loop poles map as ``z = e^{p h}``, so
their counts are the continuous ones).

Measurement noise: white noise of standard deviation ``sigma`` on the samples reaches the
controller output through ``T_nu = -C_d/(1 + C_d G_d)``; by Parseval its standard
deviation is ``sigma sqrt(sum_k t_k^2) = sigma sqrt((1/pi) int_0^pi |T_nu(e^{j theta})|^2
d theta)``, with ``t_k`` the closed loop's impulse response from noise to ``u``.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from relaytune._validation import check_positive
from relaytune.exceptions import InvalidParameterError
from relaytune.plants import Plant
from relaytune.plants._discretize import Discretization, discretize
from relaytune.relay import PID

__all__ = [
    "NOISE_POINTS",
    "SampledPlant",
    "noise_gain_from",
    "noise_grid",
    "sampled_controller_response",
    "sampled_frequency_response",
    "u_noise_std",
]

#: midpoints of the uniform grid on (0, pi) for the noise integral (doubled until it settles)
NOISE_POINTS = 4096


class SampledPlant:
    """A plant's exact discrete frequency response at one sample time (matrices reused).

    Parameters
    ----------
    plant : Plant
        The process.
    sample_time : float
        Controller period ``h`` in seconds.
    """

    __slots__ = ("_disc", "h", "m", "plant")

    def __init__(self, plant: Plant, sample_time: float) -> None:
        self.plant = plant
        self.h = check_positive("sample_time", sample_time, unit="seconds")
        self._disc: Discretization = discretize(plant.state_space(), self.h)
        self.m = int(self._disc.m)

    @property
    def nyquist(self) -> float:
        """The Nyquist frequency ``pi/h`` in rad/s."""
        return math.pi / self.h

    def at_z(self, z: NDArray[np.complex128]) -> NDArray[np.complex128]:
        """``G_d(z)`` for points ``z`` off the plant's discrete poles."""
        d = self._disc
        z = np.atleast_1d(np.asarray(z, dtype=np.complex128))
        n = d.Phi.shape[0]
        zi = 1.0 / z
        rhs = d.G1[None, :] * zi[:, None] + d.G2[None, :]
        mat = z[:, None, None] * np.eye(n)[None, :, :] - d.Phi[None, :, :]
        x = np.linalg.solve(mat, rhs[:, :, None])[:, :, 0]
        out = x @ d.C + d.Dff * zi
        return out * zi**d.m

    def __call__(self, omega: ArrayLike) -> NDArray[np.complex128]:
        """``G_d(e^{j w h})`` at frequencies ``omega`` (rad/s, ``0 < w <= pi/h``)."""
        w = np.asarray(omega, dtype=np.float64)
        out = self.at_z(np.exp(1j * w.ravel() * self.h))
        return out.reshape(w.shape)

    def grid(self, w_low: float, *, points_per_decade: int = 400) -> NDArray[np.float64]:
        """Frequencies (rad/s) from `w_low` to the Nyquist frequency for loop analysis.

        A logarithmic grid, merged with a uniform one fine enough that the dead time's
        phase ``m w h`` turns by less than 0.4 rad between neighbours (so the Nyquist
        test can unwrap it).
        """
        top = self.nyquist
        lo = min(float(w_low), top * 1e-4)
        n_log = max(int(points_per_decade * math.log10(top / lo)), 50)
        n_lin = max(16 * (self.m + 2), 400)
        w = np.concatenate([np.geomspace(lo, top, n_log), np.linspace(top / n_lin, top, n_lin)])
        return np.unique(w)


def sampled_frequency_response(plant: Plant, sample_time: float,
                               omega: ArrayLike) -> NDArray[np.complex128]:
    """The plant as a digital controller sees it: ``G_d(e^{j w h})``, hold and dead time exact.

    Parameters
    ----------
    plant : Plant
        The process.
    sample_time : float
        Sample (controller) period ``h`` in seconds.
    omega : array_like
        Frequencies in rad/s, ``0 < w <= pi/h``.

    Returns
    -------
    ndarray of complex

    Examples
    --------
    The hold adds about ``h/2`` of delay at low frequency:

    >>> import numpy as np
    >>> from relaytune.plants import FOPDT
    >>> p = FOPDT(gain=1.0, time_constant=10.0, dead_time=1.0)
    >>> w = 0.01
    >>> g = sampled_frequency_response(p, 0.5, w)
    >>> round(float(-np.angle(g / p.frequency_response(w)) / w), 2)   # seconds of delay
    0.25
    """
    w = np.asarray(omega, dtype=np.float64)
    sp = SampledPlant(plant, sample_time)
    if np.any(w <= 0) or np.any(w > sp.nyquist * (1 + 1e-12)):
        raise InvalidParameterError(
            f"`omega` must lie in (0, pi/sample_time] = (0, {sp.nyquist:.6g}] rad/s."
        )
    return sp(w)


def sampled_controller_response(pid: PID, sample_time: float,
                                omega: ArrayLike) -> NDArray[np.complex128]:
    """``C_d(e^{j w h})`` of the discrete PID :class:`relaytune.relay.PID` simulates.

    Examples
    --------
    At low frequency the discrete PID approaches the continuous one:

    >>> from relaytune.relay import PID
    >>> pid = PID(kp=2.0, ki=0.5, kd=1.0, tf=0.2)
    >>> c = sampled_controller_response(pid, 0.01, 0.1)
    >>> bool(abs(c / pid.frequency_response(0.1) - 1) < 1e-2)
    True
    """
    h = check_positive("sample_time", sample_time, unit="seconds")
    z = np.exp(1j * np.asarray(omega, dtype=np.float64) * h)
    tf = pid.filter_time
    out = pid.kp + pid.kd * (z - 1.0) / ((tf + h) * z - tf)
    if pid.ki:
        out = out + pid.ki * h / (z - 1.0)
    return np.asarray(out, dtype=np.complex128)


def noise_gain_from(sp: SampledPlant, pid: PID) -> float:
    """``std(u)/std(noise)`` of the closed loop for white measurement noise (Parseval).

    The midpoint rule on :func:`noise_grid` is refined (doubled) until the integral changes
    by less than 1e-4 of itself; inf for an unstable loop.
    """
    n = NOISE_POINTS
    prev = math.nan
    for _ in range(6):
        w = noise_grid(sp.h, n)
        c = sampled_controller_response(pid, sp.h, w)
        val = math.sqrt(float(np.mean(np.abs(c / (1.0 + c * sp(w))) ** 2)))
        if math.isfinite(prev) and abs(val - prev) <= 1e-4 * max(val, 1e-300):
            return val
        prev = val
        n *= 2
    return prev


def u_noise_std(plant: Plant, pid: PID, *, sample_time: float, noise_std: float) -> float:
    """Standard deviation of ``u`` caused by white measurement noise, sampled loop exact.

    ``sigma_u = sigma sqrt(sum_k t_k^2)`` with ``t_k`` the impulse response of the closed
    loop from the noise on a sample to the controller output, ``-C_d/(1 + C_d G_d)``
    (evaluated by Parseval on the unit circle). For a stable loop only: an unstable loop's
    noise grows without bound.

    Parameters
    ----------
    plant : Plant
        The process.
    pid : PID
        The controller (gains, filter; setpoint weights do not matter).
    sample_time : float
        Controller period ``h`` in seconds (the noise is per sample).
    noise_std : float
        Standard deviation of the measurement noise per sample (output units).

    Returns
    -------
    float
        In plant-input units.

    Examples
    --------
    A P controller on a slow plant passes the noise almost unchanged, times ``kp``:

    >>> from relaytune.plants import FOPDT
    >>> from relaytune.relay import PID
    >>> s = u_noise_std(FOPDT(gain=1.0, time_constant=100.0, dead_time=1.0), PID(kp=2.0),
    ...                 sample_time=0.1, noise_std=0.5)
    >>> round(s, 2)
    1.0
    """
    from relaytune._validation import check_nonnegative

    sigma = check_nonnegative("noise_std", noise_std)
    if not isinstance(pid, PID):
        raise InvalidParameterError(f"`pid` must be a relaytune PID; got {type(pid).__name__}.")
    return sigma * noise_gain_from(SampledPlant(plant, sample_time), pid)


def noise_grid(sample_time: float, n: int = NOISE_POINTS) -> NDArray[np.float64]:
    """``n`` midpoints of a uniform grid on ``(0, pi/h)`` in rad/s (the noise integral's)."""
    return (np.arange(n, dtype=np.float64) + 0.5) * (math.pi / (n * sample_time))
