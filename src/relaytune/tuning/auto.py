"""The recommended tuning for a model: which rule, and why.

The recommendation is Ms-constrained IAE optimisation on the model (see
:mod:`relaytune.tuning.optimize`) with an Ms bound tighter than the user's target by
``min(0.05, (ms_target - 1)/4)``, so that the Ms on the *true* plant, which differs from
the identified model mostly above the phase crossover, stays well below
``ms_target + 0.2``, while a very robust target (1.1) is still met on the model rather than
overridden. ``benchmarks/autotune.py``
measured the trade-off: with the best-fitting identified model the true-plant Ms stayed in
1.52-1.63 for a 1.6 target and the load IAE within 1.14x of the best PID; a 0.1 margin
cost up to 1.24x IAE on an exact model. SIMC is the fallback when the optimisation cannot
run. The reason names the plant's regime by the normalised dead time
``tau = L/(T + L)`` (Åström & Hägglund, *Advanced PID Control*, 2006, §7.2), computed from
the model (the half rule folds a second lag into ``T`` and ``L``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from relaytune._validation import check_choice
from relaytune.exceptions import NotApplicableError
from relaytune.plants import Plant
from relaytune.tuning.rules_model import reduce_model

__all__ = ["MODEL_MS_MARGIN", "AutoChoice", "model_ms_bound", "recommend_rule"]

#: how much tighter than the target the Ms on the model is made (room for model error)
MODEL_MS_MARGIN = 0.05


def model_ms_bound(ms_target: float) -> float:
    """The Ms bound used on the model for a target: never above it, and always above 1.

    Examples
    --------
    >>> round(model_ms_bound(1.6), 6), round(model_ms_bound(1.1), 6)
    (1.55, 1.075)
    """
    return ms_target - min(MODEL_MS_MARGIN, 0.25 * (ms_target - 1.0))


@dataclass(frozen=True, slots=True)
class AutoChoice:
    """The recommended rule for a model.

    Attributes
    ----------
    rule : str
        'optimal' (the fallback 'simc' is applied by :func:`tune_pid` if it fails).
    model_ms : float
        The Ms bound used on the model.
    regime : str
        'lag-dominant', 'balanced', 'dead-time-dominant', 'integrating' or 'unknown'.
    tau : float
        Normalised dead time ``L/(T + L)`` (NaN when it cannot be read off the model).
    reason : str
        One sentence a user can read.
    """

    rule: str
    model_ms: float
    regime: str
    tau: float
    reason: str


def _regime(model: Plant) -> tuple[str, float]:
    try:
        m = reduce_model(model)
    except NotApplicableError:
        return "unknown", math.nan
    if m.integrating:
        return "integrating", 1.0 if m.L > 0 else math.nan
    t = m.T1 + m.T2 / 2.0
    L = m.L + m.T2 / 2.0
    tau = L / (t + L)
    if tau < 0.2:
        return "lag-dominant", tau
    if tau > 0.6:
        return "dead-time-dominant", tau
    return "balanced", tau


def recommend_rule(model: Plant, *, controller: str = "pid", ms_target: float = 1.6,
                   goal: str = "load") -> AutoChoice:
    """Choose the tuning for `model` and say why.

    Parameters
    ----------
    model : Plant
        The identified model (any plant works; FOPDT/SOPDT/IPDT give a regime).
    controller : {'pid', 'pi'}
        Controller structure asked for.
    ms_target : float
        The robustness target on the true plant.
    goal : {'load', 'setpoint', 'no-overshoot'}
        The design goal (:data:`relaytune.tuning.GOALS`), named in the reason.

    Returns
    -------
    AutoChoice

    Examples
    --------
    >>> from relaytune.plants import FOPDT
    >>> c = recommend_rule(FOPDT(gain=1.0, time_constant=9.0, dead_time=1.0))
    >>> c.rule, c.regime, round(c.model_ms, 2)
    ('optimal', 'lag-dominant', 1.55)
    """
    from relaytune.tuning.conditions import GOALS

    goal = check_choice("goal", goal, GOALS)
    regime, tau = _regime(model)
    model_ms = model_ms_bound(ms_target)
    head = {
        "lag-dominant": f"lag-dominant process (normalised dead time tau = L/(T+L) = {tau:.2f} < 0.2)",
        "balanced": f"balanced lag and dead time (tau = L/(T+L) = {tau:.2f})",
        "dead-time-dominant": f"dead-time-dominant process (tau = L/(T+L) = {tau:.2f} > 0.6)",
        "integrating": "integrating process",
        "unknown": f"process {model.label()}",
    }[regime]
    advice = ""
    if regime == "dead-time-dominant" and controller == "pid":
        advice = "; derivative action gains little here, a PI (controller='pi') is nearly as good"
    elif regime in ("lag-dominant", "integrating") and controller == "pi":
        advice = "; derivative action would lower the load IAE markedly (controller='pid')"
    if controller == "pid" and type(model).__name__ == "FOPDT":
        advice += ("; an FOPDT model hides a second lag that derivative action could use: "
                   "for a PID, identify an SOPDT model")
    what = {"load": "least load-disturbance IAE",
            "setpoint": "least set-point IAE within the overshoot bound",
            "no-overshoot": "least load-disturbance IAE without set-point overshoot"}[goal]
    reason = (
        f"{head}: {what} found by optimisation on the model under "
        f"Ms <= {model_ms:.4g} ({ms_target - model_ms:.2g} below the {ms_target:g} target, "
        f"room for model error){advice}"
    )
    return AutoChoice(rule="optimal", model_ms=model_ms, regime=regime, tau=tau, reason=reason)
