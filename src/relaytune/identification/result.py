"""The result of an identification: one type for every method and structure."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from relaytune.identification.ultimate import UltimatePoint
from relaytune.plants import FOPDT, IFOPDT, IPDT, SOPDT, Plant, UnstableFOPDT

__all__ = ["GAIN_SOURCES", "SCHEMA_VERSION", "STRUCTURES", "Identification", "build_model"]

#: model structures every method understands
STRUCTURES = ("fopdt", "sopdt", "ipdt", "ifopdt", "ufopdt")
#: where the static gain K came from
GAIN_SOURCES = ("given", "biased-relay", "fit", "assumed")
#: version of the ``to_dict`` / ``relaytune identify --json`` schema (docs/identify-json.md)
SCHEMA_VERSION = 1


def build_model(structure: str, params: dict[str, float]) -> Plant:
    """Make the plant of `structure` from a parameter dict with keys K, T1, D (and T2).

    Examples
    --------
    >>> from relaytune.identification.result import build_model
    >>> build_model("fopdt", {"K": 1.0, "T1": 10.0, "D": 1.0}).spec
    'fopdt:K=1,T1=10,D=1'
    """
    k, d = params["K"], params["D"]
    if structure == "fopdt":
        return FOPDT(gain=k, time_constant=params["T1"], dead_time=d)
    if structure == "sopdt":
        t2 = params.get("T2")
        return SOPDT(gain=k, time_constant=params["T1"], dead_time=d,
                     time_constant2=None if t2 is None or not math.isfinite(t2) else t2)
    if structure == "ipdt":
        return IPDT(gain=k, dead_time=d)
    if structure == "ifopdt":
        return IFOPDT(gain=k, time_constant=params["T1"], dead_time=d)
    if structure == "ufopdt":
        return UnstableFOPDT(gain=k, time_constant=params["T1"], dead_time=d)
    raise KeyError(structure)


@dataclass(frozen=True)
class Identification:
    """An identified process model with its provenance and honest uncertainty.

    Attributes
    ----------
    model : Plant
        The identified plant.
    structure : str
        One of :data:`STRUCTURES`.
    method : str
        The method that produced the numbers (``'auto'`` resolves to the one it chose).
    parameters : dict
        ``K``, ``T1`` (not for IPDT), ``D``, and ``T2`` for a distinct-pole SOPDT.
    uncertainty : dict
        One-sigma standard uncertainty per parameter (NaN where it cannot be assessed,
        e.g. from values alone); see ``docs/identify-json.md`` for how each is obtained.
    gain_source : str
        ``'given'``, ``'biased-relay'``, ``'fit'`` or ``'assumed'`` (K = 1, said in a warning).
    residual : float
        Relative RMS misfit of the data the method used (0 for closed forms on
        two numbers; NaN if undefined).
    reason : str
        Why this method (and, for ``auto``, why it was chosen).
    warnings : tuple of str
        Everything a user should know about the result.
    limit_cycle : LimitCycle or dict
        The measured limit cycle; from values alone a dict
        ``{'amplitude': A, 'period': T, 'cycles': None}``.
    ultimate : UltimatePoint
        Ultimate gain/period from the model and the classic ``4h/(pi a)``.
    relay : dict
        Relay height, bias and hysteresis used by the method.
    """

    model: Plant
    structure: str
    method: str
    parameters: dict[str, float]
    uncertainty: dict[str, float]
    gain_source: str
    residual: float
    reason: str
    warnings: tuple[str, ...]
    limit_cycle: Any
    ultimate: UltimatePoint
    relay: dict[str, float] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        """The ``relaytune identify --json`` object (schema in ``docs/identify-json.md``).

        Examples
        --------
        >>> from relaytune.identification import identify_from_values
        >>> d = identify_from_values(0.5, 4.0, 1.0, model="fopdt", method="exact").to_dict()
        >>> sorted(k for k in d if k in ("K", "T1", "D", "method", "model"))
        ['D', 'K', 'T1', 'method', 'model']
        """
        out: dict[str, Any] = {
            "schema_version": SCHEMA_VERSION,
            "model": self.structure,
            "plant": self.model.spec,
            "method": self.method,
            "gain_source": self.gain_source,
            "reason": self.reason,
            "residual": self.residual,
            "warnings": list(self.warnings),
            "uncertainty": dict(self.uncertainty),
            "parameters": dict(self.parameters),
            "ultimate": self.ultimate.to_dict(),
            "relay": dict(self.relay),
        }
        for key in ("K", "T1", "D", "T2"):
            if key in self.parameters:
                out[key] = self.parameters[key]
        if self.limit_cycle is None:
            out["limit_cycle"] = None
        elif hasattr(self.limit_cycle, "to_dict"):
            out["limit_cycle"] = self.limit_cycle.to_dict()
        else:
            out["limit_cycle"] = dict(self.limit_cycle)
        return out

    def plot(self, ax: Any = None) -> Any:
        """Nyquist plot of the identified model with the measured frequency points.

        Returns the :class:`matplotlib.figure.Figure` (not registered with pyplot).
        """
        import numpy as np

        from relaytune._style import (
            DIMENSIONLESS,
            HARMONIC_STYLE,
            POINT_STYLE,
            ZERO_STYLE,
            axis_label,
            figure_with_axes,
            legend_below,
            style_for,
        )

        fig, ax, made = figure_with_axes(ax, (6.0, 5.4))
        lc = self.limit_cycle
        w0 = 2.0 * np.pi / self.ultimate.pu_relay
        w = np.geomspace(w0 / 20.0, w0 * 10.0, 800)
        g = self.model.frequency_response(w)
        ax.plot(g.real, g.imag, label=f"{self.structure.upper()} ({self.method})",
                **style_for(self.method))
        harmonics = getattr(lc, "harmonics", None) or ()
        pts = [h.G for h in harmonics if abs(getattr(h, "U", 1.0)) > 0 and np.isfinite(h.G)]
        if pts:
            ax.plot([p.real for p in pts], [p.imag for p in pts], label="measured G(jkω)",
                    **HARMONIC_STYLE)
        ax.plot([-1.0 / self.ultimate.ku_relay], [0.0], label="−1/Ku (relay, describing function)",
                **POINT_STYLE)
        ax.axhline(0.0, **ZERO_STYLE)
        ax.axvline(0.0, **ZERO_STYLE)
        ax.set_xlabel(axis_label("Re G(jω)", DIMENSIONLESS))
        ax.set_ylabel(axis_label("Im G(jω)", DIMENSIONLESS))
        if made:
            legend_below(fig)
        return fig
