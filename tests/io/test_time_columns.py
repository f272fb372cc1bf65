"""The time column: units from the header or the caller, date-times, and CLI-worded errors."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

from relaytune.cli.main import main
from relaytune.exceptions import DataWarning, InvalidDataError
from relaytune.io import read_experiment
from relaytune.plants import FOPDT
from relaytune.relay import Relay, simulate_relay_experiment

N = 60
T = np.arange(N) * 0.05  # seconds
Y = np.sin(2 * np.pi * T / 0.8)


def _csv(tmp_path, header, times, name="log.csv"):
    p = tmp_path / name
    rows = "".join(f"{float(a)!r},{float(b)!r}\n" for a, b in zip(times, Y, strict=True))
    p.write_text(f"{header},y\n{rows}")
    return p


@pytest.mark.parametrize(("header", "scale", "unit"), [
    ("t (ms)", 1e3, "ms"), ("time[s]", 1.0, "s"), ("Time/us", 1e6, "us"), ("t_ms", 1e3, "ms"),
    ("millis", 1e3, "ms"), ("micros", 1e6, "us"), ("Time (min)", 1 / 60, "min"),
    ("time_h", 1 / 3600, "h"), ("Zeit [sec]", 1.0, "s"),
])
def test_header_units_are_converted(tmp_path, header, scale, unit):
    p = _csv(tmp_path, header, T * scale)
    mapping = {"t": header} if header.startswith("Zeit") else None
    rec = read_experiment(p, columns=mapping, check_clipping=False)
    np.testing.assert_allclose(rec.t, T, rtol=1e-12, atol=1e-15)
    assert rec.metadata["read"]["time_unit"] == unit
    assert rec.metadata["read"]["time_unit_from"] == "header"


def test_mapped_millis_column_is_milliseconds(tmp_path):
    p = tmp_path / "arduino.csv"
    p.write_text("millis,Input,Output\n" + "".join(f"{round(1000 * a)},{float(b)!r},{50 + 50 * np.sign(b)}\n"
                                                  for a, b in zip(T, Y, strict=True)))
    rec = read_experiment(p, columns={"t": "millis", "y": "Input", "u": "Output"}, check_clipping=False)
    np.testing.assert_allclose(rec.t, T, atol=1e-12)


def test_explicit_unit_applies_to_a_bare_header_and_agrees_with_a_stated_one(tmp_path):
    rec = read_experiment(_csv(tmp_path, "t", T * 1e3), time_unit="ms", check_clipping=False)
    np.testing.assert_allclose(rec.t, T, atol=1e-12)
    assert rec.metadata["read"]["time_unit_from"] == "option"
    rec = read_experiment(_csv(tmp_path, "t (msec)", T * 1e3, name="b.csv"), time_unit="ms",
                          check_clipping=False)
    np.testing.assert_allclose(rec.t, T, atol=1e-12)


def test_contradicting_unit_names_the_cli_option(tmp_path):
    p = _csv(tmp_path, "Time/us", T * 1e6)
    with pytest.raises(InvalidDataError, match=r"`path` 'log.csv': the time column 'Time/us' is in 'us' but "
                       r"--time-unit ms \(time_unit='ms'\) was given; leave the option out to use the "
                       r"header's unit, or pass --time-unit us\."):
        read_experiment(p, time_unit="ms")


def test_unknown_header_unit_is_read_as_seconds_with_a_warning(tmp_path):
    p = _csv(tmp_path, "time (ticks)", T)
    with pytest.warns(DataWarning, match=r"states the unit 'ticks', which is not a time unit; the times "
                      r"are read as seconds \(pass --time-unit"):
        rec = read_experiment(p, check_clipping=False)
    np.testing.assert_array_equal(rec.t, T)


@pytest.mark.parametrize("sep", ["T", " "])
def test_iso_date_times_in_csv_become_seconds_since_the_first_sample(tmp_path, sep):
    start = pd.Timestamp("2024-05-01 23:59:58.5")
    stamps = [(start + pd.Timedelta(seconds=float(s))).strftime(f"%Y-%m-%d{sep}%H:%M:%S.%f")
              for s in T]
    p = tmp_path / "logger.csv"
    p.write_text("time;y\n" + "".join(f"{s};{float(b)!r}\n" for s, b in zip(stamps, Y, strict=True)))
    rec = read_experiment(p, check_clipping=False)
    np.testing.assert_allclose(rec.t, T, atol=1e-9)  # across midnight and a date change
    assert rec.metadata["read"]["time_unit"] == "datetime"
    assert rec.metadata["read"]["t0"] == "2024-05-01T23:59:58.500000"
    with pytest.raises(InvalidDataError, match=r"holds date-times, which carry their own unit; leave "
                       r"out --time-unit \(time_unit='s'\)"):
        read_experiment(p, time_unit="s", check_clipping=False)


def test_iso_date_times_with_zones_are_compared_in_utc(tmp_path):
    base = pd.Timestamp("2024-03-10T01:59:59Z")
    stamps = [(base + pd.Timedelta(seconds=float(s))).tz_convert("-05:00").isoformat() for s in T]
    p = tmp_path / "tz.csv"
    p.write_text("time,y\n" + "".join(f"{s},{float(b)!r}\n" for s, b in zip(stamps, Y, strict=True)))
    np.testing.assert_allclose(read_experiment(p, check_clipping=False).t, T, atol=1e-9)


def test_a_row_that_is_not_a_date_time_is_named(tmp_path):
    stamps = [f"2024-01-01T00:00:{s:06.3f}" for s in T]
    stamps[17] = "soon"
    p = tmp_path / "bad.csv"
    p.write_text("time,y\n" + "".join(f"{s},{float(b)!r}\n" for s, b in zip(stamps, Y, strict=True)))
    with pytest.raises(InvalidDataError, match=r"the time column 'time' holds date-times, but row 18 "
                       r"\(line 19\) has 'soon', which is not one \(1 such rows\)"):
        read_experiment(p)


@pytest.mark.parametrize("tz", [None, "Europe/Berlin"])
def test_parquet_timestamps_become_seconds_not_nanoseconds(tmp_path, tz):
    stamps = pd.Timestamp("2024-05-01T12:00:00", tz=tz) + pd.to_timedelta(T, unit="s")
    p = tmp_path / "ts.parquet"
    pd.DataFrame({"time": stamps, "y": Y}).to_parquet(p)
    rec = read_experiment(p, check_clipping=False)
    np.testing.assert_allclose(rec.t, T, atol=1e-9)
    assert rec.metadata["read"]["time_unit"] == "datetime"


def test_parquet_durations_and_string_date_times(tmp_path):
    p = tmp_path / "td.parquet"
    pd.DataFrame({"t": pd.to_timedelta(T + 5.0, unit="s"), "y": Y}).to_parquet(p)
    np.testing.assert_allclose(read_experiment(p, check_clipping=False).t, T + 5.0, atol=1e-9)
    q = tmp_path / "str.parquet"
    text = [f"2024-01-01T00:00:{s:06.3f}" for s in T]
    pd.DataFrame({"t": text, "y": Y}).to_parquet(q)
    np.testing.assert_allclose(read_experiment(q, check_clipping=False).t, T, atol=1e-9)


def test_parquet_with_a_missing_time_stamp_names_the_row(tmp_path):
    stamps = pd.Series(pd.Timestamp("2024-05-01") + pd.to_timedelta(T, unit="s"))
    stamps.iloc[7] = pd.NaT
    p = tmp_path / "nat.parquet"
    pd.DataFrame({"t": stamps, "y": Y}).to_parquet(p)
    with pytest.raises(InvalidDataError, match=r"column `t` holds 1 NaN or infinite value\(s\), at row 7"):
        read_experiment(p)


@pytest.fixture(scope="module")
def heater(tmp_path_factory):
    exp = simulate_relay_experiment(FOPDT(2.0, 4.0, 1.0), Relay(amplitude=1.5), dt=0.01, duration=80.0)
    d = tmp_path_factory.mktemp("units")
    rec = exp.to_recording()
    # a firmware log: no sidecar, time in ms (integers, as millis() gives them)
    frame = pd.DataFrame({"millis": np.round(rec.t * 1e3).astype(int), "relay": rec.u, "temp": rec.y})
    ms = d / "ms.csv"
    frame.to_csv(ms, index=False, float_format="%.17g")
    seconds = d / "s.csv"
    frame.assign(t=frame.millis / 1e3).drop(columns="millis")[["t", "relay", "temp"]].to_csv(
        seconds, index=False, float_format="%.17g")
    return seconds, ms


def test_cli_identifies_a_millis_log_like_the_seconds_file(heater, capsys):
    seconds, ms = heater
    assert main(["identify", str(seconds), "--gain", "2", "--columns", "y=temp", "--json"]) == 0
    ref = json.loads(capsys.readouterr().out)
    assert main(["identify", str(ms), "--gain", "2", "--columns", "t=millis,y=temp", "--json"]) == 0
    got = json.loads(capsys.readouterr().out)
    assert got["T1"] == pytest.approx(ref["T1"], rel=1e-6)
    assert got["D"] == pytest.approx(ref["D"], rel=1e-6)
    assert got["T1"] == pytest.approx(4.0, rel=1e-2)


def test_cli_unit_clash_and_missing_column_are_one_line_in_cli_terms(heater, capsys):
    _, ms = heater
    assert main(["identify", str(ms), "--gain", "2", "--columns", "t=millis,y=temp",
                 "--time-unit", "s"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [("relaytune identify: error: `path` 'ms.csv': the time column 'millis' is in 'ms' but "
                   "--time-unit s (time_unit='s') was given; leave the option out to use the header's "
                   "unit, or pass --time-unit ms.")]
    assert main(["identify", str(ms), "--gain", "2"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [("relaytune identify: error: `path` 'ms.csv': no column for `y` (the process output); "
                   "the file has the columns 'millis', 'relay', 'temp'. Pass --columns y=NAME "
                   "(columns={'y': NAME}) or name it 'y' in the header.")]
