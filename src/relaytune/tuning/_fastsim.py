"""Repeated load-step simulations of one plant without re-discretising it every time.

:func:`relaytune.relay.simulate_relay_experiment` discretises the plant (matrix
exponentials) on every call, which dominates the cost inside an optimiser that changes
only the PID. This helper discretises once and then drives the same loop kernel the
public simulator uses (``relay.experiment._run_single``), so results are identical; a test
checks that against the public function.
"""

from __future__ import annotations

import numpy as np

from relaytune.plants import Plant
from relaytune.plants._discretize import discretize
from relaytune.relay import PID
from relaytune.relay.experiment import _run_single


class LoadStepSimulator:
    """Unit load step at ``t = 0``: integrated absolute error for any PID on one plant."""

    __slots__ = ("_disc", "_empty", "dt", "n_steps")

    def __init__(self, plant: Plant, dt: float, duration: float) -> None:
        self._disc = discretize(plant.state_space(), dt)
        self.dt = float(dt)
        self.n_steps = int(round(duration / dt)) + 1
        self._empty = np.zeros(0)

    def response(self, pid: PID) -> np.ndarray:
        """Output deviation ``y(t)`` (NaN after a divergence)."""
        out = _run_single(self._disc, self.n_steps, None, pid, 0.0, 0.0, 0.0, None,
                          (0.0, 1.0), self._empty, 0.0, 0)
        return out[1]

    def iae(self, pid: PID) -> float:
        """``∫|y| dt`` by the trapezoidal rule; inf if the loop diverged."""
        y = self.response(pid)
        if not np.all(np.isfinite(y)):
            return float("inf")
        return float(np.trapezoid(np.abs(y), dx=self.dt))
