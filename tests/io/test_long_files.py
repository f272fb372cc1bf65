"""Records beyond the row limit are refused before they are parsed."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from relaytune.exceptions import InvalidDataError
from relaytune.io import files, read_experiment


@pytest.mark.parametrize("suffix", ["csv", "parquet"])
def test_a_record_over_the_row_limit_is_refused_by_its_size(tmp_path, monkeypatch, suffix):
    n = 2000
    t = np.arange(n) * 0.01
    frame = pd.DataFrame({"t": t, "u": np.sign(np.sin(t)), "y": np.sin(t - 0.3)})
    path = tmp_path / f"long.{suffix}"
    frame.to_csv(path, index=False) if suffix == "csv" else frame.to_parquet(path, index=False)
    monkeypatch.setattr(files, "MAX_ROWS", 1000)
    with pytest.raises(InvalidDataError, match=r"2,000 rows, more than the 1,000 a record may have"):
        read_experiment(path)
    monkeypatch.setattr(files, "MAX_ROWS", n)  # at the limit: read
    assert read_experiment(path, check_clipping=False).n == n
