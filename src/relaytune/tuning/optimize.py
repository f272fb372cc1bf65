"""Optimisation-based tuning: the best PID for a goal subject to ``Ms <= ms_max``.

The default goal is the least load-disturbance IAE (the MIGO design of Åström,
Panagopoulos & Hägglund, Automatica 34 (1998) 585, with IAE in place of the integrated
error). The load IAE is that of a load step at the plant input, which an integrating
process rejects too (the controller's integrator cancels it); it is normalised by the
step size. Candidates are evaluated by :class:`~relaytune.tuning.objective.DesignProblem`
(exact simulation of the discrete PID, exact frequency response, the sampled loop when a
sample time is given) and searched by :func:`scipy.optimize.minimize` (SLSQP in
log-gains from a feasible start, several starts, Nelder–Mead on a penalty as fallback).

Goals 'setpoint' and 'no-overshoot' (:data:`~relaytune.tuning.GOALS`) start from the
load optimum: with the setpoint weight ``b`` free, the largest ``b`` that meets the
overshoot bound is found first (``b`` does not change the load response, so for
'no-overshoot' that is already optimal when it exists); otherwise, or for 'setpoint', the
gains and ``b`` are optimised together under the overshoot bound.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from relaytune._validation import check_choice, check_positive
from relaytune.exceptions import InvalidParameterError, NoCrossoverError, NotApplicableError
from relaytune.plants import Plant, UnstableFOPDT
from relaytune.relay import PID
from relaytune.tuning.closed_loop import loop_horizon
from relaytune.tuning.conditions import LoopConditions
from relaytune.tuning.objective import DesignProblem
from relaytune.tuning.robustness import plant_sign

__all__ = ["OptimizationResult", "design_sample_time", "least_ms", "optimize_pid",
           "setpoint_weight_for"]

#: derivative filter: tf = td / N
FILTER_RATIO = 10.0
#: samples of one load-step simulation inside the optimiser (continuous loop)
OPT_STEPS = 5000
#: a sampled loop whose test would need more samples than this is designed as continuous
#: (the period is then below 1e-5 of the loop's horizon: its effect is below the
#: optimiser's resolution)
MAX_SAMPLED_STEPS = 100_000


@dataclass(frozen=True, slots=True)
class OptimizationResult:
    """The optimal controller for a goal (parallel form).

    Attributes
    ----------
    kp, ki, kd, tf : float
        Parallel-form gains and derivative filter time constant (s),
        ``tf = max(kd/(N kp), sample_time)``.
    iae : float
        The goal's IAE per unit step found by the optimiser: the load IAE (unit load at
        the plant input) for 'load' and 'no-overshoot', the set-point IAE for 'setpoint'.
    ms : float
        Maximum sensitivity on the optimisation grid (of the sampled loop when sampled).
    ms_max : float
        The constraint.
    controller : {'pi', 'pid'}
    success : bool
        True if a feasible optimum was found (every constraint met, loop stable).
    evaluations : int
        Number of closed-loop simulations.
    message : str
    setpoint_weight : float
        The setpoint weight ``b`` (chosen by the optimiser when the goal left it free).
    iae_load, iae_setpoint, overshoot : float
        Load IAE, set-point IAE (per unit step) and set-point overshoot (fraction) of
        the result (NaN where the goal did not simulate them).
    u_noise : float
        Predicted standard deviation of ``u`` from the measurement noise (0 without).
    goal : str
        The goal optimised for.
    sample_time : float or None
        The controller period the design used (None: continuous).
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
    setpoint_weight: float = 1.0
    iae_load: float = math.nan
    iae_setpoint: float = math.nan
    overshoot: float = math.nan
    u_noise: float = 0.0
    goal: str = "load"
    sample_time: float | None = None

    def pid(self) -> PID:
        """The controller as a :class:`relaytune.relay.PID`."""
        return PID(kp=self.kp, ki=self.ki, kd=self.kd, tf=self.tf,
                   setpoint_weight=self.setpoint_weight)


def _scaled_start(prob: DesignProblem, x0: np.ndarray) -> np.ndarray | None:
    """`x0` with its gains scaled down (or up) until every constraint holds, or None."""
    n = prob.n_gains
    # lower loop gain and integral action together (moves L away from -1 on stable plants);
    # failing that, less integral action only, or more gain (open-loop unstable plants)
    steps = ([0.08, 0.16, 0.08], [0.0, 0.2, 0.0], [-0.08, 0.1, -0.04])
    for step in steps:
        for k in range(40):
            x = x0.copy()
            x[:n] = x0[:n] - np.array(step[:n]) * k
            if prob.feasible(x, rtol=0.0):
                return x
    return None


def _start_vector(prob: DesignProblem, kp: float, ki: float, kd: float) -> np.ndarray | None:
    vals = [abs(kp), abs(ki), abs(kd)][: prob.n_gains]
    if prob.n_gains == 3 and vals[2] == 0.0:
        vals[2] = 0.1 * abs(kp) * abs(kp / ki) / 4.0
    if any(v <= 0 or not math.isfinite(v) for v in vals):
        return None
    x = np.log(vals)
    return np.append(x, 0.0) if prob.free_b else x


def _search(prob: DesignProblem, x0: np.ndarray) -> tuple[np.ndarray, bool]:
    """Best feasible point of several SLSQP runs from the feasible `x0` (or `x0` itself)."""
    from scipy.optimize import minimize

    n = prob.n_gains
    bounds = [(v - 8.0, v + 8.0) for v in x0[:n]] + ([(0.0, 1.0)] if prob.free_b else [])
    kicks = [np.zeros(prob.nvar)]
    for step in ([0.5, 0.7, 0.3], [0.3, 0.2, -1.0]):
        kicks.append(np.array(step[:n] + ([0.0] if prob.free_b else [])))
    cons = [{"type": "ineq", "fun": prob.constraints}]
    best: tuple[float, np.ndarray] | None = None
    if prob.feasible(x0):
        best = (prob.objective(x0), x0)
    for kick in kicks:
        xs = x0 + kick
        res = minimize(prob.objective, xs, method="SLSQP", constraints=cons, bounds=bounds,
                       options={"maxiter": 40, "ftol": 1e-6, "eps": 1e-4})
        x = np.asarray(res.x)
        if prob.feasible(x) and (best is None or prob.objective(x) < best[0]):
            best = (prob.objective(x), x)
        if best is not None and res.status == 0 and best[1] is x:
            break
    if best is None or best[1] is x0:
        # SLSQP never improved on the start: minimise a penalised objective instead
        nm = minimize(prob.penalised, x0, method="Nelder-Mead",
                      options={"xatol": 1e-4, "fatol": 1e-6, "maxfev": 800})
        x = np.clip(np.asarray(nm.x), [b[0] for b in bounds], [b[1] for b in bounds])
        if prob.feasible(x) and (best is None or prob.objective(x) < best[0]):
            best = (prob.objective(x), x)
    if best is None:
        return x0, False
    return best[1], True


def _largest_weight(prob: DesignProblem, x: np.ndarray) -> np.ndarray | None:
    """`x` with the largest setpoint weight in [0, 1] that meets the overshoot bound."""
    n = prob.n_gains

    def at(b: float) -> np.ndarray:
        y = x.copy()
        y[n] = b
        return y

    if prob.feasible(at(1.0), rtol=0.0):
        return at(1.0)
    if not prob.feasible(at(0.0), rtol=0.0):
        return None
    lo, hi = 0.0, 1.0
    for _ in range(14):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if prob.feasible(at(mid), rtol=0.0) else (lo, mid)
    return at(lo)


def design_sample_time(h: float | None, horizon: float) -> float | None:
    """The period a design at `h` simulates and analyses (None: treated as continuous).

    A period below ``horizon / MAX_SAMPLED_STEPS`` is too fine to matter to a loop of that
    horizon; the design is then continuous (and says so).
    """
    if h is None or horizon / h > MAX_SAMPLED_STEPS:
        return None
    return h


def _most_robust(prob: DesignProblem, x0: np.ndarray) -> tuple[float, np.ndarray]:
    """(Ms, point) of the most robust stabilising controller near `x0` (Nelder–Mead on Ms).

    The fallback when scaling the starting controller finds nothing feasible (open-loop
    unstable plants, tight Ms targets): the search on Ms alone either reaches the bound or
    shows how close the plant lets a PID come to it.
    """
    from scipy.optimize import minimize

    n = prob.n_gains

    def ms(x: np.ndarray) -> float:
        y = x0.copy()
        y[:n] = x
        pid = prob.pid(y)
        loop = prob.analysis.loop(pid)
        if not prob.analysis.stable(pid, loop):
            return 1e3
        return float(np.max(1.0 / np.abs(1.0 + loop)))

    best = (math.inf, x0)
    for shift in (0.0, -1.0, 1.0):
        res = minimize(ms, x0[:n] + shift, method="Nelder-Mead",
                       options={"xatol": 1e-3, "fatol": 1e-4, "maxfev": 400})
        if float(res.fun) < best[0]:
            y = x0.copy()
            y[:n] = res.x
            best = (float(res.fun), y)
    return best if best[0] < 1e3 else (math.inf, x0)


def least_ms(plant: Plant, *, controller: str = "pid", filter_ratio: float = FILTER_RATIO,
             sample_time: float | None = None) -> float:
    """The smallest Ms a stabilising PI/PID reaches on `plant` (a search, for error advice).

    Nelder–Mead on Ms alone, in log-gains, from the default starting controller; inf if
    no stabilising controller was found.

    Examples
    --------
    >>> from relaytune.plants import UnstableFOPDT
    >>> 1.5 < least_ms(UnstableFOPDT(gain=1.0, time_constant=2.0, dead_time=0.5), controller="pi")
    True
    """
    try:
        kp, ki, kd = _initial_gains(plant, controller)
    except NotApplicableError:
        return math.inf
    horizon = loop_horizon(plant, PID(kp=kp, ki=ki, kd=kd if controller == "pid" else 0.0))
    prob = DesignProblem(plant, LoopConditions(sample_time=sample_time), controller,
                         filter_ratio, math.inf, horizon, design_sample_time(sample_time, horizon),
                         OPT_STEPS)
    xs = _start_vector(prob, kp, ki, kd if controller == "pid" else 0.0)
    return math.inf if xs is None else _most_robust(prob, xs)[0]


def setpoint_weight_for(plant: Plant, pid: PID, conditions: LoopConditions,
                        filter_ratio: float) -> float | None:
    """The largest setpoint weight in [0, 1] with which `pid` meets the overshoot bound.

    The gains stay as they are (a rule's); None if even ``b = 0`` overshoots too much.
    ``b`` changes neither the load response nor the robustness.
    """
    horizon = loop_horizon(plant, pid)
    h = design_sample_time(conditions.sample_time, horizon)
    cond = replace(conditions, setpoint_weight=None,
                   goal="no-overshoot" if conditions.goal == "load" else conditions.goal)
    controller = "pid" if pid.kd else "pi"
    prob = DesignProblem(plant, cond, controller, filter_ratio, math.inf, horizon, h, OPT_STEPS)
    sign = plant_sign(plant)
    gains = [pid.kp, pid.ki] + ([pid.kd] if pid.kd else [])
    if any(g * sign <= 0 for g in gains):
        return None
    x = _largest_weight(prob, np.append(np.log(np.abs(gains)), 0.0))
    return None if x is None else float(x[prob.n_gains])


def optimize_pid(
    plant: Plant,
    *,
    ms_max: float = 1.6,
    controller: str = "pid",
    filter_ratio: float = FILTER_RATIO,
    initial: tuple[float, float, float] | None = None,
    conditions: LoopConditions | None = None,
) -> OptimizationResult:
    """The best PI/PID for a goal subject to ``Ms <= ms_max`` (default: least load IAE).

    Parameters
    ----------
    plant : Plant or control.TransferFunction
        Any relaytune plant (true plant or identified model); python-control systems are
        converted by :func:`relaytune.plants.as_plant`.
    ms_max : float
        Upper bound on the maximum sensitivity; > 1 (1.4 robust ... 2.0 aggressive).
    controller : {'pid', 'pi'}
        Controller structure.
    filter_ratio : float
        ``N`` of the derivative filter ``tf = kd / (N kp)``; > 0.
    initial : (kp, ki, kd), optional
        A starting controller (parallel form); default: AMIGO on the plant when it is an
        FOPDT/SOPDT/IPDT/IFOPDT model, otherwise Tyreus–Luyben on its exact ultimate
        point, each scaled down until feasible.
    conditions : LoopConditions, optional
        How the loop runs: sample time (the sampled loop is designed exactly, ``tf`` never
        below it), output limits and operating input (honoured in the simulated steps,
        with anti-windup), setpoint weight, measurement noise (its predicted effect on
        ``u`` is kept within ``noise_share`` of the actuator range when the range is
        known), goal and overshoot bound. Default: a continuous loop, goal 'load'.

    Returns
    -------
    OptimizationResult

    Raises
    ------
    InvalidParameterError
        For bad arguments.
    NotApplicableError
        When no stabilising controller meeting the constraints was found from the start,
        or `plant` has neither a standard model form nor a phase crossover to start from
        (pass `initial`).

    Notes
    -----
    The tests are simulated over :func:`~relaytune.tuning.closed_loop.loop_horizon` of
    the starting controller, with 5000 samples for a continuous loop and at the sample
    time for a sampled one; the discretisation error of a continuous design (< 1 %) is
    the same for all candidates.

    Examples
    --------
    >>> from relaytune.plants import FOPDT
    >>> res = optimize_pid(FOPDT(gain=1.0, time_constant=1.0, dead_time=1.0), controller="pi")
    >>> res.success, round(res.ms, 2) <= 1.6
    (True, True)
    """
    from relaytune.plants import as_plant

    plant = as_plant(plant)
    ms_max = check_positive("ms_max", ms_max)
    if ms_max <= 1.0:
        raise InvalidParameterError(f"`ms_max` must be > 1 (Ms >= 1 for every loop); got {ms_max}.")
    controller = check_choice("controller", controller, ("pi", "pid"))
    filter_ratio = check_positive("filter_ratio", filter_ratio)
    cond = LoopConditions() if conditions is None else conditions
    if not isinstance(cond, LoopConditions):
        raise InvalidParameterError(
            f"`conditions` must be a LoopConditions; got {type(cond).__name__}."
        )
    start = _initial_gains(plant, controller) if initial is None else initial
    kp0, ki0, kd0 = (float(v) for v in start)
    if ki0 == 0:
        raise InvalidParameterError("`initial` needs integral action (ki != 0).")
    kd0 = kd0 if controller == "pid" else 0.0
    horizon = loop_horizon(plant, PID(kp=kp0, ki=ki0, kd=kd0))
    h = design_sample_time(cond.sample_time, horizon)

    def problem(c: LoopConditions) -> DesignProblem:
        return DesignProblem(plant, c, controller, filter_ratio, ms_max, horizon, h, OPT_STEPS)

    # stage 1: the load optimum (the whole answer for goal 'load')
    load_cond = cond if cond.goal == "load" else replace(cond, goal="load", max_overshoot=None)
    prob = problem(load_cond)
    xs = _start_vector(prob, kp0, ki0, kd0)
    x0 = None if xs is None else _scaled_start(prob, xs)
    if x0 is None and xs is not None:
        _, xr = _most_robust(prob, xs)
        x0 = xr if prob.feasible(xr, rtol=0.0) else None
    if x0 is None:
        raise NotApplicableError(
            f"no stabilising starting controller with Ms <= {ms_max} was found for `plant` "
            f"{plant.spec}; pass `initial=(kp, ki, kd)` or relax `ms_max`."
        )
    x, ok = _search(prob, x0)
    evaluations = prob.evaluations
    msg = "SLSQP in log-gains from a feasible start"
    if cond.goal != "load":
        final = problem(cond)
        xf = np.append(x, 0.0) if final.free_b else x.copy()
        if final.free_b:
            xb = _largest_weight(final, xf)
            done = xb is not None and cond.goal == "no-overshoot"
            if xb is not None:
                xf = xb
                msg += f"; setpoint weight b = {xf[final.n_gains]:.3g} meets the overshoot bound"
        else:
            done = cond.goal == "no-overshoot" and final.feasible(xf, rtol=0.0)
        if not done:
            if not final.feasible(xf, rtol=0.0):
                start_f = _scaled_start(final, xf)
                if start_f is None:
                    raise NotApplicableError(
                        f"no controller meets the set-point overshoot bound "
                        f"{100 * (final.overshoot_max or 0):g} % with Ms <= {ms_max:g} on "
                        f"`plant` {plant.spec}; raise `max_overshoot` or use goal='load'."
                    )
                xf = start_f
                msg += "; gains detuned to meet the overshoot bound"
            xf, ok = _search(final, xf)
        evaluations += final.evaluations
        prob, x = final, xf
    c = prob.evaluate(x)
    pid = prob.pid(x)
    if not ok:
        msg = "no local search ended feasible; returned the feasible start"
    return OptimizationResult(
        kp=pid.kp, ki=pid.ki, kd=pid.kd, tf=pid.filter_time,
        iae=prob.objective_value(c), ms=c.ms, ms_max=ms_max, controller=controller,
        success=ok, evaluations=evaluations, message=msg,
        setpoint_weight=pid.setpoint_weight, iae_load=c.iae_load, iae_setpoint=c.iae_setpoint,
        overshoot=c.overshoot, u_noise=c.u_noise, goal=cond.goal, sample_time=h,
    )


def _initial_gains(plant: Plant, controller: str) -> tuple[float, float, float]:
    from relaytune.tuning.rules_model import model_rule_gains
    from relaytune.tuning.rules_ultimate import ultimate_rule_gains

    try:
        g = model_rule_gains("amigo", plant, controller).parallel()
        return g.kp, g.ki, g.kd
    except NotApplicableError:
        pass
    if isinstance(plant, UnstableFOPDT):
        # Skogestad (2003) treats an unstable lag as an integrator k' = K/T1 at the crossover
        k, L = plant.gain / plant.time_constant, max(plant.dead_time, 1e-3 * plant.time_constant)
        kc, ti = 1.0 / (k * 2.0 * L), 8.0 * L
        return kc, kc / ti, (kc * L / 3.0 if controller == "pid" else 0.0)
    try:
        ku, pu = plant.ultimate_point()
    except NoCrossoverError:
        raise NotApplicableError(
            f"`plant` {plant.spec} has no phase crossover and no standard model form; pass "
            "`initial=(kp, ki, kd)`."
        ) from None
    sign = plant_sign(plant)
    g = ultimate_rule_gains("tl", ku, pu, controller).parallel()
    return sign * g.kp, sign * g.ki, sign * g.kd


