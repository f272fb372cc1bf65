"""Exact open-loop responses: zero-order-hold input, exact dead time (no Padé)."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from relaytune._validation import as_signal, check_positive
from relaytune.exceptions import InvalidParameterError
from relaytune.plants._discretize import discretize
from relaytune.plants.base import Plant

__all__ = ["StepResponse", "simulate_response", "step_response"]


class StepResponse(NamedTuple):
    """A step response: sample times ``t`` (seconds) and the output ``y`` (plant units)."""

    t: NDArray[np.float64]
    y: NDArray[np.float64]


def simulate_response(plant: Plant, t: ArrayLike, u: ArrayLike) -> NDArray[np.float64]:
    """Output of `plant` (from rest) for the input `u` held constant between the uniform times `t`.

    Parameters
    ----------
    plant : Plant
    t : array_like, shape (n,)
        Uniformly spaced sample times in seconds, starting at 0.
    u : array_like, shape (n,)
        Input samples; ``u[k]`` is applied on ``[t[k], t[k+1])``.

    Returns
    -------
    ndarray, shape (n,)
        ``y(t_k)``, exact for the piecewise-constant input.

    Examples
    --------
    >>> import numpy as np
    >>> from relaytune.plants import FOPDT, simulate_response
    >>> t = np.linspace(0.0, 5.0, 501)
    >>> y = simulate_response(FOPDT(2.0, 1.0, 0.5), t, np.ones_like(t))
    >>> round(float(y[-1]), 6)       # 2 (1 - e^{-(5 - 0.5)/1})
    1.977782
    """
    if not isinstance(plant, Plant):
        raise InvalidParameterError(f"`plant` must be a relaytune Plant; got {type(plant).__name__}.")
    t = as_signal("t", t)
    u = as_signal("u", u, n=t.size)
    if t.size < 2:
        raise InvalidParameterError(f"`t` needs at least 2 samples; got {t.size}.")
    dt = float(t[1] - t[0])
    check_positive("t[1] - t[0]", dt, unit="seconds")
    if abs(t[0]) > 1e-9 * dt or np.max(np.abs(np.diff(t) - dt)) > 1e-6 * dt:
        raise InvalidParameterError(
            "`t` must start at 0 and be uniformly spaced; resample the input first."
        )
    disc = discretize(plant.state_space(), dt)
    n = t.size
    from relaytune._engine import runs  # numba only once a kernel runs

    ipar, fpar = runs.loop_params(m=disc.m, f=disc.f, dt=disc.dt, norm_a=disc.norm_a, n_steps=n,
                                  dff=disc.Dff)
    empty = np.zeros(0)
    run = runs.Run(runs.as_mats((disc.A, disc.B, disc.C, disc.Phi, disc.G1, disc.G2)), ipar, fpar,
                   general=True, max_switches=0, ext=(np.ascontiguousarray(u, dtype=np.float64), empty, empty))
    y_true = np.empty(n)
    run.advance(n, noise=empty, sig=(np.empty(n), y_true, np.empty(n)))
    return y_true


def step_response(plant: Plant, duration: float | None = None, *, n: int = 2001,
                  amplitude: float = 1.0) -> StepResponse:
    """Unit (or `amplitude`) step response on ``n`` samples over `duration` seconds.

    The default duration covers the dead time plus eight of the slowest time
    constants (or 10 dead times for integrating plants).

    Returns
    -------
    StepResponse
        ``(t, y)``, a named tuple: it unpacks as a pair.

    Examples
    --------
    >>> from relaytune.plants import FOPDT, step_response
    >>> t, y = step_response(FOPDT(1.0, 2.0, 1.0), 21.0)
    >>> round(float(y[-1]), 4)
    1.0
    """
    if duration is None:
        slow = max([*plant._time_constants(), 1e-3])
        duration = plant.dead_time + 8.0 * slow if plant.stable else 10.0 * max(plant.dead_time, slow)
    duration = check_positive("duration", duration, unit="seconds")
    t = np.linspace(0.0, duration, int(n))
    return StepResponse(t, simulate_response(plant, t, np.full(t.size, float(amplitude))))
