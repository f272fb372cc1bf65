"""Model structures: one :class:`Structure` record per structure, in one registry.

A structure is a parametric family of plants (FOPDT, SOPDT, ...). Its record
knows the plant class, the parameter names, how to build a plant from a
parameter dict and back, whether it integrates, and its closed forms
(describing-function balance and exact limit-cycle relations). Every layer
that needs "the list of structures" or "the plant of these parameters" reads
it here: the identification methods, the JSON reader, the command line's
choices, the reports.

=============================  ===============================================
:data:`STRUCTURES`             name -> :class:`Structure`
:func:`get_structure`          the record of a name (a clear error otherwise)
:func:`structure_of`           the record whose plant class a plant has
=============================  ===============================================

Adding a structure: its plant class in :mod:`relaytune.plants`, its record here
(and, if it has them, closed forms in :mod:`~relaytune.identification.describing`
/ :mod:`~relaytune.identification.exact`).

Examples
--------
>>> from relaytune.identification.structures import STRUCTURES, get_structure
>>> list(STRUCTURES)
['fopdt', 'sopdt', 'ipdt', 'ifopdt', 'ufopdt', 'usopdt', 'sopdtz']
>>> get_structure("fopdt").build({"K": 2.0, "T1": 5.0, "D": 1.0}).spec
'fopdt:K=2,T1=5,D=1'
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

from relaytune._validation import check_choice
from relaytune.exceptions import InvalidParameterError
from relaytune.identification import describing as df
from relaytune.identification import exact as ex
from relaytune.plants import (
    FOPDT,
    IFOPDT,
    IPDT,
    SOPDT,
    Plant,
    UnderdampedSOPDT,
    UnstableFOPDT,
    ZeroSOPDT,
)

__all__ = ["DOMAINS", "STRUCTURES", "ClosedForm", "Structure", "from_free", "get_structure", "structure_of",
           "to_free"]

#: ``(h, a, period, gain, hysteresis) -> parameters`` of a symmetric relay's limit cycle
ClosedForm = Callable[[float, float, float, float, float], dict[str, float]]


@dataclass(frozen=True, slots=True)
class Structure:
    """A model structure and everything the library knows about it.

    Attributes
    ----------
    name : str
        Registry key, as on the command line (``'fopdt'``).
    formula : str
        The transfer function, for people.
    parameters : tuple of str
        Parameter symbols in a fixed order: ``K`` (static gain, or the integrator
        gain), ``T1`` (lag or unstable time constant, s), ``zeta`` (damping ratio),
        ``T0`` (zero time, s; > 0 a right-half-plane zero), ``D`` (dead time, s).
    optional : tuple of str
        Extra parameters of a variant (``T2``: the second lag of a distinct-pole SOPDT).
    plant_class : type
        The :class:`~relaytune.plants.Plant` subclass.
    integrating : bool
        The plant has a pole at the origin (``K`` is then the velocity gain).
    df : callable or None
        Describing-function closed form (reference eqs. 3.5-3.6 for FOPDT).
    exact : callable or None
        Exact limit-cycle closed form for an ideal relay.
    exact_hysteresis : bool
        `exact` also holds with hysteresis (else the exact method inverts the
        forward model numerically).
    keywords : dict
        Parameter symbol -> keyword of the plant class (``T1`` -> ``time_constant``).
    extra_starts : callable, optional
        ``start -> starts``: starting points for the parameters beyond K, T1, T2 and D from a
        SOPDT-like start, tried in turn; the first is the repeated-pole SOPDT the family contains.
    """

    name: str
    formula: str
    parameters: tuple[str, ...]
    optional: tuple[str, ...]
    plant_class: type[Plant]
    integrating: bool
    df: ClosedForm | None
    exact: ClosedForm | None
    exact_hysteresis: bool = False
    keywords: Mapping[str, str] = field(default_factory=lambda: dict(_KEYWORDS))
    extra_starts: Callable[[Mapping[str, float]], list[dict[str, float]]] | None = None

    def starts(self, base: Mapping[str, float]) -> list[dict[str, float]]:
        """Starting points from a K/T1/D start (`base` alone unless :attr:`extra_starts`).

        Examples
        --------
        >>> [(q["T0"], q["D"]) for q in get_structure("sopdtz").starts({"K": 1.0, "T1": 2.0, "D": 1.0})]
        [(0.0, 1.0), (0.5, 0.5), (0.9, 0.1), (-1.0, 1.0)]
        """
        return [dict(base)] if self.extra_starts is None else self.extra_starts(base)


    def names(self, *, distinct_poles: bool = False) -> tuple[str, ...]:
        """Parameter symbols of this structure (with ``T2`` for distinct poles).

        Examples
        --------
        >>> get_structure("sopdt").names(distinct_poles=True)
        ('K', 'T1', 'T2', 'D')
        """
        if distinct_poles:
            if not self.optional:
                raise InvalidParameterError(
                    f"`distinct_poles` applies to a model with a second lag (sopdt, sopdtz); got "
                    f"model {self.name!r}."
                )
            return (*self.parameters[:-1], *self.optional, self.parameters[-1])
        return self.parameters

    def build(self, params: Mapping[str, float]) -> Plant:
        """The plant of a parameter dict (keys :attr:`parameters`, optionally the extras)."""
        kwargs = {}
        for name in (*self.parameters, *self.optional):
            value = params.get(name)
            if value is None or (name in self.optional and not math.isfinite(value)):
                continue
            kwargs[self.keywords[name]] = float(value)
        return self.plant_class(**kwargs)

    def parameters_of(self, plant: Plant) -> dict[str, float]:
        """The parameter dict of a plant of this structure (inverse of :meth:`build`).

        Examples
        --------
        >>> get_structure("ipdt").parameters_of(IPDT(gain=0.5, dead_time=2.0))
        {'K': 0.5, 'D': 2.0}
        """
        if not isinstance(plant, self.plant_class):
            raise InvalidParameterError(
                f"`plant` must be a {self.plant_class.__name__} for structure {self.name!r}; "
                f"got {type(plant).__name__}."
            )
        out = {}
        for name in (*self.parameters, *self.optional):
            value = getattr(plant, self.keywords[name], None)
            if value is not None:
                out[name] = float(value)
        return {n: out[n] for n in (*self.parameters[:-1], *self.optional, self.parameters[-1]) if n in out}


#: parameter symbol -> plant keyword (one mapping for every structure)
_KEYWORDS: dict[str, str] = {"K": "gain", "T1": "time_constant", "T2": "time_constant2", "D": "dead_time",
             "zeta": "damping", "T0": "zero_time"}
#: the domain of each parameter: how the optimisers keep it there
DOMAINS = {"K": "positive", "T1": "positive", "T2": "positive", "zeta": "positive", "D": "nonnegative",
           "T0": "real"}


def to_free(name: str, value: float, floor: float = 0.0) -> float:
    """The unconstrained coordinate of a parameter (log, square root above `floor`, or itself)."""
    domain = DOMAINS.get(name, "positive")
    if domain == "real":
        return float(value)
    if domain == "nonnegative":
        return math.sqrt(max(value - floor, 0.0))
    return math.log(max(value, 1e-300))


def from_free(name: str, z: float, floor: float = 0.0) -> float:
    """Inverse of :func:`to_free`."""
    domain = DOMAINS.get(name, "positive")
    if domain == "real":
        return float(z)
    if domain == "nonnegative":
        return float(floor + z * z)
    return math.exp(min(max(float(z), -700.0), 700.0))


def _fo(fn: Callable[..., tuple[float, float]], *, hysteresis: bool = True) -> ClosedForm:
    """Adapt ``fn(h, a, period, gain[, hysteresis=eps]) -> (T1, D)`` to a :data:`ClosedForm`."""

    def closed(h: float, a: float, period: float, k: float, eps: float) -> dict[str, float]:
        t1, d = fn(h, a, period, k, hysteresis=eps) if hysteresis else fn(h, a, period, k)
        return {"K": k, "T1": t1, "D": d}

    return closed


def _integrator(fn: Callable[..., tuple[float, float]]) -> ClosedForm:
    """Adapt ``fn(h, a, period, hysteresis=eps) -> (K, D)`` (the gain is identified)."""

    def closed(h: float, a: float, period: float, k: float, eps: float) -> dict[str, float]:
        kk, d = fn(h, a, period, hysteresis=eps)
        return {"K": kk, "D": d}

    return closed


def _damping_starts(base: Mapping[str, float]) -> list[dict[str, float]]:
    """Critically damped (the repeated-pole SOPDT), then ever less damped."""
    return [{**base, "zeta": z} for z in (1.0, 0.5, 0.2)]


def _zero_starts(base: Mapping[str, float]) -> list[dict[str, float]]:
    """No zero; a right-half-plane zero taking part of the dead time; a left-half-plane one.

    Near the origin ``1 - T0 s`` is ``e^{-T0 s}``: a delay-like zero explains part of the
    apparent dead time, so it starts with that part moved from D to T0.
    """
    d, t1 = float(base["D"]), float(base.get("T1", 1.0))
    return [{**base, "T0": 0.0}, {**base, "T0": 0.5 * d, "D": 0.5 * d},
            {**base, "T0": 0.9 * d, "D": 0.1 * d}, {**base, "T0": -0.5 * t1}]


#: every structure, in the order of the command line's choices
STRUCTURES: dict[str, Structure] = {
    s.name: s
    for s in (
        Structure("fopdt", "K e^{-Ds}/(T1 s+1)", ("K", "T1", "D"), (), FOPDT, False,
                  df=_fo(df.df_fopdt), exact=_fo(ex.exact_fopdt), exact_hysteresis=True),
        Structure("sopdt", "K e^{-Ds}/(T1 s+1)^2, or /((T1 s+1)(T2 s+1))", ("K", "T1", "D"),
                  ("T2",), SOPDT, False, df=_fo(df.df_sopdt), exact=_fo(ex.exact_sopdt, hysteresis=False)),
        Structure("ipdt", "K e^{-Ds}/s", ("K", "D"), (), IPDT, True,
                  df=_integrator(df.df_ipdt), exact=_integrator(ex.exact_ipdt), exact_hysteresis=True),
        Structure("ifopdt", "K e^{-Ds}/(s(T1 s+1))", ("K", "T1", "D"), (), IFOPDT, True,
                  df=_fo(df.df_ifopdt), exact=_fo(ex.exact_ifopdt, hysteresis=False)),
        Structure("ufopdt", "K e^{-Ds}/(T1 s-1)", ("K", "T1", "D"), (), UnstableFOPDT, False,
                  df=_fo(df.df_ufopdt), exact=_fo(ex.exact_ufopdt, hysteresis=False)),
        Structure("usopdt", "K e^{-Ds}/(T1^2 s^2 + 2 zeta T1 s + 1)", ("K", "T1", "zeta", "D"), (),
                  UnderdampedSOPDT, False, df=None, exact=None,
                  extra_starts=_damping_starts),
        Structure("sopdtz", "K (-T0 s+1) e^{-Ds}/((T1 s+1)(T2 s+1))", ("K", "T1", "T0", "D"), ("T2",),
                  ZeroSOPDT, False, df=None, exact=None,
                  extra_starts=_zero_starts),
    )
}


def get_structure(name: Any) -> Structure:
    """The record of structure `name`; a one-line error listing the choices otherwise.

    Examples
    --------
    >>> get_structure("sopdt").plant_class.__name__
    'SOPDT'
    """
    if isinstance(name, Structure):
        return name
    return STRUCTURES[check_choice("model", name, tuple(STRUCTURES))]


def structure_of(plant: Plant) -> Structure:
    """The structure whose plant class `plant` is an instance of.

    Examples
    --------
    >>> structure_of(FOPDT(gain=1.0, time_constant=2.0, dead_time=0.5)).name
    'fopdt'
    """
    for s in STRUCTURES.values():
        if type(plant) is s.plant_class:
            return s
    raise InvalidParameterError(
        f"`plant` {plant.spec} is not of an identifiable structure ({', '.join(STRUCTURES)})."
    )
