"""How the loop will run: sample time, actuator limits, setpoint weight, noise and the goal.

A tuning is only as good as the loop it was designed for. :class:`LoopConditions` holds
what the plant model does not say: the controller's period (a digital PID samples and
holds), the actuator's range and where in it the process sits, the weight of the setpoint
in the proportional term, the measurement noise, and what the user wants from the loop
(:data:`GOALS`). :func:`relaytune.tuning.tune_pid` designs for these conditions and
predicts the responses under them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from relaytune._validation import (
    as_float,
    check_choice,
    check_limits,
    check_nonnegative,
    check_positive,
)
from relaytune.exceptions import InvalidParameterError
from relaytune.plants import Plant

__all__ = ["DEFAULT_OVERSHOOT", "GOALS", "NOISE_SHARE", "LoopConditions"]

#: goal -> what the optimiser minimises and subject to what
GOALS: dict[str, str] = {
    "load": "least load-disturbance IAE subject to Ms <= target (disturbance rejection; the "
            "default, what process control asks for)",
    "setpoint": "least set-point IAE subject to Ms <= target and set-point overshoot <= "
                "max_overshoot (default 10 %); the setpoint weight is optimised unless given",
    "no-overshoot": "least load-disturbance IAE subject to Ms <= target and set-point "
                    "overshoot <= max_overshoot (default 2 %); the setpoint weight is optimised "
                    "unless given (heaters, beds: never above the setpoint)",
}
#: default set-point overshoot bound of each goal (fraction of the step; None: unbounded)
DEFAULT_OVERSHOOT: dict[str, float | None] = {"load": None, "setpoint": 0.10, "no-overshoot": 0.02}
#: predicted std of u from measurement noise above this share of the actuator range warns
#: (and, for the optimiser, is a constraint): a tenth of the range is where actuator wear
#: and the noise seen in the output start to matter for heaters and valves
NOISE_SHARE = 0.10
#: with output limits and no step sizes given: the set-point step whose steady state needs
#: this share of the actuator range, and a load step of this share of the range
SETPOINT_STEP_SHARE = 0.20
LOAD_STEP_SHARE = 0.10


@dataclass(frozen=True, slots=True)
class LoopConditions:
    """The loop as it will run (validated; every field optional).

    Attributes
    ----------
    sample_time : float or None
        Controller period in seconds; None for a continuous-time design.
    output_limits : (float, float) or None
        Actuator limits ``(low, high)`` in absolute plant-input units (e.g. ``(0, 100)`` %).
    operating_input : float or None
        The plant input that holds the output at the operating point (absolute units);
        default the middle of `output_limits`. A relay test measures it: the mean input
        over the settled cycles.
    setpoint_weight : float or None
        Weight ``b`` of the setpoint in the proportional term (0..1); None lets the goal
        decide (1 for 'load', optimised for 'setpoint' and 'no-overshoot').
    noise_std : float
        Standard deviation of the measurement noise on one sample (output units); 0 for
        none. Needs `sample_time` (noise per sample).
    goal : {'load', 'setpoint', 'no-overshoot'}
        What the optimiser minimises (:data:`GOALS`).
    max_overshoot : float or None
        Set-point overshoot bound as a fraction (0.02 = 2 %); default per goal
        (:data:`DEFAULT_OVERSHOOT`).
    setpoint_step, load_step : float or None
        Sizes of the predicted set-point step (output units) and load step (input units).
        Default 1; with `output_limits`, a load step of 10 % of the range and, for a
        self-regulating plant, the set-point step whose steady state needs 20 % of the
        range (so that the predicted responses show the saturation a real change causes),
        each towards the side with more headroom.
    noise_share : float
        Share of the actuator range above which the predicted noise in ``u`` warns.

    Examples
    --------
    >>> c = LoopConditions(sample_time=1.0, output_limits=(0.0, 100.0), operating_input=30.0)
    >>> c.deviation_limits, c.input_range
    ((-30.0, 70.0), 100.0)
    """

    sample_time: float | None = None
    output_limits: tuple[float, float] | None = None
    operating_input: float | None = None
    setpoint_weight: float | None = None
    noise_std: float = 0.0
    goal: str = "load"
    max_overshoot: float | None = None
    setpoint_step: float | None = None
    load_step: float | None = None
    noise_share: float = NOISE_SHARE

    def __post_init__(self) -> None:
        if self.sample_time is not None:
            object.__setattr__(self, "sample_time",
                               check_positive("sample_time", self.sample_time, unit="seconds"))
        if self.output_limits is not None:
            object.__setattr__(self, "output_limits",
                               check_limits("output_limits", self.output_limits))
        if self.operating_input is not None:
            u0 = as_float("operating_input", self.operating_input)
            lim = self.output_limits
            if lim is not None and not lim[0] < u0 < lim[1]:
                raise InvalidParameterError(
                    f"`operating_input` {u0:g} must lie inside `output_limits` {lim}: at a limit "
                    "the controller has no room to act."
                )
            object.__setattr__(self, "operating_input", u0)
        if self.setpoint_weight is not None:
            b = as_float("setpoint_weight", self.setpoint_weight)
            if not 0.0 <= b <= 1.0:
                raise InvalidParameterError(f"`setpoint_weight` must lie in [0, 1]; got {b}.")
            object.__setattr__(self, "setpoint_weight", b)
        noise = check_nonnegative("noise_std", self.noise_std)
        if noise > 0 and self.sample_time is None:
            raise InvalidParameterError(
                f"`noise_std` ({noise:g}) is the noise on one sample; give `sample_time` (the "
                "controller's period, e.g. the recording's sample interval) to predict its "
                "effect on u."
            )
        object.__setattr__(self, "noise_std", noise)
        object.__setattr__(self, "goal", check_choice("goal", self.goal, GOALS))
        if self.max_overshoot is not None:
            object.__setattr__(self, "max_overshoot",
                               check_nonnegative("max_overshoot", self.max_overshoot))
        for name in ("setpoint_step", "load_step"):
            v = getattr(self, name)
            if v is not None:
                v = as_float(name, v)
                if v == 0.0:
                    raise InvalidParameterError(f"`{name}` must be non-zero; got 0.")
                object.__setattr__(self, name, v)
        object.__setattr__(self, "noise_share", check_positive("noise_share", self.noise_share))

    # ---- derived values ----------------------------------------------------------------
    @property
    def overshoot_bound(self) -> float | None:
        """The set-point overshoot bound in force (fraction), or None."""
        return self.max_overshoot if self.max_overshoot is not None else DEFAULT_OVERSHOOT[self.goal]

    @property
    def input_range(self) -> float | None:
        """``high - low`` of the actuator, or None without limits."""
        return None if self.output_limits is None else self.output_limits[1] - self.output_limits[0]

    @property
    def u_op(self) -> float:
        """The operating input (absolute); 0 without limits and without a value."""
        if self.operating_input is not None:
            return self.operating_input
        if self.output_limits is not None:
            return 0.5 * (self.output_limits[0] + self.output_limits[1])
        return 0.0

    @property
    def deviation_limits(self) -> tuple[float, float] | None:
        """The limits relative to the operating input (what the deviation loop sees)."""
        if self.output_limits is None:
            return None
        return (self.output_limits[0] - self.u_op, self.output_limits[1] - self.u_op)

    def _headroom_sign(self) -> float:
        lo, hi = self.deviation_limits or (-1.0, 1.0)
        return 1.0 if hi >= -lo else -1.0

    def steps(self, plant: Plant) -> tuple[float, float]:
        """``(setpoint_step, load_step)`` of the predicted responses on `plant`.

        A positive load step at the plant input must be cancelled by the controller
        lowering ``u``; the default load step therefore points away from the side with
        more headroom, and the default set-point step asks for a steady input change
        towards it.
        """
        sign = self._headroom_sign()
        rng = self.input_range
        ld = self.load_step
        if ld is None:
            ld = -sign * LOAD_STEP_SHARE * rng if rng is not None else 1.0
        sp = self.setpoint_step
        if sp is None:
            k = plant.static_gain
            sp = sign * SETPOINT_STEP_SHARE * rng * k if (rng is not None and math.isfinite(k)) else 1.0
        return float(sp), float(ld)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict of the conditions (the derived operating input included)."""
        return {
            "sample_time": self.sample_time,
            "output_limits": None if self.output_limits is None else list(self.output_limits),
            "operating_input": self.u_op if self.output_limits is not None else self.operating_input,
            "setpoint_weight": self.setpoint_weight,
            "noise_std": self.noise_std,
            "goal": self.goal,
            "max_overshoot": self.overshoot_bound,
            "noise_share": self.noise_share,
        }
