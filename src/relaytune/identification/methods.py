"""Identification methods: one :class:`Method` record per method, in one registry.

The built-in methods are registered here. Others (the learned ``ml`` method of
:mod:`relaytune.ml`, or a third party's) register through the entry-point group
``relaytune.methods``: an entry point names an object with the :class:`Method`
fields, and is loaded the first time its name is asked for, so that listing the
methods (the command line's choices) imports nothing.

==========================  ====================================================
:func:`method_names`        every method name (built-in first), plus ``'auto'``
:func:`get_method`          the record of a name (loads a plug-in on first use)
==========================  ====================================================

Examples
--------
>>> from relaytune.identification.methods import get_method, method_names
>>> method_names()[:6]
('auto', 'df', 'df-thesis', 'exact', 'harmonic', 'fit')
>>> get_method("exact").needs_waveform
False
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from importlib import metadata
from typing import Any

from relaytune.exceptions import InvalidParameterError
from relaytune.identification.closed_form import run_df, run_df_thesis, run_exact
from relaytune.identification.fit import run_fit
from relaytune.identification.harmonic import run_harmonic
from relaytune.identification.problem import Estimate, Problem
from relaytune.identification.response import TIME_DOMAIN_STRUCTURES
from relaytune.identification.structures import STRUCTURES

__all__ = ["ENTRY_POINT_GROUP", "METHODS", "Method", "get_method", "method_names", "plugin_names"]

#: entry-point group through which other packages add methods
ENTRY_POINT_GROUP = "relaytune.methods"


@dataclass(frozen=True, slots=True)
class Method:
    """An identification method.

    Attributes
    ----------
    name : str
        Registry key, as on the command line.
    summary : str
        What the method does, in one sentence (the start of every result's reason).
    needs_waveform : bool
        It needs the recorded ``u`` and ``y`` (not just the cycle's numbers).
    run : callable
        ``run(problem) -> Estimate``.
    structures : tuple of str or None
        The structures it can identify (None: all).
    """

    name: str
    summary: str
    needs_waveform: bool
    run: Callable[[Problem], Estimate]
    structures: tuple[str, ...] | None = None


#: the structures with closed forms (the describing-function and exact relations)
_CLOSED = tuple(name for name, s in STRUCTURES.items() if s.df is not None)

#: the built-in methods, in the order of the command line's choices
METHODS: dict[str, Method] = {
    m.name: m
    for m in (
        Method("df", "describing-function balance (reference eqs. 3.5-3.6 for FOPDT; consistent "
               "forms otherwise).", False, run_df, _CLOSED),
        Method("df-thesis", "the reference's SOPDT eqs. 3.12-3.13 exactly as printed (not a valid "
               "inversion: see docs/reference-discrepancies.md).", False, run_df_thesis, ("sopdt",)),
        Method("exact", "exact limit-cycle relations of the relay loop (no describing-function "
               "approximation).", False, run_exact, _CLOSED),
        Method("harmonic", "least-squares fit of the model to G(jkw) = Y_k/U_k measured over whole "
               "periods.", True, run_harmonic),
        Method("fit", "least-squares fit of the model's exact response to the whole recorded "
               "waveform.", True, run_fit, TIME_DOMAIN_STRUCTURES),
    )
}


def _plugins() -> dict[str, metadata.EntryPoint]:
    eps = metadata.entry_points(group=ENTRY_POINT_GROUP)
    return {ep.name: ep for ep in eps if ep.name not in METHODS and ep.name != "auto"}


def plugin_names() -> tuple[str, ...]:
    """The names of the registered plug-in methods (none imported)."""
    return tuple(sorted(_plugins()))


def method_names() -> tuple[str, ...]:
    """``'auto'``, the built-in methods and every registered plug-in's name (none imported)."""
    return ("auto", *METHODS, *plugin_names())


def _as_method(obj: Any, name: str) -> Method:
    if isinstance(obj, Method):
        return obj
    try:
        return Method(name=name, summary=str(obj.summary), needs_waveform=bool(obj.needs_waveform),
                      run=obj.run, structures=getattr(obj, "structures", None))
    except AttributeError:
        raise InvalidParameterError(
            f"the method plug-in {name!r} does not provide summary, needs_waveform and run."
        ) from None


def get_method(name: str) -> Method:
    """The record of method `name`; a one-line error listing the choices otherwise.

    Raises
    ------
    InvalidParameterError
        For an unknown name, or a plug-in that cannot be loaded (its reason named).
    """
    if name in METHODS:
        return METHODS[name]
    ep = _plugins().get(name)
    if ep is None:
        raise InvalidParameterError(
            f"`method` must be one of {', '.join(method_names())}; got {name!r}."
        )
    try:
        obj = ep.load()
    except ImportError as exc:
        raise InvalidParameterError(
            f"`method` {name!r} is not available: {exc} (for 'ml', install the [ml] extra: "
            "pip install 'relaytune[ml]')."
        ) from None
    return _as_method(obj, name)
