"""The result of a tuning: gains in every form, where they came from, and their evidence."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from relaytune.relay import PID
from relaytune.tuning.closed_loop import ClosedLoopMetrics
from relaytune.tuning.forms import ControllerForms
from relaytune.tuning.robustness import Margins

__all__ = ["Tuning"]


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
        Predicted robustness on `model`.
    metrics : ClosedLoopMetrics or None
        Predicted closed-loop performance on `model`.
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

    @property
    def pid(self) -> PID:
        """The controller as a :class:`relaytune.relay.PID` (for simulation)."""
        return PID(kp=self.kp, ki=self.ki, kd=self.kd, tf=self.tf)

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
            "kp": self.kp, "ki": self.ki, "kd": self.kd, "tf": self.tf,
            "form": self.form, "stated": dict(self.stated), "forms": self.forms.to_dict(),
            "rule": self.rule, "controller": self.controller, "reason": self.reason,
            "source": self.source, "notes": list(self.notes),
            "parameters": dict(self.parameters), "model": self.model,
            "ms_target": self.ms_target, "Ms": self.ms,
            "margins": margins,
            "metrics": None if self.metrics is None else self.metrics.to_dict(),
        }

    def plot(self, ax: Any = None) -> Any:
        """Predicted setpoint and load responses on the model; returns the figure."""
        from relaytune.tuning._plot import plot_metrics

        if self.metrics is None:
            from relaytune.exceptions import InvalidParameterError

            raise InvalidParameterError(
                "this Tuning has no predicted responses; tune it with a model (evaluate=True)."
            )
        return plot_metrics(self.metrics, ax=ax)
