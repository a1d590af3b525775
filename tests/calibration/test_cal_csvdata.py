"""CSV parsing: tolerant of locale and spreadsheet habits, strict about values."""
import numpy as np
import pytest

from maskgen.calibration import parse_material_csv, parse_projector_csv, read_material_csv
from maskgen.errors import CalibrationError


def test_plain_material_csv():
    d = parse_material_csv("intensity_mw_cm2,lambda_par\n0,1.0\n10,0.95\n")
    np.testing.assert_array_equal(d.intensity_mw_cm2, [0.0, 10.0])
    np.testing.assert_array_equal(d.lambda_par, [1.0, 0.95])
    assert d.exposure_s is None and d.sample is None


def test_semicolon_decimal_comma_bom_comments_blank_lines_whitespace():
    text = ("\ufeff# lab notebook export\n\n"
            " Intensity_mW_cm2 ; lambda_par ; exposure_s ; sample \n"
            "# a comment between rows\n"
            "0 ; 1,0 ; 1200 ; A\n"
            "\n"
            "12,5;0,85;1200;B\n"
            ";;;\n"
            "\"25\";\"0,8\";1200;C\n")
    d = parse_material_csv(text)
    np.testing.assert_array_equal(d.intensity_mw_cm2, [0.0, 12.5, 25.0])
    np.testing.assert_array_equal(d.lambda_par, [1.0, 0.85, 0.8])
    assert d.exposure_s == 1200.0
    assert d.sample == ("A", "B", "C")


def test_strain_column_gives_one_minus_strain():
    d = parse_material_csv("intensity_mw_cm2;strain\n0;0\n50;0,15\n100;0,25\n")
    np.testing.assert_allclose(d.lambda_par, [1.0, 0.85, 0.75], rtol=0, atol=1e-15)


def test_projector_csv_with_tabs_and_extra_columns():
    d = parse_projector_csv("grey\tintensity_mw_cm2\tnote\n0\t0.05\tdark\n255\t100.2\tfull\n")
    np.testing.assert_array_equal(d.grey, [0.0, 255.0])
    np.testing.assert_array_equal(d.intensity_mw_cm2, [0.05, 100.2])


def test_read_material_file_uses_its_name_in_messages(tmp_path):
    path = tmp_path / "lab.csv"
    path.write_bytes("intensity_mw_cm2,lambda_par\n0,1\n-5,0.9\n".encode("utf-8-sig"))
    with pytest.raises(CalibrationError, match=r"^lab\.csv line 3: intensity_mw_cm2=-5 must be >= 0$"):
        read_material_csv(path)


@pytest.mark.parametrize("text, message", [
    ("intensity,lambda\n0,1\n", r"missing column 'intensity_mw_cm2' \(found 'intensity', 'lambda'\)"),
    ("intensity_mw_cm2,exposure_s\n0,1\n", r"missing column 'lambda_par' \(found 'intensity_mw_cm2', 'exposure_s'\)"),
    ("intensity_mw_cm2,lambda_par\n0,nan\n", r"line 2, column lambda_par: 'nan' is not a finite number"),
    ("intensity_mw_cm2,lambda_par\ninf,0.9\n", r"line 2, column intensity_mw_cm2: 'inf' is not a finite number"),
    ("intensity_mw_cm2,lambda_par\n1e999,0.9\n", r"line 2, column intensity_mw_cm2: '1e999' overflows"),
    ("intensity_mw_cm2,lambda_par\n10,abc\n", r"line 2, column lambda_par: 'abc' is not a number"),
    ("intensity_mw_cm2,lambda_par\n10,__import__('os')\n", r"is not a number"),
    ("intensity_mw_cm2,lambda_par\n1_000,0.9\n", r"'1_000' is not a number"),
    ("intensity_mw_cm2,lambda_par\n10,\n", r"line 2: column lambda_par is empty"),
    ("intensity_mw_cm2,lambda_par\n-1,0.9\n", r"line 2: intensity_mw_cm2=-1 must be >= 0"),
    ("intensity_mw_cm2,lambda_par\n10,0\n", r"line 2: lambda_par=0 must be > 0"),
    ("intensity_mw_cm2,lambda_par\n10,85\n", r"lambda_par=85 must be < 2 \(a ratio"),
    ("intensity_mw_cm2,strain\n10,25\n", r"line 2: strain=25 gives lambda_par = 1 - strain outside"),
    ("intensity_mw_cm2,lambda_par\n10,0,85\n", r"line 2: 3 fields but the header has 2 columns"),
    ("intensity_mw_cm2,lambda_par,strain\n10,0.8,0.2\n", r"either a lambda_par or a strain column"),
    ("intensity_mw_cm2,lambda_par,exposure_s\n0,1,600\n10,0.9,1200\n",
     r"line 3: exposure_s=1200 differs from 600 on line 2"),
    ("intensity_mw_cm2,lambda_par,lambda_par\n0,1,1\n", r"column 'lambda_par' appears twice"),
    ("# only a comment\n\n", r"no header line"),
    ("intensity_mw_cm2,lambda_par\n", r"no data rows"),
])
def test_bad_material_files_are_refused_with_one_line_messages(text, message):
    with pytest.raises(CalibrationError, match=message) as info:
        parse_material_csv(text, source="data.csv")
    assert "\n" not in str(info.value)
    assert str(info.value).startswith("data.csv")


@pytest.mark.parametrize("text, message", [
    ("grey,power\n0,1\n", r"missing column 'intensity_mw_cm2' \(found 'grey', 'power'\)"),
    ("grey,intensity_mw_cm2\n-1,0.5\n", r"line 2: grey=-1 must be >= 0"),
    ("grey,intensity_mw_cm2\n10,-0.5\n", r"line 2: intensity_mw_cm2=-0.5 must be >= 0"),
    ("grey;intensity_mw_cm2\n10;NaN\n", r"'NaN' is not a finite number"),
])
def test_bad_projector_files_are_refused(text, message):
    with pytest.raises(CalibrationError, match=message):
        parse_projector_csv(text, source="power.csv")
