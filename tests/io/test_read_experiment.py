"""read_experiment: round trips with write_experiment and a clear error for every bad input."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

from relaytune.exceptions import DataWarning, InvalidDataError, InvalidParameterError
from relaytune.io import read_experiment, write_experiment
from relaytune.plants import FOPDT
from relaytune.relay import Relay, simulate_relay_experiment
from relaytune.signals import Recording


@pytest.fixture(scope="module")
def experiment():
    exp = simulate_relay_experiment(FOPDT(2.0, 3.0, 1.0), Relay(amplitude=1.5, hysteresis=0.05),
                                    dt=0.01, duration=40.0, noise_std=0.01, rng=7)
    return exp.to_recording()


def _lines(n=40, dt=0.1):
    t = np.arange(n) * dt
    return t, np.sin(2 * t), np.sign(np.cos(2 * t) + 1e-9)


def _write(tmp_path, text, name="run.csv", encoding="utf-8"):
    p = tmp_path / name
    p.write_bytes(text.encode(encoding) if isinstance(text, str) else text)
    return p


def _csv(t, y, u=None, header="t,u,y"):
    rows = [f"{float(a)!r},{float(c)!r},{float(b)!r}" for a, b, c in zip(t, y, u, strict=True)]
    return header + "\n" + "\n".join(rows) + "\n"


@pytest.mark.parametrize("suffix", ["csv", "parquet"])
def test_round_trip_bit_for_bit(tmp_path, experiment, suffix):
    data, side = write_experiment(experiment, tmp_path / f"run.{suffix}")
    back = read_experiment(data)
    for name in ("t", "u", "y", "y_true", "r"):
        a, b = getattr(experiment, name), getattr(back, name)
        assert (a is None) == (b is None)
        if a is not None:
            assert a.dtype == b.dtype
            assert np.array_equal(a.view(np.uint64), b.view(np.uint64)), name  # same bits
    for key, value in json.loads(side.read_text()).items():
        assert back.metadata[key] == value
    assert back.metadata["read"]["format"] == suffix
    assert back.metadata["read"]["resampled"] is False


def test_column_mapping_and_aliases(tmp_path):
    t, y, u = _lines()
    p = _write(tmp_path, _csv(t, y, u, header="Time (s),Relay,PV"))
    rec = read_experiment(p)  # found by name: time / relay / pv
    assert np.array_equal(rec.t, t)
    assert np.array_equal(rec.y, y)
    assert np.array_equal(rec.u, u)
    with pytest.raises(InvalidDataError, match=r"square wave.*channels of u and y are not swapped"):
        read_experiment(p, columns={"y": "Relay", "u": "PV"})
    rec2 = read_experiment(p, columns={"y": "Relay", "u": "PV"}, check_clipping=False)
    assert np.array_equal(rec2.y, u)
    assert rec2.metadata["read"]["columns"] == {"t": "Time (s)", "y": "Relay", "u": "PV"}


def test_time_unit_conversion_and_header_check(tmp_path):
    t, y, u = _lines()
    p = _write(tmp_path, _csv(t * 1000, y, u, header="t [ms],u,y"))
    rec = read_experiment(p, time_unit="ms")
    np.testing.assert_allclose(rec.t, t, rtol=1e-15, atol=1e-18)
    with pytest.raises(InvalidDataError, match=r"time column 't \[ms\]' is in 'ms' but `time_unit` is 's'"):
        read_experiment(p)
    with pytest.raises(InvalidParameterError, match="`time_unit` must be one of"):
        read_experiment(p, time_unit="fortnights")


def test_semicolon_comments_and_utf16(tmp_path):
    t, y, u = _lines()
    body = "# exported by the bench logger\n# rig A\n" + _csv(t, y, u).replace(",", ";")
    assert np.array_equal(read_experiment(_write(tmp_path, body)).y, y)
    p16 = _write(tmp_path, _csv(t, y, u), name="w.csv", encoding="utf-16")
    assert np.array_equal(read_experiment(p16).u, u)


def test_decimal_comma_with_semicolons(tmp_path):
    t, y, u = _lines()
    text = "t;u;y\n" + "".join(f"{a:.2f};{c:.1f};{b:.6f}\n".replace(".", ",")
                               for a, b, c in zip(t, y, u, strict=True))
    rec = read_experiment(_write(tmp_path, text))
    np.testing.assert_allclose(rec.t, t, atol=1e-12)
    np.testing.assert_allclose(rec.y, np.round(y, 6), atol=1e-12)


def test_irregular_sampling_is_resampled_with_warning(tmp_path):
    t = np.cumsum(np.r_[0.0, np.tile([0.09, 0.11], 30)])
    y = 0.5 * t - 2.0  # linear: exact under linear interpolation
    u = np.ones_like(t)
    p = _write(tmp_path, _csv(t, y, u))
    with pytest.warns(DataWarning, match="resampled 61 irregular samples"):
        rec = read_experiment(p)
    np.testing.assert_allclose(np.diff(rec.t), 0.1, rtol=1e-9)
    np.testing.assert_allclose(rec.y, 0.5 * rec.t - 2.0, atol=1e-12)
    assert rec.metadata["read"]["resampled"] is True
    with pytest.raises(InvalidDataError, match=r"sampling is irregular.*resample=True"):
        read_experiment(p, resample=False)


def test_missing_file_and_directory(tmp_path):
    with pytest.raises(InvalidParameterError, match="does not exist"):
        read_experiment(tmp_path / "nope.csv")
    with pytest.raises(InvalidParameterError, match="not a regular file"):
        read_experiment(tmp_path)


@pytest.mark.parametrize(("text", "match"), [
    ("", r"is empty \(0 bytes\)"),
    ("\n  \n", r"is empty"),
    ("# only a comment\n", r"no header row"),
    ("t,u,y\n", r"no data rows"),
    ("0.0,1.0,2.0\n0.1,1.0,2.0\n", r"line 1 is numbers, not a header"),
    ("t,u,t\n0,1,2\n", r"repeats the column 't'"),
    ("time,relay\n0,1\n", r"no column for `y`.*columns 'time', 'relay'.*columns=\{'y'"),
    ("t,u,y\n" + "".join(f"{i / 10},1,{i}\n" for i in range(30)) + "3.0,1,abc\n",
     r"column `y` has the non-numeric cell 'abc' at row 31 \(line 32\)"),
    ("t,u,y\n" + "".join(f"{i / 10},1,{i}\n" for i in range(30)) + "3.0,,5\n",
     r"column `u` has an empty cell at row 31 \(line 32\)"),
    ("t,u,y\n" + "".join(f"{i / 10},1,{i}\n" for i in range(30)) + "3.0,1,2,7\n",
     r"row 31 \(line 32\) has 4 fields but the header has 3"),
    ("t,u,y\n" + "".join(f"{i / 10},1,{'nan' if i in (3, 9) else i}\n" for i in range(30)),
     r"column `y` holds 2 NaN or infinite value\(s\), at row 4 \(line 5\), row 10 \(line 11\)"),
    ("t,u,y\n" + "".join(f"{i / 10},{'inf' if i == 5 else 1},{i}\n" for i in range(30)),
     r"column `u` holds 1 NaN or infinite value\(s\), at row 6 \(line 7\)"),
    ("t,u,y\n" + "".join(f"{(i if i != 12 else 5) / 10},1,{i}\n" for i in range(30)),
     r"`t` is not sorted: it decreases at row 13 \(line 14\)"),
    ("t,u,y\n" + "".join(f"{min(i, 20) / 10},1,{i}\n" for i in range(30)),
     r"duplicated time stamps: row 21 \(line 22\) and row 22 \(line 23\)"),
    ("t,u,y\n" + "".join(f"{i / 10},1,{i}\n" for i in range(10)),
     r"`t` has 10 samples; at least 20"),
    ("t,u,y\n" + "".join(f"{i / 10 + (50 if i > 25 else 0)},1,{i % 7}\n" for i in range(40)),
     r"gap of 50.1 s .* between row 26 \(line 27\) and row 27 \(line 28\)"),
])
def test_bad_csv_input(tmp_path, text, match):
    with pytest.raises(InvalidDataError, match=match):
        read_experiment(_write(tmp_path, text))


def test_binary_garbage_and_wrong_encoding(tmp_path, rng):
    garbage = rng.integers(0, 256, 2000, dtype=np.uint8).tobytes()
    with pytest.raises(InvalidDataError, match=r"binary|not valid utf-8"):
        read_experiment(_write(tmp_path, garbage))
    with pytest.raises(InvalidDataError, match=r"binary \(NUL bytes\)"):
        read_experiment(_write(tmp_path, b"t,u,y\n\x00\x00\x01\xff\xfe\x00" * 20))
    with pytest.raises(InvalidDataError, match=r"control character 0x01 on line 2"):
        read_experiment(_write(tmp_path, b"t,u,y\n0,\x01,1\n"))
    t, y, u = _lines()
    latin = _csv(t, y, u, header="t,u,Temperatur (\u00b0C)")
    p = _write(tmp_path, latin, encoding="cp1252")
    with pytest.raises(InvalidDataError, match=r"not valid utf-8 text: byte 0xb0 .*line 1.*encoding='cp1252'"):
        read_experiment(p)
    rec = read_experiment(p, encoding="cp1252", columns={"y": "Temperatur (\u00b0C)"})
    assert np.array_equal(rec.y, y)


def test_clipped_output_is_refused_with_advice(tmp_path, experiment):
    y = np.clip(experiment.y, -10, 0.6 * experiment.y.max())
    clipped = Recording(t=experiment.t, y=y, u=experiment.u)
    data, _ = write_experiment(clipped, tmp_path / "clip.csv")
    with pytest.raises(InvalidDataError, match=r"`y` is clipped: .*on the top.*Reduce the relay height"):
        read_experiment(data)
    assert read_experiment(data, check_clipping=False).y.max() == y.max()


def test_mild_clipping_warns(tmp_path):
    t = np.arange(4000) * 0.005
    y = np.clip(np.sin(2 * np.pi * t), -2, 0.995)
    data, _ = write_experiment(Recording(t=t, y=y, u=np.sign(np.sin(2 * np.pi * t))),
                               tmp_path / "mild.csv")
    with pytest.warns(DataWarning, match="mildly clipped"):
        rec = read_experiment(data)
    assert rec.metadata["read"]["clipping"]["severity"] == "mild"


def test_bad_sidecar(tmp_path, experiment):
    data, side = write_experiment(experiment, tmp_path / "run.csv")
    side.write_text("{not json", encoding="utf-8")
    with pytest.raises(InvalidDataError, match=r"sidecar 'run.json' is not valid JSON .*line 1"):
        read_experiment(data)
    side.write_text("[1, 2]", encoding="utf-8")
    with pytest.raises(InvalidDataError, match="must hold a JSON object"):
        read_experiment(data)


def test_bad_parquet(tmp_path, experiment):
    p = _write(tmp_path, b"PAR1" + b"\x00garbage" * 10, name="bad.parquet")
    with pytest.raises(InvalidDataError, match="not a readable Parquet file"):
        read_experiment(p)
    frame = pd.DataFrame({"t": np.arange(30) * 0.1, "y": ["1.0"] * 29 + ["oops"]})
    frame.to_parquet(tmp_path / "s.parquet")
    with pytest.raises(InvalidDataError, match=r"non-numeric value 'oops' at row 29"):
        read_experiment(tmp_path / "s.parquet")


def test_bad_columns_option(tmp_path):
    t, y, u = _lines()
    p = _write(tmp_path, _csv(t, y, u))
    with pytest.raises(InvalidParameterError, match="`columns` key 'z' is not a signal"):
        read_experiment(p, columns={"z": "y"})
    with pytest.raises(InvalidDataError, match=r"names the column 'CH9'.*'t', 'u', 'y'"):
        read_experiment(p, columns={"y": "CH9"})
    with pytest.raises(InvalidParameterError, match="more than one signal to the column 'u'"):
        read_experiment(p, columns={"y": "u", "u": "u"})


def test_scope_export_read_as_experiment_points_to_read_scope():
    from pathlib import Path

    rigol = Path(__file__).resolve().parents[2] / "examples" / "scope" / "rigol_ds1054z.csv"
    with pytest.raises(InvalidDataError, match=r"no column for `t`"):
        read_experiment(rigol)
    with pytest.raises(InvalidDataError, match=r"'Sequence' at row 1 \(line 2\).*read_scope"):
        read_experiment(rigol, columns={"t": "X", "y": "CH2"})
