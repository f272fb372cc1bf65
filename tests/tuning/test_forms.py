"""Controller forms: exact conversions, checked against the transfer functions themselves."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from relaytune.exceptions import InvalidParameterError
from relaytune.tuning import (
    convert_gains,
    ideal_to_parallel,
    ideal_to_series,
    parallel_to_ideal,
    series_to_ideal,
)

S = 1j * np.array([0.01, 0.3, 1.0, 7.0, 100.0])


def _ideal(kc, ti, td):
    return kc * (1 + 1 / (ti * S) + td * S)


def _series(kc, ti, td):
    return kc * (1 + 1 / (ti * S)) * (1 + td * S)


def test_series_to_ideal_matches_transfer_function():
    # Åström & Hägglund (2006) eq. 3.9 checked by evaluating both C(s)
    g = series_to_ideal(2.0, 3.0, 0.5)
    assert g.kc == pytest.approx(2.0 * (1 + 0.5 / 3.0))
    assert g.ti == pytest.approx(3.5)
    assert g.td == pytest.approx(1.5 / 3.5)
    np.testing.assert_allclose(_ideal(g.kc, g.ti, g.td), _series(2.0, 3.0, 0.5), rtol=1e-13)


@settings(max_examples=60, deadline=None)
@given(kc=st.floats(0.01, 100), ti=st.floats(0.01, 100), ratio=st.floats(0.0, 0.25))
def test_ideal_series_roundtrip(kc, ti, ratio):
    td = ratio * ti
    s = ideal_to_series(kc, ti, td)
    assert s is not None
    np.testing.assert_allclose(_series(s.kc, s.ti, s.td), _ideal(kc, ti, td), rtol=1e-9)
    back = series_to_ideal(s.kc, s.ti, s.td)
    assert (back.kc, back.ti, back.td) == pytest.approx((kc, ti, td), rel=1e-9, abs=1e-12)


def test_complex_zeros_have_no_series_form():
    assert ideal_to_series(1.0, 1.0, 0.26) is None       # ti < 4 td
    assert ideal_to_series(1.0, 1.0, 0.25) is not None   # double real zero


def test_parallel_ideal_roundtrip_and_pi():
    p = ideal_to_parallel(2.0, 4.0, 0.5)
    assert (p.kp, p.ki, p.kd) == (2.0, 0.5, 1.0)
    i = parallel_to_ideal(p.kp, p.ki, p.kd)
    assert (i.kc, i.ti, i.td) == (2.0, 4.0, 0.5)
    assert parallel_to_ideal(1.0, 0.0, 0.0).ti == math.inf
    assert ideal_to_parallel(1.0, math.inf, 0.0).ki == 0.0


def test_convert_gains_all_forms_agree():
    f = convert_gains(3.0, 1.5, 0.9)
    par = 3.0 + 1.5 / S + 0.9 * S
    np.testing.assert_allclose(_ideal(f.ideal.kc, f.ideal.ti, f.ideal.td), par, rtol=1e-13)
    np.testing.assert_allclose(_series(f.series.kc, f.series.ti, f.series.td), par, rtol=1e-12)
    assert set(f.to_dict()) == {"parallel", "ideal", "series"}


def test_bad_form_inputs():
    with pytest.raises(InvalidParameterError, match="`kp` must be non-zero"):
        parallel_to_ideal(0.0, 1.0, 0.0)
    with pytest.raises(InvalidParameterError, match="`ti` must be > 0"):
        ideal_to_parallel(1.0, -2.0, 0.0)
    with pytest.raises(InvalidParameterError, match="`td` must be >= 0"):
        series_to_ideal(1.0, 1.0, -0.1)
    with pytest.raises(InvalidParameterError, match="`kc` must be a real number"):
        ideal_to_series("1", 1.0, 0.1)
