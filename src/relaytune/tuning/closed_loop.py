"""Closed-loop validation: setpoint and load-disturbance steps with the practical PID.

The loop is simulated exactly by :func:`relaytune.relay.simulate_relay_experiment`
(``relay=None``): ZOH plant with exact dead time and the discrete PID of
:class:`relaytune.relay.PID` (filtered derivative on the measurement, setpoint weight,
back-calculation anti-windup, output limits). The same code runs on the true plant in
simulation and on an identified model.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from relaytune._validation import as_float, check_limits, check_positive
from relaytune.exceptions import (
    InvalidParameterError,
    NoCrossoverError,
    NotApplicableError,
    SimulationError,
)
from relaytune.plants import Plant
from relaytune.relay import PID
from relaytune.tuning._fastsim import StepSimulator

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = ["ClosedLoopMetrics", "ClosedLoopResponse", "evaluate_closed_loop", "loop_horizon"]

#: samples per simulated response
STEPS = 12_000
#: most samples one simulated test of a sampled controller may take
MAX_SAMPLED_STEPS = 2_000_000
#: band (fraction of the step or of the peak deviation) for the settling time
SETTLE_BAND = 0.02


@dataclass(frozen=True, slots=True)
class ClosedLoopResponse:
    """One simulated closed-loop test.

    Attributes
    ----------
    kind : {'setpoint', 'load'}
        Which input was stepped at ``t = 0``.
    size : float
        Step size (output units for a setpoint step, input units for a load step).
    t, y, u, r : ndarray
        Time (s), plant output, plant input and setpoint. ``y`` and ``r`` are deviations
        from the operating point; ``u`` is absolute: the operating input plus the
        controller's change.
    u_limits : (float, float) or None
        The actuator limits the controller output was clipped to (absolute units).
    sample_time : float or None
        The controller period the loop was simulated with (None: a fine step standing in
        for a continuous controller).
    """

    kind: str
    size: float
    t: NDArray[np.float64]
    y: NDArray[np.float64]
    u: NDArray[np.float64]
    r: NDArray[np.float64]
    u_limits: tuple[float, float] | None = None
    sample_time: float | None = None

    def plot(self, ax: Any = None) -> Figure:
        """Plot output and input against time; returns the figure."""
        from relaytune.tuning._plot import plot_response

        return plot_response(self, ax=ax)


@dataclass(frozen=True, slots=True)
class ClosedLoopMetrics:
    """Performance of a PID on a plant for a setpoint step and a load step.

    Attributes
    ----------
    iae_load, ise_load : float
        ``∫|e| dt`` and ``∫e² dt`` after a load step of `load_step` at the plant input.
    peak_load : float
        Largest output deviation after the load step (output units).
    settling_time_load : float
        Time (s) after which the deviation stays within 2 % of its peak.
    iae_setpoint, ise_setpoint : float
        The same integrals after a setpoint step of `setpoint_step`.
    overshoot : float
        ``(max y - r) / step`` after the setpoint step, as a fraction (0.1 = 10 %).
    rise_time : float
        10 %-90 % rise time in seconds (NaN if never reached).
    settling_time : float
        Time (s) after which ``|y - r|`` stays within 2 % of the step.
    peak_control : float
        ``max |u - u_op|`` during the setpoint test (input units): the peak control effort
        (``u_op`` the operating input).
    peak_control_load : float
        ``max |u - u_op|`` during the load test.
    stable : bool
        False if the simulation diverged (all integrals are then inf).
    saturated : bool
        True if the controller output reached an output limit in either test.
    setpoint : ClosedLoopResponse or None
    load : ClosedLoopResponse or None
        The responses themselves (None when `stable` is False).
    setpoint_step, load_step : float
        The step sizes simulated (output units, input units).
    """

    iae_load: float
    ise_load: float
    peak_load: float
    settling_time_load: float
    iae_setpoint: float
    ise_setpoint: float
    overshoot: float
    rise_time: float
    settling_time: float
    peak_control: float
    peak_control_load: float
    stable: bool
    setpoint: ClosedLoopResponse | None = None
    load: ClosedLoopResponse | None = None
    saturated: bool = False
    setpoint_step: float = 1.0
    load_step: float = 1.0

    def to_dict(self) -> dict[str, float | bool]:
        """The scalar metrics as a JSON-ready dict (responses left out)."""
        keys = ("iae_load", "ise_load", "peak_load", "settling_time_load", "iae_setpoint",
                "ise_setpoint", "overshoot", "rise_time", "settling_time", "peak_control",
                "peak_control_load", "stable", "saturated", "setpoint_step", "load_step")
        return {k: getattr(self, k) for k in keys}

    def plot(self, ax: Any = None) -> Figure:
        """Setpoint and load responses side by side; returns the figure."""
        from relaytune.tuning._plot import plot_metrics

        return plot_metrics(self, ax=ax)


def loop_horizon(plant: Plant, pid: PID) -> float:
    """Default length (s) of a closed-loop test: long enough for the slowest mode to settle.

    ``max(30 (D + sum of lags), 15 ti, 10 Pu)`` with ``ti = kp/ki`` and ``Pu`` the plant's
    ultimate period when it has one.

    Examples
    --------
    >>> from relaytune.plants import FOPDT
    >>> from relaytune.relay import PID
    >>> loop_horizon(FOPDT(gain=1.0, time_constant=1.0, dead_time=1.0), PID(kp=0.5, ki=0.5))
    60.0
    """
    lags = sum(plant._time_constants())
    ti = abs(pid.kp / pid.ki) if pid.ki else 0.0
    try:
        pu = 2.0 * math.pi / plant.phase_crossover()
    except NoCrossoverError:
        pu = 0.0
    return float(max(30.0 * (plant.dead_time + lags), 15.0 * ti, 10.0 * pu, 1e-9))


def _simulate_pair(plant: Plant, pid: PID, sp: float, ld: float, dt: float, duration: float,
                   u_op: float, limits: tuple[float, float] | None, sample_time: float | None,
                   ) -> tuple[ClosedLoopResponse, ClosedLoopResponse]:
    """Setpoint and load responses sharing one discretisation of the plant.

    The kernel runs in deviation variables: the limits it sees are the absolute ones
    minus the operating input, and the operating input is added back to ``u``.
    """
    sim = StepSimulator(plant, dt, duration)
    t = sim.time()
    y, u = sim.run(pid, setpoint_step=sp)
    r = np.full(t.size, sp)
    r_sp = ClosedLoopResponse(kind="setpoint", size=sp, t=t, y=y, u=u + u_op, r=r,
                              u_limits=limits, sample_time=sample_time)
    y, u = sim.run(pid, load_step=ld)
    r_ld = ClosedLoopResponse(kind="load", size=ld, t=t, y=y, u=u + u_op, r=np.zeros(t.size),
                              u_limits=limits, sample_time=sample_time)
    return r_sp, r_ld


def _integrals(resp: ClosedLoopResponse) -> tuple[float, float]:
    e = resp.r - resp.y
    dt = float(resp.t[1] - resp.t[0])
    # trapezoidal rule on the exact ZOH samples
    return float(np.trapezoid(np.abs(e), dx=dt)), float(np.trapezoid(e * e, dx=dt))


def _settling(t: NDArray[np.float64], dev: NDArray[np.float64], band: float) -> float:
    outside = np.flatnonzero(np.abs(dev) > band)
    if outside.size == 0:
        return 0.0
    i = int(outside[-1])
    return float(t[min(i + 1, t.size - 1)])


def _crossing(t: NDArray[np.float64], y: NDArray[np.float64], level: float) -> float:
    idx = np.flatnonzero(y >= level)
    if idx.size == 0:
        return math.nan
    i = int(idx[0])
    if i == 0:
        return float(t[0])
    return float(t[i - 1] + (level - y[i - 1]) * (t[i] - t[i - 1]) / (y[i] - y[i - 1]))


def _settled(resp: ClosedLoopResponse, scale: float) -> bool:
    # settled = flat at the end (a loop without integral action settles off the setpoint)
    tail = resp.y[int(0.9 * resp.y.size):] - resp.y[-1]
    return bool(np.max(np.abs(tail)) < 1e-3 * scale)


def evaluate_closed_loop(
    plant: Plant,
    pid: PID,
    *,
    setpoint_step: float = 1.0,
    load_step: float = 1.0,
    duration: float | None = None,
    dt: float | None = None,
    output_limits: tuple[float, float] | None = None,
    setpoint_weight: float | None = None,
    sample_time: float | None = None,
    operating_input: float = 0.0,
) -> ClosedLoopMetrics:
    """Simulate a setpoint step and a load step and measure the loop's performance.

    Parameters
    ----------
    plant : Plant or control.TransferFunction
        True plant (in simulation) or identified model (python-control systems are
        converted by :func:`relaytune.plants.as_plant`).
    pid : PID
        The controller (parallel form with derivative filter, anti-windup).
    setpoint_step : float
        Size of the setpoint step at ``t = 0`` (output units); non-zero.
    load_step : float
        Size of the load step added to the plant input at ``t = 0`` (input units); non-zero.
    duration : float, optional
        Length of each test in seconds; default :func:`loop_horizon`, extended (up to
        9x) until the response has settled.
    dt : float, optional
        Simulation step in seconds for a continuous controller; default
        ``duration / 12000``. Leave it out with `sample_time`.
    output_limits : (float, float), optional
        Actuator limits in absolute plant-input units, overriding the PID's own; the
        integrator then winds back by the PID's back-calculation anti-windup.
    setpoint_weight : float, optional
        Setpoint weight ``b`` of the proportional term, overriding the PID's own.
    sample_time : float, optional
        The controller's period in seconds: the loop is simulated with the discrete PID
        running at exactly this period (output held between samples), the plant exact in
        between; the metrics are read at the samples.
    operating_input : float
        The plant input at the operating point (absolute units, default 0); the tests
        start in steady state there, so with `output_limits` it sets the headroom.

    Returns
    -------
    ClosedLoopMetrics

    Raises
    ------
    InvalidParameterError
        For a bad argument.
    NotApplicableError
        When `duration` is left out and the loop's own test length does not fit
        `sample_time` (more than ``MAX_SAMPLED_STEPS`` samples, or fewer than two).

    Notes
    -----
    Integrals use the trapezoidal rule on the exact samples of the sampled loop, so they
    differ from those of a continuous PID by O(dt). Without integral action a load step
    leaves a steady offset, and the load integrals then grow with `duration`. A diverging
    loop gives ``stable=False`` and infinite integrals instead of an exception.

    Examples
    --------
    >>> from relaytune.plants import FOPDT
    >>> from relaytune.relay import PID
    >>> m = evaluate_closed_loop(FOPDT(gain=1.0, time_constant=1.0, dead_time=0.0),
    ...                          PID(kp=1.0, ki=1.0))
    >>> round(m.iae_load, 3)    # e(t) = t e^{-t} for this loop: IAE = 1
    1.0
    """
    from relaytune.plants import as_plant

    plant = as_plant(plant)
    if not isinstance(pid, PID):
        raise InvalidParameterError(f"`pid` must be a relaytune PID; got {type(pid).__name__}.")
    sp = as_float("setpoint_step", setpoint_step)
    ld = as_float("load_step", load_step)
    if sp == 0.0 or ld == 0.0:
        raise InvalidParameterError(
            f"`setpoint_step` and `load_step` must be non-zero; got {sp} and {ld}."
        )
    u_op = as_float("operating_input", operating_input)
    if sample_time is not None:
        sample_time = check_positive("sample_time", sample_time, unit="seconds")
        if dt is not None:
            raise InvalidParameterError(
                "give `sample_time` (the controller's period, which is the simulation step) "
                "or `dt`, not both."
            )
    limits = output_limits if output_limits is not None else pid.output_limits
    if limits is not None:
        lo, hi = check_limits("output_limits", limits)
        if not lo < u_op < hi:
            raise InvalidParameterError(
                f"`operating_input` {u_op:g} must lie inside `output_limits` ({lo:g}, {hi:g})."
            )
        limits = (lo, hi)
    pid = replace(
        pid,
        output_limits=None if limits is None else (limits[0] - u_op, limits[1] - u_op),
        setpoint_weight=(pid.setpoint_weight if setpoint_weight is None
                         else as_float("setpoint_weight", setpoint_weight)),
    )
    fixed = duration is not None
    horizon = check_positive("duration", duration, unit="seconds") if fixed else loop_horizon(plant, pid)
    try:
        for _ in range(3):
            if sample_time is not None:
                step = sample_time
                # the default test's length comes from the loop, not from an argument: a
                # sample time that does not fit it does not apply to this loop
                refusal = InvalidParameterError if fixed else NotApplicableError
                if horizon / step > MAX_SAMPLED_STEPS:
                    raise refusal(
                        f"`sample_time` {step:g} s is {horizon / step:.3g} samples of the "
                        f"{horizon:.3g} s test; give a longer `sample_time` or none (a "
                        "continuous controller)."
                    )
                if not fixed and horizon < 2.0 * step:
                    raise NotApplicableError(
                        f"`sample_time` {step:g} s is longer than half of the {horizon:.3g} s "
                        f"test of this loop on `plant` {plant.spec}, which has no time scale "
                        "of its own (no lag, dead time or integral action); give `duration`."
                    )
            else:
                step = check_positive("dt", dt, unit="seconds") if dt is not None else horizon / STEPS
            r_sp, r_ld = _simulate_pair(plant, pid, sp, ld, step, horizon, u_op, limits,
                                        sample_time)
            peak = float(np.max(np.abs(r_ld.y)))
            if fixed or (_settled(r_sp, abs(sp)) and _settled(r_ld, max(peak, 1e-300))):
                break
            horizon *= 3.0
    except SimulationError:
        return _unstable()
    if not (np.all(np.isfinite(r_sp.y)) and np.all(np.isfinite(r_ld.y))):
        return _unstable()
    iae_sp, ise_sp = _integrals(r_sp)
    iae_ld, ise_ld = _integrals(r_ld)
    y_sp = r_sp.y / sp
    saturated = False
    if limits is not None:
        tol = 1e-12 * (limits[1] - limits[0])
        saturated = bool(any(np.any((r.u <= limits[0] + tol) | (r.u >= limits[1] - tol))
                             for r in (r_sp, r_ld)))
    return ClosedLoopMetrics(
        iae_load=iae_ld, ise_load=ise_ld, peak_load=peak,
        settling_time_load=_settling(r_ld.t, r_ld.y, SETTLE_BAND * peak),
        iae_setpoint=iae_sp, ise_setpoint=ise_sp,
        overshoot=max(float(np.max(y_sp)) - 1.0, 0.0),
        rise_time=_crossing(r_sp.t, y_sp, 0.9) - _crossing(r_sp.t, y_sp, 0.1),
        settling_time=_settling(r_sp.t, y_sp - 1.0, SETTLE_BAND),
        peak_control=float(np.max(np.abs(r_sp.u - u_op))),
        peak_control_load=float(np.max(np.abs(r_ld.u - u_op))),
        stable=True, setpoint=r_sp, load=r_ld, saturated=saturated,
        setpoint_step=sp, load_step=ld,
    )


def _unstable() -> ClosedLoopMetrics:
    inf, nan = math.inf, math.nan
    return ClosedLoopMetrics(
        iae_load=inf, ise_load=inf, peak_load=inf, settling_time_load=inf, iae_setpoint=inf,
        ise_setpoint=inf, overshoot=inf, rise_time=nan, settling_time=inf, peak_control=inf,
        peak_control_load=inf, stable=False, setpoint_step=nan, load_step=nan,
    )
