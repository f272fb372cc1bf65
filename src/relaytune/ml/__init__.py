"""Learned identification: datasets, the six regressor families, evaluation, safe persistence.

==================================  ====================================================
:func:`reference_model`             the label: best FOPDT/SOPDT over [0.01 w180, w180]
:func:`extract_features`            features of a limit cycle (thesis + shape + closed forms)
:func:`generate_dataset`            simulated experiments over plant families (local / dask)
:class:`RelayModelRegressor`        scikit-learn estimator over the six families
:func:`make_leaderboard`            R² / MSE per target per model on held-out plants
:func:`compare_methods`             closed forms vs learned models per T1/D bin
:func:`save_models`, :func:`load_models`  skops / XGBoost JSON with a hashed manifest
:func:`identify_ml`                 Recording or LimitCycle -> Identification (method 'ml')
==================================  ====================================================
"""

from relaytune.ml.api import default_model_dir, identify_ml, predict_from_features
from relaytune.ml.dataset import FAMILIES, TARGET_NAMES, generate_dataset, sample_plant
from relaytune.ml.evaluate import (
    compare_methods,
    data_statistics,
    make_leaderboard,
    plot_leaderboard,
    plot_scatter,
    split_by_plant,
)
from relaytune.ml.features import (
    FEATURE_NAMES,
    THESIS_FEATURES,
    closed_form_estimates,
    extract_features,
)
from relaytune.ml.models import (
    MODEL_NAMES,
    Learner,
    RelayModelRegressor,
    make_regressor,
    plant_splits,
)
from relaytune.ml.persistence import SCHEMA_VERSION, load_models, save_models
from relaytune.ml.reference import reference_model, reference_targets

__all__ = [
    "FAMILIES",
    "FEATURE_NAMES",
    "MODEL_NAMES",
    "SCHEMA_VERSION",
    "TARGET_NAMES",
    "THESIS_FEATURES",
    "Learner",
    "RelayModelRegressor",
    "closed_form_estimates",
    "compare_methods",
    "data_statistics",
    "default_model_dir",
    "extract_features",
    "generate_dataset",
    "identify_ml",
    "load_models",
    "make_leaderboard",
    "make_regressor",
    "plant_splits",
    "plot_leaderboard",
    "plot_scatter",
    "predict_from_features",
    "reference_model",
    "reference_targets",
    "sample_plant",
    "save_models",
    "split_by_plant",
]
