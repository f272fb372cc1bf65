"""`relaytune identify --method ml` passes the known gain to the ML path."""

from __future__ import annotations

import json

import pytest

from relaytune.cli.main import main
from relaytune.ml import reference_model
from relaytune.plants import parse_plant_spec


@pytest.mark.ml
def test_ml_identify_uses_the_given_gain(tmp_path, capsys):
    spec = "circuit:R=10k,C=10u"
    out = tmp_path / "run.csv"
    assert main(["simulate", "--plant", spec, "--relay-height", "9", "--out", str(out)]) == 0
    capsys.readouterr()
    assert main(["identify", str(out), "--method", "ml", "--gain", "1", "--json"]) == 0
    res = json.loads(capsys.readouterr().out)
    assert res["method"] == "ml"
    assert res["gain_source"] == "given"
    assert res["K"] == 1.0
    ref = reference_model(parse_plant_spec(spec), "fopdt")
    # the shipped model against the label definition (reference FOPDT of the eight lags)
    assert res["T1"] == pytest.approx(ref.time_constant, rel=0.05)
    assert res["D"] == pytest.approx(ref.dead_time, rel=0.05)
