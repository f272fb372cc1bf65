"""Repeated step simulations of one plant without re-discretising it every time.

A thin layer over :class:`relaytune.relay.ClosedLoopSimulator` (the public simulator,
which discretises once and runs the same engine loop as
:func:`relaytune.relay.simulate_relay_experiment`, so results are identical; a test
checks that against the public function).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from relaytune.plants import Plant
from relaytune.relay import PID, ClosedLoopSimulator


class StepSimulator:
    """Closed loop of one plant with a PID (no relay): setpoint or load step at ``t = 0``."""

    __slots__ = ("_sim", "dt", "n_steps")

    def __init__(self, plant: Plant, dt: float, duration: float) -> None:
        self._sim = ClosedLoopSimulator(plant, dt, duration)
        self.dt = self._sim.dt
        self.n_steps = self._sim.n_steps

    def time(self) -> NDArray[np.float64]:
        """Sample times in seconds."""
        return np.arange(self.n_steps, dtype=np.float64) * self.dt

    def run(self, pid: PID, *, setpoint_step: float = 0.0,
            load_step: float = 0.0) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Noise-free output and plant input (NaN after a divergence)."""
        test = self._sim.simulate_step(pid, setpoint_step=setpoint_step, load_step=load_step)
        return test.y, test.u


class LoadStepSimulator(StepSimulator):
    """Unit load step at ``t = 0``: integrated absolute error for any PID on one plant."""

    __slots__ = ()

    def iae(self, pid: PID) -> float:
        """``∫|y| dt`` by the trapezoidal rule; inf if the loop diverged."""
        y = self.run(pid, load_step=1.0)[0]
        if not np.all(np.isfinite(y)):
            return float("inf")
        return float(np.trapezoid(np.abs(y), dx=self.dt))
