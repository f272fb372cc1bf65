"""Optimisation-based tuning: least load-disturbance IAE subject to ``Ms <= ms_max``.

The load IAE is computed by exact simulation of the practical PID loop (unit load step at
the plant input, the dead time exact) and ``Ms`` on a dense frequency grid of the exact
``G(jw)``; closed-loop stability by the Nyquist argument test. This is the MIGO design of
Åström, Panagopoulos & Hägglund (Automatica 34 (1998) 585) with IAE in place of the
integrated error, solved by :func:`scipy.optimize.minimize` (SLSQP in log-gains, several
starts, Nelder–Mead on a penalty as fallback).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from relaytune._validation import check_choice, check_positive
from relaytune.exceptions import InvalidParameterError
from relaytune.plants import Plant, UnstableFOPDT
from relaytune.relay import PID
from relaytune.tuning._fastsim import LoadStepSimulator
from relaytune.tuning.closed_loop import loop_horizon
from relaytune.tuning.robustness import _open_loop_counts, frequency_grid, is_stable, plant_sign

__all__ = ["OptimizationResult", "optimize_pid"]

#: derivative filter: tf = td / N
FILTER_RATIO = 10.0
#: samples of one load-step simulation inside the optimiser
OPT_STEPS = 5000


@dataclass(frozen=True, slots=True)
class OptimizationResult:
    """The Ms-constrained IAE-optimal controller (parallel form).

    Attributes
    ----------
    kp, ki, kd, tf : float
        Parallel-form gains and derivative filter time constant (s), ``tf = kd/(N kp)``.
    iae : float
        Load-step IAE found by the optimiser (unit step at the plant input).
    ms : float
        Maximum sensitivity on the optimisation grid.
    ms_max : float
        The constraint.
    controller : {'pi', 'pid'}
    success : bool
        True if a feasible (``ms <= ms_max``, stable) optimum was found.
    evaluations : int
        Number of closed-loop simulations.
    message : str
    """

    kp: float
    ki: float
    kd: float
    tf: float
    iae: float
    ms: float
    ms_max: float
    controller: str
    success: bool
    evaluations: int
    message: str

    def pid(self) -> PID:
        """The controller as a :class:`relaytune.relay.PID`."""
        return PID(kp=self.kp, ki=self.ki, kd=self.kd, tf=self.tf)


class _Problem:
    """Objective and constraint in log-gains, with a cache of evaluated points."""

    def __init__(self, plant: Plant, ms_max: float, controller: str, filter_ratio: float,
                 sim: LoadStepSimulator) -> None:
        self.plant = plant
        self.ms_max = ms_max
        self.nvar = 3 if controller == "pid" else 2
        self.N = filter_ratio
        self.w = frequency_grid(plant, points_per_decade=400)
        self.g = plant.frequency_response(self.w)
        self.sign = plant_sign(plant)
        self.sim = sim
        self.cache: dict[tuple[float, ...], tuple[float, float]] = {}
        self.evaluations = 0

    def gains(self, x: np.ndarray) -> tuple[float, float, float, float]:
        kp = self.sign * math.exp(x[0])
        ki = self.sign * math.exp(x[1])
        kd = self.sign * math.exp(x[2]) if self.nvar == 3 else 0.0
        tf = abs(kd / (self.N * kp)) if kd else 0.0
        return kp, ki, kd, tf

    def evaluate(self, x: np.ndarray) -> tuple[float, float]:
        key = tuple(np.round(np.asarray(x, dtype=float), 12))
        if key in self.cache:
            return self.cache[key]
        kp, ki, kd, tf = self.gains(x)
        s = 1j * self.w
        loop = (kp + ki / s + kd * s / (tf * s + 1.0)) * self.g
        ms = float(np.max(1.0 / np.abs(1.0 + loop)))
        rhp, n0 = _open_loop_counts(self.plant, PID(kp=kp, ki=ki, kd=kd, tf=tf))
        if not is_stable(self.w, loop, rhp, n0):
            out = (1e6, max(ms, 1e3))
        else:
            self.evaluations += 1
            iae = self.sim.iae(PID(kp=kp, ki=ki, kd=kd, tf=tf))
            out = (iae if math.isfinite(iae) else 1e6, ms)
        self.cache[key] = out
        return out

    def objective(self, x: np.ndarray) -> float:
        return math.log(self.evaluate(x)[0])

    def constraint(self, x: np.ndarray) -> float:
        return self.ms_max - self.evaluate(x)[1]

    def penalised(self, x: np.ndarray) -> float:
        iae, ms = self.evaluate(x)
        return math.log(iae) + 50.0 * max(0.0, ms - self.ms_max)


def _feasible_start(prob: _Problem, kp: float, ki: float, kd: float) -> np.ndarray | None:
    """Log-gains of (kp, ki, kd) scaled down until stable with ``Ms <= ms_max``."""
    vals = [abs(kp), abs(ki), abs(kd)][: prob.nvar]
    if prob.nvar == 3 and vals[2] == 0.0:
        vals[2] = 0.1 * abs(kp) * abs(kp / ki) / 4.0
    if any(v <= 0 or not math.isfinite(v) for v in vals):
        return None
    x0 = np.log(vals)
    # lower loop gain and integral action together (moves L away from -1 on stable plants);
    # failing that, less integral action only, or more gain (open-loop unstable plants)
    steps = ([0.08, 0.16, 0.08], [0.0, 0.2, 0.0], [-0.08, 0.1, -0.04])
    for step in steps:
        for k in range(40):
            x = x0 - np.array(step[: prob.nvar]) * k
            if prob.constraint(x) >= 0 and prob.evaluate(x)[0] < 1e6:
                return x
    return None


def optimize_pid(
    plant: Plant,
    *,
    ms_max: float = 1.6,
    controller: str = "pid",
    filter_ratio: float = FILTER_RATIO,
    initial: tuple[float, float, float] | None = None,
) -> OptimizationResult:
    """Minimise the load-disturbance IAE subject to ``Ms <= ms_max``.

    Parameters
    ----------
    plant : Plant
        Any relaytune plant (true plant or identified model).
    ms_max : float
        Upper bound on the maximum sensitivity; > 1 (1.4 robust ... 2.0 aggressive).
    controller : {'pid', 'pi'}
        Controller structure.
    filter_ratio : float
        ``N`` of the derivative filter ``tf = kd / (N kp)``; > 0.
    initial : (kp, ki, kd), optional
        A starting controller (parallel form); default: AMIGO on the plant when it is an
        FOPDT/SOPDT/IPDT/IFOPDT model, otherwise Ziegler–Nichols on its exact ultimate
        point, each scaled down until feasible.

    Returns
    -------
    OptimizationResult

    Raises
    ------
    InvalidParameterError
        For bad arguments, or when no feasible starting controller exists.

    Notes
    -----
    The load IAE is simulated over :func:`~relaytune.tuning.closed_loop.loop_horizon` of
    the starting controller with 5000 samples; its discretisation error (< 1 %) is the
    same for all candidates. Several local searches start from the given controller and
    from more and less aggressive versions of it; the best feasible one is returned.

    Examples
    --------
    >>> from relaytune.plants import FOPDT
    >>> res = optimize_pid(FOPDT(gain=1.0, time_constant=1.0, dead_time=1.0), controller="pi")
    >>> res.success, round(res.ms, 2) <= 1.6
    (True, True)
    """
    if not isinstance(plant, Plant):
        raise InvalidParameterError(f"`plant` must be a relaytune Plant; got {type(plant).__name__}.")
    ms_max = check_positive("ms_max", ms_max)
    if ms_max <= 1.0:
        raise InvalidParameterError(f"`ms_max` must be > 1 (Ms >= 1 for every loop); got {ms_max}.")
    controller = check_choice("controller", controller, ("pi", "pid"))
    filter_ratio = check_positive("filter_ratio", filter_ratio)
    from scipy.optimize import minimize

    start = _initial_gains(plant, controller) if initial is None else initial
    kp0, ki0, kd0 = (float(v) for v in start)
    if ki0 == 0:
        raise InvalidParameterError("`initial` needs integral action (ki != 0).")
    init_pid = PID(kp=kp0, ki=ki0, kd=kd0 if controller == "pid" else 0.0)
    horizon = loop_horizon(plant, init_pid)
    sim = LoadStepSimulator(plant, horizon / OPT_STEPS, horizon)
    prob = _Problem(plant, ms_max, controller, filter_ratio, sim)
    x0 = _feasible_start(prob, kp0, ki0, kd0 if controller == "pid" else 0.0)
    if x0 is None:
        raise InvalidParameterError(
            f"no stabilising starting controller with Ms <= {ms_max} was found for `plant` "
            f"{plant.spec}; pass `initial=(kp, ki, kd)` or relax `ms_max`."
        )
    starts = [x0, x0 + np.array([0.5, 0.7, 0.3][: prob.nvar]),
              x0 + np.array([0.3, 0.2, -1.0][: prob.nvar])]
    cons = [{"type": "ineq", "fun": prob.constraint}]
    tol = ms_max * (1.0 + 1e-4)
    best: tuple[float, np.ndarray] | None = None
    for xs in starts:
        res = minimize(prob.objective, xs, method="SLSQP", constraints=cons,
                       bounds=[(v - 8.0, v + 8.0) for v in x0],
                       options={"maxiter": 40, "ftol": 1e-6, "eps": 1e-4})
        iae, ms = prob.evaluate(np.asarray(res.x))
        if ms <= tol and iae < 1e6 and (best is None or iae < best[0]):
            best = (iae, np.asarray(res.x))
        if best is not None and res.status == 0:
            break
    if best is None:
        # SLSQP never ended feasible: minimise a penalised objective instead
        nm = minimize(prob.penalised, x0, method="Nelder-Mead",
                      options={"xatol": 1e-4, "fatol": 1e-6, "maxfev": 800})
        iae, ms = prob.evaluate(np.asarray(nm.x))
        if ms <= tol and iae < 1e6:
            best = (iae, np.asarray(nm.x))
    if best is None:
        best = (prob.evaluate(x0)[0], x0)
        ok, msg = False, "no local search ended feasible; returned the feasible start"
    else:
        ok, msg = True, "SLSQP in log-gains from a feasible start"
    kp, ki, kd, tf = prob.gains(best[1])
    return OptimizationResult(kp=kp, ki=ki, kd=kd, tf=tf, iae=best[0],
                              ms=prob.evaluate(best[1])[1], ms_max=ms_max,
                              controller=controller, success=ok,
                              evaluations=prob.evaluations, message=msg)


def _initial_gains(plant: Plant, controller: str) -> tuple[float, float, float]:
    from relaytune.tuning.rules_model import model_rule_gains
    from relaytune.tuning.rules_ultimate import ultimate_rule_gains

    try:
        g = model_rule_gains("amigo", plant, controller).parallel()
        return g.kp, g.ki, g.kd
    except InvalidParameterError:
        pass
    if isinstance(plant, UnstableFOPDT):
        # Skogestad (2003) treats an unstable lag as an integrator k' = K/T1 at the crossover
        k, L = plant.gain / plant.time_constant, max(plant.dead_time, 1e-3 * plant.time_constant)
        kc, ti = 1.0 / (k * 2.0 * L), 8.0 * L
        return kc, kc / ti, (kc * L / 3.0 if controller == "pid" else 0.0)
    try:
        ku, pu = plant.ultimate_point()
    except InvalidParameterError:
        raise InvalidParameterError(
            f"`plant` {plant.spec} has no phase crossover and no standard model form; pass "
            "`initial=(kp, ki, kd)`."
        ) from None
    sign = plant_sign(plant)
    g = ultimate_rule_gains("tl", ku, pu, controller).parallel()
    return sign * g.kp, sign * g.ki, sign * g.kd


