"""Saving and loading learned models in safe formats only (never pickle).

A model directory holds:

* ``manifest.json``: ``schema_version``, the relaytune version, and per model
  its family, structure, feature names, targets, training domain, the
  estimator's parameters and the sha256 of its file; the sha256 of further files
  (the leaderboard); and ``manifest_sha256``, the sha256 of all of that in
  canonical JSON, so that every field of the manifest is covered, not only the
  model files;
* one file per model: scikit-learn pipelines in the skops format (loaded with
  an explicit list of trusted types, never ``trusted=True``), XGBoost models as
  XGBoost's own JSON.

Why a hash and not a signature: loading never executes code from the folder (skops
with a trusted-type list, XGBoost JSON), so what a forged folder can do is give
wrong predictions. A keyed signature (HMAC) would stop that only with a key the user
manages and shares along with every model (and the model shipped with relaytune could
not carry one the user holds); what goes wrong in practice is truncation, a hand edit,
files of two trainings mixed in one folder, or a field changed to hide a check (a NaN
domain that silences the out-of-domain warning, a swapped ``structure``). The hashes
catch the first three; every field is also validated on load (types, finite domains,
the estimator's family and feature count against the manifest, a probe prediction), so
even a re-hashed manifest cannot crash the loader, disable the domain check or pair a file
with another family or feature count. What only a keyed signature would catch is a
consistent relabelling that is then re-hashed (a FOPDT model declared SOPDT).

Saving writes a new folder beside the target and swaps it in
(:func:`relaytune.io.atomic_directory`), so a failed or interrupted save leaves the
previous model whole. An existing target is replaced only when it is empty or a
relaytune model folder holding nothing but its own files. On load, every defect is a
:class:`~relaytune.exceptions.ModelFileError` that names the file and the field.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import re
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from relaytune.exceptions import InvalidParameterError, ModelFileError
from relaytune.io import atomic_directory, check_output
from relaytune.ml.features import CLOSED_FORM_METHODS
from relaytune.ml.models import MODEL_NAMES, STRUCTURE_TARGETS, RelayModelRegressor, make_regressor

__all__ = ["MANIFEST", "SCHEMA_VERSION", "TRUSTED_TYPES", "check_model_dir", "load_models",
           "read_manifest", "save_models"]

#: version of the directory layout and manifest; bump on any incompatible change
SCHEMA_VERSION = 2
MANIFEST = "manifest.json"
FORMAT = "relaytune-ml-models"
#: a manifest larger than this is not one (bytes)
MAX_MANIFEST_BYTES = 32 * 1024 * 1024

#: the only types beyond skops' default-trusted ones a model file may contain (checked before loading)
TRUSTED_TYPES = (
    "sklearn.tree._tree.Tree",
    "sklearn.ensemble._hist_gradient_boosting.predictor.TreePredictor",
)
#: file format of each family
_FORMATS = {name: ("xgboost-json" if name == "xgb" else "skops") for name in MODEL_NAMES}
_SUFFIX = {"xgboost-json": ".xgb.json", "skops": ".skops"}
_KEY = re.compile(r"^[A-Za-z0-9_.-]+$")
_HEX64 = re.compile(r"^[0-9a-f]{64}$")
_ENTRY_FIELDS = ("file", "format", "sha256", "model", "structure", "residual", "base", "params",
                 "best_params", "feature_names", "targets", "domain")


def _sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def _jsonable(value: Any) -> Any:
    """Plain JSON values; NaN and infinities (a leaderboard's undefined R2) become null."""
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_jsonable(v) for v in value]
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def _canonical(manifest: Mapping[str, Any]) -> bytes:
    """The bytes `manifest_sha256` covers: everything else, in one fixed JSON spelling."""
    body = {k: v for k, v in manifest.items() if k != "manifest_sha256"}
    return json.dumps(body, sort_keys=True, separators=(",", ":"), ensure_ascii=True,
                      allow_nan=False).encode("ascii")


def check_model_dir(directory: Any, *, name: str = "directory",
                    inputs: Sequence[str | os.PathLike[str]] = ()) -> Path:
    """Validate a folder to save models into; return it as a Path.

    It may be new, empty, or a relaytune model folder holding only the files its
    manifest lists (it is then replaced as a whole). Anything else would lose files that
    are not ours, so it is refused, as is a folder holding one of `inputs`.

    Raises
    ------
    InvalidParameterError
        Naming `name` (``'--out'`` from the CLI).

    Examples
    --------
    >>> import tempfile, pathlib
    >>> check_model_dir(pathlib.Path(tempfile.mkdtemp()) / "models").name
    'models'
    """
    if (isinstance(directory, (str, os.PathLike)) and not isinstance(os.fspath(directory), bytes)
            and "\x00" not in os.fspath(directory) and Path(directory).is_dir()):
        out = Path(directory)
    else:  # type, NUL byte, below a file, ...
        out = check_output(directory, name=name)
    for src in inputs:
        src_path = Path(src).resolve()
        if out.resolve() == src_path or out.resolve() in src_path.parents:
            raise InvalidParameterError(
                f"`{name}` {str(out)!r} holds the input {os.fspath(src)!r}; saving replaces the whole "
                f"folder: give `{name}` a folder of its own."
            )
    if not out.is_dir():
        return out
    present = sorted(p.name for p in out.iterdir())
    if not present:
        return out
    if MANIFEST not in present:
        raise InvalidParameterError(
            f"`{name}` {str(out)!r} is a folder with other files ({', '.join(present[:5])}"
            f"{', ...' if len(present) > 5 else ''}) and no {MANIFEST}: saving would replace them. "
            f"Give `{name}` a new folder name."
        )
    try:
        manifest = json.loads((out / MANIFEST).read_bytes().decode("utf-8"))
        own = {MANIFEST, *(str(e["file"]) for e in manifest["models"].values()),
               *manifest.get("files", {})}
    except Exception:  # noqa: BLE001 - a broken manifest: only the folder's own files decide
        own = {MANIFEST}
        manifest = None
    foreign = [p for p in present if p not in own]
    if manifest is None or manifest.get("format") != FORMAT or foreign:
        raise InvalidParameterError(
            f"`{name}` {str(out)!r} holds files that are not part of a relaytune model "
            f"({', '.join(foreign[:5]) or MANIFEST}); saving replaces the whole folder. Move them "
            f"or give `{name}` a new folder name."
        )
    return out


def save_models(
    models: Mapping[str, RelayModelRegressor],
    directory: str | Path,
    *,
    metadata: Mapping[str, Any] | None = None,
    files: Mapping[str, str | bytes] | None = None,
) -> Path:
    """Save fitted models into `directory` with a manifest, replacing it as a whole.

    Parameters
    ----------
    models : mapping of str to RelayModelRegressor
        Name (file stem: letters, digits, ``_.-``) to fitted estimator.
    directory : path
        New, empty, or an earlier model folder (see :func:`check_model_dir`).
    metadata : mapping, optional
        Extra JSON-ready information for the manifest (dataset, leaderboard, ...).
    files : mapping of str to str or bytes, optional
        Further files to store in the folder (``leaderboard.csv``), hashed in the manifest.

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

    out = check_model_dir(directory)
    extra = dict(files or {})
    for key, est in models.items():
        if not isinstance(key, str) or not _KEY.match(key):
            raise InvalidParameterError(
                f"model name {key!r} must use only letters, digits, '_', '.', '-'."
            )
        if not isinstance(est, RelayModelRegressor) or not hasattr(est, "estimator_"):
            raise InvalidParameterError(f"`models[{key!r}]` must be a fitted RelayModelRegressor.")
    if not models:
        raise InvalidParameterError("`models` is empty: there is nothing to save.")
    for fname in extra:
        if not _KEY.match(fname) or fname == MANIFEST or fname.endswith((".skops", ".xgb.json")):
            raise InvalidParameterError(f"`files` name {fname!r} is not a plain file name of its own.")
    with atomic_directory(out) as tmp:
        entries: dict[str, Any] = {}
        for key, est in models.items():
            fmt = _FORMATS[est.model]
            fname = key + _SUFFIX[fmt]
            if fmt == "xgboost-json":
                est.estimator_.named_steps["model"].save_model(str(tmp / fname))
            else:
                sio.dump(est.estimator_, tmp / fname)
            entries[key] = {
                "file": fname, "format": fmt, "sha256": _sha256(tmp / fname),
                "model": est.model, "structure": est.structure, "residual": bool(est.residual),
                "base": est.base_, "params": _jsonable(est.get_params()),
                "best_params": _jsonable(est.best_params_),
                "feature_names": list(est.feature_names), "targets": list(est.target_names),
                "domain": _jsonable(est.domain_),
            }
        hashes = {}
        for fname, content in extra.items():
            (tmp / fname).write_bytes(content.encode("utf-8") if isinstance(content, str) else content)
            hashes[fname] = _sha256(tmp / fname)
        manifest: dict[str, Any] = {
            "schema_version": SCHEMA_VERSION, "relaytune_version": __version__, "format": FORMAT,
            "models": entries, "files": hashes, "metadata": _jsonable(dict(metadata or {})),
        }
        manifest["manifest_sha256"] = hashlib.sha256(_canonical(manifest)).hexdigest()
        text = json.dumps(manifest, indent=1, sort_keys=True, allow_nan=False)
        (tmp / MANIFEST).write_text(text + "\n", encoding="utf-8")
    return out / MANIFEST


def _no_constants(name: str) -> Any:
    # a ModelFileError is a ValueError too: json.loads passes it up, read_manifest adds the path
    raise ModelFileError(f"{name} is not a JSON number")


def read_manifest(directory: str | Path) -> dict[str, Any]:
    """Read and validate the manifest of a model directory (no model is loaded).

    Raises
    ------
    ModelFileError
        Naming the field, for a missing, oversized, non-JSON, too deeply nested, modified
        (``manifest_sha256``) or malformed manifest, or another schema version.

    Examples
    --------
    >>> from relaytune.ml.api import default_model_dir
    >>> sorted(read_manifest(default_model_dir())["models"])
    ['fopdt', 'sopdt']
    """
    path = Path(directory) / MANIFEST
    if not path.is_file():
        raise ModelFileError(
            f"`model_dir` {str(directory)!r} has no {MANIFEST}; it is not a relaytune model directory "
            "(create one with `relaytune train`)."
        )
    if path.stat().st_size > MAX_MANIFEST_BYTES:
        raise ModelFileError(f"{path} is {path.stat().st_size} bytes: too large for a manifest.")
    try:
        manifest = json.loads(path.read_bytes().decode("utf-8"), parse_constant=_no_constants)
    except (UnicodeDecodeError, ValueError) as err:
        raise ModelFileError(
            f"{path} is not valid JSON ({str(err)[:200]}); the file is truncated or corrupt."
        ) from None
    except RecursionError:
        raise ModelFileError(f"{path} is nested too deeply to be a manifest; it is corrupt.") from None
    if not isinstance(manifest, dict) or manifest.get("format") != FORMAT:
        raise ModelFileError(f"{path} is not a relaytune model manifest.")
    version = manifest.get("schema_version")
    if version != SCHEMA_VERSION:
        raise ModelFileError(
            f"{path} has schema_version {version!r}; this relaytune reads schema {SCHEMA_VERSION}. "
            "Retrain the model with this version (`relaytune train`)."
        )
    recorded = manifest.get("manifest_sha256")
    if not isinstance(recorded, str) or hashlib.sha256(_canonical(manifest)).hexdigest() != recorded:
        raise ModelFileError(
            f"{path} does not match its own manifest_sha256: a field was changed after the model was "
            "saved. Refusing it; retrain (`relaytune train`) or restore the folder."
        )
    models = manifest.get("models")
    if not isinstance(models, dict) or not models:
        raise ModelFileError(f"{path}: `models` lists no models.")
    for key, entry in models.items():
        _check_entry(path, key, entry)
    files = manifest.get("files")
    if not isinstance(files, dict) or not all(isinstance(k, str) and _KEY.match(k) and
                                              isinstance(v, str) and _HEX64.match(v)
                                              for k, v in files.items()):
        raise ModelFileError(f"{path}: `files` must map plain file names to sha256 digests.")
    meta = manifest.get("metadata")
    default = meta.get("default", {}) if isinstance(meta, dict) else None
    if not isinstance(default, dict) or not all(isinstance(v, str) for v in default.values()):
        raise ModelFileError(f"{path}: `metadata.default` must map structures to model names.")
    return manifest


def _check_entry(path: Path, key: Any, entry: Any) -> None:
    """Every field of one model entry, by name; ModelFileError on the first defect."""
    where = f"{path}: `models.{key}"

    def bad(field: str, rule: str) -> ModelFileError:
        value = entry.get(field) if isinstance(entry, dict) else None
        return ModelFileError(f"{where}.{field}` {rule}; got {_short(value)}.")

    if not isinstance(key, str) or not _KEY.match(key):
        raise ModelFileError(f"{path}: model name {_short(key)} must use letters, digits, '_.-'.")
    if not isinstance(entry, dict):
        raise ModelFileError(f"{where}` must be an object; got {type(entry).__name__}.")
    missing = [f for f in _ENTRY_FIELDS if f not in entry]
    if missing:
        raise ModelFileError(f"{where}` lacks the field(s) {', '.join(missing)}.")
    model, fmt = entry["model"], entry["format"]
    if model not in MODEL_NAMES:
        raise bad("model", f"must be one of {', '.join(MODEL_NAMES)}")
    if fmt != _FORMATS[model]:
        raise bad("format", f"must be {_FORMATS[model]!r} for model {model!r}")
    fname = entry["file"]
    if not isinstance(fname, str) or Path(fname).name != fname or not fname.endswith(_SUFFIX[fmt]):
        raise bad("file", f"must be a plain file name ending in {_SUFFIX[fmt]}")
    if not isinstance(entry["sha256"], str) or not _HEX64.match(entry["sha256"]):
        raise bad("sha256", "must be 64 hex digits")
    structure = entry["structure"]
    if structure not in STRUCTURE_TARGETS:
        raise bad("structure", f"must be one of {', '.join(STRUCTURE_TARGETS)}")
    if not isinstance(entry["residual"], bool):
        raise bad("residual", "must be true or false")
    bases = [m for s, m in CLOSED_FORM_METHODS if s == structure]
    if (entry["base"] not in bases) if entry["residual"] else (entry["base"] is not None):
        raise bad("base", f"must be one of {bases} for a residual model, else null")
    params = entry["params"]
    if not isinstance(params, dict):
        raise bad("params", "must be an object")
    expected = set(RelayModelRegressor().get_params())
    if set(params) != expected:
        raise bad("params", f"must have exactly the keys {sorted(expected)}")
    for field in ("model", "structure", "residual"):
        if params[field] != entry[field]:
            raise bad("params", f"must agree with `{field}` ({entry[field]!r})")
    if params["base"] not in ("auto", *bases):
        raise bad("params", f"must hold base 'auto' or one of {bases}")
    if not all(isinstance(params[k], int) and not isinstance(params[k], bool)
               for k in ("cv", "cv_max_rows", "random_state", "n_jobs")):
        raise bad("params", "must hold integers for cv, cv_max_rows, random_state, n_jobs")
    features = params["features"]
    if not (features is None or features == "thesis" or
            (isinstance(features, list) and features and all(isinstance(f, str) for f in features))):
        raise bad("params", "must hold features: null, 'thesis' or a list of names")
    est = RelayModelRegressor(**params)
    if entry["feature_names"] != list(est.feature_names):
        raise bad("feature_names", f"must be the features of params.features ({list(est.feature_names)})")
    if entry["targets"] != list(est.target_names):
        raise bad("targets", f"must be {list(est.target_names)} for structure {structure!r}")
    best = entry["best_params"]
    if not isinstance(best, dict) or not all(
            isinstance(k, str) and (v is None or isinstance(v, (str, int, float))) for k, v in best.items()):
        raise bad("best_params", "must map parameter names to numbers, strings or null")
    domain = entry["domain"]
    if not isinstance(domain, dict) or sorted(domain) != sorted(est.feature_names):
        raise bad("domain", "must give a [min, max] range for every feature name")
    for f, rng in domain.items():
        ok = (isinstance(rng, list) and len(rng) == 2
              and all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
                      for v in rng) and rng[0] <= rng[1])
        if not ok:
            raise ModelFileError(
                f"{where}.domain.{f}` must be [min, max] of finite numbers with min <= max; got "
                f"{_short(rng)} (a domain that is not finite would hide the out-of-domain warning)."
            )


def _short(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 80 else text[:77] + "..."


def _xgb_message(err: Exception) -> str:
    """The first line of an XGBoost error, without its C++ source location and stack."""
    first = (str(err).strip().splitlines() or [type(err).__name__])[0]
    first = re.sub(r"^\[\d\d:\d\d:\d\d\]\s+\S+:\d+:\s*", "", first)
    return first[:200]


def _structure_of(estimator: Any) -> list[tuple[str, str, str]]:
    """(step name, class, inner estimator class) of a pipeline, to compare families."""
    steps = getattr(estimator, "steps", None)
    if not isinstance(steps, list):
        return [("", type(estimator).__qualname__, "")]
    return [(str(n), type(s).__qualname__, type(getattr(s, "estimator", None)).__qualname__)
            for n, s in steps]


def _load_one(directory: Path, key: str, entry: Mapping[str, Any]) -> RelayModelRegressor:
    fname, fmt, expected = str(entry["file"]), entry["format"], str(entry["sha256"])
    path = directory / fname
    if not path.is_file():
        raise ModelFileError(f"model file {fname!r} of {key!r} is missing from {directory}.")
    actual = _sha256(path)
    if actual != expected:
        raise ModelFileError(
            f"{path} does not match its sha256 in the manifest (expected {expected[:12]}..., got "
            f"{actual[:12]}...): the file was modified or truncated. Refusing to load it; retrain or restore it."
        )
    if fmt == "skops":
        # only here: skops imports most of scikit-learn (a second), the XGBoost files need none of it
        import skops.io as sio

        try:
            untrusted = sio.get_untrusted_types(file=path)
        except Exception as err:  # noqa: BLE001 - skops raises several types for a corrupt archive
            raise ModelFileError(f"{path} is not a readable skops file ({str(err)[:200]}).") from None
        unknown = sorted(set(untrusted) - set(TRUSTED_TYPES))
        if unknown:
            raise ModelFileError(
                f"{path} contains types outside relaytune's trusted list: {unknown}. Refusing to load it."
            )
        try:
            inner = sio.load(path, trusted=list(untrusted))
        except Exception as err:  # noqa: BLE001
            raise ModelFileError(f"{path} cannot be loaded ({str(err)[:200]}).") from None
    else:
        from sklearn.pipeline import Pipeline
        from xgboost import XGBRegressor

        reg = XGBRegressor()
        try:
            reg.load_model(str(path))
        except Exception as err:  # noqa: BLE001 - XGBoostError carries a C++ stack trace
            raise ModelFileError(
                f"{path} is not a readable XGBoost JSON model ({_xgb_message(err)})."
            ) from None
        inner = Pipeline([("model", reg)])
    model = entry["model"]
    if _structure_of(inner) != _structure_of(make_regressor(model)[0]):
        raise ModelFileError(
            f"{path} holds {_structure_of(inner)[-1][1]}, not the {model!r} pipeline `models.{key}.model` "
            "names; the file belongs to another model. Retrain or restore the folder."
        )
    est = RelayModelRegressor(**entry["params"])
    est.estimator_ = inner
    est.base_ = entry["base"]
    est.best_params_ = dict(entry["best_params"])
    est.domain_ = {k: [float(v[0]), float(v[1])] for k, v in entry["domain"].items()}
    est.n_features_in_ = len(entry["feature_names"])
    _probe(path, key, est)
    return est


def _probe(path: Path, key: str, est: RelayModelRegressor) -> None:
    """One prediction at the middle of the training domain: the file must answer in shape."""
    from relaytune.ml.models import _predict

    n = len(est.feature_names)
    found = getattr(est.estimator_, "n_features_in_", n)
    if found != n:
        raise ModelFileError(
            f"{path} expects {found} features but `models.{key}.feature_names` lists {n}; the file "
            "belongs to another model. Retrain or restore the folder."
        )
    row = np.array([[0.5 * (lo + hi) for lo, hi in (est.domain_[f] for f in est.feature_names)]])
    try:
        with np.errstate(all="ignore"):
            out = np.asarray(_predict(est.estimator_, row), dtype=np.float64)
    except Exception as err:  # noqa: BLE001 - whatever the estimator raises, the file is unusable
        raise ModelFileError(
            f"{path} cannot predict ({type(err).__name__}: {_xgb_message(err)}); retrain or restore it."
        ) from None
    if out.size != len(est.target_names) or not np.all(np.isfinite(out)):
        raise ModelFileError(
            f"{path} answers {out.size} value(s) ({_short(out.ravel().tolist())}) for the targets "
            f"{list(est.target_names)}; the file belongs to another model. Retrain or restore the folder."
        )


def load_models(directory: str | Path) -> dict[str, RelayModelRegressor]:
    """Load every model of a directory written by :func:`save_models`, verifying hashes.

    Raises
    ------
    ModelFileError
        For a missing, broken or modified manifest, another schema version, a missing,
        tampered or truncated model file, an untrusted type, or a file that is not the
        model its entry describes.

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
