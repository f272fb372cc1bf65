"""The six families, grouped CV, residual learning and the out-of-domain warning."""

from __future__ import annotations

import numpy as np
import pytest

from relaytune.exceptions import InvalidDataError, NotFittedError, OutOfDomainWarning
from relaytune.ml.models import MODEL_NAMES, RelayModelRegressor, plant_splits

Y = ["fopdt_T1", "fopdt_D"]


def _split(df):
    test = (df.plant_id % 4) == 0
    return df[~test], df[test]


def test_grouped_splits_never_share_a_plant(small_dataset):
    df = small_dataset
    est = RelayModelRegressor("dt", cv=3).fit(df, df[Y], groups=df.plant_id)
    plants = df.plant_id.to_numpy()[est.cv_rows_]
    assert len(est.cv_splits_) == 3
    for train, test in est.cv_splits_:
        assert set(plants[train]).isdisjoint(plants[test])
        assert len(train) + len(test) == len(plants)
    # and a direct check of the helper against rows of 3 experiments per plant
    groups = np.repeat(np.arange(10), 3)
    for train, test in plant_splits(groups, 5):
        assert set(groups[train]).isdisjoint(groups[test])


@pytest.mark.ml
@pytest.mark.parametrize("name", MODEL_NAMES)
def test_every_family_fits_and_predicts_positive_seconds(small_dataset, name):
    train, test = _split(small_dataset)
    est = RelayModelRegressor(name, residual=True, cv=0).fit(train, train[Y], groups=train.plant_id)
    pred = est.predict(test, check_domain=False)
    assert pred.shape == (len(test), 2)
    assert np.all(pred > 0)
    # the correction to the best closed form must not be worse than that closed form itself
    truth = test[Y].to_numpy()
    base = test[[f"fopdt_{est.base_}_T1", f"fopdt_{est.base_}_D"]].to_numpy()
    err_ml = np.sqrt(np.mean(np.log(pred / truth) ** 2))
    err_cf = np.sqrt(np.mean(np.log(base / truth) ** 2))
    assert err_ml < err_cf
    assert est.get_params()["model"] == name


def test_residual_model_beats_every_closed_form_on_non_fopdt_plants(small_dataset):
    train, test = _split(small_dataset)
    test = test[~test.family.isin(["fopdt", "sopdt"])]
    est = RelayModelRegressor("rf", residual=True, cv=0).fit(train, train[Y], groups=train.plant_id)
    truth = test[Y].to_numpy()
    err_ml = np.sqrt(np.mean(np.log(est.predict(test, check_domain=False) / truth) ** 2, axis=0))
    for method in ("df", "exact", "harmonic"):
        cf = test[[f"fopdt_{method}_T1", f"fopdt_{method}_D"]].to_numpy()
        err_cf = np.sqrt(np.mean(np.log(cf / truth) ** 2, axis=0))
        assert np.all(err_ml < err_cf), (method, err_ml, err_cf)


def test_query_outside_the_training_domain_warns(small_dataset):
    df = small_dataset
    est = RelayModelRegressor("knn", cv=0).fit(df, df[Y])
    inside = df.iloc[:3]
    est.predict(inside)  # no warning (filterwarnings=error would fail)
    far = inside.copy()
    far["a_norm"] = 5.0 * df.a_norm.max()
    with pytest.warns(OutOfDomainWarning, match="a_norm"):
        est.predict(far)


def test_thesis_feature_set_and_bad_input(small_dataset):
    df = small_dataset
    est = RelayModelRegressor("dt", features="thesis", cv=0).fit(df, df[Y])
    assert est.feature_names == ("h", "A_p", "T")
    with pytest.raises(NotFittedError):
        RelayModelRegressor().predict(df)
    with pytest.raises(InvalidDataError, match="lacks the feature columns"):
        est.predict(df[["h", "A_p"]])
    with pytest.raises(InvalidDataError, match="finite and > 0"):
        RelayModelRegressor("dt", cv=0).fit(df, -df[Y])


@pytest.mark.ml
def test_small_forest_queries_equal_scikit_learn_predict(small_dataset):
    # the sequential path for a few rows must give scikit-learn's numbers exactly
    from relaytune.ml.models import FAST_FOREST_ROWS, _matrix, _predict

    train, test = _split(small_dataset)
    est = RelayModelRegressor("rf", residual=True, cv=0).fit(train, train[Y], groups=train.plant_id)
    for rows in (1, 7, FAST_FOREST_ROWS):
        X = _matrix(test.iloc[:rows], est.feature_names)
        np.testing.assert_array_equal(_predict(est.estimator_, X), est.estimator_.predict(X))
    one = test.iloc[[3]]
    full = est.estimator_.predict(_matrix(one, est.feature_names))
    expect = est._base_values(one, est.base_) * np.exp(full)
    np.testing.assert_array_equal(est.predict(one, check_domain=False), expect)
