"""`relaytune dataset` and `relaytune train` end to end on a tiny dataset, in process."""

from __future__ import annotations

import json

import pandas as pd
import pytest

from relaytune.cli.main import main
from relaytune.ml.persistence import load_models


@pytest.mark.ml
def test_dataset_then_train_end_to_end(tmp_path, capsys):
    data = tmp_path / "d.parquet"
    assert main(["dataset", "--n", "96", "--families", "lags,fopdt", "--seed", "3", "--jobs", "1",
                 "--no-progress", "--out", str(data)]) == 0  # fmt: skip
    df = pd.read_parquet(data)
    assert len(df) == 96
    assert set(df.family) == {"lags", "fopdt"}
    assert {"fopdt_T1", "fopdt_D", "plant", "h", "A_p", "T"} <= set(df.columns)
    out = tmp_path / "models"
    assert main(["train", str(data), "--out", str(out), "--models", "dt,knn", "--cv", "2"]) == 0
    text = capsys.readouterr().out
    assert "fopdt-knn-residual" in text
    assert "best held-out model" in text
    models = load_models(out)
    assert set(models) == {"fopdt-dt", "fopdt-dt-residual", "fopdt-knn", "fopdt-knn-residual"}
    board = pd.read_csv(out / "leaderboard.csv")
    assert set(board.target) == {"T1", "D"}
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["metadata"]["default"]["fopdt"] in models


def test_train_on_the_thesis_table_format(tmp_path, capsys):
    from relaytune.io.tables import load_thesis_table

    path = tmp_path / "t51.csv"
    load_thesis_table("5.1").to_csv(path, index=False)
    assert (
        main(["train", str(path), "--out", str(tmp_path / "m"), "--models", "rf", "--cv", "0"]) == 0
    )
    assert load_models(tmp_path / "m")["fopdt-rf"].feature_names == ("h", "A_p", "T")


def test_bad_arguments_exit_without_traceback(tmp_path, capsys):
    assert main(["dataset", "--n", "0", "--out", str(tmp_path / "x.parquet")]) != 0
    assert (
        main(
            [
                "dataset",
                "--n",
                "4",
                "--out",
                str(tmp_path / "x.txt"),
                "--jobs",
                "1",
                "--no-progress",
            ]
        )
        != 0
    )
    assert main(["train", str(tmp_path / "missing.parquet"), "--out", str(tmp_path / "m")]) != 0
    err = capsys.readouterr().err
    assert "Traceback" not in err
    assert "--out" in err


@pytest.mark.spice
@pytest.mark.ml
def test_spice_source_labels_each_rig_with_its_reference_model(tmp_path, capsys):
    from relaytune.ml.reference import reference_model
    from relaytune.plants import parse_plant_spec

    out = tmp_path / "s.csv"
    assert main(["dataset", "--n", "1", "--source", "spice", "--seed", "1", "--jobs", "1", "--no-progress",
                 "--out", str(out)]) == 0  # fmt: skip
    df = pd.read_csv(out)
    assert len(df) == 1
    for _, row in df.iterrows():
        ref = reference_model(parse_plant_spec(row["plant"]), "fopdt")
        assert row["fopdt_T1"] == pytest.approx(ref.time_constant, rel=1e-9)
        # the harmonic FOPDT of the ngspice cycle sits near the label (same plant, op-amp relay)
        assert row["fopdt_harmonic_D"] == pytest.approx(ref.dead_time, rel=0.3)


@pytest.mark.parametrize(("name", "content", "match"), [
    ("data.csv", b"\x00\x01\x02\xff" * 64, r"`DATA` 'data.csv' is binary \(NUL bytes\)"),
    ("data.parquet", b"\x89PNG\r\n\x1a\n" + b"\xff" * 64, (r"`DATA` 'data.parquet' is named .parquet but "
     r"is not a Parquet file; create it with `relaytune dataset`\.")),
    ("data.parquet", b"PAR1 truncated", r"`DATA` 'data.parquet' is not a readable Parquet file"),
    ("data.csv", b"a,b\n1,2\n", r"`DATA` lacks the columns \['fopdt_T1', 'fopdt_D', 'plant_id'\]"),
])
def test_train_on_a_file_that_is_not_a_dataset_is_one_line(tmp_path, capsys, name, content, match):
    import re

    data = tmp_path / name
    data.write_bytes(content)
    assert main(["train", str(data), "--out", str(tmp_path / "m"), "--models", "dt"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1
    assert re.search(match, err[0]), err[0]
    assert not (tmp_path / "m").exists()


def test_failed_train_keeps_the_working_model(tmp_path, capsys, monkeypatch):
    from relaytune.io.tables import load_thesis_table

    path = tmp_path / "t51.csv"
    load_thesis_table("5.1").to_csv(path, index=False)
    out = tmp_path / "m"
    assert main(["train", str(path), "--out", str(out), "--models", "knn", "--cv", "0"]) == 0
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    assert sorted(before) == ["fopdt-knn.skops", "leaderboard.csv", "manifest.json"]
    import skops.io as sio

    def disk_full(obj, file):
        file.write_bytes(b"half")
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(sio, "dump", disk_full)
    assert main(["train", str(path), "--out", str(out), "--models", "dt", "--cv", "0"]) == 2
    assert capsys.readouterr().err.strip().splitlines()[-1] == (
        "relaytune train: error: No space left on device")
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["m", "t51.csv"]
    assert set(load_models(out)) == {"fopdt-knn"}


def test_train_refuses_a_folder_it_would_destroy(tmp_path, capsys):
    from relaytune.io.tables import load_thesis_table

    data = tmp_path / "work" / "t51.csv"
    data.parent.mkdir()
    load_thesis_table("5.1").to_csv(data, index=False)
    assert main(["train", str(data), "--out", str(data.parent), "--models", "dt", "--cv", "0"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [(f"relaytune train: error: `--out` {str(data.parent)!r} holds the input {str(data)!r}; "
                   "saving replaces the whole folder: give `--out` a folder of its own.")]
    assert data.is_file()


def test_dataset_n_beyond_the_limit_is_refused_before_any_work(tmp_path, capsys):
    t0 = __import__("time").perf_counter()
    assert main(["dataset", "--n", "100000000000", "--jobs", "2", "--out", str(tmp_path / "d.parquet")]) == 2
    assert __import__("time").perf_counter() - t0 < 5
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [("relaytune dataset: error: `n` (--n) must be at most 1000000 experiments (about 1.8 h "
                   "on 2 workers); got 100000000000 (about 20.6 years). Generate a larger set in "
                   "several runs with different seeds (--seed) and concatenate them.")]
    assert list(tmp_path.iterdir()) == []


def test_dataset_spice_without_ngspice_names_the_install_command(tmp_path, capsys, monkeypatch):
    monkeypatch.setenv("PATH", str(tmp_path))  # a machine without ngspice
    assert main(["dataset", "--n", "3", "--source", "spice", "--jobs", "1", "--no-progress",
                 "--out", str(tmp_path / "s.csv")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [("relaytune dataset: error: ngspice was not found (looked for 'ngspice' on PATH); install "
                   "it with `sudo apt-get install ngspice` (Debian/Ubuntu) or from ngspice.sourceforge.io.")]
    assert not (tmp_path / "s.csv").exists()


def test_dataset_bad_out_is_refused_before_simulating(tmp_path, capsys):
    assert main(["dataset", "--n", "5000", "--out", str(tmp_path / "x.txt"), "--no-progress"]) == 2
    assert capsys.readouterr().err.strip().splitlines() == [
        f"relaytune dataset: error: `--out` must end in .parquet or .csv; got {str(tmp_path / 'x.txt')!r}."]
