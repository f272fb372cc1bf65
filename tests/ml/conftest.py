"""A small simulated dataset shared by the ml tests (session scope: generated once)."""

from __future__ import annotations

import pytest


@pytest.fixture(scope="session")
def small_dataset():
    from relaytune.ml.dataset import generate_dataset

    return generate_dataset(240, rng=2024, n_jobs=1, progress=False)
