"""Window-by-window experiment files: exact read-back, atomic as a set, nothing left on failure."""

from __future__ import annotations

import json
import os
import stat

import numpy as np
import pandas as pd
import pytest

from relaytune.exceptions import InvalidParameterError
from relaytune.io import open_experiment_writer, read_experiment, sidecar_path


def _windows(rng, sizes):
    k0 = 0
    for n in sizes:
        t = np.arange(k0, k0 + n) * 1e-3
        y = rng.normal(size=n) * 10.0 ** rng.integers(-300, 300, n)  # every exponent range
        y[::97] = 0.1  # a value with no short binary form
        yield {"t": t, "u": np.sign(np.sin(7 * t)), "y": y, "y_true": np.cos(t), "r": 0 * t}
        k0 += n


@pytest.mark.parametrize("suffix", [".csv", ".parquet"])
def test_windows_read_back_bit_for_bit(tmp_path, rng, suffix):
    path = tmp_path / f"run{suffix}"
    windows = list(_windows(rng, [1, 5000, 3, 20000]))
    with open_experiment_writer(path) as w:
        for win in windows:
            w.write(win)
        assert not path.exists()  # nothing in place before the commit
        data, side = w.commit({"plant": "fopdt:K=1,T1=1,D=1"})
    assert (data, side) == (path, sidecar_path(path))
    assert w.rows == 25004
    frame = pd.read_csv(path) if suffix == ".csv" else pd.read_parquet(path)
    assert list(frame.columns) == ["t", "u", "y", "y_true", "r"]
    for name in frame.columns:
        want = np.concatenate([win[name] for win in windows])
        assert np.array_equal(frame[name].to_numpy(dtype=float), want), name
    meta = json.loads(side.read_text())
    assert meta["columns"] == ["t", "u", "y", "y_true", "r"]
    assert meta["time_unit"] == "s"
    assert meta["plant"] == "fopdt:K=1,T1=1,D=1"
    umask = os.umask(0)
    os.umask(umask)
    assert stat.S_IMODE(path.stat().st_mode) == 0o666 & ~umask  # as open() would make it
    # every exponent range is no process signal: read it as it is
    assert read_experiment(path, check_clipping=False).t.size == 25004
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted([path.name, side.name])


def test_a_failure_leaves_the_earlier_files_and_no_temporary(tmp_path, rng):
    path = tmp_path / "run.csv"
    path.write_text("old data\n")
    sidecar_path(path).write_text("{}\n")
    def interrupted_run() -> None:
        with open_experiment_writer(path) as w:
            for win in _windows(rng, [100, 100]):
                w.write(win)
            raise KeyboardInterrupt  # Ctrl-C in the middle of the run

    with pytest.raises(KeyboardInterrupt):
        interrupted_run()
    with open_experiment_writer(path) as w:
        w.write(next(_windows(rng, [10])))
        # leaving the block without a commit (a refusal after the run) writes nothing either
    assert path.read_text() == "old data\n"
    assert sidecar_path(path).read_text() == "{}\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.csv", "run.csv.json"]


def test_bad_windows_and_misuse_are_refused(tmp_path, rng):
    win = next(_windows(rng, [10]))
    with pytest.raises(InvalidParameterError, match=r"\.csv or \.parquet"):
        open_experiment_writer(tmp_path / "run.xlsx")
    with pytest.raises(InvalidParameterError, match="distinct"):
        open_experiment_writer(tmp_path / "run.csv", columns=("t", "t"))
    w = open_experiment_writer(tmp_path / "run.csv")
    with pytest.raises(InvalidParameterError, match="with"):
        w.write(win)
    with open_experiment_writer(tmp_path / "run.csv") as w:
        with pytest.raises(InvalidParameterError, match="lacks column"):
            w.write({"t": win["t"]})
        with pytest.raises(InvalidParameterError, match="one length"):
            w.write({**win, "y": win["y"][:-1]})
        w.commit({})
        with pytest.raises(InvalidParameterError, match="commit once"):
            w.commit({})
    assert pd.read_csv(tmp_path / "run.csv").empty
