"""Mesh files: OBJ and PLY with each vertex's flat reference position kept.

OBJ: ``v x y z`` (deformed, mm), ``vt X Y`` (the reference position, mm -- not a
[0, 1] texture coordinate), ``f a/a b/b c/c``; scalar fields as comments.
PLY (binary little-endian): vertex properties ``x y z`` (deformed), ``ref_x ref_y``
(reference, mm), ``gauss_curvature`` (1/mm^2, NaN on the boundary), ``energy_density``
(energy per reference area); faces as uchar-counted int lists.  Property types use
the original PLY names (``double``, ``int``, ``uchar``, Turk 1994), the only ones
every reader knows (meshio and older tools refuse ``float64`` / ``int32`` / ``uint8``).
"""
from __future__ import annotations

import io

import numpy as np


def obj_bytes(x: np.ndarray, mesh, header: str = "") -> bytes:
    out = io.StringIO()
    for line in header.splitlines():
        out.write(f"# {line}\n")
    out.write("# v: deformed position (mm); vt: flat reference position (mm)\n")
    np.savetxt(out, x, fmt="v %.9g %.9g %.9g")
    np.savetxt(out, mesh.points, fmt="vt %.9g %.9g")
    f = mesh.faces + 1
    np.savetxt(out, np.column_stack([f[:, 0], f[:, 0], f[:, 1], f[:, 1], f[:, 2], f[:, 2]]),
               fmt="f %d/%d %d/%d %d/%d")
    return out.getvalue().encode()


def read_obj(data: bytes) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(deformed (N, 3), reference (N, 2), faces (F, 3)) from :func:`obj_bytes` output."""
    v, vt, f = [], [], []
    for line in data.decode().splitlines():
        if line.startswith("v "):
            v.append([float(t) for t in line.split()[1:4]])
        elif line.startswith("vt "):
            vt.append([float(t) for t in line.split()[1:3]])
        elif line.startswith("f "):
            f.append([int(t.split("/")[0]) - 1 for t in line.split()[1:4]])
    return np.array(v), np.array(vt), np.array(f, dtype=np.int64)


#: Vertex properties of the PLY file, in order (all ``double``).
_VERTEX_PROPERTIES = ("x", "y", "z", "ref_x", "ref_y", "gauss_curvature", "energy_density")


def ply_bytes(x: np.ndarray, mesh, gauss: np.ndarray, energy_density: np.ndarray,
              comment: str = "") -> bytes:
    n, m = len(x), len(mesh.faces)
    comments = "".join(f"comment {line}\n" for line in comment.splitlines())
    head = ("ply\nformat binary_little_endian 1.0\n" + comments
            + f"element vertex {n}\n"
            + "".join(f"property double {name}\n" for name in _VERTEX_PROPERTIES)
            + f"element face {m}\nproperty list uchar int vertex_indices\nend_header\n")
    vert = np.zeros(n, dtype=[("x", "<f8"), ("y", "<f8"), ("z", "<f8"), ("rx", "<f8"), ("ry", "<f8"),
                              ("k", "<f8"), ("e", "<f8")])
    vert["x"], vert["y"], vert["z"] = x.T
    vert["rx"], vert["ry"] = mesh.points.T
    vert["k"], vert["e"] = gauss, energy_density
    face = np.zeros(m, dtype=[("n", "u1"), ("i", "<i4", (3,))])
    face["n"], face["i"] = 3, mesh.faces
    return head.encode("ascii") + vert.tobytes() + face.tobytes()


def read_ply(data: bytes) -> dict:
    """The arrays written by :func:`ply_bytes` (a round-trip helper for tests)."""
    end = data.index(b"end_header\n") + len(b"end_header\n")
    header = data[:end].decode("ascii").splitlines()
    n = int(next(l for l in header if l.startswith("element vertex")).split()[-1])
    m = int(next(l for l in header if l.startswith("element face")).split()[-1])
    vdt = np.dtype([(k, "<f8") for k in _VERTEX_PROPERTIES])
    vert = np.frombuffer(data, dtype=vdt, count=n, offset=end)
    face = np.frombuffer(data, dtype=[("n", "u1"), ("i", "<i4", (3,))], count=m, offset=end + n * vdt.itemsize)
    return {"vertices": vert, "faces": face["i"].astype(np.int64)}
