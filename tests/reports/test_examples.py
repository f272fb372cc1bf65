"""The reference's Examples 1-4: its printed numbers beside ours."""

from __future__ import annotations

import json

import pytest

from relaytune.cli.main import main
from relaytune.reports import reproduce_examples

# printed in the reference, Chapter 6: (A, T, h, structure, G1 T1, G1 D, G2 T1, G2 D)
PRINTED = {
    1: (0.162, 2.1564, 7.0, "fopdt", 18.879, 1.017, 18.2042, 1.2101),
    2: (0.162, 2.1564, 7.0, "sopdt", 0.9025, 0.8925, 1.0069, 0.8221),
    3: (0.5135, 2.9002, 11.0, "fopdt", 12.5818, 1.4134, 13.5152, 2.1965),
    4: (0.5135, 2.9002, 11.0, "sopdt", 1.3705, 1.0944, 1.3344, 1.1739),
}


@pytest.fixture(scope="module")
def results():
    return {r.example.number: r for r in reproduce_examples(with_ml=False)}


def test_printed_inputs_are_the_references(results):
    for n, (a, t, h, s, *_rest) in PRINTED.items():
        ex = results[n].example
        assert (ex.amplitude, ex.period, ex.relay_height, ex.structure) == (a, t, h, s)


@pytest.mark.parametrize("n", [1, 3])
def test_fopdt_lag_reproduced_dead_time_not(results, n):
    # eq. 3.5 gives the printed T1 (truncated); eq. 3.6 gives D = (pi - atan(w T1))/w
    import math

    _a, t, _h, _, t1, d, *_ = PRINTED[n]
    r = results[n]
    assert math.floor(r.reference_formula["T1"] * 1e3) / 1e3 == math.floor(t1 * 1e3) / 1e3
    w = 2 * 3.1415 / t
    assert r.reference_formula["D"] == pytest.approx((3.1415 - math.atan(w * r.reference_formula["T1"])) / w)
    assert r.matches == {"T1": True, "D": False}
    assert abs(r.reference_formula["D"] - d) > 0.4
    assert any("does not follow" in note for note in r.notes)


@pytest.mark.parametrize("n", [2, 4])
def test_sopdt_reproduced_by_eqs_3_12_3_13(results, n):
    *_, t1, d, _g2t, _g2d = PRINTED[n]
    r = results[n]
    assert r.reference_formula["T1"] == pytest.approx(t1, abs=1e-4)
    assert r.reference_formula["D"] == pytest.approx(d, abs=1e-4)
    assert r.matches == {"T1": True, "D": True}
    assert any("not a valid inversion" in note for note in r.notes)


def test_stated_plants_do_not_produce_the_printed_cycle(results):
    # an independent check with the simulator: relay loop around eq. 6.1's plant
    from relaytune.relay import Relay, simulate_relay_experiment

    r = results[1]
    exp = simulate_relay_experiment(r.example.plant, Relay(amplitude=7.0), dt=5e-4, duration=8.0)
    late = exp.t > 4.0
    amp = (exp.y[late].max() - exp.y[late].min()) / 2
    assert amp == pytest.approx(r.stated_plant_cycle["amplitude"], rel=1e-2)
    assert amp > 5 * r.example.amplitude


def test_cli_prints_thesis_numbers_beside_ours(capsys):
    assert main(["examples", "--no-ml"]) == 0
    out = capsys.readouterr().out
    for n, (_a, _t, _h, _s, t1, d, g2t1, g2d) in PRINTED.items():
        assert f"Example {n}:" in out
        for v in (t1, d, g2t1, g2d):
            assert str(v) in out  # with the digits the reference prints
    assert "18.8798" in out
    assert "0.5453" in out


def test_cli_json(capsys):
    assert main(["examples", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    ex = {e["example"]: e for e in data["examples"]}
    assert set(ex) == {1, 2, 3, 4}
    assert ex[2]["thesis"]["G1"]["T1"] == 0.9025
    assert ex[2]["ours"]["reference_formula"]["T1"] == pytest.approx(0.9025, abs=1e-4)
    ml = ex[1]["ours"]["ml"]
    assert ("T1" in ml) or ml["error"].startswith(("not available", "failed"))
