"""Every bad option or file given to 'maskgen frames' and 'maskgen calibrate projector'.

Each case must exit 2 with exactly one line on stderr, ``maskgen: error: ...`` naming the
value (and, for numbers, the allowed range), no traceback, and nothing written.  The
exceptions are captured (``catch_exceptions=True``) so that an escaping exception fails
the case instead of passing as a crash.
"""
import json
import math
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner
from PIL import Image

from maskgen.cli.main import cli
from tests.cli.test_projector_cli import write_profile

ROOT = Path(__file__).resolve().parents[2]
CONE = (ROOT / "templates" / "cone.toml").as_posix()
GOOD_CSV = ROOT / "templates" / "data" / "demo_projector.csv"
GEOMETRY = "maskgen-projector-geometry"
#: mm -> px of the small test device below (0.25 mm per px, sample origin at the field centre)
H_DEVICE = [[4.0, 0.0, 48.0], [0.0, -4.0, 36.0], [0.0, 0.0, 1.0]]
H_CAMERA = [[20.0, 0.0, 320.0], [0.0, -20.0, 240.0], [0.0, 0.0, 1.0]]


@pytest.fixture(scope="module")
def lab(tmp_path_factory):
    """A folder of good and bad inputs, made once."""
    d = tmp_path_factory.mktemp("lab")
    write_profile(d / "dev.toml", 96, 72, mm_per_px=0.25)
    (d / "adir").mkdir()
    (d / "notimg.png").write_text("hello, not an image")
    (d / "corrupt.png").write_bytes(b"\x89PNG\r\n\x1a\n" + bytes(40))
    (d / "empty.csv").write_text("")
    (d / "bad.json").write_text("{not json")
    (d / "other.json").write_text('{"schema": "something-else"}')
    (d / "bad.toml").write_text("x = = 1\n")
    Image.fromarray(np.zeros((72, 96), np.uint8)).save(d / "dark.png")
    Image.fromarray(np.full((10, 10), 200, np.uint8)).save(d / "small.png")
    # a grey disk PNG whose sidecar report is not JSON
    (d / "cap.png").write_bytes((d / "corrupt.png").read_bytes())
    (d / "cap.json").write_text("{broken")
    for name, radius, radii in [("cap_huge", 1e308, [0, 1, 2]), ("cap_nan", float("nan"), [0, 1, 2]),
                                ("cap_radii", 2.0, [0, float("nan"), 2])]:
        (d / f"{name}.png").write_bytes(b"read through its report")
        (d / f"{name}.json").write_text(json.dumps({"profile": {"R_mm": radii, "intensity_mw_cm2": [1, 2, 3]},
                                                    "design": {"radius_mm": radius}}))
    device = {"name": "test 96x72", "width_px": 96, "height_px": 72, "pixel_layout": "orthogonal"}
    base = {"schema": GEOMETRY, "homography_mm_to_px": H_DEVICE, "device": device,
            "reprojection": {}, "points": {}}
    camera = {"homography_mm_to_camera": H_CAMERA, "size_px": [640, 480], "photo": "nowhere.png"}
    geometries = {
        "g_camera": {**base, "camera": camera},
        "g_device_not_table": {**base, "device": 3},
        "g_other_device": {**base, "device": {**device, "width_px": 912}},
        "g_singular": {**base, "homography_mm_to_px": [[0.0] * 3] * 3},
        "g_huge": {**base, "homography_mm_to_px": [[1e300, 0, 0], [0, 1e300, 0], [0, 0, 1]]},
        "g_text": {**base, "homography_mm_to_px": "abc"},
        "g_camera_singular": {**base, "camera": {**camera, "homography_mm_to_camera": [[0.0] * 3] * 3}},
        "g_camera_shape": {**base, "camera": {**camera, "homography_mm_to_camera": [[1.0]]}},
        "g_camera_photo_number": {**base, "camera": {**camera, "photo": 3}},
    }
    for name, body in geometries.items():
        (d / f"{name}.json").write_text(json.dumps(body))
    demo = json.loads((ROOT / "maskgen" / "data" / "demo_calibration.json").read_text())
    for name, change in {"cal_bits": ("bits", 99), "cal_measured": ("measured_in", "sideways"),
                         "cal_part": (None, 3)}.items():
        body = json.loads(json.dumps(demo))
        if change[0] is None:
            body["projector"] = change[1]
        else:
            body["projector"][change[0]] = change[1]
        (d / f"{name}.json").write_text(json.dumps(body))
    profiles = {"dev_zero_width": {"width_px": 0}, "dev_text_width": {"width_px": '"wide"'},
                "dev_nan_scale": {"mm_per_px": "nan"}, "dev_inf_pitch": {"pitch_um": "inf"},
                "dev_huge": {"width_px": 20000, "height_px": 20000},
                "dev_min_over_max": {"min_exposure_us": 5000000},
                "dev_packing": {"packing": '"hdmi"'}, "dev_bits": {"bit_depths": "[0, 9]"},
                "dev_unknown": {"flux": 3}}
    for name, extra in profiles.items():
        write_profile(d / f"{name}.toml", 96, 72, **{"mm_per_px": 0.25, **extra})
    csvs = {"text": "grey,intensity_mw_cm2\n0,a\n255,b\n", "header_only": "grey,intensity_mw_cm2\n",
            "nan": "grey,intensity_mw_cm2\n0,nan\n128,5\n255,10\n",
            "inf": "grey,intensity_mw_cm2\n0,1\n128,inf\n255,10\n",
            "negative": "grey,intensity_mw_cm2\n0,1\n128,-5\n255,10\n",
            "huge": "".join(["grey,intensity_mw_cm2\n"] + [f"{g},{g}\n" for g in range(0, 250, 30)]
                            + ["255,1e308\n"]),
            "negative_grey": "grey,intensity_mw_cm2\n0,1\n-5,5\n255,10\n",
            "grey_beyond_16_bit": "grey,intensity_mw_cm2\n0,1\n128,5\n99999,10\n",
            "columns": "a,b\n1,2\n", "ragged": "grey,intensity_mw_cm2\n0,1,3\n128,5\n",
            "three_levels": "grey,intensity_mw_cm2\n0,1\n128,5\n255,10\n",
            "falling": "".join(["grey,intensity_mw_cm2\n"] + [f"{g},{100 - g / 4}\n" for g in range(0, 256, 32)]),
            "flat": "".join(["grey,intensity_mw_cm2\n"] + [f"{g},5\n" for g in range(0, 256, 32)]),
            "all_dark": "".join(["grey,intensity_mw_cm2\n"] + [f"{g},0\n" for g in range(0, 256, 32)]),
            "nanowatts": "".join(["grey,intensity_mw_cm2\n"] + [f"{g},{g * 1e-300}\n" for g in range(0, 256, 32)])}
    for name, text in csvs.items():
        (d / f"{name}.csv").write_text(text)
    (d / "existing.json").write_text("{not json")
    return d


def invoke(folder: Path, *args):
    return CliRunner().invoke(cli, [str(a).replace("@", f"{folder}/") for a in args],
                              catch_exceptions=True)


def assert_one_line(res, needle: str) -> str:
    crashed = res.exception is not None and not isinstance(res.exception, SystemExit)
    assert not crashed, f"traceback: {res.exception!r}"
    lines = res.stderr.strip().splitlines()
    assert res.exit_code == 2, (res.exit_code, res.output)
    assert len(lines) == 1 and lines[0].startswith("maskgen: error:"), res.stderr
    assert "Traceback" not in res.output
    assert needle in lines[0], lines[0]
    return lines[0]


#: (options, text the one line must contain); '@' is the lab folder.
FRAMES_CASES = [
    # SOURCE
    (["@missing.toml", "--exposure", 1], "design @missing.toml: no such file"),
    (["@adir"], "Invalid value for 'SOURCE': File '@adir' is a directory"),
    (["@notimg.png", "--exposure", 1], "sidecar report notimg.json"),
    (["@cap.png", "--exposure", 1], "@cap.json: not valid JSON"),
    (["@empty.csv", "--exposure", 1], "design @empty.csv: use a template"),
    (["@cap_huge.png"], "cap_huge: radius=1e+308 must be a number in (0, 10000] mm"),
    (["@cap_nan.png"], "cap_nan: radius=nan must be a number in (0, 10000] mm"),
    (["@cap_radii.png"], "cap_radii: radial profile needs >= 2 finite, increasing radii"),
    (["@bad.toml", "--exposure", 1], "@bad.toml"),
    # --device
    (["--device", "nope"], "device 'nope' is neither a profile"),
    (["--device", "@missing.toml"], "no such device profile"),
    (["--device", "@adir"], "adir"),
    (["--device", "@bad.toml"], "not valid TOML"),
    (["--device", "@notimg.png"], "not valid TOML"),
    (["--device", "@dev_zero_width.toml"], "width_px=0 must be an integer in [8, 20000]"),
    (["--device", "@dev_text_width.toml"], "width_px='wide' must be an integer"),
    (["--device", "@dev_nan_scale.toml"], "mm_per_px=nan must be a number in (0, 100]"),
    (["--device", "@dev_inf_pitch.toml"], "pitch_um=inf must be a number in (0, 1000]"),
    (["--device", "@dev_huge.toml"], "400000000 mirrors; at most 33177600"),
    (["--device", "@dev_min_over_max.toml"], "min_exposure_us=5000000 must be an integer in [1, 2000000]"),
    (["--device", "@dev_packing.toml"], "packing='hdmi' must be one of"),
    (["--device", "@dev_bits.toml"], "bit_depths=[0, 9] must be a list of integers in [1, 8]"),
    (["--device", "@dev_unknown.toml"], "unknown key(s) flux"),
    # --geometry
    (["--geometry", "@missing.json"], "geometry @missing.json: no such file"),
    (["--geometry", "@adir"], "geometry @adir: not a file"),
    (["--geometry", "@bad.json"], "not valid JSON"),
    (["--geometry", "@corrupt.png"], "not valid JSON"),
    (["--geometry", "@other.json"], "not a projector geometry calibration"),
    (["--geometry", "@g_device_not_table.json"], "was fitted for None, not test 96x72"),
    (["--geometry", "@g_other_device.json"], "was fitted for 'test 96x72', not test 96x72"),
    (["--geometry", "@g_singular.json"], "singular"),
    (["--geometry", "@g_huge.json"], "ill-conditioned"),
    (["--geometry", "@g_text.json"], "malformed projector geometry calibration"),
    (["--geometry", "@g_camera_singular.json"], "camera homography"),
    (["--geometry", "@g_camera_shape.json"], "malformed projector geometry calibration"),
    (["--geometry", "@g_camera_photo_number.json", "--preview"], "camera photo=3 must be a file name"),
    # --calibration
    (["--calibration", "@missing.json"], "calibration='@missing.json': no such file"),
    (["--calibration", "@adir"], "adir"),
    (["--calibration", "@bad.json"], "not valid JSON"),
    (["--calibration", "@corrupt.png"], "not valid JSON"),
    (["--calibration", "@other.json"], "not a maskgen calibration file"),
    (["--calibration", "@cal_bits.json"], "bits=99 must be 8 or 16"),
    (["--calibration", "@cal_measured.json"], "measured_in='sideways' must be one of video, patterns"),
    (["--calibration", "@cal_part.json"], "malformed calibration"),
    # --flat
    (["--flat", "@missing.png"], "flat @missing.png: no such file"),
    (["--flat", "@adir"], "flat @adir: not a readable image"),
    (["--flat", "@notimg.png"], "flat @notimg.png: not a readable image"),
    (["--flat", "@corrupt.png"], "flat @corrupt.png: not a readable image"),
    (["--flat", "@empty.csv"], "flat @empty.csv: not a readable image"),
    (["--flat", "@dark.png"], "the flat-field image is dark everywhere"),
    (["--flat", "@small.png"], "give a 96 x 72 px image in projector pixels"),
    # --flat-smooth
    (["--flat-smooth", -1], "'--flat-smooth': -1.0 is not in the range 0.0<=x<=100.0"),
    (["--flat-smooth", "nan"], "'--flat-smooth': nan is not a finite number"),
    (["--flat-smooth", "inf"], "'--flat-smooth': inf is not in the range"),
    (["--flat-smooth", 1e308], "'--flat-smooth': 1e+308 is not in the range"),
    (["--flat-smooth", "x"], "'--flat-smooth': 'x' is not a valid float"),
    # --mode, --bits, --dither, --supersample, --led
    (["--mode", "foo"], "'--mode': 'foo' is not one of"),
    (["--mode", "grey", "--bits", 4], "bits=4 needs mode 'bitplanes'"),
    (["--bits", 0], "bits=0 is not a bit depth test 96x72 takes; allowed: 1, 2"),
    (["--bits", -1], "bits=-1 is not a bit depth"),
    (["--bits", 9], "bits=9 is not a bit depth"),
    (["--bits", 10**15], "bits=1000000000000000 is not a bit depth"),
    (["--bits", "1e3"], "'--bits': '1e3' is not a valid integer"),
    (["--dither", "foo"], "'--dither': 'foo' is not one of"),
    (["--dither", "diffusion"], "dither='diffusion' makes 1-bit frames; bits=8"),
    (["--mode", "dither", "--dither", "none"], "mode 'dither' needs dither 'ordered' or 'diffusion'"),
    (["--supersample", 0], "supersample=0 must be an integer in [1, 8]"),
    (["--supersample", 100], "supersample=100 must be an integer in [1, 8]"),
    (["--supersample", "x"], "'--supersample': 'x' is not a valid integer"),
    (["--led", ""], "--led '' must be a non-empty light-source name"),
    # --exposure, --dose, --intensity
    (["--exposure", 0], "'--exposure': 0.0 is not in the range 0.0<x<=1000000.0"),
    (["--exposure", -1], "'--exposure': -1.0 is not in the range"),
    (["--exposure", "nan"], "'--exposure': nan is not a finite number"),
    (["--exposure", "inf"], "'--exposure': inf is not in the range"),
    (["--exposure", 1e308], "'--exposure': 1e+308 is not in the range"),
    (["--exposure", 2e6], "'--exposure': 2000000.0 is not in the range"),
    (["--exposure", "x"], "'--exposure': 'x' is not a valid float"),
    (["--exposure", 1e-300], "below test 96x72's minimum of 100 us"),
    (["--dose", 5], "dose_mj_cm2 needs intensities in mW/cm2"),
    (["--dose", 0], "'--dose': 0.0 is not in the range x>0.0"),
    (["--dose", "nan"], "'--dose': nan is not a finite number"),
    (["--dose", 1e308, "--calibration", "demo"], "dose_mj_cm2=1e+308 at 129.854 mW/cm2 needs"),
    (["--dose", 5, "--intensity", 1e-300, "--calibration", "demo"], "needs 5e+300 s; an exposure must be in (0, 1e+06] s"),
    (["--dose", 5, "--exposure", 5], "give exposure_s or dose_mj_cm2, not both"),
    (["--intensity", 0], "'--intensity': 0.0 is not in the range x>0.0"),
    (["--intensity", "inf"], "'--intensity': inf is not a finite number"),
    (["--intensity", 1e308, "--calibration", "demo"], "asks for 1e+308 mW/cm2 but the usable maximum is 129.854"),
    (["--intensity", 1e-300, "--calibration", "demo"], "a lit intensity of 1e-300 mW/cm2 lights no mirror"),
    # --offset, --rotation, --reset, --wait, --max-pattern-exposure
    (["--offset", "a,b"], "--offset 'a,b' must be x,y in mm, each in [-10000, 10000]"),
    (["--offset", "1"], "--offset '1' must be x,y in mm"),
    (["--offset", "1,2,3"], "--offset '1,2,3' must be x,y in mm"),
    (["--offset", "nan,0"], "--offset 'nan,0' must be x,y in mm"),
    (["--offset", "1e308,0"], "--offset '1e308,0' must be x,y in mm"),
    (["--offset", "100,0"], "leaves the 96 x 72 px projector field"),
    (["--rotation", "nan"], "'--rotation': nan is not a finite number in the range -360.0<=x<=360.0"),
    (["--rotation", 1e308], "'--rotation': 1e+308 is not in the range"),
    (["--rotation", "x"], "'--rotation': 'x' is not a valid float"),
    (["--reset", -1], "'--reset': -1.0 is not in the range 0.0<=x<=1000000.0"),
    (["--reset", 1e308], "'--reset': 1e+308 is not in the range"),
    (["--reset", 1e-300], "an exposure of 1 us is below"),
    (["--wait", "nan"], "'--wait': nan is not a finite number"),
    (["--wait", 1e308], "'--wait': 1e+308 is not in the range"),
    (["--max-pattern-exposure", 0], "'--max-pattern-exposure': 0 is not in the range x>=1"),
    (["--max-pattern-exposure", "1e3"], "'--max-pattern-exposure': '1e3' is not a valid integer"),
    (["--max-pattern-exposure", 10**30], "exceeds test 96x72's limit of 2000000 us"),
    (["--max-pattern-exposure", 50], "beyond the 50 us per-pattern limit; use fewer bits"),
    # --set
    (["--set", "size"], "--set 'size' must be KEY=VALUE"),
    (["--set", "=3"], "--set '=3' must be KEY=VALUE"),
    (["--set", "size=abc"], "size='abc' must be a length in mm in (0, 10000]"),
    (["--set", "size=-1"], "size=-1 must be a length in mm"),
    (["--set", "size=nan"], "size=nan must be a length in mm"),
    (["--set", "size=1e308"], "size=1e+308 must be a length in mm"),
    (["--set", "colour=3"], "set colour: not a key of pattern 'cone'"),
    # --out, --preview, --photo
    (["--out", "@notimg.png"], "'--out': Directory '@notimg.png' is a file"),
    (["--preview"], "--preview needs --geometry from a camera calibration"),
    (["--preview", "--geometry", "@g_camera.json"], "@nowhere.png: no such file"),
    (["--preview", "--geometry", "@g_camera.json", "--photo", "@corrupt.png"], "not a readable image"),
    (["--preview", "--geometry", "@g_camera.json", "--photo", "@adir"], "not a readable image"),
]


def _frames_args(args):
    source = [] if args and str(args[0]).startswith("@") else [CONE, "--set", "size=6"]
    options = list(args)
    defaults = {"--device": "@dev.toml", "--exposure": 2}
    for flag, value in defaults.items():
        if flag not in options and not (flag == "--exposure" and "--dose" in options):
            options += [flag, value]
    return ["frames", *source, *options]


@pytest.mark.parametrize("args,needle", FRAMES_CASES, ids=[" ".join(map(str, a)) for a, _ in FRAMES_CASES])
def test_frames_bad_input_is_one_line(lab, tmp_path, args, needle):
    out = tmp_path / "f"
    argv = _frames_args(args)
    if "--out" not in argv:
        argv += ["--out", out]
    assert_one_line(invoke(lab, *argv), needle.replace("@", f"{lab}/"))
    assert not out.exists()


def _sequence(lab: Path, tmp: Path, header: str, step: str) -> Path:
    path = tmp / "seq.toml"
    path.write_text(f'device = "{lab}/dev.toml"\n{header}\n[[step]]\ndesign = "{CONE}"\n'
                    f"set = {{ size = 6.0 }}\n{step}\n")
    return path


#: (header lines, step lines, text of the one line) for sequence files.
SEQUENCE_CASES = [
    ("", "exposure_s = 1e308", "step 1: exposure_s=1e+308 must be a number in (0, 1e+06] s"),
    ("", "exposure_s = inf", "exposure_s=inf must be a number in (0, 1e+06] s"),
    ("", "exposure_s = nan", "exposure_s=nan must be a number"),
    ("", 'exposure_s = "5"', "exposure_s='5' must be a number"),
    ("", "exposure_s = 0", "exposure_s=0 must be a number in (0, 1e+06] s"),
    ("", "exposure_s = 5\nwait_s = 1e308", "wait_s=1e+308 must be a number in [0, 1e+06] s"),
    ("", "exposure_s = 5\nreset_s = -1", "reset_s=-1 must be a number in [0, 1e+06] s"),
    ("", "exposure_s = 5\nrotation_deg = 1e308", "rotation_deg=1e+308 must be a number in [-360, 360] deg"),
    ("", "exposure_s = 5\noffset_mm = [1e308, 0]", "offset_mm=1e+308 must be a number in [-10000, 10000] mm"),
    ("", "exposure_s = 5\noffset_mm = 3", "offset_mm=3 must be [x, y] in mm"),
    ("", 'exposure_s = 5\noffset_mm = ["a", 0]', "offset_mm='a' must be a number"),
    ("", "exposure_s = 5\nmax_pattern_exposure_us = 1e6", "max_pattern_exposure_us=1000000.0 must be an integer >= 1 us"),
    ("", "exposure_s = 5\nmax_pattern_exposure_us = 0", "max_pattern_exposure_us=0 must be an integer >= 1 us"),
    ("", 'exposure_s = 5\nreset_led = ""', "reset_led='' must be a non-empty string"),
    ("", "exposure_s = 5\ncolour = 3", "step 1: unknown key(s) colour"),
    ("", "dose_mj_cm2 = 5", "dose_mj_cm2 needs intensities in mW/cm2"),
    ('calibration = "demo"', "dose_mj_cm2 = 1e308", "dose_mj_cm2=1e+308 at 129.854 mW/cm2 needs"),
    ('calibration = "demo"', "exposure_s = 5\nintensity_mw_cm2 = 1e-300", "lights no mirror"),
    ("bits = 0", "exposure_s = 5", "bits=0 is not a bit depth"),
    ("bits = 1e3", "exposure_s = 5", "bits=1000.0 must be an integer"),
    ("supersample = 100", "exposure_s = 5", "supersample=100 must be an integer in [1, 8]"),
    ('mode = "foo"', "exposure_s = 5", "mode='foo' must be one of bitplanes, grey, dither"),
    ('dither = "foo"', "exposure_s = 5", "dither='foo' must be one of none, ordered, diffusion"),
    ("mode = 3", "exposure_s = 5", "mode=3 must be a non-empty string"),
    ('flat = "nope.png"', "exposure_s = 5", "nope.png: no such file"),
    ('geometry = "nope.json"', "exposure_s = 5", "nope.json: no such file"),
    ('calibration = "nope.json"', "exposure_s = 5", "nope.json'"),
    ("led = 3", "exposure_s = 5", "led=3 must be a non-empty string"),
    ("colour = 3", "exposure_s = 5", "unknown key(s) colour; allowed: device"),
]


@pytest.mark.parametrize("header,step,needle", SEQUENCE_CASES,
                         ids=[f"{h} {s}".strip().replace("\n", " ") for h, s, _ in SEQUENCE_CASES])
def test_sequence_bad_values_are_one_line(lab, tmp_path, header, step, needle):
    seq = _sequence(lab, tmp_path, header, step)
    assert_one_line(invoke(lab, "frames", seq, "--out", tmp_path / "f"), needle)
    assert not (tmp_path / "f").exists()


@pytest.mark.parametrize("body,needle", [
    ("x = = 1", "not valid TOML"),
    ('device = "dev.toml"\nstep = 3\n', "a sequence needs at least one [[step]] table"),
    ('device = "dev.toml"\nstep = [1]\n', "step 1: must be a table"),
    ('device = "dev.toml"\n[[step]]\nexposure_s = 1\n', "needs design ="),
    ('device = "dev.toml"\n[[step]]\ndesign = "adir"\nexposure_s = 1\n', "design"),
])
def test_malformed_sequence_files_are_one_line(lab, tmp_path, body, needle):
    seq = tmp_path / "seq.toml"
    seq.write_text(body)
    assert_one_line(invoke(lab, "frames", seq, "--out", tmp_path / "f"), needle)


#: calibrate projector: (arguments after the CSV, text of the one line); '@' is the lab folder.
CALIBRATE_CASES = [
    (["@missing.csv"], "@missing.csv: no such file"),
    (["@adir"], "Invalid value for 'CSV': File '@adir' is a directory"),
    (["@empty.csv"], "empty.csv: no header line"),
    (["@header_only.csv"], "header_only.csv: no data rows after the header"),
    (["@text.csv"], "text.csv line 2, column intensity_mw_cm2: 'a' is not a number"),
    (["@nan.csv"], "'nan' is not a finite number"),
    (["@inf.csv"], "'inf' is not a finite number"),
    (["@negative.csv"], "intensity_mw_cm2=-5 must be >= 0"),
    (["@huge.csv"], "intensity_mw_cm2=1e+308 must be <= 100000"),
    (["@negative_grey.csv"], "grey=-5 must be >= 0"),
    (["@grey_beyond_16_bit.csv"], "grey=99999 is beyond the 16-bit full scale 65535"),
    (["@columns.csv"], "missing column 'grey'"),
    (["@ragged.csv"], "3 fields but the header has 2 columns"),
    (["@three_levels.csv"], "3 distinct grey levels"),
    (["@falling.csv"], "intensity_mw_cm2 does not rise with grey"),
    (["@flat.csv"], "intensity_mw_cm2 does not rise with grey"),
    (["@all_dark.csv"], "every intensity_mw_cm2 is 0"),
    (["@nanowatts.csv"], "is below 1e-06 mW/cm2"),
    (["@notimg.png"], "missing column 'grey'"),
    (["@corrupt.png"], "missing column 'grey'"),
    (["@good.csv", "--model", "foo"], "'--model': 'foo' is not one of 'table', 'gamma'"),
    (["@good.csv", "--bits", "12"], "'--bits': '12' is not one of '8', '16'"),
    (["@grey_beyond_16_bit.csv", "--bits", "8"], "grey=99999 is beyond the 8-bit full scale 255"),
    (["@good.csv", "--measured-in", "sideways"], "'--measured-in': 'sideways' is not one of"),
    (["@good.csv", "--wavelength", -1], "wavelength_nm=-1.0 must be a finite number > 0"),
    (["@good.csv", "--wavelength", 0], "wavelength_nm=0.0 must be a finite number > 0"),
    (["@good.csv", "--wavelength", "nan"], "wavelength_nm=nan must be a finite number"),
    (["@good.csv", "--wavelength", "inf"], "wavelength_nm=inf must be a finite number"),
    (["@good.csv", "--wavelength", 1e308], "wavelength_nm=1e+308 must be a finite number > 0 and <= 100000"),
    (["@good.csv", "--wavelength", "x"], "'--wavelength': 'x' is not a valid float"),
    (["@good.csv", "--date", "someday"], "date='someday' must be an ISO date"),
    (["@good.csv", "--date", "2026-13-45"], "date='2026-13-45' must be an ISO date"),
    (["@good.csv", "--plot", "@adir"], "--plot @adir: must name a .png file"),
    (["@good.csv", "--plot", "@plot.txt"], "--plot @plot.txt: must name a .png file"),
]


@pytest.mark.parametrize("args,needle", CALIBRATE_CASES, ids=[" ".join(map(str, a)) for a, _ in CALIBRATE_CASES])
def test_calibrate_projector_bad_input_is_one_line(lab, tmp_path, args, needle):
    (lab / "good.csv").write_bytes(GOOD_CSV.read_bytes())
    out = tmp_path / "cal.json"
    assert_one_line(invoke(lab, "calibrate", "projector", *args, "--out", out), needle.replace("@", f"{lab}/"))
    assert not out.exists()


@pytest.mark.parametrize("out,needle", [
    ("@adir", "'--out': File '@adir' is a directory"),
    ("@existing.json", "existing.json: not valid JSON"),
    ("@other.json", "not a maskgen calibration file"),
    ("@notimg.png/cal.json", "notimg.png"),
])
def test_calibrate_projector_bad_out_is_one_line(lab, out, needle):
    (lab / "good.csv").write_bytes(GOOD_CSV.read_bytes())
    assert_one_line(invoke(lab, "calibrate", "projector", "@good.csv", "--out", out),
                    needle.replace("@", f"{lab}/"))


def test_calibrate_projector_refuses_to_replace_without_force(lab, tmp_path):
    (lab / "good.csv").write_bytes(GOOD_CSV.read_bytes())
    out = tmp_path / "cal.json"
    assert invoke(lab, "calibrate", "projector", "@good.csv", "--out", out).exit_code == 0
    assert_one_line(invoke(lab, "calibrate", "projector", "@good.csv", "--out", out),
                    "already holds a projector calibration; pass --force")


def test_cli_ranges_match_the_library():
    import maskgen.cli.frames as frames_cli
    from maskgen.projector import flatfield, sequence

    assert frames_cli.MAX_STEP_S == sequence.MAX_STEP_S
    assert frames_cli.MAX_OFFSET_MM == sequence.MAX_OFFSET_MM
    assert frames_cli.MAX_ROTATION_DEG == sequence.MAX_ROTATION_DEG
    assert frames_cli.MAX_SMOOTH_PX == flatfield.MAX_SMOOTH_PX
    assert math.isfinite(sequence.MAX_STEP_S * 1e6) and sequence.MAX_STEP_S * 1e6 < 2**63
