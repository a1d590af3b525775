"""Malformed and hostile input files for every reader: SVG, DXF, GDSII, CSV, TOML, JSON.

Each file goes to the commands that read it; each run keeps the contract of
:mod:`tests.fuzz.contract` (exit 0/1/2, one-line refusals, no traceback, no file left
unannounced, no ``.part``).  The issue's own cases are in the corpora, and a few
byte-level mutations of valid files (Hypothesis, derandomised) cover what no list of
cases thinks of.
"""
from __future__ import annotations

import json

import pytest
from hypothesis import HealthCheck, given, settings, strategies as st

from tests.fuzz.contract import check_invocation, sandbox

SVG_HEAD = ('<?xml version="1.0"?>\n<svg xmlns="http://www.w3.org/2000/svg" '
            'xmlns:xlink="http://www.w3.org/1999/xlink" width="40mm" height="40mm" viewBox="0 0 40 40">')
SHEET = '<g id="sheet"><path d="M 0,0 L 40,0 L 40,40 L 0,40 Z"/></g>'
BOWTIE = '<path d="M 10,10 L 30,30 L 30,10 L 10,30 Z"/>'


def svg(body: str) -> str:
    return f"{SVG_HEAD}{body}</svg>"


SVG_CORPUS = {
    "empty": "",
    "not_xml": "this is not xml <",
    "not_svg": "<?xml version='1.0'?><html/>",
    "no_lit": svg(SHEET),
    "bowtie": svg(SHEET + f'<g id="lit">{BOWTIE}</g>'),
    "bowtie_1e308": svg(SHEET + f'<g id="lit">{BOWTIE}<path d="M 1e308,1e308 L 1.5e308,1e308 L 1e308,1.5e308 Z"/></g>'),
    "bowtie_1e300_no_sheet": svg(f'<g id="lit">{BOWTIE}<path d="M 1e300,1e300 L 2e300,1e300 L 1e300,2e300 Z"/></g>'),
    "inf": svg(SHEET + '<g id="lit"><path d="M 1,1 L 1e999,1 L 1,5 Z"/></g>'),
    "open_path": svg(SHEET + '<g id="lit"><path d="M 10,10 L 30,30 L 30,10"/></g>'),
    "use": svg('<defs>' + BOWTIE.replace("<path", "<path id='b'") + '</defs>' + SHEET
               + '<g id="lit"><use xlink:href="#b"/></g>'),
    "xxe": ('<?xml version="1.0"?><!DOCTYPE svg [<!ENTITY x SYSTEM "file:///etc/passwd">]>'
            + '<svg xmlns="http://www.w3.org/2000/svg"><g id="lit"><path d="M 0,0 L 1,0 L 0,1 Z"/>&x;</g></svg>'),
    "billion_laughs": ('<?xml version="1.0"?><!DOCTYPE lolz [<!ENTITY a "aaaaaaaaaa">'
                       + "".join(f'<!ENTITY {chr(98 + k)} "{("&" + chr(97 + k) + ";") * 10}">' for k in range(8))
                       + ']><svg xmlns="http://www.w3.org/2000/svg"><g id="lit"><text>&i;</text></g></svg>'),
    "deep_groups": svg(SHEET + "<g>" * 3000 + f'<g id="lit">{BOWTIE}</g>' + "</g>" * 3000),
    "bad_transform": svg(SHEET + f'<g id="lit" transform="matrix(1 2)">{BOWTIE}</g>'),
    "singular_transform": svg(SHEET + f'<g id="lit" transform="scale(0)">{BOWTIE}</g>'),
    "huge_transform": svg(SHEET + f'<g id="lit" transform="scale(1e300)">{BOWTIE}</g>'),
    "bad_units": svg(SHEET.replace("<g", '<g width="3parsecs"') + f'<g id="lit">{BOWTIE}</g>').replace('width="40mm"', 'width="40lightyears"'),
    "zero_viewbox": svg(SHEET + f'<g id="lit">{BOWTIE}</g>').replace('viewBox="0 0 40 40"', 'viewBox="0 0 0 0"'),
    "bad_path": svg(SHEET + '<g id="lit"><path d="M 1,1 Q nan"/></g>'),
    "arc_flags": svg(SHEET + '<g id="lit"><path d="M 1,1 A 5 5 0 2 1 9 9 Z"/></g>'),
    "huge_arc": svg(SHEET + '<g id="lit"><path d="M 1,1 A 1e-300 1e-300 0 1 1 9 9 Z"/></g>'),
    "tiny_circle": svg(SHEET + '<g id="lit"><circle cx="20" cy="20" r="1e-300"/></g>'),
    "text_in_lit": svg(SHEET + f'<g id="lit">{BOWTIE}<text>x</text></g>'),
    "stroke_only": svg(SHEET + '<g id="lit" style="fill:none"><path d="M 1,1 L 9,1 L 1,9 Z" '
                       'stroke="#000" stroke-width="0.5"/></g>'),
    "no_paint": svg(SHEET + '<g id="lit"><path d="M 1,1 L 9,1 L 1,9 Z" style="fill:none;stroke:none"/></g>'),
    "bad_stroke_width": svg(SHEET + '<g id="lit"><path d="M 1,1 L 9,1 L 1,9 Z" fill="none" stroke="#000" '
                            'stroke-width="wide"/></g>'),
    "bad_metadata": svg('<metadata><maskgen:provenance xmlns:maskgen="urn:maskgen:metadata:1">{not json'
                        '</maskgen:provenance></metadata>' + SHEET + f'<g id="lit">{BOWTIE}</g>'),
    "metadata_nan_lambda": svg('<metadata><maskgen:provenance xmlns:maskgen="urn:maskgen:metadata:1">'
                               '{"material": {"lambda_par": "NaN", "nu": 1e309}, "director_deg": [1]}'
                               '</maskgen:provenance></metadata>' + SHEET + f'<g id="lit">{BOWTIE}</g>'),
}


@pytest.mark.parametrize("name", sorted(SVG_CORPUS))
def test_svg_corpus(name):
    with sandbox({"m.svg": SVG_CORPUS[name]}) as folder:
        check_invocation(["check", "m.svg", "--lambda", "0.8"], folder)
        check_invocation(["snap", "--lambda", "0.8", "--input", "m.svg", "--tooth", "2",
                          "--out", "s.svg"], folder)


def _dxf_lines(*entities: str) -> str:
    return "0\nSECTION\n2\nENTITIES\n" + "".join(entities) + "0\nENDSEC\n0\nEOF\n"


def _polyline(layer: str, points, closed: bool = True) -> str:
    head = f"0\nPOLYLINE\n8\n{layer}\n66\n1\n70\n{1 if closed else 0}\n"
    verts = "".join(f"0\nVERTEX\n8\n{layer}\n10\n{x}\n20\n{y}\n" for x, y in points)
    return head + verts + "0\nSEQEND\n"


DXF_CORPUS = {
    "garbage": "garbage\x00\x01",
    "empty": "",
    "no_lit": _dxf_lines(_polyline("SHEET", [(0, 0), (40, 0), (40, 40), (0, 40)])),
    "bowtie": _dxf_lines(_polyline("LIT", [(10, 10), (30, 30), (30, 10), (10, 30)])),
    "nan": _dxf_lines(_polyline("LIT", [(10, 10), ("nan", 30), (30, 10)])),
    "inf": _dxf_lines(_polyline("LIT", [(10, 10), ("1e999", 30), (30, 10)])),
    "huge": _dxf_lines(_polyline("LIT", [(1e300, 1e300), (2e300, 1e300), (1e300, 2e300)])),
    "open": _dxf_lines(_polyline("LIT", [(10, 10), (30, 30), (30, 10)], closed=False)),
    "text_coordinate": _dxf_lines(_polyline("LIT", [(10, 10), ("ten", 30), (30, 10)])),
    "truncated": _dxf_lines(_polyline("LIT", [(10, 10), (30, 30), (30, 10)]))[:60],
}


@pytest.mark.parametrize("name", sorted(DXF_CORPUS))
def test_dxf_corpus(name):
    with sandbox({"m.dxf": DXF_CORPUS[name]}) as folder:
        check_invocation(["check", "m.dxf", "--lambda", "0.8"], folder)
        check_invocation(["snap", "--lambda", "0.8", "--input", "m.dxf", "--tooth", "2",
                          "--out", "s.svg"], folder)


def _valid_gds() -> bytes:
    with sandbox() as folder:
        check_invocation(["cone", "--lambda", "0.8", "--out", "m.gds"], folder)
        return (folder / "m.gds").read_bytes()


def test_gds_corpus():
    good = _valid_gds()
    corpus = {"garbage": b"garbage", "empty": b"", "half": good[: len(good) // 2],
              "no_end": good[:-4], "header_only": good[:6], "good": good,
              "corrupt_record_length": b"\x00\x06\x00\x02\x00\x07" + b"\xff" * 50}
    for name, data in corpus.items():
        with sandbox({"m.gds": data}) as folder:
            result = check_invocation(["check", "m.gds", "--lambda", "0.8"], folder)
            if name == "corrupt_record_length":  # gdstk's MemoryError: not "out of memory"
                assert "corrupt record" in result.stderr and "out of memory" not in result.stderr


MATERIAL_CSV = {
    "empty": "", "header_only": "intensity_mw_cm2,lambda_par\n",
    "wrong_columns": "a,b\n1,2\n", "text": "intensity_mw_cm2,lambda_par\nten,0.9\n",
    "nan": "intensity_mw_cm2,lambda_par\n0,1\n10,nan\n20,0.8\n30,0.7\n",
    "inf": "intensity_mw_cm2,lambda_par\n0,1\n10,inf\n20,0.8\n30,0.7\n",
    "overflow": "intensity_mw_cm2,lambda_par\n0,1\n1e999,0.9\n20,0.8\n30,0.7\n",
    "decimal_commas": "intensity_mw_cm2;lambda_par\n0;1\n10;0,95\n20;0,9\n30;0,85\n40;0,8\n",
    "zigzag": "intensity_mw_cm2,lambda_par\n0,0.99\n20,0.6\n40,0.95\n60,0.5\n80,0.9\n100,0.5\n",
    "one_intensity": "intensity_mw_cm2,lambda_par\n" + "5,0.9\n" * 10,
    "negative": "intensity_mw_cm2,lambda_par\n-5,1\n10,0.9\n20,0.8\n30,0.7\n",
    "expanding": "intensity_mw_cm2,lambda_par\n0,1\n10,1.1\n20,1.2\n30,1.3\n40,1.4\n",
    "duplicate_column": "intensity_mw_cm2,lambda_par,lambda_par\n0,1,1\n",
    "ragged": "intensity_mw_cm2,lambda_par\n0,1,5\n10\n",
    "underscores": "intensity_mw_cm2,lambda_par\n0,1\n1_0,0.9\n20,0.8\n30,0.7\n40,0.6\n",
    "bom_cp1252": b"\xef\xbb\xbfintensity_mw_cm2,lambda_par\n0,1\n10,0.9\n20,0.8\n30,0.7\n40,0.6\n# \xe9\n",
    "binary": b"\x00\xff\xfe" * 100,
    "dense": "intensity_mw_cm2,lambda_par\n" + "".join(
        f"{k * 0.0002:.4f},{1 - 0.3 * k * 0.0002 / (k * 0.0002 + 5):.6f}\n" for k in range(20_000)),
}
PROJECTOR_CSV = {
    "zigzag": "grey,intensity_mw_cm2\n0,0.1\n50,20\n100,10\n150,60\n255,130\n",
    "beyond_16_bit": "grey,intensity_mw_cm2\n0,1\n128,5\n99999,10\n200,11\n255,12\n",
    "dark": "grey,intensity_mw_cm2\n0,0\n64,0\n128,0\n192,0\n255,0\n",
    "negative_grey": "grey,intensity_mw_cm2\n-1,0\n64,1\n128,2\n192,3\n255,4\n",
    "fractional_grey": "grey,intensity_mw_cm2\n0.5,0\n64,1\n128,2\n192,3\n255,4\n",
    "nanowatts": "grey,intensity_mw_cm2\n" + "".join(f"{g},{g * 1e-300}\n" for g in range(0, 256, 32)),
}


@pytest.mark.parametrize("name", sorted(MATERIAL_CSV))
def test_material_csv_corpus(name):
    with sandbox({"d.csv": MATERIAL_CSV[name]}) as folder:
        check_invocation(["calibrate", "material", "d.csv", "--out", "cal.json", "--plot"], folder)
        check_invocation(["snap", "--lambda", "0.8", "--input", "d.csv", "--out", "s.svg"], folder)


@pytest.mark.parametrize("name", sorted(PROJECTOR_CSV) + ["empty", "text", "binary"])
def test_projector_csv_corpus(name):
    data = PROJECTOR_CSV.get(name) or MATERIAL_CSV[name]
    with sandbox({"p.csv": data}) as folder:
        check_invocation(["calibrate", "projector", "p.csv", "--out", "cal.json"], folder)


TOML_CORPUS = {
    "invalid": "pattern = \n",
    "no_pattern": "size = 20\n",
    "unknown_pattern": "pattern = 'hexagon'\n",
    "unknown_key": "pattern = 'cone'\ncolour = 'red'\n",
    "string_size": "pattern = 'cone'\nsize = 'big'\n",
    "nan_size": "pattern = 'cone'\nsize = nan\n",
    "inf_lambda": "pattern = 'cone'\nlambda_par = inf\n",
    "huge_nx": "pattern = 'array'\nnx = 100000000000000000000\n",
    "array_for_scalar": "pattern = 'cone'\nsize = [1, 2]\n",
    "table_for_output": "pattern = 'cone'\noutput = 3\n",
    "bad_format": "pattern = 'cone'\n[output]\nformats = ['pdf']\n",
    "disk_bad_calibration": "pattern = 'disk'\ntarget = 'sphere'\ncurvature_radius = 12\ncalibration = 'missing.json'\n",
    "disk_nu": "pattern = 'disk'\ntarget = 'sphere'\ncurvature_radius = 12\ncalibration = 'demo'\nnu = 1600\n",
    "binary": "\x00\x01\x02",
}


@pytest.mark.parametrize("name", sorted(TOML_CORPUS))
def test_template_corpus(name):
    with sandbox({"t.toml": TOML_CORPUS[name]}) as folder:
        check_invocation(["build", "t.toml", "--out", "out/"], folder)
        check_invocation(["relax", "--model", "isometry", "--out", "s.ply", "t.toml"], folder)


def _calibration_json() -> dict:
    from importlib import resources as importlib_resources

    raw = importlib_resources.files("maskgen").joinpath("data/demo_calibration.json").read_text()
    return json.loads(raw)


def _json_corpus() -> dict[str, str]:
    good = _calibration_json()
    edited = json.loads(json.dumps(good))
    edited["material"]["pchip"]["knots_lambda_par"] = list(reversed(
        edited["material"]["pchip"]["knots_lambda_par"]))
    wrong_type = json.loads(json.dumps(good))
    wrong_type["material"]["bins"]["count"] = "many"
    nulls = json.loads(json.dumps(good))
    nulls["material"]["domain_mw_cm2"] = None
    nulls["material"]["data"]["intensity_mw_cm2"] = [None] * 3
    return {"not_json": "{", "list": "[]", "wrong_schema": json.dumps({"schema": "x"}),
            "future": json.dumps({**good, "schema_version": 99}), "edited_knots": json.dumps(edited),
            "nan": json.dumps(good).replace("0.5", "NaN", 1), "wrong_type": json.dumps(wrong_type),
            "nulls": json.dumps(nulls), "deep": "[" * 100_000 + "]" * 100_000,
            "warnings_not_list": json.dumps({**good, "material": {**good["material"], "warnings": 3}}),
            "good": json.dumps(good)}


@pytest.mark.parametrize("name", sorted(_json_corpus()))
def test_calibration_json_corpus(name):
    with sandbox({"cal.json": _json_corpus()[name]}) as folder:
        check_invocation(["disk", "sphere", "--radius", "5", "--curvature-radius", "12",
                          "--calibration", "cal.json", "--dpi", "100", "--out", "d.png"], folder)


@settings(max_examples=25, deadline=None, derandomize=True, database=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
@given(data=st.data(), kind=st.sampled_from(["svg", "dxf", "csv", "toml", "json"]))
def test_mutated_valid_files(data, kind):
    """Byte flips, cuts and splices of valid files."""
    valid = {"svg": SVG_CORPUS["bowtie"], "dxf": DXF_CORPUS["bowtie"],
             "csv": MATERIAL_CSV["decimal_commas"], "toml": "pattern = 'cone'\nsize = 20\n",
             "json": _json_corpus()["good"]}[kind].encode()
    cut = data.draw(st.integers(0, len(valid)))
    noise = data.draw(st.binary(max_size=12))
    keep = data.draw(st.integers(0, len(valid)))
    mutated = valid[:cut] + noise + valid[min(keep, len(valid)):]
    name = {"svg": "m.svg", "dxf": "m.dxf", "csv": "d.csv", "toml": "t.toml", "json": "cal.json"}[kind]
    args = {"svg": ["check", name, "--lambda", "0.8"], "dxf": ["check", name, "--lambda", "0.8"],
            "csv": ["calibrate", "material", name, "--out", "out.json"],
            "toml": ["build", name, "--out", "out/"],
            "json": ["disk", "sphere", "--radius", "5", "--curvature-radius", "12",
                     "--calibration", name, "--dpi", "100", "--out", "d.png"]}[kind]
    with sandbox({name: mutated}) as folder:
        check_invocation(args, folder)
