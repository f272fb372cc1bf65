"""Leaderboard, method comparison, statistics tables and figures on held-out plants."""

from __future__ import annotations

import numpy as np
import pytest
from sklearn.metrics import r2_score

from relaytune.exceptions import InvalidParameterError
from relaytune.ml.evaluate import (
    compare_methods,
    data_statistics,
    make_leaderboard,
    plot_leaderboard,
    plot_scatter,
    split_by_plant,
)
from relaytune.ml.models import RelayModelRegressor

Y = ["fopdt_T1", "fopdt_D"]


def test_leaderboard_and_comparison_on_held_out_plants(small_dataset):
    train, test = split_by_plant(small_dataset, rng=3)
    assert set(train.plant_id).isdisjoint(test.plant_id)
    est = RelayModelRegressor("knn", residual=True, cv=0).fit(train, train[Y])
    board = make_leaderboard({"knn-residual": est}, test)
    pred = est.predict(test, check_domain=False)
    row = board[board.target == "T1"].iloc[0]
    r2, mse = float(row.R2), float(row.MSE)
    assert r2 == pytest.approx(r2_score(test.fopdt_T1, pred[:, 0]))
    assert mse == pytest.approx(np.mean((test.fopdt_T1 - pred[:, 0]) ** 2))
    table = compare_methods(test, {"knn-residual": est})
    assert {"df", "exact", "harmonic", "knn-residual"} == set(table.index)
    # on FOPDT plants the exact inversion is (nearly) exact; the DF formula is not
    assert table.loc["exact", ("fopdt", "any", "T1")] < 2.0
    assert table.loc["df", ("fopdt", "any", "T1")] > 5.0
    ax = plot_leaderboard(board, metric="MSE", target="D")
    assert len(ax.patches) == 1


def test_statistics_table_and_scatter_figure(small_dataset):
    stats = data_statistics(small_dataset)
    assert list(stats.columns) == ["H", "A_p", "T", "T_1", "D"]
    assert stats.loc["count", "H"] == len(small_dataset)
    assert stats.loc["mean", "T_1"] == pytest.approx(small_dataset.fopdt_T1.mean())
    fig = plot_scatter(small_dataset)
    assert len(fig.axes) == 6


def test_fit_method_joins_the_comparison_on_the_same_rows(small_dataset):
    # fit re-simulates each row from its spec and seed; on noise-free FOPDT plants it is exact
    rows = small_dataset[(small_dataset.family == "fopdt") & (small_dataset.noise_std == 0.0)]
    assert len(rows) >= 4
    table = compare_methods(rows, {}, fit_rows=3, rng=5)
    assert {"df", "exact", "harmonic", "fit"} == set(table.index)
    assert table.loc["fit", ("fopdt", "any", "T1")] < 0.5
    assert table.loc["fit", ("fopdt", "any", "D")] < 0.5
    # every other column is a median over the same three rows
    pick = np.sort(np.random.default_rng(5).choice(len(rows), 3, replace=False))
    same = compare_methods(rows.iloc[pick], {})
    assert table.loc["df", ("fopdt", "any", "T1")] == same.loc["df", ("fopdt", "any", "T1")]
    with pytest.raises(InvalidParameterError, match="fit_rows"):
        compare_methods(rows, {}, fit_rows=-1)
