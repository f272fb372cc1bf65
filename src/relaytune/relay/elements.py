"""Relay elements: ideal, hysteresis and biased (asymmetric) relays."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from relaytune._validation import as_float, check_choice, check_nonnegative, check_positive
from relaytune.exceptions import InvalidParameterError

__all__ = ["SWITCHING_MODES", "Relay"]

SWITCHING_MODES = ("exact", "sample")


@dataclass(frozen=True, slots=True)
class Relay:
    """A two-level relay acting on the control error ``e = r - y``.

    The output is ``high = bias + amplitude`` while the relay is on and
    ``low = bias - amplitude`` while it is off. It switches off when
    ``e < -hysteresis`` (the output rose above the band) and on when
    ``e > +hysteresis``. With ``hysteresis = 0`` and ``bias = 0`` this is the
    reference document's ideal symmetric relay of height ``h``.

    Parameters
    ----------
    amplitude : float
        Relay height ``h`` (half the output swing), in plant-input units; > 0.
    hysteresis : float
        Half-width ``eps`` of the hysteresis band, in plant-output units; >= 0.
    bias : float
        Offset of the output centre, in plant-input units. ``bias != 0`` makes
        the relay asymmetric (``+h1/-h2`` with ``h1 = h + bias``,
        ``h2 = h - bias``), which lets the static gain be measured.
    switching : {'exact', 'sample'}
        ``'exact'``: the relay switches at the exact crossing instant between
        samples, like an analog comparator (the reference's op-amp).
        ``'sample'``: it decides only at sample instants and holds its output
        for a sample, like a digital controller.
    output_limits : (float, float) or None
        Limits applied to the total plant input (relay, PID and operating point).

    Examples
    --------
    >>> from relaytune.relay import Relay
    >>> r = Relay.asymmetric(high=1.0, low=-0.5, hysteresis=0.05)
    >>> r.amplitude, r.bias
    (0.75, 0.25)
    >>> Relay(amplitude=7.0).high
    7.0
    """

    amplitude: float = 1.0
    hysteresis: float = 0.0
    bias: float = 0.0
    switching: Literal["exact", "sample"] = "exact"
    output_limits: tuple[float, float] | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "amplitude", check_positive("amplitude", self.amplitude))
        object.__setattr__(self, "hysteresis", check_nonnegative("hysteresis", self.hysteresis))
        object.__setattr__(self, "bias", as_float("bias", self.bias))
        check_choice("switching", self.switching, SWITCHING_MODES)
        if self.output_limits is not None:
            try:
                lo, hi = self.output_limits
            except (TypeError, ValueError):
                raise InvalidParameterError(
                    f"`output_limits` must be a pair (low, high); got {self.output_limits!r}."
                ) from None
            lo = as_float("output_limits[0]", lo)
            hi = as_float("output_limits[1]", hi)
            if not lo < hi:
                raise InvalidParameterError(
                    f"`output_limits` must satisfy low < high; got ({lo}, {hi})."
                )
            object.__setattr__(self, "output_limits", (lo, hi))

    @classmethod
    def asymmetric(
        cls,
        high: float,
        low: float,
        *,
        hysteresis: float = 0.0,
        switching: Literal["exact", "sample"] = "exact",
        output_limits: tuple[float, float] | None = None,
    ) -> Relay:
        """Build a relay from its two output levels ``high > low`` (``+h1`` and ``-h2``)."""
        hi, lo = as_float("high", high), as_float("low", low)
        if not hi > lo:
            raise InvalidParameterError(f"`high` must exceed `low`; got high={hi}, low={lo}.")
        return cls(
            amplitude=(hi - lo) / 2.0,
            hysteresis=hysteresis,
            bias=(hi + lo) / 2.0,
            switching=switching,
            output_limits=output_limits,
        )

    @property
    def high(self) -> float:
        """Output while on (``bias + amplitude``)."""
        return self.bias + self.amplitude

    @property
    def low(self) -> float:
        """Output while off (``bias - amplitude``)."""
        return self.bias - self.amplitude

    @property
    def symmetric(self) -> bool:
        """True if ``bias == 0``."""
        return self.bias == 0.0
