"""The shipped model: loads, and identify_ml on a simulated circuit is close to the reference model."""

from __future__ import annotations

import json

import numpy as np
import pytest

from relaytune.exceptions import ModelFileError
from relaytune.ml import default_model_dir, identify_ml, load_models, reference_model
from relaytune.ml.features import closed_form_estimates
from relaytune.plants import parse_plant_spec
from relaytune.relay import Relay, simulate_relay_experiment


def test_shipped_model_loads_and_is_small():
    d = default_model_dir()
    models = load_models(d)
    assert set(models) == {"fopdt", "sopdt"}
    assert sum(p.stat().st_size for p in d.iterdir()) < 2_000_000
    manifest = json.loads((d / "manifest.json").read_text())
    assert manifest["metadata"]["script"] == "scripts/make_default_model.py"


@pytest.mark.ml
def test_identify_ml_on_a_circuit_is_close_to_the_reference_model():
    plant = parse_plant_spec("circuit:R=10k*5+4.7k*3,C=10u*8")
    period = 2 * np.pi / plant.phase_crossover()
    exp = simulate_relay_experiment(plant, Relay(7.0), dt=period / 300, duration=20 * period, rng=1)
    ref = reference_model(plant, "fopdt")
    res = identify_ml(exp.to_recording(), gain=1.0)
    assert res.method == "ml"
    assert res.parameters["T1"] == pytest.approx(ref.time_constant, rel=0.05)
    assert res.parameters["D"] == pytest.approx(ref.dead_time, rel=0.05)
    # and far closer than the describing-function formula of the reference document
    lc = res.limit_cycle
    df = closed_form_estimates(7.0, lc.amplitude, lc.period, gain=1.0)
    assert (
        abs(res.parameters["T1"] / ref.time_constant - 1)
        < abs(df["fopdt_df_T1"] / ref.time_constant - 1) / 3
    )
    sopdt = identify_ml(exp.to_recording(), gain=1.0, model="sopdt")
    ref2 = reference_model(plant, "sopdt", double_pole=True)
    assert sopdt.parameters["T1"] == pytest.approx(ref2.time_constant, rel=0.05)
    assert sopdt.parameters["D"] == pytest.approx(ref2.dead_time, rel=0.05)


def test_missing_model_dir_is_a_model_file_error(tmp_path):
    plant = parse_plant_spec("fopdt:K=1,T1=2,D=1")
    exp = simulate_relay_experiment(plant, Relay(1.0), dt=0.02, duration=60.0)
    with pytest.raises(ModelFileError, match="manifest"):
        identify_ml(exp.to_recording(), model_dir=tmp_path)
