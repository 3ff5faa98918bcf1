r"""Triangle meshes from files (STL, OBJ, PLY, OFF, ...): walls and fluid fills in 3D.

Files are read by trimesh (https://trimesh.org), which merges duplicate
vertices and reports whether a mesh is closed (watertight).  A scene names a
mesh in two places:

* a boundary ``{kind: mesh, file, scale, offset}``: every triangle becomes a
  wall (:mod:`sphrun.boundaries`).  A closed convex mesh is a solid, its faces
  facing out, like the pivot: a particle that ends a step inside is pushed out
  through the nearest face, which closes the mesh's edges.  Any other mesh is
  a set of two-sided triangles the fluid cannot cross; at a sharp edge of such
  a mesh a particle whose crossing points fall just outside both faces slips
  through (the seams are closed only to 1e-9 relative), so split a non-convex
  solid into convex meshes where fluid hits its edges;
* a particle block ``{kind: mesh, file, ...}``: the lattice of spacing
  ``particles.spacing`` (points at lo + dx (i + 1/2) over the mesh's bounding
  box) kept where the point is inside the closed mesh.

Inside is decided by the generalised winding number (Jacobson, Kavan &
Sorkine-Hornung 2013, *Robust inside-outside segmentation using generalized
winding numbers*, ACM TOG 32(4)): :math:`w(\mathbf p) = \sum_t \Omega_t(\mathbf p) / 4\pi`
with each triangle's signed solid angle (Van Oosterom & Strackee 1983, IEEE
Trans. Biomed. Eng. 30)

.. math::

    \tan\frac{\Omega}{2} = \frac{\mathbf a \cdot (\mathbf b \times \mathbf c)}
        {abc + (\mathbf a\cdot\mathbf b)c + (\mathbf a\cdot\mathbf c)b + (\mathbf b\cdot\mathbf c)a},

a, b, c the vectors from p to the corners; w is 1 inside a closed, outward
oriented mesh and 0 outside, and a point counts as inside where |w| > 1/2.

A vertex is placed at ``scale * v + offset`` (metres).  Every wall is tested
against every particle each step, so a wall mesh is capped at
:data:`MAX_WALL_TRIANGLES` triangles (decimate a finer one first).
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Optional

import numpy as np

from .errors import ConfigError

MAX_WALL_TRIANGLES = 5000


@dataclass(frozen=True)
class Mesh:
    vertices: np.ndarray   # (V, 3), placed: scale * v + offset
    faces: np.ndarray      # (F, 3) vertex indices, degenerate faces dropped
    closed: bool           # watertight (every edge shared by two faces)
    convex: bool           # closed and convex: a solid the collision test can push particles out of
    normals: np.ndarray    # (F, 3) face normals, outward for a closed mesh

    @property
    def triangles(self) -> np.ndarray:
        """(F, 3, 3): each face's corners."""
        return self.vertices[self.faces]

    @property
    def volume(self) -> float:
        """The enclosed volume (closed meshes; signed by orientation, made positive)."""
        t = self.triangles
        return abs(float(np.einsum("ij,ij->i", t[:, 0], np.cross(t[:, 1], t[:, 2])).sum()) / 6.0)


_cache: dict[tuple, Mesh] = {}


def load_mesh(file: str, scale: float, offset: Optional[list[float]], source: str, key: str) -> Mesh:
    """Read and place a mesh file; a file that is missing, unreadable or holds no
    triangles is a ConfigError naming ``key``.  Cached by path, modification time
    and placement."""
    path = Path(file)
    try:
        stat = os.stat(path)
    except OSError as exc:
        raise ConfigError(source, key, f"cannot read {file} ({exc.strerror or exc})") from None
    ck = (str(path.resolve()), stat.st_mtime_ns, stat.st_size, float(scale), tuple(offset or ()))
    if ck in _cache:
        return _cache[ck]
    import trimesh

    try:
        m = trimesh.load(str(path), force="mesh", process=True)
    except Exception as exc:  # noqa: BLE001 - trimesh raises many kinds for a bad file
        raise ConfigError(source, key, f"cannot read {file} as a mesh ({type(exc).__name__}: {exc})") from None
    if not isinstance(m, trimesh.Trimesh) or len(m.faces) == 0:
        raise ConfigError(source, key, f"{file} holds no triangles")
    m.update_faces(m.nondegenerate_faces())
    m.remove_unreferenced_vertices()
    if m.is_watertight:
        m.fix_normals()  # consistent winding, normals outward
    v = np.asarray(m.vertices, float) * float(scale) + np.asarray(offset or [0.0, 0.0, 0.0], float)
    if not np.all(np.isfinite(v)):
        raise ConfigError(source, key, f"{file}: non-finite vertex coordinates")
    closed = bool(m.is_watertight)
    mesh = Mesh(v, np.asarray(m.faces, np.int64), closed, closed and bool(m.is_convex),
                np.asarray(m.face_normals, float))
    _cache[ck] = mesh
    return mesh


def winding_number(points: np.ndarray, triangles: np.ndarray, chunk: int = 2_000_000) -> np.ndarray:
    """The generalised winding number of a triangle soup at each point (P,): the sum
    of the triangles' signed solid angles over 4 pi (module docstring)."""
    points = np.asarray(points, float)
    out = np.zeros(points.shape[0])
    step = max(1, chunk // max(1, triangles.shape[0]))
    for s in range(0, points.shape[0], step):
        p = points[s:s + step, None, :]                        # (p, 1, 3)
        a, b, c = (triangles[None, :, k, :] - p for k in range(3))  # (p, F, 3)
        la, lb, lc = (np.linalg.norm(q, axis=2) for q in (a, b, c))
        num = np.einsum("pfk,pfk->pf", a, np.cross(b, c))
        den = (la * lb * lc + np.einsum("pfk,pfk->pf", a, b) * lc + np.einsum("pfk,pfk->pf", a, c) * lb
               + np.einsum("pfk,pfk->pf", b, c) * la)
        out[s:s + step] = 2.0 * np.arctan2(num, den).sum(axis=1) / (4.0 * np.pi)
    return out


_fills: dict[tuple, np.ndarray] = {}


def fill_points(mesh: Mesh, dx: float) -> np.ndarray:
    """The lattice points (pitch dx, offset dx/2 from the bounding box's lower
    corner) inside a closed mesh, in lattice order (x slowest).  Cached per mesh
    and spacing (a scene counts its particles before it builds them)."""
    key = (id(mesh), float(dx))
    if key not in _fills:
        _fills[key] = _fill(mesh, dx)
    return _fills[key]


def _fill(mesh: Mesh, dx: float) -> np.ndarray:
    lo, hi = mesh.vertices.min(axis=0), mesh.vertices.max(axis=0)
    # 1e-6: STL stores float32 coordinates, so a 0.4 m cube may measure 0.39999998 m
    axes = [lo[k] + dx * (np.arange(max(1, int(np.floor((hi[k] - lo[k]) / dx + 1e-6)))) + 0.5) for k in range(3)]
    x = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    return x[np.abs(winding_number(x, mesh.triangles)) > 0.5]
