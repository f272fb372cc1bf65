"""Identification from (amplitude, period, relay height) over every finite double: no crash."""

from __future__ import annotations

import math
import warnings

from hypothesis import given
from hypothesis import strategies as st

from fuzz_strategies import (
    NUMBER_TEXT,
    WIDE_POSITIVE,
    WIDE_REAL,
    assert_clean_exit,
    fuzz_settings,
    run_cli,
)
from relaytune.exceptions import RelayTuneError, RelayTuneWarning
from relaytune.identification import STRUCTURES, identify_from_values

MODELS = st.sampled_from(sorted(STRUCTURES))
METHODS = st.sampled_from(["df", "df-thesis", "exact", "auto"])


@fuzz_settings(80)
@given(a=WIDE_POSITIVE, period=WIDE_POSITIVE, h=WIDE_POSITIVE,
       gain=st.one_of(st.none(), WIDE_REAL), model=MODELS, method=METHODS,
       eps=st.one_of(st.just(0.0), WIDE_POSITIVE))
def test_identify_from_values_raises_only_relaytune_errors(a, period, h, gain, model, method, eps):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            res = identify_from_values(a, period, h, gain=gain, model=model, method=method, hysteresis=eps)
        except RelayTuneError:
            return
    assert all(issubclass(w.category, RelayTuneWarning) for w in caught), [str(w.message) for w in caught]
    assert res.structure == model
    assert all(math.isfinite(v) for v in res.parameters.values()), res.parameters


@fuzz_settings(40)
@given(a=NUMBER_TEXT, period=NUMBER_TEXT, h=NUMBER_TEXT, model=MODELS, method=METHODS,
       extra=st.lists(st.sampled_from([["--gain", "-2"], ["--gain", "1e308"], ["--hysteresis", "1e-300"],
                                       ["--hysteresis", "5"], ["--json"], ["--pid", "1,0,0"],
                                       ["--operating-point", "0,0"], ["--gain", "0"]]), max_size=3))
def test_cli_identify_from_values_exits_0_or_2_in_one_line(a, period, h, model, method, extra):
    argv = ["identify", "--amplitude", a, "--period", period, "--relay-height", h, "--model", model,
            "--method", method, *[w for pair in extra for w in pair]]
    status, _, err = run_cli(argv)
    assert_clean_exit(status, err, "identify", argv)
