import json
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from maskgen.relax.meshio_out import read_obj, read_ply

ROOT = Path(__file__).resolve().parents[2]


def test_relax_cone_all_outputs_and_report(run):
    res = run("relax", "--quality", "draft", "--out", "c.obj", "--out", "c.ply", "--out", "c.png",
              "--report", "cone", "--lambda", 0.8, "--size", 20)
    assert res.exit_code == 0, res.output
    rep = json.loads(Path("c.json").read_text())
    for key in ("converged", "iterations", "wall_time_s", "vertices", "stretch_energy", "bend_energy",
                "final_gradient_norm", "measured", "model"):
        assert key in rep
    assert rep["converged"] and "pyramid" in rep["model"]
    est, err = rep["estimated_discretisation_error"], rep["shape_error"]
    assert 0 < est["max_mm"] < 0.05 * rep["length_mm"] and "interpolated" in est["method"]
    assert est["max_relative"] == pytest.approx(est["max_mm"] / rep["length_mm"])
    assert err["max_mm"] >= err["rms_mm"] > 0 and "isometry" in err["against"]
    assert rep["measured"]["tips"][0]["measured_deg"] == pytest.approx(35.994, rel=0.1)
    x, ref, faces = read_obj(Path("c.obj").read_bytes())
    ply = read_ply(Path("c.ply").read_bytes())
    assert len(x) == rep["vertices"] == len(ply["vertices"])
    np.testing.assert_allclose(ply["vertices"]["ref_x"], ref[:, 0], atol=1e-6)
    np.testing.assert_array_equal(ply["faces"], faces)
    assert np.abs(ref).max() == pytest.approx(10.0)  # reference kept in mm
    assert Image.open("c.png").size[0] > 100


def test_ply_reads_in_meshio(tmp_path):
    # standard PLY type names (double, int, uchar): meshio refuses float64/int32/uint8
    meshio = pytest.importorskip("meshio")
    from maskgen.relax.mesh import mesh_disk
    from maskgen.relax.meshio_out import ply_bytes

    mesh = mesh_disk(5.0, size=2.0, levels=0)
    x = np.column_stack([mesh.points * 0.9, np.hypot(*mesh.points.T)])
    gauss = np.linspace(0.0, 1.0, mesh.n_vertices)
    path = tmp_path / "s.ply"
    path.write_bytes(ply_bytes(x, mesh, gauss, 2 * gauss, "scene: disk\nline two"))
    read = meshio.read(path)
    np.testing.assert_array_equal(read.points, x)
    np.testing.assert_array_equal(read.cells_dict["triangle"], mesh.faces)
    np.testing.assert_array_equal(read.point_data["ref_x"], mesh.points[:, 0])
    np.testing.assert_array_equal(read.point_data["ref_y"], mesh.points[:, 1])
    np.testing.assert_array_equal(read.point_data["gauss_curvature"], gauss)


def test_relax_disk_and_isometry_model(run):
    res = run("relax", "--model", "isometry", "--quality", "draft", "--out", "s.ply", "--report",
              "disk", "sphere", "--radius", 10, "--curvature-radius", 7)
    assert res.exit_code == 0, res.output
    rep = json.loads(Path("s.json").read_text())
    assert rep["status"] == "isometry" and "isometry" in rep["model"]
    assert rep["measured"]["sphere_radius_mm"] == pytest.approx(7.0, rel=0.03)


def test_relax_template(run):
    res = run("relax", "--quality", "draft", "--out", "t.ply", ROOT / "templates/cone.toml")
    assert res.exit_code == 0, res.output


@pytest.mark.parametrize("args,needle", [
    (["relax"], "scene"),
    (["relax", "hexagon"], "hexagon"),
    (["relax", "--thickness", "-1", "cone"], "--thickness=-1"),
    (["relax", "--out", "x.stl", "cone"], ".stl"),
    (["relax", "cone", "--lambda", "-2"], "--lambda=-2"),
    (["relax", "--mesh-size", "0", "cone"], "--mesh-size=0"),
    (["relax", "--accuracy", "3x", "cone"], "--accuracy='3x'"),
    (["relax", "--accuracy", "80%", "cone"], "--accuracy=0.8"),
])
def test_relax_bad_input(run, args, needle):
    res = run(*args)
    assert res.exit_code == 2, res.output
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0], res.stderr
    assert not Path("output").exists()
