"""Plant spec strings: every documented form, round trips and clear errors."""

from __future__ import annotations

import numpy as np
import pytest

from relaytune.exceptions import InvalidParameterError
from relaytune.plants import (
    FOPDT,
    IPDT,
    SOPDT,
    LagCascade,
    ReferenceCircuit,
    TransferFunctionPlant,
    UnstableFOPDT,
    parse_plant_spec,
)

W = np.logspace(-2, 2, 50)


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("fopdt:K=1,T1=10,D=1", FOPDT(1.0, 10.0, 1.0)),
        ("sopdt:K=2,T1=3,D=0.5", SOPDT(2.0, 3.0, 0.5)),
        ("sopdt:K=1,T1=2,T2=0.5,D=0.3", SOPDT(1.0, 2.0, 0.3, 0.5)),
        ("lags:K=1,T=0.1x3+0.001x5,D=0.8", LagCascade(1.0, (0.1,) * 3 + (0.001,) * 5, 0.8)),
        ("circuit:R=10k,C=10u", ReferenceCircuit()),
        ("circuit:R=10k*5+4.7k*3,C=10u*8", ReferenceCircuit(resistances=[10e3] * 5 + [4.7e3] * 3)),
        ("ipdt:K=0.5,D=1", IPDT(0.5, 1.0)),
        ("ufopdt:K=1,T1=5,D=1", UnstableFOPDT(1.0, 5.0, 1.0)),
        ("tf:num=2;1,den=1;3;1,D=0.5", TransferFunctionPlant([2.0, 1.0], [1.0, 3.0, 1.0], 0.5)),
        ("usopdt:K=1,T1=2,zeta=0.3,D=0.5", TransferFunctionPlant([1.0], [4.0, 1.2, 1.0], 0.5)),
        ("sopdtz:K=1,T1=3,T0=1,D=0.5", TransferFunctionPlant([-1.0, 1.0], [9.0, 6.0, 1.0], 0.5)),
        ("sopdtz:K=2,T1=3,T2=1,T0=-0.5,D=0", TransferFunctionPlant([1.0, 2.0], [3.0, 4.0, 1.0], 0.0)),
    ],
)
def test_documented_forms_parse_to_the_plant(text, expected):
    plant = parse_plant_spec(text)
    np.testing.assert_allclose(plant.frequency_response(W), expected.frequency_response(W), rtol=1e-12)
    # the canonical spec parses back to the same plant
    again = parse_plant_spec(plant.spec)
    np.testing.assert_allclose(again.frequency_response(W), plant.frequency_response(W), rtol=1e-12)


@pytest.mark.parametrize(
    ("text", "needle"),
    [
        ("fopdt:K=1,T1=,D=1", "T1"),              # missing value
        ("fopdt:K=1,T1=10,D=1,Q=3", "Q"),        # unknown key
        ("fopdt:K=1,T1=-10,D=1", "T1"),          # non-physical
        ("fopdt:K=1,T1=0,D=1", "T1"),
        ("fopdt:K=1,T1=10,D=-1", "D"),
        ("fopdt:K=0,T1=10,D=1", "K"),
        ("fopdt:K=1,T1=abc,D=1", "T1"),          # not a number
        ("fopdt:K=1,T1=nan,D=1", "T1"),
        ("usopdt:K=1,T1=2,zeta=0,D=0.5", "zeta"),
        ("usopdt:K=1,T1=2,D=0.5", "zeta"),
        ("sopdtz:K=1,T1=3,T0=inf,D=0.5", "T0"),
        ("circuit:R=10q,C=10u", "R"),            # bad unit
        ("circuit:R=-10k,C=10u", "R"),
        ("circuit:R=10k*3,C=10u", "R"),          # wrong count: 3 resistors for 8 stages
        ("lags:K=1,T=0.1x0,D=1", "T"),
        ("spline:K=1", "spline"),               # unknown kind
        ("", "spec"),
        ("fopdt", "T1"),
        ("tf:num=1,den=0,D=0", "den"),
    ],
)
def test_bad_specs_name_the_problem(text, needle):
    with pytest.raises(InvalidParameterError) as err:
        parse_plant_spec(text)
    assert needle in str(err.value)


@pytest.mark.parametrize(
    ("text", "needle"),
    [
        # sizes are checked before anything is built: these used to raise MemoryError
        ("lags:K=1,T=0.1x99999999999,D=1", "99999999999 times; at most 40"),
        ("lags:K=1,T=0.1x30+0.2x11,D=1", "lists 41 values; at most 40"),
        ("circuit:R=10k*999999999999999,C=10u", "at most 40"),
        ("hopdt:K=1,T1=1,n=" + "9" * 5000 + ",D=1", "at most 6 digits"),  # int() would raise
        ("tf:num=1,den=" + ";".join(["1"] * 60) + ",D=0", "lists 60 values; at most 41"),
    ],
)
def test_oversized_specs_are_refused_before_allocating(text, needle):
    with pytest.raises(InvalidParameterError, match=needle):
        parse_plant_spec(text)
    # the largest accepted sizes still parse
    assert len(parse_plant_spec("lags:K=1,T=0.1x40,D=1").time_constants) == 40
