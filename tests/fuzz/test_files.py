"""Experiment files as users (and attackers) make them: a valid Recording or one RelayTuneError."""

from __future__ import annotations

import os
import tempfile
import warnings
from pathlib import Path

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from fuzz_strategies import (
    EXPERIMENT_FILES,
    assert_clean_exit,
    fuzz_settings,
    relay_records,
    run_cli,
)
from relaytune.exceptions import RelayTuneError, RelayTuneWarning
from relaytune.io import read_experiment
from relaytune.signals import Recording

COLUMNS = st.sampled_from([None, "t=t", "y=pv", "t=millis,y=y", "t=time,y=relay,u=y", "y=T_oven (\u00b0C)",
                           "t=,y=", "x=1", "t=t,y=t"])
UNITS = st.sampled_from([None, "s", "ms", "us", "min", "h"])


@fuzz_settings(150)
@given(EXPERIMENT_FILES, st.sampled_from([None, "s", "ms", "us", "min", "h", "ns", "fortnight"]),
       st.sampled_from([None, {"t": "millis"}, {"y": "pv"}, {"t": "t", "y": "y"}]))
def test_read_experiment_returns_a_valid_recording_or_raises(file, unit, columns):
    name, data = file
    with tempfile.TemporaryDirectory() as d:
        p = Path(d) / name
        p.write_bytes(data)
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            message = ""
            try:
                rec = read_experiment(p, time_unit=unit, columns=columns)
            except RelayTuneError as err:
                message, rec = str(err), None
        assert "\n" not in message, message
        assert os.listdir(d) == [name]  # a reader writes nothing
        assert all(issubclass(w.category, RelayTuneWarning) for w in caught), [str(w.message) for w in caught]
    if rec is not None:
        assert isinstance(rec, Recording)
        assert rec.n >= 20
        assert np.all(np.diff(rec.t) > 0)
        for sig in (rec.t, rec.y, rec.u):
            assert sig is None or np.all(np.isfinite(sig))


@fuzz_settings(25)
@given(st.one_of(relay_records(), relay_records(), EXPERIMENT_FILES), COLUMNS, UNITS,
       st.lists(st.sampled_from([["--model", "sopdt"], ["--model", "ipdt"], ["--method", "exact"],
                                 ["--method", "fit"], ["--gain", "-1"], ["--hysteresis", "1e308"],
                                 ["--operating-point", "0,1e308"], ["--min-cycles", "1"],
                                 ["--switching", "sample"], ["--no-clip-check"], ["--json"]]), max_size=3))
def test_cli_identify_on_hostile_files_exits_0_or_2(file, columns, unit, extra):
    name, data = file
    with tempfile.TemporaryDirectory() as d:
        p = Path(d) / name
        p.write_bytes(data)
        argv = ["identify", str(p), *(["--columns", columns] if columns else []),
                *(["--time-unit", unit] if unit else []), *[w for pair in extra for w in pair]]
        status, _, err = run_cli(argv)
        assert sorted(os.listdir(d)) == [name]
    assert_clean_exit(status, err, "identify", argv)


@fuzz_settings(30)
@given(EXPERIMENT_FILES, st.sampled_from(["out.csv", "out.parquet", "run.csv", "sub/o.csv", "o.json",
                                          "", "a\x00b.csv"]))
def test_cli_import_scope_on_junk_exits_0_or_2_and_writes_only_on_success(file, out):
    name, data = file
    with tempfile.TemporaryDirectory() as d:
        p = Path(d) / name
        p.write_bytes(data)
        before = p.read_bytes()
        argv = ["import-scope", str(p), "--out", os.path.join(d, out) if out else out]
        status, _, err = run_cli(argv)
        assert p.read_bytes() == before  # the export is never touched
        left = sorted(str(q.relative_to(d)) for q in Path(d).rglob("*") if q.is_file())
    assert_clean_exit(status, err, "import-scope", argv)
    if status != 0:
        assert left == [name], left
    else:
        assert not any(x.endswith(".tmp") for x in left), left
