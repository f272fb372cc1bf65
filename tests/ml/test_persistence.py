"""Safe persistence: identical predictions after a round trip; tampered, truncated, foreign files refused."""

from __future__ import annotations

import json

import numpy as np
import pytest

from relaytune.exceptions import ModelFileError
from relaytune.ml.models import RelayModelRegressor
from relaytune.ml.persistence import MANIFEST, SCHEMA_VERSION, load_models, save_models

Y = ["fopdt_T1", "fopdt_D"]


@pytest.fixture(scope="module")
def saved(small_dataset, tmp_path_factory):
    df = small_dataset
    models = {
        "rf": RelayModelRegressor("rf", residual=True, cv=0).fit(df, df[Y]),
        "xgb": RelayModelRegressor("xgb", residual=True, cv=0).fit(df, df[Y]),
        "knn": RelayModelRegressor("knn", cv=0).fit(df, df[Y]),
    }
    out = tmp_path_factory.mktemp("models")
    save_models(models, out, metadata={"note": "test"})
    return models, out


def test_round_trip_gives_identical_predictions(saved, small_dataset):
    models, out = saved
    loaded = load_models(out)
    assert sorted(loaded) == sorted(models)
    for key, est in models.items():
        np.testing.assert_array_equal(
            loaded[key].predict(small_dataset), est.predict(small_dataset)
        )
        assert loaded[key].get_params() == est.get_params()
    manifest = json.loads((out / MANIFEST).read_text())
    assert manifest["schema_version"] == SCHEMA_VERSION
    assert manifest["models"]["xgb"]["format"] == "xgboost-json"
    assert manifest["models"]["rf"]["feature_names"][:3] == ["h", "A_p", "T"]
    assert set(manifest["models"]["rf"]["domain"]) == set(manifest["models"]["rf"]["feature_names"])


def _copy(src, dst):
    dst.mkdir()
    for p in src.iterdir():
        (dst / p.name).write_bytes(p.read_bytes())
    return dst


def test_tampered_file_is_refused(saved, tmp_path):
    d = _copy(saved[1], tmp_path / "m")
    data = bytearray((d / "rf.skops").read_bytes())
    data[len(data) // 2] ^= 0xFF
    (d / "rf.skops").write_bytes(bytes(data))
    with pytest.raises(ModelFileError, match="sha256"):
        load_models(d)


def test_truncated_files_are_refused(saved, tmp_path):
    d = _copy(saved[1], tmp_path / "m")
    text = (d / "xgb.xgb.json").read_bytes()
    (d / "xgb.xgb.json").write_bytes(text[: len(text) // 3])
    with pytest.raises(ModelFileError, match="modified or truncated"):
        load_models(d)
    manifest = (d / MANIFEST).read_text()
    (d / MANIFEST).write_text(manifest[: len(manifest) // 2])
    with pytest.raises(ModelFileError, match="not valid JSON"):
        load_models(d)


def test_other_schema_and_untrusted_types_are_refused(saved, tmp_path):
    d = _copy(saved[1], tmp_path / "m")
    manifest = json.loads((d / MANIFEST).read_text())
    manifest["schema_version"] = SCHEMA_VERSION + 1
    (d / MANIFEST).write_text(json.dumps(manifest))
    with pytest.raises(ModelFileError, match="schema_version"):
        load_models(d)
    # a skops file holding a type outside the trusted list, with a matching hash, is still refused
    import hashlib

    import skops.io as sio

    e = _copy(saved[1], tmp_path / "n")
    sio.dump(saved[0]["knn"], e / "rf.skops")  # a relaytune class: not on the trusted list
    manifest = json.loads((e / MANIFEST).read_text())
    manifest["models"]["rf"]["sha256"] = hashlib.sha256((e / "rf.skops").read_bytes()).hexdigest()
    (e / MANIFEST).write_text(json.dumps(manifest))
    with pytest.raises(ModelFileError, match=r"trusted list"):
        load_models(e)
    with pytest.raises(ModelFileError, match=r"no manifest\.json"):
        load_models(tmp_path)
