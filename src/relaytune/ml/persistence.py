"""Saving and loading learned models in safe formats only (never pickle).

A model directory holds:

* ``manifest.json``: ``schema_version``, the relaytune version, and per model
  its family, structure, feature names, targets, training domain, the
  estimator's parameters and the sha256 of its file;
* one file per model: scikit-learn pipelines in the skops format (loaded with
  an explicit list of trusted types, never ``trusted=True``), XGBoost models as
  XGBoost's own JSON.

Every file is written atomically and the manifest last, so an interrupted save
leaves no manifest pointing at half-written files. On load, a missing file, a
hash mismatch (tampered or truncated), a broken manifest, another schema
version or a type outside the trusted list is refused with
:class:`~relaytune.exceptions.ModelFileError`.
"""

from __future__ import annotations

import hashlib
import json
import re
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from relaytune.exceptions import InvalidParameterError, ModelFileError
from relaytune.io import atomic_path, atomic_write_text
from relaytune.ml.models import RelayModelRegressor

__all__ = ["MANIFEST", "SCHEMA_VERSION", "TRUSTED_TYPES", "load_models", "save_models"]

#: version of the directory layout and manifest; bump on any incompatible change
SCHEMA_VERSION = 1
MANIFEST = "manifest.json"

#: the only types beyond skops' default-trusted ones a model file may contain (checked before loading)
TRUSTED_TYPES = (
    "sklearn.tree._tree.Tree",
    "sklearn.ensemble._hist_gradient_boosting.predictor.TreePredictor",
)

_KEY = re.compile(r"^[A-Za-z0-9_.-]+$")


def _sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def _jsonable(value: Any) -> Any:
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_jsonable(v) for v in value]
    if isinstance(value, np.generic):
        return value.item()
    return value


def save_models(
    models: Mapping[str, RelayModelRegressor],
    directory: str | Path,
    *,
    metadata: Mapping[str, Any] | None = None,
) -> Path:
    """Save fitted models into `directory` (created if missing) with a manifest.

    Parameters
    ----------
    models : mapping of str to RelayModelRegressor
        Name (file stem: letters, digits, ``_.-``) to fitted estimator.
    directory : path
    metadata : mapping, optional
        Extra JSON-ready information for the manifest (dataset, leaderboard, ...).

    Returns
    -------
    Path
        The manifest path.

    Examples
    --------
    >>> import tempfile
    >>> from relaytune.ml.dataset import generate_dataset
    >>> df = generate_dataset(24, families=("fopdt",), rng=0, n_jobs=1, progress=False)
    >>> est = RelayModelRegressor("dt", cv=0).fit(df, df[["fopdt_T1", "fopdt_D"]])
    >>> path = save_models({"fopdt": est}, tempfile.mkdtemp())
    >>> path.name
    'manifest.json'
    """
    import skops.io as sio

    from relaytune import __version__

    out = Path(directory)
    out.mkdir(parents=True, exist_ok=True)
    entries: dict[str, Any] = {}
    for key, est in models.items():
        if not _KEY.match(key):
            raise InvalidParameterError(
                f"model name {key!r} must use only letters, digits, '_', '.', '-'."
            )
        if not isinstance(est, RelayModelRegressor) or not hasattr(est, "estimator_"):
            raise InvalidParameterError(f"`models[{key!r}]` must be a fitted RelayModelRegressor.")
        if est.model == "xgb":
            fname, fmt = f"{key}.xgb.json", "xgboost-json"
            with atomic_path(out / fname) as tmp:
                # XGBoost's own format; the '.json' suffix selects JSON
                json_tmp = tmp.with_name(tmp.name + ".json")
                est.estimator_.named_steps["model"].save_model(str(json_tmp))
                json_tmp.replace(tmp)
        else:
            fname, fmt = f"{key}.skops", "skops"
            with atomic_path(out / fname) as tmp:
                sio.dump(est.estimator_, tmp)
        entries[key] = {
            "file": fname,
            "format": fmt,
            "sha256": _sha256(out / fname),
            "model": est.model,
            "structure": est.structure,
            "residual": bool(est.residual),
            "base": est.base_,
            "params": _jsonable(est.get_params()),
            "best_params": _jsonable(est.best_params_),
            "feature_names": list(est.feature_names),
            "targets": list(est.target_names),
            "domain": _jsonable(est.domain_),
        }
    manifest = {
        "schema_version": SCHEMA_VERSION,
        "relaytune_version": __version__,
        "format": "relaytune-ml-models",
        "models": entries,
        "metadata": _jsonable(dict(metadata or {})),
    }
    path = out / MANIFEST
    atomic_write_text(path, json.dumps(manifest, indent=1, sort_keys=True) + "\n")
    return path


def read_manifest(directory: str | Path) -> dict[str, Any]:
    """Read and validate the manifest of a model directory (no model is loaded)."""
    path = Path(directory) / MANIFEST
    if not path.is_file():
        raise ModelFileError(
            f"`model_dir` {str(directory)!r} has no {MANIFEST}; it is not a relaytune model directory "
            "(create one with `relaytune train`)."
        )
    try:
        manifest = json.loads(path.read_text(encoding="utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError) as err:
        raise ModelFileError(
            f"{path} is not valid JSON ({err}); the file is truncated or corrupt."
        ) from err
    if not isinstance(manifest, dict) or manifest.get("format") != "relaytune-ml-models":
        raise ModelFileError(f"{path} is not a relaytune model manifest.")
    version = manifest.get("schema_version")
    if version != SCHEMA_VERSION:
        raise ModelFileError(
            f"{path} has schema_version {version!r}; this relaytune reads schema {SCHEMA_VERSION}. "
            "Retrain the model with this version (`relaytune train`)."
        )
    if not isinstance(manifest.get("models"), dict) or not manifest["models"]:
        raise ModelFileError(f"{path} lists no models.")
    return manifest


def _load_one(directory: Path, key: str, entry: Mapping[str, Any]) -> RelayModelRegressor:
    import skops.io as sio

    try:
        fname = str(entry["file"])
        fmt = entry["format"]
        expected = str(entry["sha256"])
    except (KeyError, TypeError) as err:
        raise ModelFileError(f"manifest entry {key!r} is incomplete ({err}).") from err
    path = directory / fname
    if Path(fname).name != fname or not path.is_file():
        raise ModelFileError(f"model file {fname!r} of {key!r} is missing from {directory}.")
    actual = _sha256(path)
    if actual != expected:
        raise ModelFileError(
            f"{path} does not match its sha256 in the manifest (expected {expected[:12]}..., got "
            f"{actual[:12]}...): the file was modified or truncated. Refusing to load it; retrain or restore it."
        )
    if fmt == "skops":
        try:
            untrusted = sio.get_untrusted_types(file=path)
        except Exception as err:  # skops raises several types for a corrupt archive
            raise ModelFileError(f"{path} is not a readable skops file ({err}).") from err
        unknown = sorted(set(untrusted) - set(TRUSTED_TYPES))
        if unknown:
            raise ModelFileError(
                f"{path} contains types outside relaytune's trusted list: {unknown}. Refusing to load it."
            )
        try:
            inner = sio.load(path, trusted=list(untrusted))
        except Exception as err:
            raise ModelFileError(f"{path} cannot be loaded ({err}).") from err
    elif fmt == "xgboost-json":
        from sklearn.pipeline import Pipeline
        from xgboost import XGBRegressor

        reg = XGBRegressor()
        try:
            reg.load_model(str(path))
        except Exception as err:
            raise ModelFileError(f"{path} is not a readable XGBoost JSON model ({err}).") from err
        inner = Pipeline([("model", reg)])
    else:
        raise ModelFileError(f"model {key!r} has unknown format {fmt!r}.")
    try:
        est = RelayModelRegressor(**entry["params"])
        est.estimator_ = inner
        est.base_ = entry["base"]
        est.best_params_ = dict(entry["best_params"])
        est.domain_ = {k: [float(v[0]), float(v[1])] for k, v in entry["domain"].items()}
        est.n_features_in_ = len(entry["feature_names"])
    except (KeyError, TypeError, ValueError) as err:
        raise ModelFileError(f"manifest entry {key!r} is inconsistent ({err}).") from err
    if list(est.feature_names) != list(entry["feature_names"]):
        raise ModelFileError(
            f"model {key!r} was trained on features {entry['feature_names']} but this relaytune computes "
            f"{list(est.feature_names)}; retrain it with this version."
        )
    return est


def load_models(directory: str | Path) -> dict[str, RelayModelRegressor]:
    """Load every model of a directory written by :func:`save_models`, verifying hashes.

    Raises
    ------
    ModelFileError
        For a missing or broken manifest, another schema version, a missing,
        tampered or truncated model file, or an untrusted type.

    Examples
    --------
    >>> from relaytune.ml.persistence import load_models
    >>> from relaytune.ml.api import default_model_dir
    >>> sorted(load_models(default_model_dir()))
    ['fopdt', 'sopdt']
    """
    directory = Path(directory)
    manifest = read_manifest(directory)
    return {key: _load_one(directory, key, entry) for key, entry in manifest["models"].items()}
