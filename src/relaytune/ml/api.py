"""The learned identification method ``ml``: a plug-in of the identification registry.

Registered through the entry point ``relaytune.methods: ml`` (``pyproject.toml``), so
``identify(..., method="ml")`` and ``relaytune identify --method ml`` load it on first use
and nothing else in the identification layer knows about machine learning.
"""

from __future__ import annotations

import math
import warnings
from importlib import resources
from pathlib import Path
from typing import Any

import pandas as pd

from relaytune._validation import check_choice
from relaytune.exceptions import IdentificationError, ModelFileError, OutOfDomainWarning
from relaytune.identification import Estimate, Identification, LagDelay, Method, Problem, identify
from relaytune.ml.features import experiment_features
from relaytune.ml.models import RelayModelRegressor
from relaytune.ml.persistence import load_models, read_manifest

__all__ = ["ML_METHOD", "default_model_dir", "identify_ml", "predict_from_features", "run_ml"]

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


def _pick(model_dir: Path, structure: str) -> tuple[str, RelayModelRegressor]:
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
) -> LagDelay:
    """``LagDelay(T1, D)`` in seconds of one feature row (:func:`~relaytune.ml.features.extract_features`).

    Warns :class:`~relaytune.exceptions.OutOfDomainWarning` outside the training domain.
    """
    structure = check_choice("model", model, ML_STRUCTURES)
    directory = default_model_dir() if model_dir is None else Path(model_dir)
    _, est = _pick(directory, structure)
    row = pd.DataFrame([features])
    t1, d = est.predict(row)[0]
    return LagDelay(float(t1), float(d))


def run_ml(p: Problem) -> Estimate:
    """The ``ml`` method on a measured experiment (the plug-in's ``run``).

    The static gain is the problem's (given, or from a biased relay); otherwise
    it comes from the method ``auto`` would pick (fit or harmonic), and the
    result says that the learned model inherits its error. The limit cycle's
    features, with the relay as used, go through the learned model, which
    corrects the closed-form estimate for the plant's real shape.
    """
    structure = check_choice("model", p.structure.name, ML_STRUCTURES)
    model_dir = p.method_options.get("model_dir")
    directory = default_model_dir() if model_dir is None else Path(model_dir)
    key, est = _pick(directory, structure)
    notes: list[str] = []
    k = p.gain
    k_sigma = 0.0
    source = None
    if k is None:
        from relaytune.identification.auto import choose_method
        from relaytune.identification.methods import get_method

        name, _ = choose_method(p)
        base = get_method(name).run(p)
        k, k_sigma, source = float(base.parameters["K"]), base.uncertainty.get("K", math.nan), \
            base.gain_source or "fit"
        notes.append(
            f"static gain K={k:.4g} comes from method {name!r} ({source}); the learned model was "
            "trained with K known, so T1 and D inherit any error in K: pass gain= (--gain) or use a "
            "biased relay.")
    feats = experiment_features(p, gain=k)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", OutOfDomainWarning)
        t1, d = est.predict(pd.DataFrame([feats]))[0]
    for w in caught:
        notes.append(str(w.message))
    if not (math.isfinite(t1) and math.isfinite(d) and t1 > 0 and d > 0):
        raise IdentificationError(f"the learned model returned T1={t1}, D={d}; use a closed-form method.")
    nan = math.nan
    kind = f"residual to {est.base_}" if est.residual else "direct"
    return Estimate(
        {"K": float(k), "T1": float(t1), "D": float(d)}, {"K": k_sigma, "T1": nan, "D": nan},
        residual=nan, gain_source=source, notes=tuple(notes),
        detail=f" Learned model {key!r} ({est.model}, {kind}) from {directory}.",
    )


#: the plug-in the identification registry loads for ``method='ml'`` (entry point
#: ``relaytune.methods: ml``)
ML_METHOD = Method(
    name="ml", summary="learned model (six families, trained on simulated plants) correcting the "
    "closed-form estimate for the plant's real shape.", needs_waveform=False, run=run_ml,
    structures=ML_STRUCTURES,
)


def identify_ml(data: Any, *, model: str = "fopdt", model_dir: str | Path | None = None,
                gain: float | None = None, relay_height: float | None = None,
                hysteresis: float | None = None) -> Identification:
    """Identify an FOPDT or double-pole SOPDT with a learned model.

    The same as ``identify(data, method="ml", method_options={"model_dir": model_dir})``.

    Parameters
    ----------
    data : Recording, LimitCycle or MeasuredExperiment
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
        ``method='ml'``; ``warnings`` include an out-of-domain note when the query
        is outside the training data.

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
    return identify(data, model=model, method="ml", gain=gain, relay_height=relay_height,
                    hysteresis=hysteresis, method_options={"model_dir": model_dir})
