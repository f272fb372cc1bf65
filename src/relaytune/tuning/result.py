"""The result of a tuning: gains in every form, where they came from, and their evidence."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

from relaytune.relay import PID
from relaytune.tuning.closed_loop import ClosedLoopMetrics
from relaytune.tuning.conditions import LoopConditions
from relaytune.tuning.forms import ControllerForms
from relaytune.tuning.robustness import Margins

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = ["SCHEMA_VERSION", "Tuning"]

#: version of :meth:`Tuning.to_dict` (and of ``relaytune tune --json``, docs/tune-json.md):
#: 1 was the unversioned output before loop conditions, warnings and noise were added
SCHEMA_VERSION = 2


@dataclass(frozen=True, slots=True)
class Tuning:
    """A tuned PI/PID controller.

    Attributes
    ----------
    kp, ki, kd : float
        Parallel-form gains, always: ``C(s) = kp + ki/s + kd s`` (kp in input units per
        output unit, ki per second, kd in seconds).
    tf : float
        Derivative filter time constant in seconds (``kd s/(tf s + 1)``); 0 for a PI.
    form : str
        The form the rule itself is stated in: 'ideal', 'series' or 'parallel'.
    stated : dict
        The gains in that form (``kc, ti, td`` or ``kp, ki, kd``).
    forms : ControllerForms
        The same controller in parallel, ideal and series form (series None for complex
        zeros).
    rule : str
        Rule name ('simc', 'amigo', 'zn', 'optimal', ...); for 'auto' the rule chosen.
    controller : str
        'p', 'pi' or 'pid'.
    reason : str
        Why this rule and these gains (the recommendation's reason for 'auto').
    source : str
        Literature source of the rule.
    notes : tuple of str
        Approximations made (half rule, PI instead of PID, ...).
    parameters : dict
        Rule parameters used (``tau_c``, ``lambda``, ``ultimate_gain``, ...).
    model : str or None
        Spec of the model tuned on.
    ms_target : float or None
        Robustness target (for 'optimal' and 'auto').
    margins : Margins or None
        Predicted robustness on `model` (of the sampled loop when the design was sampled).
    metrics : ClosedLoopMetrics or None
        Predicted closed-loop performance on `model` under `conditions` (steps, limits,
        sample time).
    setpoint_weight : float
        Setpoint weight ``b`` of the proportional term (1 unless given or chosen by the
        goal).
    goal : str
        The design goal ('load', 'setpoint' or 'no-overshoot').
    conditions : LoopConditions or None
        The loop conditions designed for and predicted under.
    u_noise : float
        Predicted standard deviation of ``u`` caused by the measurement noise (input units;
        exact for white noise through the sampled closed loop), NaN without noise data.
    u_noise_share : float
        `u_noise` as a share of the actuator range (NaN without output limits).
    design_model : str or None
        Spec of the model the controller was designed on when it differs from `model`
        (assumed dead time, hold delay added for a rule, mirrored sign).
    warnings : tuple of str
        What the user must know before using these gains (noise, overshoot, fallbacks,
        assumptions, poor robustness); empty when there is nothing to say.
    """

    kp: float
    ki: float
    kd: float
    tf: float
    form: str
    stated: dict[str, float]
    forms: ControllerForms
    rule: str
    controller: str
    reason: str
    source: str
    notes: tuple[str, ...] = ()
    parameters: dict[str, float] = field(default_factory=dict)
    model: str | None = None
    ms_target: float | None = None
    margins: Margins | None = None
    metrics: ClosedLoopMetrics | None = None
    setpoint_weight: float = 1.0
    goal: str = "load"
    conditions: LoopConditions | None = None
    u_noise: float = math.nan
    u_noise_share: float = math.nan
    design_model: str | None = None
    warnings: tuple[str, ...] = ()

    @property
    def pid(self) -> PID:
        """The controller as a :class:`relaytune.relay.PID` (for simulation).

        Gains, filter and setpoint weight; the actuator limits are in `conditions`
        (absolute units, around its operating input).
        """
        return PID(kp=self.kp, ki=self.ki, kd=self.kd, tf=self.tf,
                   setpoint_weight=self.setpoint_weight)

    @property
    def overshoot(self) -> float:
        """Predicted set-point overshoot (fraction), NaN without metrics."""
        return self.metrics.overshoot if self.metrics is not None else math.nan

    @property
    def ms(self) -> float:
        """Predicted maximum sensitivity on the model (NaN without margins)."""
        return self.margins.ms if self.margins is not None else float("nan")

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict; the schema is documented in ``docs/tune-json.md``."""
        margins = None
        if self.margins is not None:
            margins = {"gm": self.margins.gm, "pm": self.margins.pm, "ms": self.margins.ms,
                       "mt": self.margins.mt, "delay_margin": self.margins.delay_margin,
                       "gain_crossover": self.margins.gain_crossover,
                       "phase_crossover": self.margins.phase_crossover,
                       "stable": self.margins.stable}
        return {
            "schema_version": SCHEMA_VERSION,
            "kp": self.kp, "ki": self.ki, "kd": self.kd, "tf": self.tf,
            "setpoint_weight": self.setpoint_weight, "goal": self.goal,
            "conditions": None if self.conditions is None else self.conditions.to_dict(),
            "overshoot": self.overshoot, "u_noise": self.u_noise,
            "u_noise_share": self.u_noise_share, "design_model": self.design_model,
            "warnings": list(self.warnings),
            "form": self.form, "stated": dict(self.stated), "forms": self.forms.to_dict(),
            "rule": self.rule, "controller": self.controller, "reason": self.reason,
            "source": self.source, "notes": list(self.notes),
            "parameters": dict(self.parameters), "model": self.model,
            "ms_target": self.ms_target, "Ms": self.ms,
            "margins": margins,
            "metrics": None if self.metrics is None else self.metrics.to_dict(),
        }

    def plot(self, ax: Any = None) -> Figure:
        """Predicted setpoint and load responses on the model; returns the figure."""
        from relaytune.tuning._plot import plot_metrics

        if self.metrics is None:
            from relaytune.exceptions import InvalidParameterError

            raise InvalidParameterError(
                "this Tuning has no predicted responses; tune it with a model (evaluate=True)."
            )
        return plot_metrics(self.metrics, ax=ax)
