"""Outputs as a set: an experiment and its sidecar replace the old pair whole or not at all."""

from __future__ import annotations

import json
import os
import signal
import warnings

import numpy as np
import pytest

from relaytune.exceptions import DataWarning, InvalidParameterError
from relaytune.io import atomic as atomic_module
from relaytune.io import (
    atomic_directory,
    atomic_paths,
    check_output,
    read_experiment,
    sidecar_path,
    write_experiment,
)
from relaytune.signals import Recording


def _rec(seed=0, n=400, **meta):
    rng = np.random.default_rng(seed)
    t = np.arange(n) * 0.01
    y = np.sin(2 * np.pi * t) + 0.01 * rng.standard_normal(n)
    return Recording(t=t, y=y, u=np.sign(np.cos(2 * np.pi * t) + 1e-12), metadata=dict(meta))


def _snapshot(folder):
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir()) if p.is_file()}


def test_sidecar_names_cannot_collide_across_formats(tmp_path):
    csv, side_csv = write_experiment(_rec(0, hysteresis=0.15), tmp_path / "exp.csv")
    pq, side_pq = write_experiment(_rec(1, hysteresis=0.02), tmp_path / "exp.parquet")
    assert (side_csv.name, side_pq.name) == ("exp.csv.json", "exp.parquet.json")
    assert sidecar_path(tmp_path / "old.txt").name == "old.txt.json"
    assert read_experiment(csv).metadata["hysteresis"] == 0.15
    assert read_experiment(pq).metadata["hysteresis"] == 0.02


def test_an_unrelated_json_beside_the_output_is_never_touched(tmp_path):
    own = tmp_path / "old.json"
    own.write_text('{"mine": true}')
    write_experiment(_rec(), tmp_path / "old.txt")
    write_experiment(_rec(), tmp_path / "old.csv")
    assert own.read_text() == '{"mine": true}'


def test_failed_sidecar_leaves_the_old_data_byte_for_byte(tmp_path):
    victim = tmp_path / "victim.csv"
    write_experiment(_rec(0), victim)
    sidecar_path(victim).unlink()
    sidecar_path(victim).mkdir()  # the sidecar cannot be replaced
    before = victim.read_bytes()
    with pytest.raises(IsADirectoryError):
        write_experiment(_rec(1), victim)
    assert victim.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["victim.csv", "victim.csv.json"]


def test_a_failed_data_rename_restores_the_old_sidecar(tmp_path, monkeypatch):
    victim = tmp_path / "run.csv"
    write_experiment(_rec(0, rig="old"), victim)
    before = _snapshot(tmp_path)
    real = os.replace
    calls = []

    def second_rename_fails(src, dst):
        calls.append(dst)
        if len(calls) == 2:
            raise OSError(28, "No space left on device")
        return real(src, dst)

    monkeypatch.setattr(atomic_module.os, "replace", second_rename_fails)
    with pytest.raises(OSError, match="No space left"):
        write_experiment(_rec(1, rig="new"), victim)
    monkeypatch.undo()
    assert _snapshot(tmp_path) == before  # both files as they were, no temporary, no backup
    assert read_experiment(victim).metadata["rig"] == "old"


@pytest.mark.parametrize("suffix", ["csv", "parquet"])
def test_interrupted_write_leaves_nothing_behind(tmp_path, monkeypatch, suffix):
    """Ctrl-C (or the CLI's SIGTERM exception) after the data temporary is written."""
    from relaytune.io import files

    target = tmp_path / f"run.{suffix}"
    write_experiment(_rec(0), target)
    before = _snapshot(tmp_path)

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(files, "fingerprint", interrupted)
    with pytest.raises(KeyboardInterrupt):
        write_experiment(_rec(1), target)
    assert _snapshot(tmp_path) == before


def test_parquet_writer_interrupted_midway_leaves_nothing_behind(tmp_path, monkeypatch):
    import pandas as pd

    def half(self, path, *args, **kwargs):
        with open(path, "wb") as fh:
            fh.write(b"PAR1 half a file")
        raise KeyboardInterrupt

    monkeypatch.setattr(pd.DataFrame, "to_parquet", half)
    with pytest.raises(KeyboardInterrupt):
        write_experiment(_rec(1), tmp_path / "run.parquet")
    assert list(tmp_path.iterdir()) == []


def test_signal_during_the_renames_is_delivered_after_them(tmp_path, monkeypatch):
    """SIGINT arriving between the two renames is held back: the set is complete, then it acts."""
    real = os.replace

    def rename_then_signal(src, dst):
        real(src, dst)
        if str(dst).endswith(".json"):
            os.kill(os.getpid(), signal.SIGINT)

    monkeypatch.setattr(atomic_module.os, "replace", rename_then_signal)
    target = tmp_path / "run.csv"
    with pytest.raises(KeyboardInterrupt):
        write_experiment(_rec(2, rig="new"), target)
    monkeypatch.undo()
    assert read_experiment(target).metadata["rig"] == "new"  # data and sidecar both written
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.csv", "run.csv.json"]


def test_atomic_paths_renames_nothing_when_the_block_fails(tmp_path):
    a, b = tmp_path / "a.txt", tmp_path / "b.txt"
    a.write_text("old a")

    def fails():
        with atomic_paths(a, b) as (ta, tb):
            ta.write_text("new a")
            tb.write_text("new b")
            raise RuntimeError("disk full")

    with pytest.raises(RuntimeError):
        fails()
    assert _snapshot(tmp_path) == {"a.txt": b"old a"}


def test_atomic_directory_swaps_whole_or_keeps_the_old(tmp_path):
    d = tmp_path / "model"
    d.mkdir()
    (d / "manifest.json").write_text("old")

    def interrupted():
        with atomic_directory(d) as new:
            (new / "manifest.json").write_text("half")
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        interrupted()
    assert [p.name for p in tmp_path.iterdir()] == ["model"]
    assert (d / "manifest.json").read_text() == "old"
    with atomic_directory(d) as new:
        (new / "manifest.json").write_text("new")
    assert [p.name for p in tmp_path.iterdir()] == ["model"]
    assert _snapshot(d) == {"manifest.json": b"new"}


@pytest.mark.parametrize(("out", "match"), [
    ("a\x00b.csv", r"`out` must be a file path without NUL bytes; got 'a\\x00b.csv'\."),
    ("", r"`out` must be a file name; got ''\."),
    (b"run.csv", r"`out` must be a file path \(str or pathlib.Path\); got b'run.csv' \(bytes\)\."),
    (3, r"`out` must be a file path .*got 3 \(int\)\."),
    ("x" * 300 + ".csv", r"is longer than 255 bytes"),
])
def test_invalid_output_paths_are_parameter_errors(tmp_path, out, match):
    with pytest.raises(InvalidParameterError, match=match):
        write_experiment(_rec(), out)


def test_output_below_a_file_or_onto_a_directory_is_refused(tmp_path):
    (tmp_path / "f").write_text("x")
    with pytest.raises(InvalidParameterError, match=r"lies below '.*f', which is a file, not a folder"):
        write_experiment(_rec(), tmp_path / "f" / "run.csv")
    with pytest.raises(InvalidParameterError, match=r"is a directory; give a file name inside it"):
        check_output(tmp_path)
    assert _snapshot(tmp_path) == {"f": b"x"}


def test_an_input_file_is_never_an_output(tmp_path):
    src = tmp_path / "x.csv"
    src.write_text("raw export")
    with pytest.raises(InvalidParameterError, match=r"`--out` '.*x.csv' is the input file '.*x.csv'; "
                       r"writing it would destroy the data it is made from: give `--out` another"):
        check_output(str(tmp_path / "." / "x.csv"), name="--out", inputs=[src])
    link = tmp_path / "link.csv"
    link.symlink_to(src)
    with pytest.raises(InvalidParameterError, match="is the input file"):
        check_output(link, name="--out", inputs=[src])
    with pytest.raises(InvalidParameterError, match=r"its companion file '.*x.csv'"):
        check_output(tmp_path / "y", name="--out", inputs=[src], companions=[src])
    assert src.read_text() == "raw export"


def test_edited_data_makes_the_sidecar_ignored_with_a_warning(tmp_path):
    data, _ = write_experiment(_rec(0, relay={"hysteresis": 0.15}), tmp_path / "run.csv")
    lines = data.read_text().splitlines()
    data.write_text("\n".join(lines[:-5]) + "\n")  # trimmed by hand
    with pytest.warns(DataWarning, match=r"run.csv: the sidecar 'run.csv.json' was written for other data"):
        rec = read_experiment(data)
    assert "relay" not in rec.metadata
    assert rec.metadata["read"]["sidecar_ignored"] == "run.csv.json"


def _legacy(tmp_path, name="run.csv", **meta):
    data, side = write_experiment(_rec(0), tmp_path / name)
    stored = json.loads(side.read_text())
    stored.pop("data_file")
    stored.update(meta)
    side.unlink()
    old = data.with_suffix(".json")
    old.write_text(json.dumps(stored))
    return data, old


def test_old_sidecar_name_is_read_with_a_rename_hint(tmp_path):
    data, _ = _legacy(tmp_path, rig="B")
    with pytest.warns(DataWarning, match=r"read the sidecar under its old name 'run.json'; rename it "
                      r"'run.csv.json'"):
        rec = read_experiment(data)
    assert rec.metadata["rig"] == "B"
    assert rec.metadata["read"]["sidecar"] == "run.json"


def test_old_sidecar_of_another_file_is_ignored(tmp_path):
    data, _ = _legacy(tmp_path, rig="B", columns=["t", "u", "y", "y_true"])
    with pytest.warns(DataWarning, match=r"lists the columns \['t', 'u', 'y', 'y_true'\] but the file "
                      r"has \['t', 'u', 'y'\]: it belongs to another file and is ignored"):
        rec = read_experiment(data)
    assert "rig" not in rec.metadata


@pytest.mark.parametrize("text", ['{"schema_version": 2, "kp": 1.5, "relay_zn": null}', "not json {"])
def test_a_json_beside_the_data_that_is_no_sidecar_is_ignored(tmp_path, text):
    # `relaytune tune run.csv --json > run.json` writes where the old sidecar name was
    data, _ = write_experiment(_rec(0), tmp_path / "run.csv")
    (tmp_path / "run.csv.json").unlink()
    (tmp_path / "run.json").write_text(text)
    with pytest.warns(DataWarning, match=r"'run.json' beside it is not its sidecar"):
        rec = read_experiment(data)
    assert rec.metadata["read"]["sidecar"] is None
    assert "kp" not in rec.metadata


def test_old_sidecar_shared_by_two_data_files_is_ambiguous(tmp_path):
    data, _ = _legacy(tmp_path, rig="B")
    write_experiment(_rec(3), tmp_path / "run.parquet")
    with pytest.warns(DataWarning, match=r"'run.json' \(the old naming\) is ignored because 'run.parquet' "
                      r"shares its name"):
        rec = read_experiment(data)
    assert "rig" not in rec.metadata


def test_sidecar_nested_too_deeply_is_a_data_error(tmp_path):
    from relaytune.exceptions import InvalidDataError

    data, side = write_experiment(_rec(0), tmp_path / "run.csv")
    side.write_text("[" * 100000 + "]" * 100000)
    with pytest.raises(InvalidDataError, match="nested too deeply"):
        read_experiment(data)


@pytest.mark.parametrize("value", [9999.0, -273.0])
def test_a_one_sample_spike_in_y_is_refused_naming_its_row(tmp_path, value):
    from relaytune.exceptions import InvalidDataError

    data, _ = write_experiment(_rec(0), tmp_path / "run.csv")
    lines = data.read_text().splitlines()
    cells = lines[101].split(",")
    cells[2] = repr(value)  # y of data row 101 (line 102)
    lines[101] = ",".join(cells)
    data.write_text("\n".join(lines) + "\n")
    (tmp_path / "run.csv.json").unlink()
    with pytest.raises(InvalidDataError, match=rf"1 isolated spike \(row 101 \(line 102\): {value:g}\)"):
        read_experiment(data)
    # the record is read as it is when asked
    assert read_experiment(data, check_clipping=False).y[100] == value


def test_whole_milliseconds_read_as_seconds_are_pointed_out(tmp_path):
    # an Arduino log of millis() every 20 ms for 100 s, with a bare 't' header: read as seconds
    # (over a day), with a hint
    p = tmp_path / "log.csv"
    k = np.arange(5000)
    p.write_text("t,u,y\n" + "\n".join(f"{20 * i},{1 if (i // 25) % 2 else -1},{np.sin(i / 8):.6f}"
                                        for i in k) + "\n")
    with pytest.warns(DataWarning, match=r"whole numbers 20 apart, read as seconds.*--time-unit ms"):
        rec = read_experiment(p)
    assert rec.dt == pytest.approx(20.0)
    with warnings.catch_warnings():
        warnings.simplefilter("error", DataWarning)
        assert read_experiment(p, time_unit="ms").dt == pytest.approx(0.02)
