"""Oscilloscope exports: each vendor layout parsed to the right values and time base."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from relaytune.exceptions import DataWarning, InvalidDataError, InvalidParameterError
from relaytune.io import detect_scope_style, read_scope

DATA = Path(__file__).resolve().parents[2] / "examples" / "scope"
SAMPLES = {
    "rigol": [DATA / "rigol_ds1054z.csv"],
    "tektronix-mdo": [DATA / "tektronix_mdo3024.csv"],
    "tektronix-tbs": [DATA / "tektronix_tbs1052b_ch1.csv", DATA / "tektronix_tbs1052b_ch2.csv"],
    "keysight": [DATA / "keysight_dsox1204g.csv"],
    "generic": [DATA / "generic_daq.csv"],
}
# The headers of the sample files state 2500 samples at 4 ms, the first at -5 s (generic: 0 s);
# the first rows print u = -6 V and y = 78.125 mV (Rigol and generic with fewer digits).
N, DT = 2500, 4e-3


@pytest.fixture(scope="module")
def recordings():
    return {k: read_scope(v if len(v) > 1 else v[0]) for k, v in SAMPLES.items()}


@pytest.mark.parametrize(("key", "style"), [
    ("rigol", "rigol"), ("tektronix-mdo", "tektronix"), ("tektronix-tbs", "tektronix"),
    ("keysight", "keysight"), ("generic", "generic"),
])
def test_style_detected(key, style, recordings):
    assert detect_scope_style(SAMPLES[key][0]) == style
    assert recordings[key].metadata["scope_style"] == style


@pytest.mark.parametrize("key", list(SAMPLES))
def test_time_base(key, recordings):
    rec = recordings[key]
    t0 = 0.0 if key == "generic" else -5.0
    assert rec.n == N
    assert rec.t[0] == t0
    # uniform to float rounding: the printed (rounded) times were replaced by their grid
    np.testing.assert_allclose(np.diff(rec.t), DT, rtol=1e-9 if key != "generic" else 1e-6)
    assert rec.t[-1] == pytest.approx(t0 + (N - 1) * DT, abs=1e-12)
    assert rec.metadata["units"]["t"] == "s"


@pytest.mark.parametrize("key", list(SAMPLES))
def test_first_row_values(key, recordings):
    rec = recordings[key]
    assert rec.u[0] == -6.0
    expected_y0 = 0.0781 if key in ("rigol", "generic") else 0.078125  # as printed
    assert rec.y[0] == expected_y0


def test_rigol_time_is_start_plus_index_times_increment(recordings):
    rec = recordings["rigol"]
    # header: Start -5.000000e+00, Increment 4.000000e-03
    np.testing.assert_array_equal(rec.t, -5.0 + np.arange(N) * 4e-3)
    assert rec.metadata["preamble"] == {"Start": "-5.000000e+00", "Increment": "4.000000e-03"}


def test_all_layouts_give_the_same_waveform(recordings):
    # one acquisition written five ways: equal up to the digits each vendor prints
    ref = recordings["tektronix-mdo"]
    # half a unit of the last printed digit: Rigol 3 significant digits (values up to 6 V),
    # generic 4 decimals, Keysight 5 significant digits, Tektronix the full ADC value
    atol = {"rigol": 5.001e-3, "generic": 5.001e-5, "keysight": 5.001e-5}
    for key, rec in recordings.items():
        np.testing.assert_allclose(rec.y, ref.y, rtol=0, atol=atol.get(key, 1e-12))
        np.testing.assert_allclose(rec.u, ref.u, rtol=0, atol=atol.get(key, 1e-12))
        np.testing.assert_allclose(rec.t - rec.t[0], ref.t - ref.t[0], atol=1e-12)


def test_relay_channel_is_a_square_wave(recordings):
    u = recordings["keysight"].u
    # 2 V/div on 256 codes: the relay levels +-6 V, within one code (62.5 mV)
    assert np.all(np.abs(np.abs(u) - 6.0) <= 0.0625)
    assert np.count_nonzero(np.diff(np.sign(u))) >= 15  # about 9 periods on screen


def test_metadata_of_tektronix(recordings):
    meta = recordings["tektronix-mdo"].metadata
    assert meta["preamble"]["Model"] == "MDO3024"
    assert meta["sample_interval"] == DT
    assert meta["units"] == {"t": "s", "u": "V", "y": "V"}
    assert "stated sample interval" in meta["time_base"]
    tbs = recordings["tektronix-tbs"].metadata
    assert tbs["preamble"]["Source"] == "CH1"
    assert tbs["preamble"]["Source (tektronix_tbs1052b_ch2.csv)"] == "CH2"


def test_channel_mapping_and_scale():
    rec = read_scope(SAMPLES["keysight"][0], channels={"u": "2", "y": "chan1"},
                     scale={"u": 10.0}, check_clipping=False)
    ref = read_scope(SAMPLES["keysight"][0])
    np.testing.assert_array_equal(rec.u, 10.0 * ref.y)
    np.testing.assert_array_equal(rec.y, ref.u)
    only_y = read_scope(SAMPLES["rigol"][0], channels={"y": "CH2"})
    assert only_y.u is None


def test_keysight_leading_empty_rows_dropped(tmp_path):
    text = SAMPLES["keysight"][0].read_text().splitlines()
    text[2] = text[2].split(",")[0] + ",,"
    text[3] = text[3].split(",")[0] + ",,"
    p = tmp_path / "ks.csv"
    p.write_text("\n".join(text) + "\n")
    with pytest.warns(DataWarning, match="dropped 2 row"):
        rec = read_scope(p)
    assert rec.n == N - 2
    assert rec.t[0] == pytest.approx(-5.0 + 2 * DT)


def test_generic_with_units_row_and_semicolons(tmp_path):
    t = np.arange(50) * 1e-3
    rows = "".join(f"{a * 1e3:.1f};{np.sin(300 * a):.5f};{np.sign(np.cos(300 * a)):.1f}\n"
                   for a in t)
    p = tmp_path / "g.csv"
    p.write_text("Logger,XYZ\nTime;CH2;CH1\nms;V;V\n" + rows)
    rec = read_scope(p)
    np.testing.assert_allclose(rec.t, t, atol=1e-12)
    np.testing.assert_allclose(rec.y, np.round(np.sin(300 * t), 5), atol=1e-12)
    assert rec.metadata["preamble"] == {"Logger": "XYZ"}


@pytest.mark.parametrize(("kwargs", "err", "match"), [
    ({"style": "lecroy"}, InvalidParameterError, "`style` must be one of"),
    ({"style": "rigol"}, InvalidDataError, "does not look like a rigol export.*keysight"),
    ({"channels": {"u": "CH1", "y": "CH4"}}, InvalidDataError,
     r"asks for 'CH4'.*its channels are CH1, CH2"),
    ({"channels": {"u": "CH1", "y": "1"}}, InvalidParameterError, "same channel"),
    ({"channels": {"u": "CH1"}}, InvalidParameterError, "must name the channel of `y`"),
    ({"channels": {"x": "CH1", "y": "CH2"}}, InvalidParameterError, "keys must be 'u' and 'y'"),
    ({"scale": {"y": 0}}, InvalidParameterError, r"`scale\['y'\]` must be non-zero"),
    ({"scale": {"y": "ten"}}, InvalidParameterError, r"`scale\['y'\]` must be a real number"),
])
def test_bad_options(kwargs, err, match):
    with pytest.raises(err, match=match):
        read_scope(SAMPLES["keysight"][0], **kwargs)


def test_bad_exports(tmp_path):
    p = tmp_path / "r.csv"
    p.write_text("X,CH1,CH2,Start,Increment,\nSequence,Volt,Volt,-1.0,zero\n0,1,2,\n")
    with pytest.raises(InvalidDataError, match="Start and Increment"):
        read_scope(p)
    p.write_text("x-axis,1,2\nHertz,dBV,dBV\n" + "".join(f"{i},{i},{i}\n" for i in range(30)))
    with pytest.raises(InvalidDataError, match="horizontal axis is in 'hertz'"):
        read_scope(p)
    lines = SAMPLES["rigol"][0].read_text().splitlines()
    lines[100] = "98,6.00e+00,****,"
    p.write_text("\n".join(lines) + "\n")
    with pytest.raises(InvalidDataError, match=r"column `CH2` has the non-numeric cell '\*\*\*\*' at row 99 \(line 101\)"):
        read_scope(p)
    p.write_text("Just some notes\nno numbers here\n")
    with pytest.raises(InvalidDataError, match="no rows of numbers"):
        read_scope(p)
    # channel files of two different acquisitions
    other = tmp_path / "ch2.csv"
    text = SAMPLES["tektronix-tbs"][1].read_text().splitlines()
    other.write_text("\n".join(text[:1000]) + "\n")
    with pytest.raises(InvalidDataError, match="another time base"):
        read_scope([SAMPLES["tektronix-tbs"][0], other])
    with pytest.raises(InvalidParameterError, match="does not exist"):
        read_scope(tmp_path / "missing.csv")


def test_clipped_scope_trace_refused(tmp_path):
    lines = SAMPLES["tektronix-mdo"][0].read_text().splitlines()
    k = lines.index("TIME,CH1,CH2")
    out = lines[:k + 1]
    for ln in lines[k + 1:]:
        t, u, y = ln.split(",")
        out.append(f"{t},{u},{min(float(y), 1.0):g}")  # the trace leaves the screen at +1 V
    p = tmp_path / "clip.csv"
    p.write_text("\n".join(out) + "\n")
    with pytest.raises(InvalidDataError, match="`y` is clipped"):
        read_scope(p)


def test_swapped_channels_are_diagnosed():
    with pytest.raises(InvalidDataError, match="is a square wave: is it the relay output"):
        read_scope(SAMPLES["keysight"][0], channels={"u": "CH2", "y": "CH1"})


def test_tektronix_classic_channels_side_by_side(tmp_path):
    # some TDS models save both channels into one file: two six-column blocks per row
    a = SAMPLES["tektronix-tbs"][0].read_text().splitlines()
    b = SAMPLES["tektronix-tbs"][1].read_text().splitlines()
    p = tmp_path / "ALL.CSV"
    p.write_text("\n".join(f"{x},{y}" for x, y in zip(a, b, strict=True)) + "\n")
    rec = read_scope(p)
    ref = read_scope(SAMPLES["tektronix-tbs"])
    np.testing.assert_array_equal(rec.y, ref.y)
    np.testing.assert_array_equal(rec.u, ref.u)
    np.testing.assert_array_equal(rec.t, ref.t)


def test_tektronix_hash_prefixed_preamble(tmp_path):
    lines = SAMPLES["tektronix-mdo"][0].read_text().splitlines()
    k = lines.index("TIME,CH1,CH2")
    p = tmp_path / "mdo.csv"
    p.write_text("\n".join(["#" + ln for ln in lines[:k + 1]] + lines[k + 1:]) + "\n")
    rec = read_scope(p)
    assert rec.metadata["scope_style"] == "tektronix"
    assert rec.metadata["preamble"]["Model"] == "MDO3024"
    np.testing.assert_array_equal(rec.y, read_scope(SAMPLES["tektronix-mdo"][0]).y)


def test_old_rigol_ds1000e_layout_and_decimal_comma(tmp_path):
    # DS1000E: 'Time,X(CH1),X(CH2)' / 'Second,Volt,Volt'; a European export with ';' and ','
    t = -0.1 + np.arange(40) * 5e-3
    rows = "".join(f"{a:.4e};{np.sign(np.sin(60 * a)):.2f};{np.cos(60 * a):.3f}\n".replace(".", ",")
                   for a in t)
    p = tmp_path / "ds1000e.csv"
    p.write_text("Time;X(CH1);X(CH2)\nSecond;Volt;Volt\n" + rows)
    rec = read_scope(p)
    assert rec.metadata["scope_style"] == "generic"
    np.testing.assert_allclose(rec.t, t, atol=1e-12)
    np.testing.assert_allclose(rec.y, np.round(np.cos(60 * t), 3), atol=1e-12)
    assert rec.metadata["units"]["y"] == "Volt"
