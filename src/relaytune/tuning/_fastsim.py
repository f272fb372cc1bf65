"""Repeated step simulations of one plant without re-discretising it every time.

:func:`relaytune.relay.simulate_relay_experiment` discretises the plant (matrix
exponentials) on every call, which dominates the cost inside an optimiser that changes
only the PID. This helper discretises once and then drives the same loop kernel the
public simulator uses (``relay.experiment._run_single``), so results are identical; a test
checks that against the public function.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from relaytune.plants import Plant
from relaytune.plants._discretize import discretize
from relaytune.relay import PID
from relaytune.relay.experiment import _run_single


class StepSimulator:
    """Closed loop of one plant with a PID (no relay): setpoint or load step at ``t = 0``."""

    __slots__ = ("_disc", "_empty", "dt", "n_steps")

    def __init__(self, plant: Plant, dt: float, duration: float) -> None:
        self._disc = discretize(plant.state_space(), dt)
        self.dt = float(dt)
        self.n_steps = int(round(duration / dt)) + 1
        self._empty = np.zeros(0)

    def time(self) -> NDArray[np.float64]:
        """Sample times in seconds."""
        return np.arange(self.n_steps, dtype=np.float64) * self.dt

    def run(self, pid: PID, *, setpoint_step: float = 0.0,
            load_step: float = 0.0) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Noise-free output and plant input (NaN after a divergence)."""
        sp = (0.0, setpoint_step) if setpoint_step else None
        ld = (0.0, load_step) if load_step else None
        out = _run_single(self._disc, self.n_steps, None, pid, 0.0, 0.0, 0.0, sp, ld,
                          self._empty, 0.0, 0)
        return out[1], out[2]


class LoadStepSimulator(StepSimulator):
    """Unit load step at ``t = 0``: integrated absolute error for any PID on one plant."""

    __slots__ = ()

    def iae(self, pid: PID) -> float:
        """``∫|y| dt`` by the trapezoidal rule; inf if the loop diverged."""
        y = self.run(pid, load_step=1.0)[0]
        if not np.all(np.isfinite(y)):
            return float("inf")
        return float(np.trapezoid(np.abs(y), dx=self.dt))
