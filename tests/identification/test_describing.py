"""Describing-function formulas against the reference's printed Tables 5.1, 5.2 and Examples 1-4."""

from __future__ import annotations

import math

import numpy as np
import pytest

from relaytune.exceptions import IdentificationError, InvalidParameterError
from relaytune.identification import (
    THESIS_PI,
    describing_function,
    df_fopdt,
    df_ifopdt,
    df_ipdt,
    df_sopdt,
    df_thesis_sopdt,
    df_ufopdt,
)
from relaytune.plants import FOPDT, IFOPDT, IPDT, SOPDT, UnstableFOPDT

# Reference Table 5.1 (FOPDT), every printed row: H, A_p, T, T_1, D
TABLE_5_1 = [
    (6.0, 0.0655, 2.5988, 48.241712, 0.653227),
    (6.0, 0.0830, 2.7200, 39.844859, 0.684683),
    (6.0, 0.0960, 2.8004, 35.466772, 0.705680),
    (6.0, 0.0840, 2.8240, 40.875800, 0.710921),
    (6.0, 0.0625, 2.8216, 54.891868, 0.709053),
    (12.0, 0.3530, 18.4440, 127.028622, 4.678690),
    (12.0, 0.2600, 20.3600, 190.405133, 5.144994),
    (12.0, 0.2770, 21.5952, 189.558470, 5.460955),
    (12.0, 0.3115, 22.1608, 172.971370, 5.611949),
    (12.0, 0.2635, 23.1928, 214.015430, 5.861692),
]
# Reference Table 5.2 (SOPDT), every printed row: H, A_p, T, D, T_1 (note the column order)
TABLE_5_2 = [
    (6.0, 0.0655, 2.5988, 1.146022, 0.996787),
    (6.0, 0.0830, 2.7200, 1.179217, 1.068457),
    (6.0, 0.0960, 2.8004, 1.199967, 1.118009),
    (6.0, 0.0840, 2.8240, 1.223173, 1.110738),
    (6.0, 0.0625, 2.8216, 1.248142, 1.077511),
    (12.0, 0.3530, 18.4440, 7.430553, 8.004221),
    (12.0, 0.2600, 20.3600, 8.484617, 8.443974),
    (12.0, 0.2770, 21.5952, 8.941145, 9.035209),
    (12.0, 0.3115, 22.1608, 9.059374, 9.431709),
    (12.0, 0.2635, 23.1928, 9.652096, 9.636430),
]


def same_6_significant(value: float, printed: float) -> bool:
    """True if `value` rounds to the printed 6-decimal number (6 significant digits or more)."""
    return round(value, 6) == printed


@pytest.mark.parametrize(("h", "a", "period", "t1", "d"), TABLE_5_1)
def test_table_5_1_reproduced_with_the_reference_pi(h, a, period, t1, d):
    got_t1, got_d = df_fopdt(h, a, period, 1.0, pi=THESIS_PI)
    assert same_6_significant(got_t1, t1)
    assert same_6_significant(got_d, d)


@pytest.mark.parametrize(("h", "a", "period", "d", "t1"), TABLE_5_2)
def test_table_5_2_reproduced_by_eqs_3_12_3_13_as_printed(h, a, period, d, t1):
    got_t1, got_d = df_thesis_sopdt(h, a, period, 1.0, pi=THESIS_PI)
    assert abs(got_t1 / t1 - 1) < 1e-6
    assert abs(got_d / d - 1) < 1e-6


def test_tables_were_computed_with_pi_3_1415_not_math_pi():
    # with math.pi the T1 column is off by a constant 5.9e-5 relative (docs/reference-discrepancies.md)
    errs = [df_fopdt(h, a, p)[0] / t1 - 1 for h, a, p, t1, _ in TABLE_5_1]
    assert np.allclose(errs, -5.9e-5, atol=0.2e-5)


def test_example_1_and_3_fopdt_lag_matches_printed_digits():
    # printed values are truncated to the shown digits
    t1, _ = df_fopdt(7.0, 0.162, 2.1564, pi=THESIS_PI)
    assert math.floor(t1 * 1e3) / 1e3 == 18.879
    t1, _ = df_fopdt(11.0, 0.5135, 2.9002, pi=THESIS_PI)
    assert math.floor(t1 * 1e4) / 1e4 == 12.5818


def test_example_1_and_3_printed_dead_time_does_not_follow_from_eq_3_6():
    # documented discrepancy: eq. 3.6 gives D = 0.545 and 0.742, the text prints 1.017 and 1.4134
    _, d1 = df_fopdt(7.0, 0.162, 2.1564, pi=THESIS_PI)
    _, d3 = df_fopdt(11.0, 0.5135, 2.9002, pi=THESIS_PI)
    assert d1 == pytest.approx(0.5453, abs=1e-4)
    assert d3 == pytest.approx(0.7420, abs=1e-4)


@pytest.mark.parametrize(("h", "a", "period", "t1", "d"),
                         [(7.0, 0.162, 2.1564, 0.9025, 0.8925), (11.0, 0.5135, 2.9002, 1.3705, 1.0944)])
def test_examples_2_and_4_sopdt_match_eqs_3_12_3_13(h, a, period, t1, d):
    got_t1, got_d = df_thesis_sopdt(h, a, period, pi=THESIS_PI)
    assert math.floor(got_t1 * 1e4) / 1e4 == t1
    assert math.floor(got_d * 1e4) / 1e4 == d


@pytest.mark.parametrize("plant", [FOPDT(1.0, 5.0, 1.0), SOPDT(1.0, 2.0, 1.0), IFOPDT(1.0, 2.0, 1.0),
                                   UnstableFOPDT(1.0, 5.0, 1.0)])
def test_df_formulas_invert_the_harmonic_balance(plant):
    # build an (a, P) pair that satisfies N(a) G(jw) = -1 exactly at the phase crossover
    w = plant.phase_crossover()
    g = abs(complex(plant.frequency_response(w)))
    a = 4.0 * 1.0 * g / math.pi
    fn = {"fopdt": df_fopdt, "sopdt": df_sopdt, "ifopdt": df_ifopdt, "ufopdt": df_ufopdt}[plant.kind]
    t1, d = fn(1.0, a, 2 * math.pi / w, 1.0)
    assert t1 == pytest.approx(plant.time_constant, rel=1e-9)
    assert d == pytest.approx(plant.dead_time, rel=1e-6)


def test_df_ipdt_inverts_the_harmonic_balance():
    plant = IPDT(0.5, 1.0)
    w = plant.phase_crossover()
    a = 4.0 * abs(complex(plant.frequency_response(w))) / math.pi
    k, d = df_ipdt(1.0, a, 2 * math.pi / w)
    assert k == pytest.approx(0.5, rel=1e-9)
    assert d == pytest.approx(1.0, rel=1e-9)


def test_hysteresis_df_matches_python_control():
    control = pytest.importorskip("control")
    n = describing_function(2.0, 0.7, 0.2)
    ref = control.relay_hysteresis_nonlinearity(2.0, 0.2).describing_function(0.7)
    assert n == pytest.approx(complex(ref), rel=1e-12)


def test_df_with_hysteresis_uses_the_phase_term():
    plant = FOPDT(1.0, 5.0, 1.0)
    eps, a = 0.05, 0.3
    # find w where angle G = -pi + asin(eps/a), then a consistent relay height
    from scipy.optimize import brentq

    target = -math.pi + math.asin(eps / a)
    w = brentq(lambda x: float(plant.phase(x)[()]) - target, 0.1, 3.0)
    h = math.pi * a / (4 * abs(complex(plant.frequency_response(w))))
    t1, d = df_fopdt(h, a, 2 * math.pi / w, 1.0, hysteresis=eps)
    assert t1 == pytest.approx(5.0, rel=1e-9)
    assert d == pytest.approx(1.0, rel=1e-7)


def test_bad_values_raise_clear_errors():
    with pytest.raises(InvalidParameterError, match="amplitude"):
        df_fopdt(1.0, -0.1, 2.0)
    with pytest.raises(IdentificationError, match="4hK/"):
        df_fopdt(1.0, 2.0, 2.0)  # amplitude too large for K = 1
    with pytest.raises(IdentificationError, match="hysteresis"):
        df_fopdt(1.0, 0.1, 2.0, hysteresis=0.2)
    with pytest.raises(IdentificationError, match=r"3\.12"):
        df_thesis_sopdt(1.0, 2.0, 2.0)


@pytest.mark.parametrize("number", ["5.1", "5.2"])
def test_package_tables_reproduced_to_six_digits(number):
    # the io package's own transcription of the printed tables (an independent copy of the rows)
    from relaytune.io import load_thesis_table

    df = load_thesis_table(number)
    fn = df_fopdt if number == "5.1" else df_thesis_sopdt
    for row in df.itertuples(index=False):
        t1, d = fn(row.H, row.A_p, row.T, 1.0, pi=THESIS_PI)
        assert abs(t1 / row.T_1 - 1) < 1e-6
        assert abs(d / row.D - 1) < 1e-6
