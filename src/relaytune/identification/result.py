"""The result of an identification: one type for every method and structure."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

from relaytune.exceptions import InvalidDataError
from relaytune.identification.structures import STRUCTURES, get_structure
from relaytune.identification.ultimate import UltimatePoint
from relaytune.plants import Plant, parse_plant_spec

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = ["GAIN_SOURCES", "SCHEMA_VERSION", "Identification"]

#: where the static gain K came from
GAIN_SOURCES = ("given", "biased-relay", "fit", "assumed")
#: version of the ``to_dict`` / ``relaytune identify --json`` schema (docs/identify-json.md)
SCHEMA_VERSION = 1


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
    switching : {'analog', 'sample'}
        How the relay switched (given, stated in the metadata, or decided from the data).
    from_values : bool
        Identified from the cycle's amplitude and period alone.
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
    switching: str = "analog"
    from_values: bool = False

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
            "switching": self.switching,
        }
        for key in ("K", "T1", "D", "T2"):
            if key in self.parameters:
                out[key] = self.parameters[key]
        lc = self.limit_cycle
        if lc is None:
            out["limit_cycle"] = None
        elif self.from_values:
            out["limit_cycle"] = {"amplitude": lc.amplitude, "period": lc.period, "cycles": None,
                                  "relay_amplitude": lc.relay_amplitude, "hysteresis": lc.hysteresis}
        elif hasattr(lc, "to_dict"):
            out["limit_cycle"] = lc.to_dict()
        else:
            out["limit_cycle"] = dict(lc)
        return out

    @classmethod
    def from_dict(cls, data: Any, source: str = "the JSON") -> Identification:
        """Rebuild an identification from its :meth:`to_dict` object (``relaytune identify --json``).

        The model comes from :meth:`model_from_dict`; the limit cycle keeps the
        numbers the JSON holds (amplitude, period, relay height, hysteresis), so the
        result can be tuned and compared with the classic relay estimate.

        Examples
        --------
        >>> from relaytune.identification import identify_from_values
        >>> d = identify_from_values(0.5, 4.0, 1.0, model="fopdt", method="exact").to_dict()
        >>> back = Identification.from_dict(d)
        >>> back.model == identify_from_values(0.5, 4.0, 1.0, model="fopdt", method="exact").model
        True
        """
        from relaytune.identification.ultimate import ultimate_point
        from relaytune.signals import LimitCycle

        model = cls.model_from_dict(data, source)

        def num(obj: Any, key: str) -> float | None:
            v = obj.get(key) if isinstance(obj, dict) else None
            if isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v):
                return float(v)
            return None

        lc_d = data.get("limit_cycle") if isinstance(data.get("limit_cycle"), dict) else {}
        relay = data.get("relay") if isinstance(data.get("relay"), dict) else {}
        a, period = num(lc_d, "amplitude"), num(lc_d, "period")
        h = num(data, "relay_height") or num(relay, "amplitude") or num(lc_d, "relay_amplitude")
        eps = num(relay, "hysteresis") or num(lc_d, "hysteresis") or 0.0
        lc = None
        if a is not None and period is not None and h is not None and a > 0 and period > 0 and h > 0:
            lc = LimitCycle.from_values(a, period, h, hysteresis=min(max(eps, 0.0), 0.99 * a))
        if lc is not None:
            ultimate = ultimate_point(model, lc.relay_amplitude, lc.amplitude, lc.period)
        else:
            nan = math.nan
            ultimate = UltimatePoint(ku_model=nan, pu_model=nan, ku_relay=nan, pu_relay=nan)
        structure = data.get("model") if data.get("model") in STRUCTURES else model.kind
        params = data.get("parameters") if isinstance(data.get("parameters"), dict) else {}
        warns = data.get("warnings")
        return cls(
            model=model, structure=str(structure), method=str(data.get("method", "unknown")),
            parameters={k: float(v) for k, v in params.items()
                        if isinstance(v, (int, float)) and not isinstance(v, bool)},
            uncertainty={k: (float(v) if isinstance(v, (int, float)) else math.nan)
                         for k, v in (data.get("uncertainty") or {}).items()}
            if isinstance(data.get("uncertainty"), dict) else {},
            gain_source=str(data.get("gain_source", "given")),
            residual=num(data, "residual") or 0.0, reason=str(data.get("reason", f"read from {source}")),
            warnings=tuple(str(w) for w in warns) if isinstance(warns, list) else (),
            limit_cycle=lc, ultimate=ultimate,
            relay={"amplitude": h or math.nan, "hysteresis": eps, "bias": num(relay, "bias") or 0.0},
            switching=str(data.get("switching", "analog")), from_values=True,
        )

    @staticmethod
    def model_from_dict(data: Any, source: str = "the JSON") -> Plant:
        """The model of an identification object (``relaytune identify --json`` or a hand-written one).

        Accepts the ``plant`` spec (which keeps distinct poles), or ``model`` (a
        structure name, a spec, or ``{"structure", "spec"}``) with the parameters
        at the top level or under ``parameters``.

        Raises
        ------
        InvalidDataError
            If the object names no known structure or lacks a parameter.

        Examples
        --------
        >>> Identification.model_from_dict({"model": "fopdt", "K": 2.0, "T1": 5.0, "D": 1.0}).spec
        'fopdt:K=2,T1=5,D=1'
        """
        if not isinstance(data, dict):
            raise InvalidDataError(f"{source} must hold a JSON object; got {type(data).__name__}.")
        kind = data.get("model")
        if isinstance(kind, dict):
            if isinstance(kind.get("spec"), str):
                return parse_plant_spec(kind["spec"])
            kind = kind.get("structure")
        if isinstance(kind, str) and ":" in kind:
            return parse_plant_spec(kind)
        if isinstance(data.get("plant"), str) and ":" in data["plant"]:
            return parse_plant_spec(data["plant"])
        if kind not in STRUCTURES:
            raise InvalidDataError(
                f"`model` in {source} must be one of {', '.join(STRUCTURES)}; got {kind!r}."
            )
        structure = get_structure(kind)
        given = data.get("parameters")
        params = given if isinstance(given, dict) else data
        values: dict[str, float] = {}
        missing = []
        for name in (*structure.parameters, *structure.optional):
            value = params.get(name)
            if value is None:
                if name in structure.parameters:
                    missing.append(name)
                continue
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
                raise InvalidDataError(f"`{name}` in {source} must be a finite number; got {value!r}.")
            values[name] = float(value)
        if missing:
            raise InvalidDataError(f"{source} lacks {', '.join(missing)} for a {kind} model.")
        return structure.build(values)

    def plot(self, ax: Any = None) -> Figure:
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
