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
['fopdt', 'sopdt', 'ipdt', 'ifopdt', 'ufopdt']
>>> get_structure("fopdt").build({"K": 2.0, "T1": 5.0, "D": 1.0}).spec
'fopdt:K=2,T1=5,D=1'
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

from relaytune._validation import check_choice
from relaytune.exceptions import InvalidParameterError
from relaytune.identification import describing as df
from relaytune.identification import exact as ex
from relaytune.plants import FOPDT, IFOPDT, IPDT, SOPDT, Plant, UnstableFOPDT

__all__ = ["STRUCTURES", "ClosedForm", "Structure", "get_structure", "structure_of"]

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
        gain), ``T1`` (lag or unstable time constant, s), ``D`` (dead time, s).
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
                    f"`distinct_poles` applies to model 'sopdt' only; got model {self.name!r}."
                )
            return (*self.parameters[:-1], *self.optional, self.parameters[-1])
        return self.parameters

    def build(self, params: Mapping[str, float]) -> Plant:
        """The plant of a parameter dict (keys :attr:`parameters`, optionally ``T2``)."""
        k, d = float(params["K"]), float(params["D"])
        if self.plant_class is IPDT:
            return IPDT(gain=k, dead_time=d)
        if self.plant_class is SOPDT:
            t2 = params.get("T2")
            return SOPDT(gain=k, time_constant=float(params["T1"]), dead_time=d,
                         time_constant2=None if t2 is None or not math.isfinite(t2) else float(t2))
        return self.plant_class(gain=k, time_constant=float(params["T1"]), dead_time=d)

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
        out = {"K": float(plant.gain)}  # type: ignore[attr-defined]
        if "T1" in self.parameters:
            out["T1"] = float(plant.time_constant)  # type: ignore[attr-defined]
        t2 = getattr(plant, "time_constant2", None)
        if t2 is not None:
            out["T2"] = float(t2)
        out["D"] = float(plant.dead_time)
        return out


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
