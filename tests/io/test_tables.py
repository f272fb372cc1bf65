"""Thesis reference tables: the packaged transcription and the table reader/writer."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from relaytune.exceptions import InvalidDataError, InvalidParameterError
from relaytune.io import load_thesis_table, read_reference_table, write_reference_table

# Row S.N. 0 and 195 of Tables 5.1 and 5.2 exactly as printed in the reference document
PRINTED = {
    "5.1": {0: (6.0, 0.0655, 2.5988, 48.241712, 0.653227),
            195: (12.0, 0.2635, 23.1928, 214.015430, 5.861692)},
    "5.2": {0: (6.0, 0.0655, 2.5988, 0.996787, 1.146022),
            195: (12.0, 0.2635, 23.1928, 9.636430, 9.652096)},
}


@pytest.mark.parametrize("number", ["5.1", "5.2"])
def test_thesis_table_has_all_printed_rows(number):
    df = load_thesis_table(number)
    assert list(df.columns) == ["H", "A_p", "T", "T_1", "D"]
    assert df.index.name == "S.N."
    assert df.index.tolist() == [0, 1, 2, 3, 4, 191, 192, 193, 194, 195]
    for sn, row in PRINTED[number].items():
        assert tuple(df.loc[sn]) == row


# The printed tables were computed with pi rounded to 3.1415: with math.pi every T_1 of
# Table 5.1 comes out 0.0059 % low and every D 0.0030 % high (constant ratios); with 3.1415
# all printed digits are reproduced. Half a unit of the 6th decimal, plus float fuzz:
PI_THESIS = 3.1415
HALF_ULP_PRINTED = 5e-7 + 1e-12


def test_table_5_1_follows_eqs_3_5_and_3_6():
    # An independent check of the transcription: with K = 1 the printed T_1 and D are the
    # FOPDT describing-function inversion (eqs. 3.5-3.6) of the printed (H, A_p, T).
    df = load_thesis_table("5.1")
    for _, r in df.iterrows():
        w = 2 * PI_THESIS / r["T"]
        t1 = math.sqrt((4 * r["H"] / (PI_THESIS * r["A_p"])) ** 2 - 1) / w
        d = (PI_THESIS - math.atan(w * t1)) / w
        assert t1 == pytest.approx(r["T_1"], rel=0, abs=HALF_ULP_PRINTED)
        assert d == pytest.approx(r["D"], rel=0, abs=HALF_ULP_PRINTED)


def test_table_5_2_follows_eqs_3_12_and_3_13():
    # The printed SOPDT columns follow from eqs. 3.12-3.13 as printed (K = 1).
    df = load_thesis_table("5.2")
    for _, r in df.iterrows():
        d = r["T"] * math.asin(1 - PI_THESIS * r["A_p"] / (2 * r["H"])) / PI_THESIS
        t1 = -r["T"] * math.tan((PI_THESIS * d / r["T"] - PI_THESIS) / 2) / PI_THESIS
        assert d == pytest.approx(r["D"], rel=0, abs=HALF_ULP_PRINTED)
        assert t1 == pytest.approx(r["T_1"], rel=0, abs=HALF_ULP_PRINTED)


def test_packaged_files_keep_printed_digits():
    from importlib import resources

    text = resources.files("relaytune").joinpath("data", "thesis_table_5_1.csv").read_text("utf-8")
    assert "1,6.0,0.0830,2.7200,39.844859,0.684683" in text.splitlines()
    text = resources.files("relaytune").joinpath("data", "thesis_table_5_2.csv").read_text("utf-8")
    assert text.splitlines()[0] == "S.N.,H,A_p,T,D,T₁"  # printed column order and header


def test_printed_header_variants(tmp_path):
    p = tmp_path / "t.tsv"
    p.write_text("<i>S.N.</i>\t<i>H</i>\t<i>A_p</i>\t<i>T</i>\t<i>D</i>\t<i>T₁</i>\n"
                 "0\t6.0\t0.0655\t2.5988\t1.146022\t0.996787\n", encoding="utf-8")
    df = read_reference_table(p)
    assert df.loc[0].tolist() == [6.0, 0.0655, 2.5988, 0.996787, 1.146022]
    p2 = tmp_path / "t.csv"
    p2.write_text("h;Ap;T (s);T1 (s);D (s);spec\n6;0.1;2;3;0.5;fopdt:K=1\n", encoding="utf-8")
    df2 = read_reference_table(p2)
    assert df2.loc[0, ["H", "A_p", "T", "T_1", "D"]].tolist() == [6.0, 0.1, 2.0, 3.0, 0.5]
    assert df2.loc[0, "spec"] == "fopdt:K=1"


def test_write_read_round_trip_bit_for_bit(tmp_path, rng):
    df = pd.DataFrame({"H": rng.uniform(6, 12, 50), "A_p": rng.uniform(0.05, 0.6, 50),
                       "T": rng.uniform(0.4, 24, 50), "T_1": rng.uniform(2, 300, 50),
                       "D": rng.uniform(0.1, 6, 50), "R1": rng.uniform(1e3, 1e5, 50)})
    p = write_reference_table(df, tmp_path / "out" / "table.csv")
    back = read_reference_table(p)
    for c in df.columns:
        assert np.array_equal(back[c].to_numpy(), df[c].to_numpy())
    assert back.index.tolist() == list(range(50))


def test_missing_column_lists_present(tmp_path):
    p = tmp_path / "t.csv"
    p.write_text("H,A_p,T,T_1\n6,0.1,2,3\n", encoding="utf-8")
    with pytest.raises(InvalidDataError, match=r"no column 'D'.*'H', 'A_p', 'T', 'T_1'"):
        read_reference_table(p)


def test_non_numeric_cell_named(tmp_path):
    p = tmp_path / "t.csv"
    p.write_text("H,A_p,T,T_1,D\n6,0.1,2,3,0.5\n6,0.1,2,x,0.5\n", encoding="utf-8")
    with pytest.raises(InvalidDataError, match=r"column `T_1`.*'x' at row 2 \(line 3\)"):
        read_reference_table(p)


def test_domain_checked(tmp_path):
    p = tmp_path / "t.csv"
    p.write_text("H,A_p,T,T_1,D\n6,-0.1,2,3,0.5\n", encoding="utf-8")
    with pytest.raises(InvalidDataError, match=r"`A_p` must be > 0; row 1 \(line 2\) has -0.1"):
        read_reference_table(p)


def test_write_rejects_bad_frames(tmp_path):
    with pytest.raises(InvalidParameterError, match="lacks the column"):
        write_reference_table(pd.DataFrame({"H": [1.0]}), tmp_path / "x.csv")
    bad = load_thesis_table("5.1").copy()
    bad.iloc[2, 1] = np.nan
    with pytest.raises(InvalidDataError, match="`A_p` holds 1 NaN"):
        write_reference_table(bad, tmp_path / "x.csv")
    assert not (tmp_path / "x.csv").exists()
    with pytest.raises(InvalidParameterError, match=r"'5\.1' or '5\.2'"):
        load_thesis_table("5.3")
