"""Memory limits found, budgets parsed, estimates refused before allocating (issue 10)."""
from __future__ import annotations

import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from maskgen import resources
from maskgen.errors import ResourceError


@pytest.mark.parametrize("text, value", [("512M", 512 << 20), ("4G", 4 << 30), ("1.5GiB", 3 << 29),
                                         ("800MB", 800 << 20), ("2t", 2 << 40),
                                         (str(300 << 20), 300 << 20)])
def test_sizes_parse_in_powers_of_1024(text, value):
    assert resources.parse_memory(text) == value


@pytest.mark.parametrize("text", ["lots", "-1G", "4 G B", "nan", "10M", "0"])
def test_bad_or_tiny_sizes_are_refused(text):
    with pytest.raises(ResourceError, match="max_memory="):
        resources.parse_memory(text)


def test_cgroup_limits_v2_and_v1_are_read(tmp_path):
    (tmp_path / "cgroup").write_text("0::/user.slice/job\n4:memory:/box\n")
    v2 = tmp_path / "fs" / "user.slice" / "job"
    v2.mkdir(parents=True)
    (v2 / "memory.max").write_text("2147483648\n")
    (tmp_path / "fs" / "user.slice" / "memory.max").write_text("max\n")
    v1 = tmp_path / "fs" / "memory"
    v1.mkdir(parents=True)
    (v1 / "memory.limit_in_bytes").write_text("9223372036854771712\n")  # v1's "no limit"
    (v1 / "box").mkdir()
    (v1 / "box" / "memory.limit_in_bytes").write_text("1073741824\n")
    found = resources._cgroup_limits(str(tmp_path / "cgroup"), str(tmp_path / "fs"))
    assert sorted((m.bytes, m.source.split(" (")[0]) for m in found) == [
        (1 << 30, "cgroup v1 memory.limit_in_bytes"), (2 << 30, "cgroup v2 memory.max")]


def test_ulimit_v_sets_the_default_budget():
    script = textwrap.dedent("""
        import resource
        resource.setrlimit(resource.RLIMIT_AS, (3 << 30, resource.RLIM_INFINITY))
        from maskgen import resources
        value, why = resources.default_budget()
        print(value, why)
    """)
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                         timeout=60, check=True).stdout
    value, why = out.split(" ", 1)
    assert "RLIMIT_AS (ulimit -v 3145728 kB)" in why
    assert 0 < int(value) < 0.8 * (3 << 30)


def test_require_refuses_over_the_budget_with_the_advice():
    with resources.memory_budget("256M"):
        assert resources.budget()[0] == 256 << 20
        with pytest.raises(ResourceError, match=r"a big thing needs about .* over the 256 MiB "
                                                r"budget \(--max-memory 256M\); make it smaller, "
                                                r"or raise it with maskgen --max-memory"):
            resources.require("a big thing", 1e12, "make it smaller")
    assert resources.budget() == resources.default_budget()


def test_an_output_larger_than_the_free_space_is_refused(tmp_path):
    with pytest.raises(ResourceError, match="would take .* free; nothing was written there"):
        resources.require_disk_space(tmp_path / "sub" / "x.png", 1 << 62)
    resources.require_disk_space(tmp_path / "x.png", 1000)


# -- the cases through the command line ------------------------------------------------
def _maskgen(tmp_path, *args, env=None):
    import os

    from click.testing import CliRunner

    from maskgen.cli.main import cli

    old = os.getcwd()
    os.chdir(tmp_path)
    try:
        return CliRunner(env=env).invoke(cli, [str(a) for a in args])
    finally:
        os.chdir(old)


def test_relax_mesh_too_fine_is_refused_before_meshing(tmp_path):
    # --mesh-size 0.05 on a 20 mm cone needed > 8 GB and ended in a SuperLU traceback
    r = _maskgen(tmp_path, "--max-memory", "4G", "relax", "--mesh-size", "0.05", "--out", "s.ply",
                 "cone", "--lambda", "0.8", "--size", "20")
    assert r.exit_code == 2, r.output
    (line,) = r.stderr.strip().splitlines()
    assert "relaxing a mesh of about" in line and "over the 4 GiB budget" in line
    assert "use a larger --mesh-size" in line
    assert list(tmp_path.iterdir()) == []


def _room(mib: int) -> str:
    """A budget ``mib`` MiB above what this (test) process holds now."""
    return f"{max(resources.resident_bytes() // resources.MiB + mib, 256)}M"


def test_environment_budget_refuses_a_large_array(tmp_path):
    # 200 x 200 cells took 70 s and 461 MB: ~320 MB over what is resident
    r = _maskgen(tmp_path, "array", "--nx", 200, "--ny", 200, "--out", "a.svg",
                 env={"MASKGEN_MAX_MEMORY": _room(100)})
    assert r.exit_code == 2
    assert "an array of 200 x 200 cells needs about" in r.stderr and "--nx/--ny" in r.stderr
    assert not (tmp_path / "a.svg").exists()


def test_disk_map_and_samples_are_guarded(tmp_path):
    common = ["disk", "sphere", "--radius", 10, "--curvature-radius", 12, "--calibration", "demo",
              "--out", "d.png"]
    r = _maskgen(tmp_path, "--max-memory", _room(100), *common, "--dpi", 4800)  # ~690 MB map
    assert r.exit_code == 2 and "px map needs about" in r.stderr and "lower --dpi" in r.stderr
    r = _maskgen(tmp_path, *common, "--samples", 10_000_000)  # 9.7 GB and 103 s
    assert r.exit_code == 2 and "1000000" in r.stderr
    assert not Path(tmp_path / "d.png").exists()


def test_frames_estimate_grows_with_steps_patterns_and_grey_designs():
    one = resources.frames_bytes(1e6, [False], 0, 1)
    assert resources.frames_bytes(1e6, [False, False, False], 0, 1) > one
    assert resources.frames_bytes(1e6, [False], 8, 24) > one
    assert resources.frames_bytes(1e6, [True], 0, 1) > one
    assert resources.frames_bytes(2e6, [False], 0, 1) == pytest.approx(2 * one)


def test_frames_on_a_large_device_are_refused_before_rendering(tmp_path):
    # a 4K on/off frame: ~466 MiB estimated, ~340 MiB measured (bench/resources.py)
    template = Path(__file__).resolve().parents[1] / "templates" / "cone.toml"
    r = _maskgen(tmp_path, "--max-memory", _room(150), "frames", template, "--device", "generic-4k",
                 "--exposure", 60, "--out", "fr")
    assert r.exit_code == 2, r.output
    (line,) = r.stderr.strip().splitlines()
    assert "rendering 1 step(s) on the 3840 x 2160 px Generic 4K UHD projector needs about" in line
    assert "use a device profile with fewer pixels" in line and "--max-memory" in line
    assert list(tmp_path.iterdir()) == []


def test_photos_and_boards_are_refused_before_decoding(tmp_path):
    from PIL import Image

    Image.new("L", (6000, 6000)).save(tmp_path / "big.png")  # 36 Mpx: ~2.2 GB to work on
    profile = tmp_path / "dev.toml"
    profile.write_text((Path(__file__).resolve().parents[1] / "templates" / "devices" /
                        "generic-4k.toml").read_text().replace("3840", "7680").replace("2160", "4320"))
    r = _maskgen(tmp_path, "--max-memory", _room(100), "projector", "calibrate", "--device", profile,
                 "--board", "big.png", "--photo", "big.png", "--camera-mm-per-px", 0.01, "--out", "g.json")
    assert r.exit_code == 2, r.output
    (line,) = r.stderr.strip().splitlines()
    assert "reading 1 photo(s) (36 Mpx" in line and "fewer pixels" in line
    r = _maskgen(tmp_path, "--max-memory", _room(100), "projector", "checkerboard", "--device", profile,
                 "--out", "b.png")
    assert r.exit_code == 2 and "a 7680 x 4320 px checkerboard frame needs about" in r.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["big.png", "dev.toml"]


def test_design_estimate_adds_the_adjoint_values_maps_and_report():
    base = resources.design_bytes(1000, 36, map_pixels=0, error_map=False, report=False)
    assert base == pytest.approx(1.5 * resources.relax_bytes(1000) + 36_000)
    full = resources.design_bytes(1000, 36, map_pixels=1e6, error_map=True, report=True)
    assert full - base == pytest.approx(240e6 + 32 * resources.MiB + 1e6)


def test_design_is_refused_before_optimising(tmp_path):
    common = ["design", "bump", "--size", 20, "--calibration", "demo", "--max-iter", 1, "--out", "d.png"]
    # 20000 dpi on a 20 mm sheet: a 15748 x 15748 px map, ~60 GB to draw
    r = _maskgen(tmp_path, "--max-memory", "4G", *common, "--dpi", 20000)
    assert r.exit_code == 2, r.output
    (line,) = r.stderr.strip().splitlines()
    assert "designing on" in line and "20000 dpi map needs about" in line and "lower --dpi" in line
    # a height map is refused from its header, before it is decoded
    import struct
    import zlib

    def chunk(kind, data):
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))

    header = struct.pack(">IIBBBBB", 60_000, 60_000, 16, 0, 0, 0, 0)  # 3.6 Gpx, 16-bit grey
    (tmp_path / "huge.png").write_bytes(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", header)
                                        + chunk(b"IDAT", zlib.compress(b"\0" * 64)) + chunk(b"IEND", b""))
    r = _maskgen(tmp_path, "--max-memory", "4G", *common[:1], "huge.png", *common[2:],
                 "--height-scale", 1)
    assert r.exit_code == 2, r.output
    assert "reading the height map huge.png (3,600,000,000 px) needs about" in r.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["huge.png"]
