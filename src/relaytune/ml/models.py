"""The reference document's six regressor families as one scikit-learn estimator.

:class:`RelayModelRegressor` maps limit-cycle features to FOPDT (``T1``, ``D``)
or double-pole SOPDT (``T1``, ``D``) parameters. Inside it is one of the six
families of the reference document (Chapter 5.2): decision tree, random forest,
SVR, XGBoost, gradient boosting and KNN, each in a pipeline with scaling where
the method needs it. Targets are learned in log space, because time constants
span four decades and an error of 10 % should cost the same at 0.1 s and 100 s:

* ``residual=False`` (the reference document's setup): learn ``log T1`` and
  ``log D`` directly from the features;
* ``residual=True``: learn the log ratio ``log(T1 / T1_cf)`` to the best
  closed-form estimate ``T1_cf`` (chosen on the training data among
  :data:`relaytune.ml.features.CLOSED_FORM_METHODS`), so the model starts from
  a formula that is exact for FOPDT plants and only learns the correction.

Hyperparameters are chosen by :class:`~sklearn.model_selection.GridSearchCV`
over :class:`~sklearn.model_selection.GroupKFold` splits grouped by plant
(pass ``groups=df.plant_id`` to ``fit``), so no plant is in both the training
and validation folds. The log transform is done by the estimator itself and
not by ``TransformedTargetRegressor`` because the residual target depends on
the features (a ``TransformedTargetRegressor`` function sees only ``y``).
"""

from __future__ import annotations

import sys
import warnings
from collections.abc import Sequence
from typing import Any, NamedTuple

import numpy as np
import pandas as pd
from sklearn.base import BaseEstimator, RegressorMixin

from relaytune._validation import check_choice
from relaytune.exceptions import (
    InvalidDataError,
    InvalidParameterError,
    NotFittedError,
    OutOfDomainWarning,
)
from relaytune.ml.features import CLOSED_FORM_METHODS, FEATURE_NAMES, THESIS_FEATURES

__all__ = [
    "MODEL_LABELS", "MODEL_NAMES", "Learner", "RelayModelRegressor", "make_regressor", "plant_splits",
]

#: short names of the six families, in the reference document's order
MODEL_NAMES = ("dt", "rf", "svr", "xgb", "gb", "knn")
#: display names (the reference's figure labels)
MODEL_LABELS = {
    "dt": "Decision tree",
    "rf": "Random forest",
    "svr": "SVR",
    "xgb": "XGBoost",
    "gb": "Gradient boosting",
    "knn": "KNN",
}
#: target parameters per structure
STRUCTURE_TARGETS = {"fopdt": ("T1", "D"), "sopdt": ("T1", "D")}
#: SVR is O(n^2) in memory and time: it is trained on at most this many rows
SVR_MAX_ROWS = 8000


class Learner(NamedTuple):
    """An unfitted learner of one family and its hyperparameter grid."""

    estimator: Any
    grid: dict[str, list[Any]]


def make_regressor(
    name: str, *, random_state: int = 0, n_jobs: int = 1
) -> Learner:
    """The unfitted multi-output pipeline of family `name` and its hyperparameter grid.

    Parameters
    ----------
    name : {'dt', 'rf', 'svr', 'xgb', 'gb', 'knn'}
    random_state : int
        Seed of the randomised learners (deterministic training).
    n_jobs : int
        Threads of the learners that use them (rf, xgb).

    Returns
    -------
    Learner
        ``(estimator, grid)``: a scikit-learn estimator accepting a 2-D target, and the
        grid for :class:`~sklearn.model_selection.GridSearchCV` (a tuple).

    Examples
    --------
    >>> est, grid = make_regressor("knn")
    >>> sorted(grid)
    ['model__n_neighbors']
    """
    name = check_choice("model", name, MODEL_NAMES)
    # each family imports only its own learner: loading one XGBoost model should not pay for
    # scikit-learn's ensembles, SVMs and neighbours
    return _BUILDERS[name](random_state, n_jobs)


def _pipeline(*steps: tuple[str, Any]) -> Any:
    from sklearn.pipeline import Pipeline

    return Pipeline(list(steps))


def _dt(random_state: int, n_jobs: int) -> Learner:
    from sklearn.tree import DecisionTreeRegressor

    return Learner(_pipeline(("model", DecisionTreeRegressor(random_state=random_state))),
            {"model__max_depth": [8, 14, None], "model__min_samples_leaf": [2, 8]})


def _rf(random_state: int, n_jobs: int) -> Learner:
    from sklearn.ensemble import RandomForestRegressor

    model = RandomForestRegressor(n_estimators=60, random_state=random_state, n_jobs=n_jobs)
    return Learner(_pipeline(("model", model)),
            {"model__max_features": [0.4, 1.0], "model__min_samples_leaf": [1, 4]})


def _svr(random_state: int, n_jobs: int) -> Learner:
    from sklearn.multioutput import MultiOutputRegressor
    from sklearn.preprocessing import StandardScaler
    from sklearn.svm import SVR

    return Learner(_pipeline(("scale", StandardScaler()), ("model", MultiOutputRegressor(SVR(gamma="scale")))),
            {"model__estimator__C": [1.0, 10.0], "model__estimator__epsilon": [0.01, 0.05]})


def _xgb(random_state: int, n_jobs: int) -> Learner:
    from xgboost import XGBRegressor

    model = XGBRegressor(
        n_estimators=200, learning_rate=0.1, tree_method="hist",
        multi_strategy="one_output_per_tree", random_state=random_state,
        # OpenMP threads spin-wait: on a shared 2-core machine n_jobs=2 is 20x slower
        n_jobs=1,
    )
    return Learner(_pipeline(("model", model)), {"model__max_depth": [4, 7]})


def _gb(random_state: int, n_jobs: int) -> Learner:
    from sklearn.ensemble import HistGradientBoostingRegressor
    from sklearn.multioutput import MultiOutputRegressor

    # the histogram variant of gradient boosting: same method, minutes instead of hours at 100k rows
    model = HistGradientBoostingRegressor(max_iter=300, learning_rate=0.08, random_state=random_state)
    return Learner(_pipeline(("model", MultiOutputRegressor(model))),
            {"model__estimator__max_leaf_nodes": [15, 63]})


def _knn(random_state: int, n_jobs: int) -> Learner:
    from sklearn.neighbors import KNeighborsRegressor
    from sklearn.preprocessing import StandardScaler

    return Learner(_pipeline(("scale", StandardScaler()), ("model", KNeighborsRegressor(weights="distance"))),
            {"model__n_neighbors": [4, 8, 16]})


_BUILDERS = {"dt": _dt, "rf": _rf, "svr": _svr, "xgb": _xgb, "gb": _gb, "knn": _knn}


def plant_splits(groups: Any, n_splits: int) -> list[tuple[np.ndarray, np.ndarray]]:
    """GroupKFold train/test index pairs: every plant's rows fall on one side only.

    Examples
    --------
    >>> splits = plant_splits([0, 0, 1, 1, 2, 2], 3)
    >>> sorted(sorted(int(i) for i in test) for _, test in splits)
    [[0, 1], [2, 3], [4, 5]]
    """
    from sklearn.model_selection import GroupKFold

    g = np.asarray(groups)
    dummy = np.zeros((len(g), 1))
    return [(tr, te) for tr, te in GroupKFold(n_splits=n_splits).split(dummy, groups=g)]


#: queries up to this many rows take the sequential forest path of `_predict`
FAST_FOREST_ROWS = 64


def _predict(estimator: Any, Xm: np.ndarray) -> np.ndarray:
    """``estimator.predict(Xm)``, without a forest's per-tree job dispatch for small queries.

    scikit-learn's forest runs every tree through joblib even with ``n_jobs=1``;
    for one experiment that dispatch (~0.15 ms per tree) is most of the time. For
    a few rows the trees are summed here in the same order, with the same
    float32 input and the same final division as ``RandomForestRegressor.predict``,
    so the result is identical (tested), about 10x sooner.
    """
    from sklearn.pipeline import Pipeline

    final = estimator[-1] if isinstance(estimator, Pipeline) else estimator
    # a forest exists only once sklearn.ensemble is loaded: do not import it to find out
    ensemble = sys.modules.get("sklearn.ensemble")
    if (ensemble is None or not isinstance(final, ensemble.RandomForestRegressor)
            or len(Xm) > FAST_FOREST_ROWS):
        return estimator.predict(Xm)
    X = estimator[:-1].transform(Xm) if isinstance(estimator, Pipeline) and len(estimator) > 1 else Xm
    X = np.ascontiguousarray(X, dtype=np.float32)
    total = final.estimators_[0].predict(X, check_input=False).astype(np.float64, copy=True)
    for tree in final.estimators_[1:]:
        total += tree.predict(X, check_input=False)
    return total / len(final.estimators_)


def _matrix(X: Any, features: Sequence[str]) -> np.ndarray:
    if isinstance(X, pd.DataFrame):
        missing = [f for f in features if f not in X.columns]
        if missing:
            raise InvalidDataError(
                f"`X` lacks the feature columns {missing}; build rows with relaytune.ml.extract_features."
            )
        try:
            arr = X.loc[:, list(features)].to_numpy(dtype=np.float64)
        except (TypeError, ValueError):
            bad = [f for f in features if X[f].dtype.kind not in "fiub"]
            raise InvalidDataError(
                f"`X` feature columns {bad} hold values that are not numbers; rebuild the rows with "
                "relaytune.ml.extract_features (or `relaytune dataset`)."
            ) from None
    else:
        try:
            arr = np.asarray(X, dtype=np.float64)
        except (TypeError, ValueError):
            raise InvalidDataError("`X` must be a 2-D array of numbers.") from None
        if arr.ndim != 2 or arr.shape[1] != len(features):
            raise InvalidDataError(
                f"`X` must have {len(features)} columns ({', '.join(features)}); got shape {arr.shape}."
            )
    if not np.all(np.isfinite(arr)):
        raise InvalidDataError(
            "`X` contains NaN or infinite feature values; drop or repair those rows."
        )
    return arr


class RelayModelRegressor(RegressorMixin, BaseEstimator):
    """Learned FOPDT/SOPDT identification from limit-cycle features (scikit-learn estimator).

    Parameters
    ----------
    model : {'dt', 'rf', 'svr', 'xgb', 'gb', 'knn'}
        Regressor family (:data:`MODEL_NAMES`).
    structure : {'fopdt', 'sopdt'}
        Model structure whose ``(T1, D)`` are predicted.
    features : sequence of str or 'thesis', optional
        Feature columns; default :data:`~relaytune.ml.features.FEATURE_NAMES`.
        ``'thesis'`` uses only the reference document's ``(h, A_p, T)``.
    residual : bool
        Learn the log correction to the best closed-form estimate instead of the
        parameters themselves (see the module docstring).
    base : str
        Closed-form method the residual starts from (``'df'``, ``'exact'``,
        ``'harmonic'``), or ``'auto'``: the one with the smallest training error.
    cv : int
        GroupKFold splits for the hyperparameter search; 0 or 1 skips the search
        and uses the first grid point.
    cv_max_rows : int
        The search runs on at most this many rows (whole plants, drawn with
        `random_state`); the final model is refitted on all rows.
    random_state : int
    n_jobs : int
        Threads for the learners and the grid search.

    Attributes
    ----------
    estimator_ : the fitted inner regressor (predicts log targets)
    best_params_ : dict, the chosen hyperparameters
    base_ : str or None, the closed-form method of the residual model
    domain_ : dict, per feature ``[min, max]`` of the training data
    n_features_in_ : int

    Examples
    --------
    >>> from relaytune.ml.dataset import generate_dataset
    >>> df = generate_dataset(48, families=("lags",), rng=3, n_jobs=1, progress=False)
    >>> est = RelayModelRegressor("knn", cv=2).fit(df, df[["fopdt_T1", "fopdt_D"]], groups=df.plant_id)
    >>> est.predict(df.iloc[:2]).shape
    (2, 2)
    """

    def __init__(
        self,
        model: str = "rf",
        *,
        structure: str = "fopdt",
        features: Sequence[str] | str | None = None,
        residual: bool = False,
        base: str = "auto",
        cv: int = 3,
        cv_max_rows: int = 20000,
        random_state: int = 0,
        n_jobs: int = 1,
    ) -> None:
        self.model = model
        self.structure = structure
        self.features = features
        self.residual = residual
        self.base = base
        self.cv = cv
        self.cv_max_rows = cv_max_rows
        self.random_state = random_state
        self.n_jobs = n_jobs

    # ---- helpers -----------------------------------------------------------------------
    @property
    def feature_names(self) -> tuple[str, ...]:
        """The feature columns this estimator reads."""
        if self.features is None:
            return FEATURE_NAMES
        if isinstance(self.features, str):
            if self.features == "thesis":
                return THESIS_FEATURES
            raise InvalidParameterError(
                f"`features` must be a list of names or 'thesis'; got {self.features!r}."
            )
        return tuple(self.features)

    @property
    def target_names(self) -> tuple[str, ...]:
        """Output columns, e.g. ``('T1', 'D')``."""
        return STRUCTURE_TARGETS[
            check_choice("structure", self.structure, tuple(STRUCTURE_TARGETS))
        ]

    def _base_columns(self, method: str) -> list[str]:
        return [f"{self.structure}_{method}_{p}" for p in self.target_names]

    def _base_values(self, X: pd.DataFrame, method: str) -> np.ndarray:
        cols = self._base_columns(method)
        if not isinstance(X, pd.DataFrame) or any(c not in X.columns for c in cols):
            raise InvalidDataError(
                f"the residual model needs the closed-form columns {cols} in `X` (a DataFrame from "
                "generate_dataset or extract_features)."
            )
        return X.loc[:, cols].to_numpy(dtype=np.float64)

    def _check_fitted(self) -> None:
        if not hasattr(self, "estimator_"):
            raise NotFittedError(
                f"this {type(self).__name__} is not fitted yet; call fit(X, y, groups=...) first."
            )

    # ---- sklearn API -------------------------------------------------------------------
    def fit(self, X: Any, y: Any, groups: Any = None) -> RelayModelRegressor:
        """Fit on features `X` and targets `y` (seconds; columns in :attr:`target_names` order).

        Parameters
        ----------
        X : DataFrame
            Feature rows (from :func:`~relaytune.ml.dataset.generate_dataset`).
        y : array_like of shape (n, 2)
            Reference ``T1`` and ``D`` in seconds.
        groups : array_like, optional
            Plant identifier per row for the grouped cross-validation; without it
            every row is its own group (rows of one plant could then leak).
        """
        from threadpoolctl import threadpool_limits

        # OpenMP learners (hist gradient boosting) spin on a busy machine: cap their threads
        with threadpool_limits(limits=max(int(self.n_jobs), 1)):
            return self._fit(X, y, groups)

    def _fit(self, X: Any, y: Any, groups: Any = None) -> RelayModelRegressor:
        check_choice("model", self.model, MODEL_NAMES)
        feats = self.feature_names
        Xm = _matrix(X, feats)
        ym = np.asarray(y, dtype=np.float64)
        if ym.ndim != 2 or ym.shape != (Xm.shape[0], len(self.target_names)):
            raise InvalidDataError(
                f"`y` must have shape ({Xm.shape[0]}, {len(self.target_names)}) with columns "
                f"{self.target_names}; got {ym.shape}."
            )
        if not np.all(np.isfinite(ym) & (ym > 0)):
            raise InvalidDataError(
                "`y` must be finite and > 0 (time constants and dead times in seconds)."
            )
        groups = np.arange(len(ym)) if groups is None else np.asarray(groups)
        if self.residual:
            methods = [m for s, m in CLOSED_FORM_METHODS if s == self.structure]
            if self.base == "auto":
                errs = {
                    m: float(np.mean(np.log(ym / self._base_values(X, m)) ** 2)) for m in methods
                }
                base = min(errs, key=errs.__getitem__)
            else:
                base = check_choice("base", self.base, methods)
            self.base_: str | None = base
            target = np.log(ym / self._base_values(X, base))
        else:
            self.base_ = None
            target = np.log(ym)
        est, grid = make_regressor(self.model, random_state=self.random_state, n_jobs=self.n_jobs)
        rng = np.random.default_rng(self.random_state)
        fit_rows = np.arange(len(ym))
        if self.model == "svr" and len(ym) > SVR_MAX_ROWS:
            fit_rows = np.sort(rng.choice(len(ym), SVR_MAX_ROWS, replace=False))
        if self.cv and self.cv > 1 and len(np.unique(groups)) >= self.cv:
            rows = fit_rows
            uniq = np.unique(groups[rows])
            if len(rows) > self.cv_max_rows:
                keep = rng.choice(
                    uniq, max(self.cv, int(len(uniq) * self.cv_max_rows / len(rows))), replace=False
                )
                rows = rows[np.isin(groups[rows], keep)]
            from sklearn.model_selection import GridSearchCV

            self.cv_splits_ = plant_splits(groups[rows], self.cv)
            search = GridSearchCV(
                est,
                grid,
                cv=self.cv_splits_,
                scoring="neg_mean_squared_error",
                n_jobs=1,
                refit=False,
            )
            search.fit(Xm[rows], target[rows])
            self.cv_rows_ = rows
            self.best_params_ = dict(search.best_params_)
            self.cv_results_ = {
                "params": list(search.cv_results_["params"]),
                "mean_test_score": list(map(float, search.cv_results_["mean_test_score"])),
            }
        else:
            self.best_params_ = {k: v[0] for k, v in grid.items()}
        est.set_params(**self.best_params_)
        est.fit(Xm[fit_rows], target[fit_rows])
        self.estimator_ = est
        self.n_features_in_ = Xm.shape[1]
        self.domain_ = {
            f: [float(Xm[:, i].min()), float(Xm[:, i].max())] for i, f in enumerate(feats)
        }
        return self

    def predict(self, X: Any, *, check_domain: bool = True) -> np.ndarray:
        """Predict ``(T1, D)`` in seconds, shape ``(n, 2)``.

        Rows outside the training domain (any feature beyond the training
        range by more than 5 % of that range) raise an
        :class:`~relaytune.exceptions.OutOfDomainWarning` naming the features.
        """
        self._check_fitted()
        Xm = _matrix(X, self.feature_names)
        if check_domain:
            out = self.out_of_domain(Xm)
            if out:
                warnings.warn(
                    "query outside the training domain of the learned model (feature: value, trained range): "
                    + "; ".join(out)
                    + ". The prediction is an extrapolation; prefer a closed-form method here.",
                    OutOfDomainWarning,
                    stacklevel=2,
                )
        # no threadpool_limits here: entering it costs milliseconds, more than one prediction
        pred = np.asarray(_predict(self.estimator_, Xm), dtype=np.float64).reshape(len(Xm), -1)
        if self.base_ is not None:  # a residual model
            return self._base_values(X, self.base_) * np.exp(pred)
        return np.exp(pred)

    def out_of_domain(self, X: Any, *, margin: float = 0.05) -> list[str]:
        """Descriptions of the features of `X` outside the training range (widened by `margin`)."""
        self._check_fitted()
        Xm = X if isinstance(X, np.ndarray) else _matrix(X, self.feature_names)
        out = []
        for i, f in enumerate(self.feature_names):
            lo, hi = self.domain_[f]
            pad = margin * (hi - lo)
            col = Xm[:, i]
            bad = (col < lo - pad) | (col > hi + pad)
            if np.any(bad):
                v = float(col[bad][0])
                out.append(f"{f}: {v:.4g} not in [{lo:.4g}, {hi:.4g}]")
        return out
