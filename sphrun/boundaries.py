r"""Boundaries as walls: the numpy builder (paper section IV-D).

Every boundary of a scene (planes, boxes, polygons, finite walls, funnels,
pivots) is turned into *walls*: an oriented plane through ``point`` with unit
normal ``n`` pointing to the fluid side, optionally limited to a finite extent
(a segment in 2D, a planar convex polygon in 3D).  Closed convex obstacles
(pivots, convex polygons with the fluid outside) are *solids* whose faces point
outward.  :func:`build_walls` checks the geometry (degenerate, non-planar or
concave walls are config errors) and returns the struct-of-arrays
:class:`Walls` the compiled collision code (:mod:`sphrun.engine.collide`,
where the detection and response are described) reads.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np

from . import config as C
from .engine.state import WallArrays
from .errors import ConfigError

MAX_VERTS = 64


@dataclass
class Walls:
    """Struct-of-arrays wall set: the arrays of :class:`sphrun.engine.state.WallArrays`
    (shapes and meanings documented there), as the compiled collision code reads
    them, and ``owner``, the index of the config boundary each wall came from."""

    point: np.ndarray
    normal: np.ndarray
    nvert: np.ndarray
    verts: np.ndarray
    restitution: np.ndarray
    friction: np.ndarray
    two_sided: np.ndarray
    solid: np.ndarray
    exit_face: np.ndarray
    mirror_point: np.ndarray
    mirror_normal: np.ndarray
    image_map: np.ndarray
    image_shift: np.ndarray
    image_walls: np.ndarray
    owner: np.ndarray

    @property
    def count(self) -> int:
        return int(self.point.shape[0])

    def polygons(self, pad3: bool = False) -> list[np.ndarray]:
        """The finite walls' vertices (segments in 2D, polygons in 3D), in wall
        order; with ``pad3`` every vertex has three components (zeros past D)."""
        out = []
        for w in range(self.count):
            v = self.verts[w, : self.nvert[w]]
            if v.shape[0]:
                out.append(np.hstack([v, np.zeros((v.shape[0], 3 - v.shape[1]))]) if pad3 else v)
        return out

    def as_tuple(self) -> WallArrays:
        """The arrays the compiled collision code reads."""
        return WallArrays(*(getattr(self, name) for name in WallArrays._fields))


class _WallList:
    def __init__(self, dim: int, source: str):
        self.dim = dim
        self.source = source
        self.rows: list[tuple] = []
        self.solids = 0

    def new_solid(self) -> int:
        self.solids += 1
        return self.solids - 1

    def add(self, owner, point, normal, verts, resp, two_sided=False, solid=-1, mirror=False):
        normal = np.asarray(normal, dtype=float)
        normal = normal / np.linalg.norm(normal)
        verts = np.zeros((0, self.dim)) if verts is None else np.asarray(verts, dtype=float)
        self.rows.append((owner, np.asarray(point, float), normal, verts, resp.restitution,
                          resp.friction, two_sided, solid, mirror))

    def error(self, path, msg):
        raise ConfigError(self.source, path, msg)

    def build(self) -> Walls:
        d = self.dim
        w = len(self.rows)
        maxv = max([r[3].shape[0] for r in self.rows] + [1])
        out = Walls(
            point=np.zeros((w, d)), normal=np.zeros((w, d)), nvert=np.zeros(w, np.int64),
            verts=np.zeros((w, maxv, d)), restitution=np.zeros(w), friction=np.zeros(w),
            two_sided=np.zeros(w, np.int8), solid=np.full(w, -1, np.int64),
            exit_face=np.ones(w, np.int8),
            **mirror_images([(r[1], r[2]) for r in self.rows if r[8]], d),
            owner=np.zeros(w, np.int64),
        )
        for k, (owner, p, n, v, e, f, two, solid, _) in enumerate(self.rows):
            out.point[k] = p
            out.normal[k] = n
            out.nvert[k] = v.shape[0]
            out.verts[k, : v.shape[0]] = v
            out.restitution[k] = e
            out.friction[k] = f
            out.two_sided[k] = two
            out.solid[k] = solid
            out.owner[k] = owner
        # a solid's face lying on an infinite plane, facing it (a pivot standing on the
        # floor) is no way out: pushing a particle through it would put it behind the plane
        scale = max(1.0, float(np.abs(out.point).max())) if w else 1.0
        for k in range(w):
            if out.solid[k] < 0:
                continue
            for q in range(w):
                if out.nvert[q] == 0 and np.dot(out.normal[k], out.normal[q]) < -1 + 1e-9 \
                        and abs(np.dot(out.point[k] - out.point[q], out.normal[q])) <= 1e-9 * scale:
                    out.exit_face[k] = 0
        return out


def mirror_images(planes: list[tuple[np.ndarray, np.ndarray]], dim: int) -> dict[str, np.ndarray]:
    """The images the engine adds for mirror walls (points q, unit normals n): the
    reflection in each wall, x -> x - 2 ((x - q) . n) n, and the composition of
    the reflections in every two or three mutually perpendicular walls, so a
    particle in a box's corner sees its neighbours mirrored in both faces and
    across the corner: the images and the particles are then the scene repeated
    by the reflections, exactly (walls meeting at other angles get their single
    images only).  Arrays as WallArrays' mirror_* and image_* fields."""
    point = np.array([q for q, _ in planes], float).reshape(-1, dim)
    normal = np.array([n for _, n in planes], float).reshape(-1, dim)
    maps, shifts, walls = [], [], []
    for size in range(1, min(dim, 3) + 1):
        for combo in itertools.combinations(range(len(planes)), size):
            if any(abs(float(np.dot(normal[a], normal[b]))) > 1e-12 for a, b in itertools.combinations(combo, 2)):
                continue
            A = np.eye(dim)
            b = np.zeros(dim)
            for w in combo:  # reflections in perpendicular planes commute
                R = np.eye(dim) - 2.0 * np.outer(normal[w], normal[w])
                A = R @ A
                b = R @ b + 2.0 * float(np.dot(point[w], normal[w])) * normal[w]
            maps.append(A)
            shifts.append(b)
            walls.append(list(combo) + [-1] * (3 - size))
    return {"mirror_point": point, "mirror_normal": normal,
            "image_map": np.array(maps, float).reshape(-1, dim, dim),
            "image_shift": np.array(shifts, float).reshape(-1, dim),
            "image_walls": np.array(walls, np.int64).reshape(-1, 3)}


def _segment(wl: _WallList, owner, path, a, b, normal_hint, resp, two_sided, solid=-1):
    a = np.asarray(a, float)
    b = np.asarray(b, float)
    t = b - a
    length = float(np.linalg.norm(t))
    if length == 0.0 or not math.isfinite(length):
        wl.error(path, "degenerate segment (two identical vertices)")
    n = np.array([-t[1], t[0]]) / length
    if normal_hint is not None and np.dot(n, normal_hint) < 0:
        n = -n
    wl.add(owner, a, n, [a, b], resp, two_sided, solid)


def _polygon3(wl: _WallList, owner, path, verts, normal_hint, resp, two_sided, solid=-1, normal_path=None):
    """A planar convex 3D polygon; vertices are reordered to run counter-clockwise about n.

    ``normal_hint`` picks the side the normal points to; when ``normal_path`` is
    given (a user's normal) it must also be perpendicular to the plane.
    """
    v = np.asarray(verts, float)
    if v.shape[0] > MAX_VERTS:
        wl.error(path, f"at most {MAX_VERTS} vertices per wall")
    # Newell's method: robust polygon normal
    n = np.zeros(3)
    for k in range(v.shape[0]):
        p, q = v[k], v[(k + 1) % v.shape[0]]
        n += np.array([(p[1] - q[1]) * (p[2] + q[2]), (p[2] - q[2]) * (p[0] + q[0]),
                       (p[0] - q[0]) * (p[1] + q[1])])
    size = float(np.ptp(v, axis=0).max())
    nn = float(np.linalg.norm(n))
    if size == 0.0 or nn <= 1e-12 * size * size:
        wl.error(path, "degenerate polygon (zero area or collinear vertices)")
    n /= nn
    dist = np.abs((v - v[0]) @ n)
    if dist.max() > 1e-9 * size:
        wl.error(path, f"vertices are not coplanar (off the plane by {dist.max():.3g})")
    for k in range(v.shape[0]):
        e = v[(k + 1) % v.shape[0]] - v[k]
        f = v[(k + 2) % v.shape[0]] - v[(k + 1) % v.shape[0]]
        if np.dot(np.cross(e, f), n) < -1e-12 * size * size:
            wl.error(path, "polygon must be convex (split a concave wall into convex ones)")
    if normal_hint is not None:
        hint = np.asarray(normal_hint, float)
        if normal_path is not None:
            if np.linalg.norm(hint) == 0:
                wl.error(normal_path, "must be non-zero")
            if abs(np.dot(hint, n)) < 0.999 * np.linalg.norm(hint):
                wl.error(normal_path, "must be perpendicular to the wall's plane")
        if np.dot(hint, n) < 0:
            n = -n
            v = v[::-1]
    wl.add(owner, v[0], n, v, resp, two_sided, solid)


def _convex2(v: np.ndarray) -> bool:
    """Is the closed 2D polygon convex?"""
    e = np.roll(v, -1, axis=0) - v
    cross = e[:, 0] * np.roll(e, -1, axis=0)[:, 1] - e[:, 1] * np.roll(e, -1, axis=0)[:, 0]
    return bool(np.all(cross >= 0) or np.all(cross <= 0))


def _ring(center2, half_width, sides):
    """Vertices of a regular polygon with apothem ``half_width`` (faces axis-aligned for 4 sides)."""
    radius = half_width / math.cos(math.pi / sides)
    ang = 2 * math.pi * np.arange(sides) / sides + math.pi / sides
    return np.stack([center2[0] + radius * np.cos(ang), center2[1] + radius * np.sin(ang)], axis=1)


def build_walls(cfg: C.SceneConfig, source: str = "<config>") -> Walls:
    """Turn the config's boundaries into a wall set."""
    d = cfg.dimension
    wl = _WallList(d, source)
    for i, b in enumerate(cfg.boundaries):
        path = f"boundaries.{i}"
        if isinstance(b, C.PlaneBoundary):
            wl.add(i, b.point, b.normal, None, b.response, mirror=b.mirror)
        elif isinstance(b, C.BoxBoundary):
            for k in range(d):
                e = np.zeros(d)
                e[k] = 1.0
                wl.add(i, b.lo, e, None, b.response, mirror=b.mirror)
                wl.add(i, b.hi, -e, None, b.response, mirror=b.mirror)
        elif isinstance(b, C.PolygonBoundary):
            v = np.asarray(b.vertices, float)
            area = 0.5 * float(np.sum(v[:, 0] * np.roll(v[:, 1], -1) - np.roll(v[:, 0], -1) * v[:, 1]))
            if abs(area) <= 1e-12 * float(np.ptp(v, axis=0).max()) ** 2:
                wl.error(path + ".vertices", "degenerate polygon (zero area)")
            # for a counter-clockwise polygon the left normal of each edge points inside
            sign = (1.0 if area > 0 else -1.0) * (1.0 if b.fluid == "inside" else -1.0)
            solid = wl.new_solid() if b.fluid == "outside" and _convex2(v) else -1
            for k in range(v.shape[0]):
                a_, b_ = v[k], v[(k + 1) % v.shape[0]]
                t = b_ - a_
                hint = sign * np.array([-t[1], t[0]])
                _segment(wl, i, f"{path}.vertices.{k}", a_, b_, hint, b.response, False, solid)
        elif isinstance(b, C.WallBoundary):
            if d == 2:
                _segment(wl, i, path + ".vertices", b.vertices[0], b.vertices[1],
                         None if b.normal is None else np.asarray(b.normal, float), b.response,
                         b.two_sided)
            else:
                _polygon3(wl, i, path + ".vertices", b.vertices, b.normal, b.response, b.two_sided,
                          normal_path=path + ".normal")
        elif isinstance(b, C.FunnelBoundary):
            if d == 2:
                c = b.axis[0]
                _segment(wl, i, path, [c - b.top_half_width, b.top], [c - b.bottom_half_width, b.bottom],
                         None, b.response, True)
                _segment(wl, i, path, [c + b.bottom_half_width, b.bottom], [c + b.top_half_width, b.top],
                         None, b.response, True)
            else:
                top = _ring(b.axis, b.top_half_width, b.sides)
                bot = _ring(b.axis, b.bottom_half_width, b.sides)
                for k in range(b.sides):
                    k1 = (k + 1) % b.sides
                    quad = [[*top[k], b.top], [*top[k1], b.top], [*bot[k1], b.bottom], [*bot[k], b.bottom]]
                    _polygon3(wl, i, path, quad, None, b.response, True)
        elif isinstance(b, C.PivotBoundary):
            # a closed convex solid: outward faces, base included
            solid = wl.new_solid()
            if d == 2:
                c = b.axis[0]
                apex = np.array([c, b.apex])
                left, right = np.array([c - b.half_width, b.base]), np.array([c + b.half_width, b.base])
                centre = (apex + left + right) / 3
                for p_, q_ in ((left, apex), (apex, right), (right, left)):
                    mid = (p_ + q_) / 2
                    _segment(wl, i, path, p_, q_, mid - centre, b.response, False, solid)
            else:
                ring = _ring(b.axis, b.half_width, b.sides)
                apex = np.array([*b.axis, b.apex])
                base = [np.array([*ring[k], b.base]) for k in range(b.sides)]
                centre = (apex + np.mean(base, axis=0)) / 2
                for k in range(b.sides):
                    tri = [apex, base[k], base[(k + 1) % b.sides]]
                    _polygon3(wl, i, path, tri, np.mean(tri, axis=0) - centre, b.response, False, solid)
                _polygon3(wl, i, path, base, [0.0, 0.0, -1.0], b.response, False, solid)
        elif isinstance(b, C.MeshBoundary):
            from .meshes import MAX_WALL_TRIANGLES, load_mesh

            mesh = load_mesh(b.file, b.scale, b.offset, source, path + ".file")
            if mesh.faces.shape[0] > MAX_WALL_TRIANGLES:
                wl.error(path + ".file", f"{mesh.faces.shape[0]} triangles: at most {MAX_WALL_TRIANGLES} (each wall "
                                         "is tested against every particle each step; decimate the mesh)")
            if mesh.convex:  # a solid: outward faces, particles inside pushed out (as the pivot)
                solid = wl.new_solid()
                for t, tri in enumerate(mesh.triangles):
                    _polygon3(wl, i, f"{path}.file (triangle {t})", tri, mesh.normals[t], b.response, False, solid)
            else:  # two-sided triangles
                for t, tri in enumerate(mesh.triangles):
                    _polygon3(wl, i, f"{path}.file (triangle {t})", tri, None, b.response, True)
    return wl.build()


def inside_fluid_side(x: np.ndarray, walls: Walls) -> np.ndarray:
    """For infinite planes: which particles are on the fluid side of all of them."""
    ok = np.ones(x.shape[0], dtype=bool)
    for w in range(walls.count):
        if walls.nvert[w] == 0:
            ok &= (x - walls.point[w]) @ walls.normal[w] >= 0.0
    return ok
