"""Dataset generation: labels against closed forms, determinism across local processes and dask."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from relaytune.exceptions import InvalidParameterError
from relaytune.ml.dataset import generate_dataset
from relaytune.ml.features import FEATURE_NAMES


def test_fopdt_rows_match_the_exact_closed_form(small_dataset):
    df = small_dataset
    clean = df[
        (df.family == "fopdt")
        & (df.noise_std == 0)
        & (df.relay_bias == 0)
        & (df.switching == "exact")
    ]
    assert len(clean) >= 5
    # an FOPDT plant is its own label, and the exact limit-cycle inversion recovers it from (h, A_p, T)
    for col in ("T1", "D"):
        ratio = clean[f"fopdt_exact_{col}"] / clean[f"fopdt_{col}"]
        assert np.all(np.abs(ratio - 1) < 0.02), ratio.describe()
    assert set(FEATURE_NAMES) <= set(df.columns)
    assert np.all(np.isfinite(df[list(FEATURE_NAMES)].to_numpy()))
    assert set(df.family) == {"fopdt", "sopdt", "lags", "circuit", "zeros"}
    assert df.h.between(6, 12).all()


def test_same_seed_same_rows_for_any_number_of_workers():
    a = generate_dataset(24, families=("lags", "circuit"), rng=11, n_jobs=1, progress=False)
    b = generate_dataset(24, families=("lags", "circuit"), rng=11, n_jobs=2, progress=False)
    pd.testing.assert_frame_equal(a, b)
    assert a.groupby("plant_id").size().max() <= 8


@pytest.mark.ml
def test_dask_local_cluster_gives_the_local_dataset():
    from distributed import LocalCluster

    local = generate_dataset(16, families=("sopdt", "zeros"), rng=5, n_jobs=1, progress=False)
    with LocalCluster(
        n_workers=1, processes=False, protocol="tcp", host="127.0.0.1", dashboard_address=None
    ) as cluster:
        remote = generate_dataset(16, families=("sopdt", "zeros"), rng=5, scheduler=cluster.scheduler_address,
                                  progress=False)  # fmt: skip
    pd.testing.assert_frame_equal(local, remote)


def test_bad_arguments_are_refused():
    with pytest.raises(InvalidParameterError, match="families"):
        generate_dataset(4, families=("bogus",), progress=False)
    with pytest.raises(InvalidParameterError, match="`n`"):
        generate_dataset(0, progress=False)
