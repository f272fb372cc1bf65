"""Sweeps and the reference's table columns (no ngspice needed)."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from relaytune.exceptions import ExternalToolError, InvalidParameterError
from relaytune.spice import (
    THESIS_TABLE_STATISTICS,
    CircuitParameters,
    compare_table_statistics,
    netlist_text,
    parse_wrdata,
    sweep_circuits,
    thesis_labels,
    write_netlist,
)
from relaytune.spice.sweep import E12

# printed rows of the reference's Tables 5.1 (FOPDT labels) and 5.2 (SOPDT labels):
# (H, A_p, T, T_1 (5.1), D (5.1), D (5.2), T_1 (5.2))
PRINTED_ROWS = [
    (6.0, 0.0655, 2.5988, 48.241712, 0.653227, 1.146022, 0.996787),
    (6.0, 0.0830, 2.7200, 39.844859, 0.684683, 1.179217, 1.068457),
    (12.0, 0.3530, 18.4440, 127.028622, 4.678690, 7.430553, 8.004221),
    (12.0, 0.2635, 23.1928, 214.015430, 5.861692, 9.652096, 9.636430),
]


@pytest.mark.parametrize("row", PRINTED_ROWS)
def test_labels_reproduce_the_printed_tables(row):
    h, a, period, t1, d, d2, t12 = row
    got = thesis_labels(h, a, period)
    assert got["T_1"] == pytest.approx(t1, rel=2e-4)  # the reference used pi = 3.1415
    assert got["D"] == pytest.approx(d, rel=2e-4)
    assert got["D_sopdt"] == pytest.approx(d2, rel=2e-4)
    assert got["T_1_sopdt"] == pytest.approx(t12, rel=2e-4)


def test_labels_are_nan_where_the_formulas_have_no_solution():
    got = thesis_labels(1.0, 2.0, 1.0)  # 4h/(pi a) < 1 and |1 - pi a/(2h)| > 1
    assert all(np.isnan(v) for v in got.values())
    assert set(got) == {"T_1", "D", "T_1_sopdt", "D_sopdt"}


def test_sweep_is_reproducible_and_varies_only_the_process_stages():
    a = sweep_circuits(20, rng=5)
    b = sweep_circuits(20, rng=5)
    assert a == b
    e12 = {round(m * 10.0**k, 15) for k in range(-7, 7) for m in E12}
    for p in a:
        assert 6.0 <= p.vsat <= 12.0
        assert (p.vsat * 2).is_integer()
        assert p.resistances[5:] == (10e3,) * 3
        assert p.capacitances[5:] == (10e-6,) * 3
        assert all(1e3 <= r <= 100e3 and round(r, 15) in e12 for r in p.resistances[:5])
        assert all(1e-6 <= c <= 100e-6 and round(c, 15) in e12 for c in p.capacitances[:5])
    assert len({p.resistances for p in a}) == 20
    assert len({p.vsat for p in a}) > 5


def test_sweep_all_stages_and_continuous_values(rng):
    rigs = sweep_circuits(10, rng=rng, vary="all", series=None, vsat_step=None,
                          r_range=(2e3, 3e3), c_range=(1e-6, 1e-6), vsat_range=(7.0, 7.5))
    res = np.array([p.resistances for p in rigs])
    assert res.min() >= 2e3
    assert res.max() <= 3e3
    assert len(np.unique(res[:, 7])) == 10  # the delay stages vary too
    assert all(7.0 <= p.vsat <= 7.5 for p in rigs)


def test_sweep_keeps_the_op_amp_models_of_the_base(rng):
    rigs = sweep_circuits(3, rng=rng, base=CircuitParameters.realistic(hysteresis=0.2))
    assert all(p.buffer_gbw == 80e6 and p.hysteresis == 0.2 for p in rigs)
    assert all(p.buffer_rail == p.vsat for p in rigs)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"r_range": (100e3, 1e3)}, r"`r_range` must have low <= high"),
        ({"c_range": (-1.0, 1.0)}, r"`c_range\[0\]` must be > 0"),
        ({"vsat_range": 6.0}, r"`vsat_range` must be a \(low, high\) pair"),
        ({"vary": "delay"}, r"`vary` must be one of"),
        ({"r_range": (1.1e3, 1.15e3)}, r"no E12 value lies in the range"),
    ],
)
def test_sweep_rejects_bad_ranges(kwargs, match):
    with pytest.raises(InvalidParameterError, match=match):
        sweep_circuits(2, rng=0, **kwargs)


def test_compare_statistics_puts_printed_and_ours_side_by_side(rng):
    df = pd.DataFrame({k: rng.uniform(1, 2, 50) for k in
                       ("H", "A_p", "T", "T_1", "D", "T_1_sopdt", "D_sopdt")})
    for table in ("5.3", "5.4"):
        cmp = compare_table_statistics(df, table=table)
        printed = THESIS_TABLE_STATISTICS[table]
        assert cmp.loc["mean", ("T", "printed")] == 6.056677
        assert cmp.loc["count", ("H", "ours")] == 50
        assert cmp.loc["std", ("A_p", "ours")] == pytest.approx(df["A_p"].std())
        assert cmp.loc["max", ("D", "printed")] == printed["D"][-1]
        ours_d = df["D"] if table == "5.3" else df["D_sopdt"]
        assert cmp.loc["50%", ("D", "ours")] == pytest.approx(ours_d.median())
        assert cmp.loc["mean", ("D", "ratio")] == pytest.approx(ours_d.mean() / printed["D"][1])
    with pytest.raises(InvalidParameterError, match="lacks column"):
        compare_table_statistics(df.drop(columns="D_sopdt"), table="5.4")


def test_printed_statistics_are_consistent_with_the_printed_rows():
    # the T_1/D statistics were computed from H, A_p, T with eqs. 3.5-3.6: the extremes of the
    # printed rows must lie inside the printed min/max
    stats = THESIS_TABLE_STATISTICS["5.3"]
    for _h, _a, period, t1, d, *_ in PRINTED_ROWS:
        assert stats["T_1"][3] <= t1 <= stats["T_1"][7]
        assert stats["D"][3] <= d <= stats["D"][7]
        assert stats["T"][3] <= period <= stats["T"][7]


def test_netlist_holds_every_component_and_the_models(tmp_path):
    p = CircuitParameters.realistic(vsat=9.0, resistances=[1e3 * (i + 1) for i in range(8)],
                                    capacitances=[1e-6 * (i + 1) for i in range(8)],
                                    hysteresis=0.9)
    text = netlist_text(p, duration=5.0, max_step=1e-3, step=1e-3)
    lines = text.splitlines()
    for i in range(8):
        assert any(ln.startswith(f"R{i + 1} ") and ln.endswith(repr(1e3 * (i + 1))) for ln in lines)
        assert any(ln.startswith(f"C{i + 1} ") and ln.endswith(repr(1e-6 * (i + 1))) for ln in lines)
    # hysteresis divider: eps = vsat Rg/(Rg+Rf)
    rf = float(next(ln for ln in lines if ln.startswith("Rhf")).split()[-1])
    rg = float(next(ln for ln in lines if ln.startswith("Rhg")).split()[-1])
    assert 9.0 * rg / (rg + rf) == pytest.approx(0.9)
    # single-pole buffers: R = A0, C = 1/(2 pi GBW) -> pole at GBW/A0
    rbuf = float(next(ln for ln in lines if ln.startswith("Rbuf1")).split()[-1])
    cbuf = float(next(ln for ln in lines if ln.startswith("Cbuf1")).split()[-1])
    assert 1 / (2 * np.pi * rbuf * cbuf) == pytest.approx(80e6 / 1e4)
    assert sum(ln.startswith("Gbuf") for ln in lines) == 7
    path = write_netlist(p, tmp_path / "sub" / "rig.cir", duration=5.0)
    assert path.read_text().startswith("* relaytune reference relay rig")
    assert list((tmp_path / "sub").iterdir()) == [path]  # atomic: no temporary left


def test_netlist_rejects_bad_arguments():
    with pytest.raises(InvalidParameterError, match="`params` must be a CircuitParameters"):
        netlist_text({"vsat": 10})
    with pytest.raises(InvalidParameterError, match="`output` must be a file name"):
        netlist_text(CircuitParameters(), output="a b.dat")


def test_parameters_round_trip_through_dict():
    p = CircuitParameters.realistic(vsat=7.5, hysteresis=0.1, noise_std=0.01)
    assert CircuitParameters.from_dict(p.to_dict()) == p
    with pytest.raises(InvalidParameterError, match="unknown circuit parameter"):
        CircuitParameters.from_dict({**p.to_dict(), "gain": 2})


def test_parse_wrdata_paired_columns_and_repeated_times(tmp_path):
    f = tmp_path / "o.dat"
    f.write_text(" 0.0 1.0 0.0 -0.5\n 0.1 1.0 0.1 -0.4\n 0.1 -1.0 0.1 -0.3\n 0.2 -1.0 0.2 0.1\n")
    t, u, y = parse_wrdata(f)
    assert t.tolist() == [0.0, 0.1, 0.2]
    assert u.tolist() == [1.0, -1.0, -1.0]
    assert y.tolist() == [-0.5, -0.3, 0.1]


@pytest.mark.parametrize(
    ("content", "match"),
    [
        ("", "holds no data rows"),
        (" 0.0 1.0\n", "must have 3"),
        (" 0.0 1.0 nan\n 0.1 1.0 0.0\n", "NaN or infinite"),
        (" 0.0 1.0 0.0\n oops\n", "line 2 is not numeric"),
    ],
)
def test_parse_wrdata_rejects_unusable_output(tmp_path, content, match):
    f = tmp_path / "o.dat"
    f.write_text(content)
    with pytest.raises(ExternalToolError, match=match):
        parse_wrdata(f)
    with pytest.raises(ExternalToolError, match="no output file"):
        parse_wrdata(tmp_path / "missing.dat")


def test_ladder_netlist_and_transfer_function():
    from relaytune.spice.netlist import ladder_denominator

    # two equal sections R, C: A(s) = (RC s)^2 + 3 RC s + 1 (textbook RC ladder)
    np.testing.assert_allclose(ladder_denominator((2.0, 2.0), (0.5, 0.5)), [1.0, 3.0, 1.0])
    p = CircuitParameters(process_buffers=False)
    lines = netlist_text(p).splitlines()
    assert not any(ln.startswith(("Ebuf1 ", "Ebuf2 ", "Ebuf3 ", "Ebuf4 ")) for ln in lines)
    assert "R2 n1 n2 10000.0" in lines
    assert "Ebuf5 b5 0 n5 0 1" in lines
    # the ladder's static gain is 1 and its DC-to-w180 response follows the chain matrix
    g = p.plant
    assert abs(g.frequency_response(0.0)) == pytest.approx(1.0)
    w = 3.0
    s = 1j * w * 0.1
    m = np.eye(2, dtype=complex)
    for _ in range(5):
        m = m @ np.array([[1 + s, 1.0], [s, 1.0]])  # per-unit R = 1, C s = s (RC = 0.1 s)
    expected = 1.0 / m[0, 0] / (1 + s) ** 3
    assert complex(g.frequency_response(w)) == pytest.approx(expected, rel=1e-9)
    with pytest.raises(InvalidParameterError, match="`process_buffers` must be True or False"):
        CircuitParameters(process_buffers="no")
