"""What the report's figures share: the models shown, their labels, the signals' units."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from relaytune._style import ratio_unit
from relaytune.reports.analysis import Analysis
from relaytune.reports.units import signal_units

__all__ = [
    "MIN_HARMONIC_INPUT",
    "TRUE_LABEL",
    "figure_units",
    "gain_unit",
    "measured_harmonics",
    "model_label",
    "models",
]

#: label of the true plant's curves
TRUE_LABEL = "true plant"
#: harmonics whose input |U_k| is below this fraction of |U_1| are not shown (noise over ~0)
MIN_HARMONIC_INPUT = 0.05


def figure_units(analysis: Analysis) -> dict[str, str | None]:
    """Units of ``t``, ``y`` and ``u`` of the analysed recording (see :mod:`relaytune.reports.units`)."""
    return signal_units(analysis.recording)


def gain_unit(analysis: Analysis) -> str:
    """Unit of the plant's gain and frequency response, ``y/u``."""
    units = figure_units(analysis)
    return ratio_unit(units["y"], units["u"])


def measured_harmonics(analysis: Analysis) -> list[Any]:
    """The recorded cycle's harmonics whose ``G = Y/U`` means something (``U`` not ~0)."""
    hs = analysis.limit_cycle.harmonics
    u1 = abs(hs[0].U) if hs else 0.0
    # even harmonics of a (nearly) symmetric relay have U_k ~ 0: their G = Y/U is noise
    return [h for h in hs if np.isfinite(h.G.real) and np.isfinite(h.G.imag)
            and abs(h.U) > MIN_HARMONIC_INPUT * u1]


def model_label(res: Any) -> str:
    """Short label of an identified model: its structure and parameters to 4 digits."""
    params = ", ".join(f"{k}={v:.4g}" for k, v in res.parameters.items() if math.isfinite(v))
    return f"{res.structure.upper()} {params}"


def models(analysis: Analysis) -> dict[str, Any]:
    """method -> Identification, one entry per distinct model ('auto' shown as 'auto = harmonic')."""
    out: dict[str, Any] = {}
    for key, res in analysis.successful_identifications().items():
        label = key if res.method == key else f"{key} = {res.method}"
        if key == "auto" and any(res.model == r.model for r in out.values()):
            continue  # the same curve as the method 'auto' chose
        out[label] = res
    return out
