"""Property tests: whatever the input, the readers return a valid Recording or raise a RelayTuneError.

They never raise anything else, never warn with anything but a RelayTuneWarning, and never
write a file.
"""

from __future__ import annotations

import os
import tempfile
import warnings
from pathlib import Path

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from relaytune.exceptions import RelayTuneError, RelayTuneWarning
from relaytune.io import read_experiment, read_scope
from relaytune.signals import Recording

PROFILE = settings(max_examples=80, deadline=None, derandomize=True, database=None,
                   suppress_health_check=[HealthCheck.too_slow])
CELLS = st.sampled_from(["0", "1", "-2.5", "1e-3", "nan", "inf", "-inf", "", "abc", " 3 ",
                         "1,5", "0x10", "\u00b5", "1e999", "\x00", "\"4\"", "7"])


def _check(reader, data: bytes, name: str = "run.csv") -> None:
    with tempfile.TemporaryDirectory() as d:
        p = Path(d) / name
        p.write_bytes(data)
        before = sorted(os.listdir(d))
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            try:
                rec = reader(p)
            except RelayTuneError:
                rec = None
        assert sorted(os.listdir(d)) == before  # nothing written, no partial outputs
        assert all(issubclass(w.category, RelayTuneWarning) for w in caught), caught
        if rec is not None:
            assert isinstance(rec, Recording)
            assert rec.n >= 20
            assert np.all(np.diff(rec.t) > 0)
            assert np.all(np.isfinite(rec.y))


@PROFILE
@given(st.text(alphabet=st.sampled_from(list("0123456789.,;-+eE\t\n #tuyTimeCH\r\"x")),
               max_size=400))
def test_random_text(text):
    _check(read_experiment, text.encode("utf-8"))


@PROFILE
@given(st.binary(max_size=300))
def test_random_bytes(data):
    _check(read_experiment, data)
    _check(read_scope, data, name="scope.csv")


@PROFILE
@given(st.lists(st.lists(CELLS, min_size=2, max_size=4), min_size=0, max_size=40),
       st.sampled_from(["t,u,y", "t,y", "time,pv,mv", "x-axis,1,2", "X,CH1,CH2,Start,Increment,",
                        "TIME,CH1,CH2", "a,b"]))
def test_random_tables(rows, header):
    text = header + "\n" + "\n".join(",".join(r) for r in rows)
    _check(read_experiment, text.encode("utf-8"))
    _check(read_scope, text.encode("utf-8"), name="scope.csv")


finite_or_not = st.floats(allow_nan=True, allow_infinity=True, width=64)


@PROFILE
@given(hnp.arrays(np.float64, st.integers(0, 60), elements=finite_or_not),
       st.integers(0, 3), st.booleans(), st.randoms(use_true_random=False))
def test_random_arrays_with_nan_duplicates_and_shuffled_time(y, n_dup, shuffle, rnd):
    n = y.size
    t = np.arange(n) * 0.01
    if n_dup and n > n_dup:
        t[-n_dup:] = t[-n_dup - 1]  # duplicated time stamps
    if shuffle and n > 2:
        order = list(range(n))
        rnd.shuffle(order)
        t = t[order]
    u = np.sign(np.sin(np.arange(n)))
    lines = ["t,u,y"] + [f"{float(a)!r},{float(b)!r},{float(c)!r}" for a, b, c in zip(t, u, y, strict=True)]
    _check(read_experiment, ("\n".join(lines) + "\n").encode("utf-8"))


@PROFILE
@given(hnp.arrays(np.float64, st.integers(20, 80),
                  elements=st.floats(-1e6, 1e6, allow_nan=False, width=64)))
def test_valid_data_round_trips(y):
    # finite values on a uniform grid: accepted unless y is constant, clipped or has a one-sample
    # spike; exact when read
    t = np.arange(y.size) * 0.5
    text = "t,y\n" + "\n".join(f"{float(a)!r},{float(b)!r}" for a, b in zip(t, y, strict=True))
    with tempfile.TemporaryDirectory() as d:
        p = Path(d) / "ok.csv"
        p.write_text(text, encoding="utf-8")
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RelayTuneWarning)
            try:
                rec = read_experiment(p)
                message = ""
            except RelayTuneError as err:
                rec, message = None, str(err)
    if rec is None:
        assert "clipped" in message or "constant" in message or "isolated spike" in message
        return
    assert np.array_equal(rec.y, y)
    assert np.array_equal(rec.t, t)
