"""The private record a tuning rule returns: gains in the form the rule is stated in."""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass, field

from relaytune.exceptions import InvalidParameterError, NotApplicableError
from relaytune.tuning.forms import ParallelGains, ideal_to_parallel, series_to_ideal


@dataclass(frozen=True, slots=True)
class RuleGains:
    """Gains ``kc, ti, td`` in `form` ('ideal' or 'series'), with the source and notes."""

    kc: float
    ti: float
    td: float
    form: str
    source: str
    notes: tuple[str, ...] = ()
    parameters: dict[str, float] = field(default_factory=dict)

    def parallel(self) -> ParallelGains:
        """The same controller as parallel gains ``kp, ki, kd``."""
        if self.form == "series":
            ideal = series_to_ideal(self.kc, self.ti, self.td)
            return ideal_to_parallel(ideal.kc, ideal.ti, ideal.td)
        return ideal_to_parallel(self.kc, self.ti, self.td)


def pi_only(kc: float, ti: float, source: str, *, notes: tuple[str, ...] = (),
            parameters: dict[str, float] | None = None) -> RuleGains:
    """A PI rule result in ideal form (series and ideal coincide without derivative)."""
    return RuleGains(kc=kc, ti=ti, td=0.0, form="ideal", source=source, notes=notes,
                     parameters={} if parameters is None else parameters)


def undefined_controller(rule: str, controller: str,
                         defined: Iterable[str]) -> InvalidParameterError:
    """The error for a `controller` that `rule` does not define.

    A :class:`NotApplicableError` for one of 'p', 'pi', 'pid' (the rule does not apply to
    that structure: callers trying every rule skip it); any other value is a bad argument.
    """
    listed = tuple(defined)
    cls = NotApplicableError if controller in ("p", "pi", "pid") else InvalidParameterError
    return cls(
        f"`controller` {controller!r} is not defined by rule {rule!r}; it defines "
        f"{', '.join(repr(c) for c in listed)}."
    )


INF = math.inf
