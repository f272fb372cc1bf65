"""Model folders edited, truncated, swapped or re-hashed: a model that works, or one ModelFileError."""

from __future__ import annotations

import json
import shutil
import warnings

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from fuzz_strategies import (
    JSON_VALUES,
    assert_clean_exit,
    fuzz_settings,
    manifest_paths,
    rehash,
    run_cli,
)
from relaytune.exceptions import ModelFileError, RelayTuneWarning

pytestmark = pytest.mark.ml


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    from relaytune.ml.dataset import generate_dataset
    from relaytune.ml.models import RelayModelRegressor
    from relaytune.ml.persistence import save_models

    df = generate_dataset(64, families=("fopdt", "lags"), rng=4, n_jobs=1, progress=False)
    y = df[["fopdt_T1", "fopdt_D"]]
    models = {"fopdt": RelayModelRegressor("xgb", residual=True, cv=0).fit(df, y),
              "fopdt-dt": RelayModelRegressor("dt", cv=0).fit(df, y)}
    out = tmp_path_factory.mktemp("model") / "m"
    save_models(models, out, metadata={"default": {"fopdt": "fopdt"}})
    return out, df


@pytest.fixture(scope="module")
def run_csv(tmp_path_factory):
    from relaytune.io import write_experiment
    from relaytune.plants import parse_plant_spec
    from relaytune.relay import Relay, simulate_relay_experiment

    exp = simulate_relay_experiment(parse_plant_spec("lags:K=1,T=1x3,D=0.5"), Relay(8.0), dt=0.02,
                                    duration=120.0)
    path = tmp_path_factory.mktemp("run") / "run.csv"
    write_experiment(exp.to_recording(), path)
    return path


@st.composite
def corruptions(draw, manifest):
    """One edit of a model folder: a field set or deleted, a file cut, flipped or swapped; re-hashed or not."""
    kind = draw(st.sampled_from(["set", "set", "delete", "cut", "flip", "swap", "garbage"]))
    paths = manifest_paths(manifest)
    return (kind, draw(st.sampled_from(paths)), draw(JSON_VALUES), draw(st.integers(0, 10**6)),
            draw(st.booleans()), draw(st.sampled_from(["fopdt.xgb.json", "fopdt-dt.skops"])))


def _apply(d, edit):
    import hashlib

    kind, path, value, where, hashed, fname = edit
    manifest = json.loads((d / "manifest.json").read_text())
    if kind in ("set", "delete"):
        node = manifest
        for k in path[:-1]:
            node = node[k]
        if kind == "set":
            node[path[-1]] = value
        else:
            del node[path[-1]]
    else:
        f = d / fname
        data = bytearray(f.read_bytes())
        if kind == "cut":
            data = data[: where % max(len(data), 1)]
        elif kind == "flip" and data:
            data[where % len(data)] ^= 0x5A
        elif kind == "swap":
            other = "fopdt-dt.skops" if fname.endswith(".json") else "fopdt.xgb.json"
            data = bytearray((d / other).read_bytes())
        else:
            data = bytearray(json.dumps(value).encode())
        f.write_bytes(bytes(data))
        key = "fopdt" if fname.endswith(".json") else "fopdt-dt"
        if hashed:
            manifest["models"][key]["sha256"] = hashlib.sha256(bytes(data)).hexdigest()
    if hashed:
        rehash(manifest)
    (d / "manifest.json").write_text(json.dumps(manifest))


def _copy(folder, tmp_path, i):
    d = tmp_path / f"m{i}"
    shutil.rmtree(d, ignore_errors=True)
    shutil.copytree(folder, d)
    return d


@fuzz_settings(60)
@given(data=st.data())
def test_load_models_refuses_or_loads_a_working_model(folder, tmp_path, data):
    from relaytune.ml.persistence import load_models

    src, df = folder
    manifest = json.loads((src / "manifest.json").read_text())
    d = _copy(src, tmp_path, 0)
    _apply(d, data.draw(corruptions(manifest)))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        message, models = "", {}
        try:
            models = load_models(d)
        except ModelFileError as err:
            message = str(err)
        for est in models.values():  # whatever was accepted must work
            pred = est.predict(df.iloc[:3])
            assert pred.shape == (3, 2)
            assert np.all(np.isfinite(pred))
            assert np.all(pred > 0)
    assert "\n" not in message, message
    assert all(issubclass(w.category, RelayTuneWarning) for w in caught), [str(w.message) for w in caught]


@fuzz_settings(15)
@given(data=st.data())
def test_cli_identify_ml_on_a_corrupted_folder_exits_0_or_2(folder, run_csv, tmp_path, data):
    src, _ = folder
    manifest = json.loads((src / "manifest.json").read_text())
    d = _copy(src, tmp_path, 1)
    _apply(d, data.draw(corruptions(manifest)))
    argv = ["identify", str(run_csv), "--method", "ml", "--ml-model", str(d), "--gain", "1"]
    status, _, err = run_cli(argv)
    assert_clean_exit(status, err, "identify", argv)
