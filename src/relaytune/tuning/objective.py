"""What the optimiser evaluates for one candidate PID: robustness, performance, noise.

A candidate is a point ``x`` in log-gains (``log|kp|, log|ki|[, log|kd|]``, plus the
setpoint weight ``b`` in ``[0, 1]`` when the goal leaves it free). For each one the
:class:`DesignProblem` computes, under the :class:`~relaytune.tuning.LoopConditions`:

* ``Ms`` and closed-loop stability on the exact frequency response, of the sampled loop
  when a sample time is given (:mod:`relaytune.tuning.sampled`);
* the load-step IAE and, when the goal needs them, the set-point IAE and overshoot, by
  exact simulation of the discrete PID (with its limits and anti-windup) on the plant,
  normalised by the step size;
* the standard deviation of ``u`` caused by the measurement noise (sampled loop only).

The derivative filter is ``tf = max(kd/(N kp), h)``: never faster than the controller
samples.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from relaytune.plants import Plant
from relaytune.relay import PID
from relaytune.tuning._fastsim import StepSimulator
from relaytune.tuning.conditions import LoopConditions
from relaytune.tuning.robustness import LoopAnalysis, plant_sign

__all__ = ["Candidate", "DesignProblem"]

#: value standing for "infeasible" in the objective (its log is what the optimiser sees)
BAD = 1e6


@dataclass(frozen=True, slots=True)
class Candidate:
    """Everything the optimiser knows about one controller."""

    iae_load: float
    iae_setpoint: float
    overshoot: float
    ms: float
    u_noise: float
    stable: bool


class DesignProblem:
    """Objective and constraints of the Ms-constrained design, with a cache of evaluations.

    Parameters
    ----------
    plant : Plant
        The model designed on.
    conditions : LoopConditions
        The loop as it runs (sample time, limits, steps, goal, noise).
    controller : {'pi', 'pid'}
        Structure.
    filter_ratio : float
        ``N`` of ``tf = kd/(N kp)``.
    ms_max : float
        The robustness bound.
    horizon : float
        Length of each simulated test in seconds.
    sample_time : float or None
        The period the analysis and simulation use (None: continuous loop, simulated at
        ``horizon / steps``).
    steps : int
        Samples of one simulated test for a continuous loop.
    """

    def __init__(self, plant: Plant, conditions: LoopConditions, controller: str,
                 filter_ratio: float, ms_max: float, horizon: float,
                 sample_time: float | None, steps: int) -> None:
        self.plant = plant
        self.cond = conditions
        self.ms_max = ms_max
        self.N = filter_ratio
        self.h = sample_time
        self.n_gains = 3 if controller == "pid" else 2
        self.free_b = conditions.goal != "load" and conditions.setpoint_weight is None
        self.b_fixed = 1.0 if conditions.setpoint_weight is None else conditions.setpoint_weight
        self.sign = plant_sign(plant)
        self.analysis = LoopAnalysis(plant, sample_time, points_per_decade=400)
        dt = sample_time if sample_time is not None else horizon / steps
        self.sim = StepSimulator(plant, dt, horizon)
        self.dt = dt
        self.sp, self.ld = conditions.steps(plant)
        self.limits = conditions.deviation_limits
        self.overshoot_max = conditions.overshoot_bound
        self.needs_setpoint = conditions.goal == "setpoint" or self.overshoot_max is not None
        rng = conditions.input_range
        self.noise_max = (conditions.noise_share * rng
                          if (rng is not None and conditions.noise_std > 0 and sample_time is not None)
                          else None)
        self._noise_w: NDArray[np.float64] | None = None
        self._noise_g: NDArray[np.complex128] | None = None
        if conditions.noise_std > 0 and sample_time is not None:
            from relaytune.tuning.sampled import SampledPlant, noise_grid

            self._noise_w = noise_grid(sample_time)
            self._noise_g = SampledPlant(plant, sample_time)(self._noise_w)
        self.cache: dict[tuple[float, ...], Candidate] = {}
        self.evaluations = 0

    @property
    def nvar(self) -> int:
        """Number of optimisation variables."""
        return self.n_gains + (1 if self.free_b else 0)

    # ---- candidate -> controller ----------------------------------------------------
    def pid(self, x: NDArray[np.float64]) -> PID:
        """The controller at `x` (deviation-loop limits, tf never below the sample time)."""
        kp = self.sign * math.exp(x[0])
        ki = self.sign * math.exp(x[1])
        kd = self.sign * math.exp(x[2]) if self.n_gains == 3 else 0.0
        tf = abs(kd / (self.N * kp)) if kd else 0.0
        if kd and self.h is not None:
            tf = max(tf, self.h)
        b = float(np.clip(x[self.n_gains], 0.0, 1.0)) if self.free_b else self.b_fixed
        return PID(kp=kp, ki=ki, kd=kd, tf=tf, setpoint_weight=b, output_limits=self.limits)

    def u_noise(self, pid: PID) -> float:
        """Predicted std of ``u`` from the measurement noise (0 without noise or sampling)."""
        if self._noise_w is None or self._noise_g is None or self.h is None:
            return 0.0
        from relaytune.tuning.sampled import sampled_controller_response

        c = sampled_controller_response(pid, self.h, self._noise_w)
        gain = math.sqrt(float(np.mean(np.abs(c / (1.0 + c * self._noise_g)) ** 2)))
        return gain * self.cond.noise_std

    # ---- evaluation ----------------------------------------------------------------
    def evaluate(self, x: NDArray[np.float64]) -> Candidate:
        """The candidate at `x` (cached)."""
        key = tuple(np.round(np.asarray(x, dtype=float), 12))
        hit = self.cache.get(key)
        if hit is not None:
            return hit
        pid = self.pid(np.asarray(x, dtype=float))
        loop = self.analysis.loop(pid)
        ms = float(np.max(1.0 / np.abs(1.0 + loop)))
        if not self.analysis.stable(pid, loop):
            out = Candidate(BAD, BAD, BAD, max(ms, 1e3), BAD, False)
        else:
            self.evaluations += 1
            iae_ld = self._load_iae(pid)
            iae_sp, over = (self._setpoint(pid) if self.needs_setpoint else (math.nan, math.nan))
            out = Candidate(iae_ld, iae_sp, over, ms, self.u_noise(pid), True)
        self.cache[key] = out
        return out

    def _load_iae(self, pid: PID) -> float:
        y = self.sim.run(pid, load_step=self.ld)[0]
        if not np.all(np.isfinite(y)):
            return BAD
        val = float(np.trapezoid(np.abs(y), dx=self.dt)) / abs(self.ld)
        return val if math.isfinite(val) else BAD

    def _setpoint(self, pid: PID) -> tuple[float, float]:
        y = self.sim.run(pid, setpoint_step=self.sp)[0]
        if not np.all(np.isfinite(y)):
            return BAD, BAD
        yn = y / self.sp
        iae = float(np.trapezoid(np.abs(1.0 - yn), dx=self.dt))
        return iae, max(float(np.max(yn)) - 1.0, 0.0)

    # ---- what the optimiser sees -------------------------------------------------------
    def objective_value(self, c: Candidate) -> float:
        """The goal's IAE of a candidate (load IAE unless the goal is 'setpoint')."""
        return c.iae_setpoint if self.cond.goal == "setpoint" else c.iae_load

    def objective(self, x: NDArray[np.float64]) -> float:
        """log of the goal's IAE."""
        v = self.objective_value(self.evaluate(x))
        return math.log(min(max(v, 1e-300), BAD)) if math.isfinite(v) else math.log(BAD)

    def constraints(self, x: NDArray[np.float64]) -> NDArray[np.float64]:
        """Constraint values, all ``>= 0`` when feasible (Ms, overshoot, noise), relative."""
        c = self.evaluate(x)
        out = [self.ms_max - c.ms]
        if self.overshoot_max is not None:
            over = c.overshoot if math.isfinite(c.overshoot) else BAD
            out.append((self.overshoot_max - over) * 2.0)
        if self.noise_max is not None:
            out.append(1.0 - c.u_noise / self.noise_max)
        return np.asarray(out, dtype=float)

    def feasible(self, x: NDArray[np.float64], *, rtol: float = 1e-4) -> bool:
        """True if every constraint holds (Ms to `rtol`) and the loop is stable."""
        c = self.evaluate(x)
        if not c.stable or self.objective_value(c) >= BAD:
            return False
        scale = self.ms_max if math.isfinite(self.ms_max) else 1.0
        return bool(np.all(self.constraints(x) >= -rtol * scale))

    def penalised(self, x: NDArray[np.float64]) -> float:
        """Objective plus a steep penalty on constraint violations (Nelder–Mead fallback)."""
        viol = float(np.sum(np.maximum(0.0, -self.constraints(x))))
        return self.objective(x) + 50.0 * viol
