"""Closed-loop step tests of one plant under many PIDs, discretised once.

:func:`~relaytune.relay.simulate_relay_experiment` with ``relay=None`` simulates a
PID loop exactly, but discretises the plant (matrix exponentials) on every call,
which dominates inside an optimiser that changes only the PID.
:class:`ClosedLoopSimulator` discretises once and then runs the same engine loop,
so its responses equal those of ``simulate_relay_experiment(plant, None, pid=pid,
dt=dt, duration=duration, setpoint_step=(0, size))`` bit for bit.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from relaytune._engine.layout import DIVERGED
from relaytune._validation import as_float, check_positive
from relaytune.exceptions import InvalidParameterError
from relaytune.plants import Plant
from relaytune.plants._discretize import discretize
from relaytune.relay._runner import run_single
from relaytune.relay.experiment import MAX_STEPS, step_count
from relaytune.relay.pid import PID

__all__ = ["ClosedLoopSimulator", "StepTest"]


@dataclass(frozen=True, slots=True)
class StepTest:
    """One simulated step test of :class:`ClosedLoopSimulator`.

    Attributes
    ----------
    t : ndarray
        Sample times in seconds (shared by every test of one simulator).
    y : ndarray
        Noise-free plant output (NaN from a divergence on).
    u : ndarray
        Plant input (the PID output, clipped to its limits).
    diverged : bool
        The loop left +-1e12 (an unstable loop).
    """

    t: NDArray[np.float64]
    y: NDArray[np.float64]
    u: NDArray[np.float64]
    diverged: bool


class ClosedLoopSimulator:
    """Closed loop of one plant with a PID (no relay): setpoint or load steps at ``t = 0``.

    Parameters
    ----------
    plant : Plant
        The process.
    dt : float
        Sample interval in seconds.
    duration : float
        Length of each response in seconds.

    Examples
    --------
    >>> from relaytune.plants import FOPDT
    >>> from relaytune.relay import PID, ClosedLoopSimulator
    >>> sim = ClosedLoopSimulator(FOPDT(2.0, 1.0, 0.0), dt=0.001, duration=20.0)
    >>> test = sim.simulate_step(PID(kp=1.5, ki=0.0, kd=0.0), load_step=0.4)
    >>> round(float(test.y[-1]), 6)        # P control: K d / (1 + K kp) = 0.8 / 4
    0.2
    """

    __slots__ = ("_disc", "_empty", "_t", "dt", "n_steps", "plant")

    def __init__(self, plant: Plant, dt: float, duration: float) -> None:
        if not isinstance(plant, Plant):
            raise InvalidParameterError(
                f"`plant` must be a relaytune Plant; got {type(plant).__name__}.")
        self.dt = check_positive("dt", dt, unit="seconds")
        duration = check_positive("duration", duration, unit="seconds")
        self.n_steps = step_count(duration, self.dt, limit=MAX_STEPS)
        self.plant = plant
        self._disc = discretize(plant.state_space(), self.dt)
        self._empty = np.zeros(0)
        self._t = np.arange(self.n_steps, dtype=np.float64) * self.dt
        self._t.setflags(write=False)

    @property
    def t(self) -> NDArray[np.float64]:
        """Sample times in seconds (read-only)."""
        return self._t

    def simulate_step(self, pid: PID, *, setpoint_step: float = 0.0,
                      load_step: float = 0.0) -> StepTest:
        """Response to a setpoint step and/or a load step (plant-input units) at ``t = 0``.

        Parameters
        ----------
        pid : PID
            The controller (its limits, weights and anti-windup apply).
        setpoint_step : float
            Size of the setpoint step (output units); 0 for none.
        load_step : float
            Size of the step added to the plant input; 0 for none.

        Returns
        -------
        StepTest
        """
        if not isinstance(pid, PID):
            raise InvalidParameterError(f"`pid` must be a PID; got {type(pid).__name__}.")
        sp_size = as_float("setpoint_step", setpoint_step)
        ld_size = as_float("load_step", load_step)
        sp = (0.0, sp_size) if sp_size else None
        ld = (0.0, ld_size) if ld_size else None
        _, y_true, u, _, status, _, _ = run_single(
            self._disc, self.n_steps, None, pid, 0.0, 0.0, 0.0, sp, ld, self._empty, 0.0, 0)
        return StepTest(t=self._t, y=y_true, u=u, diverged=status == DIVERGED)
