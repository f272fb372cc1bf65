"""Safe persistence: identical predictions after a round trip; tampered, truncated, foreign files refused."""

from __future__ import annotations

import hashlib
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
    (d / MANIFEST).write_text(json.dumps(_rehash(manifest)))
    with pytest.raises(ModelFileError, match="schema_version"):
        load_models(d)
    # a skops file holding a type outside the trusted list, with matching hashes, is still refused
    import skops.io as sio

    e = _copy(saved[1], tmp_path / "n")
    sio.dump(saved[0]["knn"], e / "rf.skops")  # a relaytune class: not on the trusted list
    manifest = json.loads((e / MANIFEST).read_text())
    manifest["models"]["rf"]["sha256"] = hashlib.sha256((e / "rf.skops").read_bytes()).hexdigest()
    (e / MANIFEST).write_text(json.dumps(_rehash(manifest)))
    with pytest.raises(ModelFileError, match=r"trusted list"):
        load_models(e)
    with pytest.raises(ModelFileError, match=r"no manifest\.json"):
        load_models(tmp_path)


def _rehash(manifest):
    """What a careful editor would do: recompute manifest_sha256 (canonical JSON, documented)."""
    body = {k: v for k, v in manifest.items() if k != "manifest_sha256"}
    text = json.dumps(body, sort_keys=True, separators=(",", ":"), ensure_ascii=True, allow_nan=False)
    manifest["manifest_sha256"] = hashlib.sha256(text.encode("ascii")).hexdigest()
    return manifest


def _edit(saved, tmp_path, change, *, rehash=True, name="m"):
    d = _copy(saved[1], tmp_path / name)
    manifest = json.loads((d / MANIFEST).read_text())
    change(manifest, d)
    if rehash:
        _rehash(manifest)
    (d / MANIFEST).write_text(json.dumps(manifest))
    return d


def _set(path, value):
    def change(manifest, d):
        *keys, last = path
        node = manifest
        for k in keys:
            node = node[k]
        node[last] = value
    return change


def test_any_manifest_edit_without_the_hash_is_refused(saved, tmp_path):
    for i, change in enumerate([_set(("models", "rf", "structure"), "sopdt"),
                                _set(("models", "knn", "domain", "h"), [-1e300, 1e300]),
                                _set(("metadata", "note"), "edited")]):
        d = _edit(saved, tmp_path, change, rehash=False, name=f"m{i}")
        with pytest.raises(ModelFileError, match=r"does not match its own manifest_sha256: a field was "
                           r"changed after the model was saved"):
            load_models(d)


def test_nan_domain_is_refused_even_unhashed(saved, tmp_path):
    d = _copy(saved[1], tmp_path / "m")
    text = (d / MANIFEST).read_text()
    manifest = json.loads(text)
    lo, _hi = manifest["models"]["knn"]["domain"]["h"]
    (d / MANIFEST).write_text(text.replace(repr(lo), "NaN", 1))
    with pytest.raises(ModelFileError, match=r"is not valid JSON \(NaN is not a JSON number\)"):
        load_models(d)


@pytest.mark.parametrize(("change", "match"), [
    (_set(("models", "knn", "domain"), {}),
     r"`models.knn.domain` must give a \[min, max\] range for every feature name; got \{\}"),
    (_set(("models", "knn", "domain", "h"), [5.0, 1.0]),
     (r"`models.knn.domain.h` must be \[min, max\] of finite numbers with min <= max; got \[5.0, 1.0\] "
     r"\(a domain that is not finite would hide the out-of-domain warning\)")),
    (_set(("models", "knn"), "a string entry"), r"`models.knn` must be an object; got str"),
    (_set(("models", "knn", "structure"), "pid"), r"`models.knn.structure` must be one of fopdt, sopdt"),
    (_set(("models", "knn", "model"), "rf"), (r"`models.knn.format` must be 'skops' for model 'rf'|"
                                              r"`models.knn.params` must agree with `model`")),
    (_set(("models", "knn", "residual"), "yes"), r"`models.knn.residual` must be true or false"),
    (_set(("models", "knn", "params", "n_jobs"), "all"), r"`models.knn.params` must hold integers"),
    (_set(("models", "knn", "file"), "../../etc/passwd.skops"), r"`models.knn.file` must be a plain file"),
    (_set(("models", "knn", "targets"), ["D", "T1"]), r"`models.knn.targets` must be \['T1', 'D'\]"),
    (_set(("metadata", "default"), "knn"), r"`metadata.default` must map structures to model names"),
    (_set(("models",), {}), r"`models` lists no models"),
])
def test_malformed_manifests_name_the_field(saved, tmp_path, change, match):
    with pytest.raises(ModelFileError, match=match):
        load_models(_edit(saved, tmp_path, change))


def test_deep_nesting_is_a_model_file_error(saved, tmp_path):
    d = _copy(saved[1], tmp_path / "m")
    (d / MANIFEST).write_text("[" * 200000 + "]" * 200000)
    with pytest.raises(ModelFileError, match=r"nested too deeply to be a manifest"):
        load_models(d)


def test_other_feature_count_is_refused(saved, tmp_path):
    feats = saved[0]["knn"].feature_names[:3]

    def change(manifest, d):
        e = manifest["models"]["knn"]
        e["params"]["features"] = list(feats)
        e["feature_names"] = list(feats)
        e["domain"] = {f: e["domain"][f] for f in feats}

    with pytest.raises(ModelFileError, match=r"knn.skops expects 26 features but `models.knn.feature_names` "
                       r"lists 3; the file belongs to another model"):
        load_models(_edit(saved, tmp_path, change))


def test_file_of_another_family_is_refused(saved, tmp_path):
    def change(manifest, d):
        (d / "knn.skops").write_bytes((d / "rf.skops").read_bytes())
        manifest["models"]["knn"]["sha256"] = hashlib.sha256((d / "knn.skops").read_bytes()).hexdigest()

    with pytest.raises(ModelFileError, match=r"knn.skops holds RandomForestRegressor, not the 'knn' pipeline"):
        load_models(_edit(saved, tmp_path, change))


@pytest.mark.parametrize("garbage", [b"garbage", b"{}", b'{"learner": 1}'])
def test_garbage_xgboost_file_rehashed_is_one_line(saved, tmp_path, garbage):
    def change(manifest, d):
        (d / "xgb.xgb.json").write_bytes(garbage)
        manifest["models"]["xgb"]["sha256"] = hashlib.sha256(garbage).hexdigest()

    with pytest.raises(ModelFileError, match=r"xgb.xgb.json is not a readable XGBoost JSON model") as info:
        load_models(_edit(saved, tmp_path, change))
    assert len(str(info.value).splitlines()) == 1
    assert "Stack trace" not in str(info.value)
    assert "[bt]" not in str(info.value)


def test_old_schema_is_refused_with_the_remedy(saved, tmp_path):
    d = _edit(saved, tmp_path, _set(("schema_version",), 1), rehash=False)
    with pytest.raises(ModelFileError, match=r"schema_version 1; this relaytune reads schema 2\. Retrain"):
        load_models(d)


def test_failed_save_keeps_the_previous_model_whole(saved, small_dataset, tmp_path, monkeypatch):
    import skops.io as sio

    d = _copy(saved[1], tmp_path / "m")
    before = {p.name: p.read_bytes() for p in d.iterdir()}

    def half(obj, path):
        path.write_bytes(b"half a model")
        raise KeyboardInterrupt

    monkeypatch.setattr(sio, "dump", half)
    with pytest.raises(KeyboardInterrupt):
        save_models(saved[0], d)
    monkeypatch.undo()
    assert {p.name: p.read_bytes() for p in d.iterdir()} == before
    assert [p.name for p in tmp_path.iterdir()] == ["m"]  # no half-written folder beside it
    assert sorted(load_models(d)) == ["knn", "rf", "xgb"]


def test_save_replaces_an_old_model_folder_whole(saved, small_dataset, tmp_path):
    d = _copy(saved[1], tmp_path / "m")
    only = {"dt": RelayModelRegressor("dt", cv=0).fit(small_dataset, small_dataset[Y])}
    save_models(only, d, files={"leaderboard.csv": "model,R2\n"})
    assert sorted(p.name for p in d.iterdir()) == ["dt.skops", "leaderboard.csv", "manifest.json"]
    assert sorted(load_models(d)) == ["dt"]


def test_save_refuses_a_folder_with_other_files(saved, tmp_path):
    from relaytune.exceptions import InvalidParameterError

    d = _copy(saved[1], tmp_path / "m")
    (d / "notes.txt").write_text("mine")
    with pytest.raises(InvalidParameterError, match=r"holds files that are not part of a relaytune model "
                       r"\(notes.txt\); saving replaces the whole folder"):
        save_models(saved[0], d)
    home = tmp_path / "home"
    home.mkdir()
    (home / "thesis.pdf").write_text("years of work")
    with pytest.raises(InvalidParameterError, match=r"is a folder with other files \(thesis.pdf\) and no "
                       r"manifest.json"):
        save_models(saved[0], home)
    assert (home / "thesis.pdf").read_text() == "years of work"
