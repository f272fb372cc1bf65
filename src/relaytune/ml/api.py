"""``identify_ml``: the learned identification as one call (``relaytune identify --method ml``)."""

from __future__ import annotations

import math
import warnings
from importlib import resources
from pathlib import Path
from typing import Any

import pandas as pd

from relaytune._validation import check_choice
from relaytune.exceptions import IdentificationError, ModelFileError, OutOfDomainWarning
from relaytune.identification import Identification, identify
from relaytune.identification.result import build_model
from relaytune.identification.ultimate import ultimate_point
from relaytune.ml.features import extract_features
from relaytune.ml.persistence import load_models, read_manifest

__all__ = ["default_model_dir", "identify_ml", "predict_from_features"]

#: structures a learned model can identify
ML_STRUCTURES = ("fopdt", "sopdt")


def default_model_dir() -> Path:
    """Directory of the small model shipped inside the package (``scripts/make_default_model.py``).

    Examples
    --------
    >>> (default_model_dir() / "manifest.json").is_file()
    True
    """
    return Path(str(resources.files("relaytune") / "data" / "default_model"))


def _pick(model_dir: Path, structure: str):
    manifest = read_manifest(model_dir)
    names = [k for k, e in manifest["models"].items() if e.get("structure") == structure]
    if not names:
        raise ModelFileError(
            f"{model_dir} has no model for structure {structure!r} (it has {sorted(manifest['models'])}); "
            f"train one with `relaytune train DATA --target {structure}`."
        )
    default = manifest.get("metadata", {}).get("default", {}).get(structure)
    key = default if default in names else min(names)
    return key, load_models(model_dir)[key]


def predict_from_features(
    features: dict[str, float], *, model: str = "fopdt", model_dir: str | Path | None = None
):
    """``(T1, D)`` in seconds of one feature row (:func:`~relaytune.ml.features.extract_features`).

    Warns :class:`~relaytune.exceptions.OutOfDomainWarning` outside the training domain.
    """
    structure = check_choice("model", model, ML_STRUCTURES)
    directory = default_model_dir() if model_dir is None else Path(model_dir)
    _, est = _pick(directory, structure)
    row = pd.DataFrame([features])
    t1, d = est.predict(row)[0]
    return float(t1), float(d)


def identify_ml(
    data: Any,
    *,
    model: str = "fopdt",
    model_dir: str | Path | None = None,
    gain: float | None = None,
    relay_height: float | None = None,
    hysteresis: float | None = None,
) -> Identification:
    """Identify an FOPDT or double-pole SOPDT with a learned model.

    The limit cycle is measured and the static gain found exactly as
    :func:`relaytune.identification.identify` does (``gain`` given, a biased
    relay, or the waveform fit); the features of that limit cycle then go
    through the learned model, which corrects the closed-form estimate for the
    plant's real shape.

    Parameters
    ----------
    data : Recording or LimitCycle
        A recorded relay experiment, or its measured limit cycle.
    model : {'fopdt', 'sopdt'}
        Structure to identify (the SOPDT is ``K e^{-Ds}/(T1 s+1)^2``).
    model_dir : path, optional
        A directory written by ``relaytune train``; default the model shipped
        with relaytune (trained on simulated plants, see ``docs/ml.md``).
    gain, relay_height, hysteresis : float, optional
        As for :func:`relaytune.identification.identify`.

    Returns
    -------
    Identification
        ``method='ml'``; ``reason`` names the learned model, ``warnings``
        include an out-of-domain note when the query is outside the training data.

    Raises
    ------
    ModelFileError
        If the model directory is missing, tampered with or of another schema.
    LimitCycleNotFoundError, IdentificationError
        As :func:`relaytune.identification.identify`.

    Examples
    --------
    >>> from relaytune.plants import parse_plant_spec
    >>> from relaytune.relay import Relay, simulate_relay_experiment
    >>> plant = parse_plant_spec("lags:K=1,T=1x4,D=0.5")
    >>> exp = simulate_relay_experiment(plant, Relay(8.0), dt=0.05, duration=200.0)
    >>> res = identify_ml(exp.to_recording(), gain=1.0)
    >>> res.method, res.structure
    ('ml', 'fopdt')
    """
    structure = check_choice("model", model, ML_STRUCTURES)
    directory = default_model_dir() if model_dir is None else Path(model_dir)
    key, est = _pick(directory, structure)
    # harmonic (fast, exact for any LTI plant's G(jw)) when K is known; else auto finds K
    method = "harmonic" if gain is not None else "auto"
    base = identify(
        data,
        model=structure,
        method=method,
        gain=gain,
        relay_height=relay_height,
        hysteresis=hysteresis,
    )
    k = float(base.parameters["K"])
    cycle = base.limit_cycle if base.limit_cycle is not None else data
    feats = extract_features(cycle, None, gain=k)
    if relay_height is not None:
        feats = extract_features(_Override(cycle, relay_height, hysteresis), None, gain=k)
    notes = list(base.warnings)
    if base.gain_source not in ("given", "biased-relay"):
        notes.append(
            f"static gain K={k:.4g} comes from method {base.method!r} ({base.gain_source}); the learned model "
            "was trained with K known, so T1 and D inherit any error in K: pass gain= or use a biased relay."
        )
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", OutOfDomainWarning)
        t1, d = est.predict(pd.DataFrame([feats]))[0]
    for w in caught:
        if issubclass(w.category, OutOfDomainWarning):
            notes.append(str(w.message))
            warnings.warn(str(w.message), OutOfDomainWarning, stacklevel=2)
        else:  # pragma: no cover - pass other warnings on unchanged
            warnings.warn(w.message, w.category, stacklevel=2)
    if not (math.isfinite(t1) and math.isfinite(d) and t1 > 0 and d > 0):
        raise IdentificationError(
            f"the learned model returned T1={t1}, D={d}; use a closed-form method."
        )
    params = {"K": k, "T1": float(t1), "D": float(d)}
    plant = build_model(structure, params)
    h, a, period = feats["h"], feats["A_p"], feats["T"]
    nan = float("nan")
    return Identification(
        model=plant,
        structure=structure,
        method="ml",
        parameters=params,
        uncertainty={"K": base.uncertainty.get("K", nan), "T1": nan, "D": nan},
        gain_source=base.gain_source,
        residual=nan,
        reason=(
            f"learned model {key!r} ({est.model}, {'residual to ' + str(est.base_) if est.residual else 'direct'}) "
            f"from {directory}; limit cycle and gain as method {base.method!r}"
        ),
        warnings=tuple(notes),
        limit_cycle=base.limit_cycle,
        ultimate=ultimate_point(plant, h, a, period),
        relay=dict(base.relay),
    )


class _Override:
    """A limit cycle seen with a user-given relay height / hysteresis."""

    def __init__(self, cycle: Any, h: float, eps: float | None) -> None:
        self._cycle, self.relay_amplitude = cycle, float(h)
        self.hysteresis = (
            float(eps) if eps is not None else float(getattr(cycle, "hysteresis", 0.0) or 0.0)
        )

    def __getattr__(self, name: str) -> Any:
        return getattr(self._cycle, name)
