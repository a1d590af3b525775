"""Every command's options at and beyond their ranges, NaN, inf, huge and tiny (issue 10).

Hypothesis draws a few option sets per command (derandomised, so a CI run is the same
run); each invocation goes through :func:`tests.fuzz.contract.check_invocation`.  In-range
values that would only make a command slow (thousands of cells, 400 Mpx rasters, fine
meshes) are drawn from the cheap end of their range; beyond-range values of every size
are drawn as they are, because those must be refused before any work.
"""
from __future__ import annotations

from hypothesis import HealthCheck, given, settings, strategies as st

from tests.fuzz.contract import check_invocation, sandbox

FUZZ = settings(max_examples=12, deadline=None, derandomize=True, database=None,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])

#: Values no numeric option accepts, or only some do.
HOSTILE = ["nan", "-nan", "inf", "-inf", "1e308", "-1e308", "1e-308", "0", "-0", "-1",
           "1e999", "abc", "", "0x10", "1_000"]


def number(low: float, high: float, *, beyond: bool = True) -> st.SearchStrategy[str]:
    """A float option value: in [low, high], at its ends, or hostile/beyond."""
    inside = st.floats(low, high, allow_nan=False).map(repr)
    ends = st.sampled_from([repr(low), repr(high)])
    if not beyond:
        return st.one_of(inside, ends)
    span = max(abs(high - low), 1.0)
    outside = st.sampled_from([repr(low - 1e-9 * span), repr(high + 1e-9 * span),
                               repr(high * 10 + 1), repr(-abs(low) - 1)])
    return st.one_of(inside, ends, outside, st.sampled_from(HOSTILE))


def count(low: int, high: int, cheap: int) -> st.SearchStrategy[str]:
    """An integer option value: cheap in-range, the range's ends beyond it, or hostile."""
    return st.one_of(st.integers(low, min(high, cheap)).map(str),
                     st.sampled_from([str(low - 1), str(high + 1), str(2 ** 63), "-1", "0",
                                      "1.5", "nan", "abc", ""]))


def options(spec: dict[str, st.SearchStrategy[str]], max_size: int = 4):
    """A few of ``spec``'s options, each with a drawn value, as a flat argument list."""
    names = st.lists(st.sampled_from(sorted(spec)), unique=True, max_size=max_size)
    return names.flatmap(lambda chosen: st.tuples(*(spec[n] for n in chosen)).map(
        lambda values: [a for n, v in zip(chosen, values) for a in (n, v)]))


MATERIAL = {"--lambda": number(0.3, 1.2), "--nu": number(0.0, 10.0)}
SHEET = {"--size": number(1.0, 60.0), "--width": number(1.0, 60.0), "--height": number(1.0, 60.0)}
RENDER = {"--dpi": number(10.0, 300.0), "--margin": number(0.0, 20.0),
          "--tone": st.sampled_from(["lit-clear", "lit-opaque", "grey"]),
          "--png-mode": st.sampled_from(["grey", "1bit", "2bit"]),
          "--min-feature": number(0.0, 1.0)}
OUTPUTS = st.sampled_from([["--out", "m.svg"], ["--out", "m.png"], ["--out", "m.dxf", "--report"],
                           ["--out", "m.gds", "--out", "m.svg"], ["--out", "m.svg", "--report", "m.svg"],
                           ["--out", "m.pdf"], []])


def _run(args):
    with sandbox() as folder:
        check_invocation(args, folder)


@FUZZ
@given(opts=options({**MATERIAL, **SHEET, **RENDER}), out=OUTPUTS,
       command=st.sampled_from(["cone", "anticone"]))
def test_cone_and_anticone(command, opts, out):
    _run([command, *opts, *out])


@FUZZ
@given(opts=options({**MATERIAL, **SHEET, "--nx": count(1, 200, 6), "--ny": count(1, 200, 6)}),
       out=OUTPUTS)
def test_array(opts, out):
    _run(["array", *opts, *out])


@FUZZ
@given(opts=options({**MATERIAL, **SHEET, "--teeth": count(1, 10_000, 40),
                     "--pitch": st.one_of(number(0.5, 10.0), st.sampled_from(["1e-4", "1e-9", "1e-6"])),
                     "--join": st.sampled_from(["zigzag", "straight", "wavy"]),
                     "--lit-side": st.sampled_from(["left", "right", "up"])}), out=OUTPUTS)
def test_bistrip(opts, out):
    _run(["bistrip", *opts, *out])


POINTS = st.sampled_from(["0,0 10,0 10,8 0,8 0,0", "0,0 10,3", "0,0", "a,b c,d", "0,0 nan,1",
                          "0,0 1e308,1e308 0,1", "0,0 1e6,0 1e6,1e6 0,0", "0,0;5,5;10,0", ""])


@FUZZ
@given(points=POINTS, opts=options({**MATERIAL, "--tooth": st.one_of(
           number(0.3, 3.0), st.sampled_from(["1e-6", "1e-3"])),
           "--corner-deg": number(0.0, 180.0), "--sheet": st.sampled_from(
               ["-1,-1,11,9", "0,0,0,0", "a", "1,2,3", "nan,0,1,1"]),
           "--lit-side": st.sampled_from(["inside", "outside", "left", "right", "up"]),
           "--path-index": count(0, 3, 3)}), out=OUTPUTS)
def test_snap(points, opts, out):
    _run(["snap", "--points", points, *opts, *out])


@FUZZ
@given(opts=options({**MATERIAL, "--angle-tol": number(0.0, 90.0), "--mismatch-tol": number(0.0, 1.0),
                     "--min-length": number(0.0, 1000.0),
                     "--json": st.sampled_from(["r.json", "m.svg", "sub/r.json"])}),
       force=st.booleans())
def test_check(opts, force):
    with sandbox() as folder:
        check_invocation(["bistrip", "--lambda", "0.8", "--out", "m.svg"], folder)
        check_invocation(["check", "m.svg", *opts, *(["--force"] if force else [])], folder)


DISK_TARGETS = st.sampled_from([["cone", "--lambda", "0.9"], ["cone", "--sin-alpha", "0.4"],
                                ["sphere", "--curvature-radius", "12"], ["cylinder", "--hole", "2"],
                                ["truncated-cone", "--hole", "2", "--sin-alpha", "0.5"],
                                ["negative-k", "--hole", "2", "--curvature-radius", "6"], ["sphere"]])


@FUZZ
@given(target=DISK_TARGETS, opts=options({
    "--radius": number(1.0, 20.0), "--hole": number(0.0, 5.0), "--nu": number(0.0, 10.0),
    "--lambda": number(0.5, 1.0), "--sin-alpha": number(0.0, 1.0),
    "--curvature-radius": number(5.0, 50.0), "--inner-lambda": number(0.5, 1.0),
    "--dpi": number(10.0, 200.0), "--samples": count(17, 1_000_000, 3000),
    "--bits": st.sampled_from(["8", "16", "12"]), "--margin": number(0.0, 5.0),
    "--dither": st.sampled_from(["none", "ordered", "diffusion", "blue"])}),
    extra=st.sampled_from([[], ["--clip"], ["--report"], ["--plot"], ["--report", "d.png"]]))
def test_disk(target, opts, extra):
    _run(["disk", *target, *opts, "--calibration", "demo", "--out", "d.png", *extra])


@settings(max_examples=6, deadline=None, derandomize=True, database=None,
          suppress_health_check=[HealthCheck.too_slow])
@given(opts=options({"--thickness": number(0.05, 1.0), "--mesh-size": st.one_of(
           number(4.0, 10.0), st.sampled_from(["1e-9", "0.001"])),
           "--tol": number(1e-6, 0.5), "--max-iter": count(1, 10_000, 2),
           "--seed": count(0, 2 ** 32 - 1, 10)}, max_size=3),
       model=st.sampled_from(["shell", "isometry"]))
def test_relax(opts, model):
    _run(["relax", "--quality", "draft", "--max-iter", "2", "--model", model, *opts,
          "--out", "s.ply", "cone", "--lambda", "0.8", "--size", "10"])


@FUZZ
@given(sets=st.lists(st.sampled_from(["lambda_par=0.8", "lambda_par=nan", "size=1e9", "size=-1",
                                      "nx=3", "nx=100000", "bogus=1", "nu=1600", "size='x'",
                                      "lambda_par=[1,2]", "=3", "size"]), max_size=3),
       name=st.sampled_from(["cone", "array", "bistrip", "nonesuch"]))
def test_build_templates_with_overrides(name, sets):
    _run(["build", name, *[a for s in sets for a in ("--set", s)], "--out", "out/"])


@FUZZ
@given(size=st.sampled_from(["256M", "1G", "64M", "lots", "0", "1e3G", "1.5GiB", "-2G"]),
       command=st.sampled_from([["cone", "--out", "m.svg"], ["array", "--nx", "20", "--ny", "20",
                                                              "--out", "a.svg"]]))
def test_max_memory(size, command):
    _run(["--max-memory", size, *command])


@__import__("pytest").mark.parametrize("opts", [
    ["--seed", "-1"], ["--seed", str(2 ** 63)], ["--max-iter", "0"], ["--max-iter", "1000000"],
    ["--mesh-size", "nan"], ["--mesh-size", "-1"], ["--mesh-size", "1e-9"], ["--thickness", "inf"],
    ["--thickness", "0"], ["--tol", "1"], ["--tol", "nan"], ["--quality", "best"]])
def test_relax_hostile_values_are_refused_before_any_work(opts):
    with sandbox() as folder:
        result = check_invocation(["relax", "--quality", "draft", *opts, "--out", "s.ply", "cone",
                                   "--size", "10"], folder)
        assert result.exit_code == 2


FRAMES = {"--exposure": number(1.0, 600.0), "--bits": count(1, 8, 8),
          "--supersample": count(1, 8, 2), "--flat-smooth": number(0.0, 100.0),
          "--rotation": number(-180.0, 180.0), "--offset": st.sampled_from(["0,0", "1,1", "nan,0", "1e9,0", "a"]),
          "--reset": number(0.0, 60.0), "--wait": number(0.0, 60.0),
          "--max-pattern-exposure": count(1, 10_000_000, 100_000),
          "--mode": st.sampled_from(["bitplanes", "grey", "dither", "video"]),
          "--device": st.sampled_from(["generic-1080p", "lcr4500", "nonesuch", "missing.toml"]),
          "--calibration": st.sampled_from(["demo", "missing.json"])}


@settings(max_examples=8, deadline=None, derandomize=True, database=None,
          suppress_health_check=[HealthCheck.too_slow])
@given(opts=options(FRAMES, max_size=3))
def test_frames(opts):
    from importlib import resources

    cone = resources.files("maskgen").joinpath("data/templates/cone.toml")
    text = cone.read_text() if cone.is_file() else "pattern = 'cone'\n"
    with sandbox({"cone.toml": text}) as folder:
        device = [] if "--device" in opts else ["--device", "generic-1080p"]
        exposure = [] if "--exposure" in opts else ["--exposure", "60"]
        check_invocation(["frames", "cone.toml", "--set", "size=10", *device, *exposure, *opts,
                          "--out", "fr"], folder)


@FUZZ
@given(opts=options({"--device": st.sampled_from(["vialux-xga", "generic-1080p", "x", ""]),
                     "--corners": st.sampled_from(["9x6", "2x2", "1x1", "0x0", "100x100", "axb", "9x"]),
                     "--square": number(1.0, 200.0)}, max_size=3))
def test_projector_checkerboard(opts):
    device = [] if "--device" in opts else ["--device", "vialux-xga"]
    _run(["projector", "checkerboard", *device, *opts, "--out", "board.png"])


@FUZZ
@given(name=st.sampled_from(["cone", "snap", "nonesuch", "../cone", "", "disk/sphere"]),
       dest=st.sampled_from([[], ["."], ["sub/"], ["x.toml"], ["/dev/null/x"]]), force=st.booleans())
def test_templates(name, dest, force):
    with sandbox() as folder:
        check_invocation(["templates"], folder)
        check_invocation(["templates", "copy", name, *dest, *(["--force"] if force else [])], folder)


@FUZZ
@given(opts=options({"--wavelength": number(200.0, 1000.0), "--temperature": number(-50.0, 200.0),
                     "--exposure": number(0.0, 3600.0), "--date": st.sampled_from(
                         ["2024-05-03", "yesterday", "2024-13-45", ""]),
                     "--model": st.sampled_from(["pchip", "hill", "table", "gamma", "lut"])}),
       kind=st.sampled_from(["material", "projector"]))
def test_calibrate_options(opts, kind):
    if kind == "projector":
        opts = [o for k, o in zip(opts[::2], zip(opts[::2], opts[1::2]))
                if k not in ("--temperature", "--exposure")]
        opts = [a for pair in opts for a in pair]
    data = {"material": "intensity_mw_cm2,lambda_par\n" + "".join(
                f"{i},{1 - 0.3 * i / (i + 40) + 0.002 * (-1) ** k}\n"
                for k, i in enumerate(range(0, 121, 10)) for _ in range(2)),
            "projector": "grey,intensity_mw_cm2\n" + "".join(
                f"{g},{100 * (g / 255) ** 2.2 + 0.05}\n" for g in range(0, 256, 16))}
    with sandbox({"d.csv": data[kind]}) as folder:
        check_invocation(["calibrate", kind, "d.csv", "--out", "cal.json", *opts], folder)
