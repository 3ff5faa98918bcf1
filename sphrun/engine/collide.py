r"""Compiled wall collisions (paper section IV-D; Witkin 1993).

The engine sees every boundary as *walls* (built by :mod:`sphrun.boundaries`): an oriented plane through ``point`` with
unit normal ``n`` pointing to the fluid side, optionally limited to a finite
extent (a segment in 2D, a planar convex polygon in 3D).  A particle at P is on
the fluid side when :math:`d = (P - X)\cdot n \ge 0`.  (The paper writes
:math:`(X - P)\cdot n > 0` with an inward normal, which has the opposite sign;
we use the signed distance along the fluid-side normal.)

Detection: an infinite plane is crossed when d < 0 after the drift; a finite
wall is crossed when the drift segment from the old to the new position changes
the side and the crossing point lies inside the wall's extent.  A *two-sided*
wall (funnels, pivots) blocks from whichever side the particle came.

Response, for a crossing with normal n (taken toward the side the particle
came from) and new signed distance :math:`d_1 < 0`:

* position: :math:`P \leftarrow P - (1 + e)\, d_1 n` (mirrored back inside,
  scaled by the restitution e; e = 0 puts it on the wall, or rather a tiny gap
  of 1e-6 h off it),
* bounce: the normal velocity :math:`V_N = (V\cdot n) n`, if it points out of
  the fluid, becomes :math:`-e V_N`,
* repel/friction: the tangential velocity :math:`V_T = V - V_N` becomes
  :math:`(1 - f) V_T`.

A particle may hit several walls in one step (a corner); the test is repeated,
from the last crossing point, up to ``MAX_PASSES`` times, and a particle still
outside an infinite plane after that is projected onto it.

Closed convex obstacles (pivots, convex polygons with the fluid outside) are
*solids*: their faces point outward and, after the crossing tests, the paper's
point/plane test is applied to the whole solid: a particle behind every face
plane is inside and is pushed out through the nearest face (its inward normal
velocity reflected with the restitution).  This catches what the crossing test
cannot see, such as a particle sliding along the floor under a pivot's edge.
"""

import numpy as np
from numba import njit

MAX_PASSES = 4
_TOL = 1e-9  # relative tolerance of the extent tests (closes seams between walls)


@njit(cache=True, inline="always")
def _dot_off(a, i, p, w, n, dim):
    """(a[i] - p[w]) . n[w], summed in the order of the axes.

    Written out for 2D and 3D: a loop over a dimension known only at run time
    is not unrolled, and the drift tests every particle against every wall
    each step (four planes in 2D: 7.1 against 4.4 ns a particle, two threads).
    The sums are the loop's, from 0.0 and term by term, so every result is as
    before, bit for bit."""
    if dim == 2:
        return 0.0 + (a[i, 0] - p[w, 0]) * n[w, 0] + (a[i, 1] - p[w, 1]) * n[w, 1]
    if dim == 3:
        return 0.0 + (a[i, 0] - p[w, 0]) * n[w, 0] + (a[i, 1] - p[w, 1]) * n[w, 1] + (a[i, 2] - p[w, 2]) * n[w, 2]
    s = 0.0
    for k in range(dim):
        s += (a[i, k] - p[w, k]) * n[w, k]
    return s


@njit(cache=True)
def _inside_extent(p0, p1, p2, w, nvert, verts, normal, dim):
    """Is the point (p0, p1, p2) on wall w's plane within the wall's finite extent?"""
    nv = nvert[w]
    if dim == 2:
        e0 = verts[w, 1, 0] - verts[w, 0, 0]
        e1 = verts[w, 1, 1] - verts[w, 0, 1]
        t = ((p0 - verts[w, 0, 0]) * e0 + (p1 - verts[w, 0, 1]) * e1) / (e0 * e0 + e1 * e1)
        return t >= -_TOL and t <= 1.0 + _TOL
    for k in range(nv):
        k1 = k + 1 if k + 1 < nv else 0
        e0 = verts[w, k1, 0] - verts[w, k, 0]
        e1 = verts[w, k1, 1] - verts[w, k, 1]
        e2 = verts[w, k1, 2] - verts[w, k, 2]
        r0 = p0 - verts[w, k, 0]
        r1 = p1 - verts[w, k, 1]
        r2 = p2 - verts[w, k, 2]
        s = (e1 * r2 - e2 * r1) * normal[w, 0] + (e2 * r0 - e0 * r2) * normal[w, 1] \
            + (e0 * r1 - e1 * r0) * normal[w, 2]
        if s < -_TOL * (e0 * e0 + e1 * e1 + e2 * e2):
            return False
    return True


@njit(cache=True, inline="always")
def touches_no_wall(i, x, xo, point, normal, nvert, solid):
    """The fast path of :func:`collide_particle`, inlined into the drift loop so
    that the common case (no wall near) costs no function call: True when the
    drift from xo[i] to x[i] crosses no wall and ends inside no solid."""
    dim = x.shape[1]
    for w in range(point.shape[0]):
        d1 = _dot_off(x, i, point, w, normal, dim)
        if nvert[w] == 0:
            if d1 < 0.0:
                return False
        else:
            d0 = _dot_off(xo, i, point, w, normal, dim)
            if (d0 >= 0.0) != (d1 >= 0.0) or (solid[w] >= 0 and d1 < 0.0):
                return False
    return True


@njit(cache=True)
def collide_particle(i, x, xo, v, point, normal, nvert, verts, rest, fric, two, solid, exit_face, gap):
    """Apply all walls to particle i after its drift from xo[i] to x[i].

    ``xo`` is scratch: it is moved to each contact point, so a second wall hit
    in the same step is tested along the reflected path.  After a contact the
    particle stays at least ``gap`` off the wall, so that the side it is on is
    never ambiguous.  Returns the number of wall contacts handled.
    """
    dim = x.shape[1]
    nw = point.shape[0]
    if touches_no_wall(i, x, xo, point, normal, nvert, solid):  # most particles, most steps
        return 0
    contacts = 0
    hit = True
    it = 0
    while hit and it < MAX_PASSES:
        hit = False
        it += 1
        for w in range(nw):
            d1 = _dot_off(x, i, point, w, normal, dim)
            s = 1.0
            if nvert[w] == 0:
                if d1 >= 0.0:
                    continue
                tc = 1.0
            else:
                d0 = _dot_off(xo, i, point, w, normal, dim)
                if two[w] != 0:
                    if d0 > 0.0 and d1 < 0.0:
                        s = 1.0
                    elif d0 < 0.0 and d1 > 0.0:
                        s = -1.0
                    else:
                        continue
                elif not (d0 >= 0.0 and d1 < 0.0):
                    continue
                tc = d0 / (d0 - d1)
                p0 = xo[i, 0] + tc * (x[i, 0] - xo[i, 0])
                p1 = xo[i, 1] + tc * (x[i, 1] - xo[i, 1])
                p2 = xo[i, 2] + tc * (x[i, 2] - xo[i, 2]) if dim == 3 else 0.0
                if not _inside_extent(p0, p1, p2, w, nvert, verts, normal, dim):
                    continue
            e = rest[w]
            dd = s * d1  # < 0: depth beyond the wall along the fluid-side normal
            vn = 0.0
            for k in range(dim):
                vn += v[i, k] * s * normal[w, k]
            back = max(-e * dd, gap)  # distance on the fluid side after the response
            for k in range(dim):
                nk = s * normal[w, k]
                contact = x[i, k] - dd * nk if nvert[w] == 0 else xo[i, k] + tc * (x[i, k] - xo[i, k])
                x[i, k] += (back - dd) * nk
                vnk = vn * nk
                vt = v[i, k] - vnk
                if vn < 0.0:
                    vnk = -e * vnk
                v[i, k] = vnk + (1.0 - fric[w]) * vt
                xo[i, k] = contact + gap * nk
            contacts += 1
            hit = True
    if hit:
        # still moving through walls after MAX_PASSES: stop at the last contact
        for k in range(dim):
            x[i, k] = xo[i, k]
    for w in range(nw):
        if nvert[w] == 0:
            d1 = _dot_off(x, i, point, w, normal, dim)
            if d1 < 0.0:
                for k in range(dim):
                    x[i, k] -= d1 * normal[w, k]
    # point/plane test against closed convex solids (faces contiguous, outward normals):
    # inside when behind every face plane; push out through the nearest face
    g = -1
    dmax = 0.0
    wbest = -1
    for w in range(nw + 1):
        gw = solid[w] if w < nw else -2
        if gw != g:
            if g >= 0 and dmax < 0.0 and wbest >= 0:
                vn = 0.0
                for k in range(dim):
                    vn += v[i, k] * normal[wbest, k]
                for k in range(dim):
                    x[i, k] += (gap - dmax) * normal[wbest, k]
                    if vn < 0.0:
                        v[i, k] -= (1.0 + rest[wbest]) * vn * normal[wbest, k]
                contacts += 1
            g = gw
            dmax = -np.inf
        if gw >= 0:
            d = _dot_off(x, i, point, w, normal, dim)
            if d >= 0.0:
                dmax = d  # outside this face: outside the solid
                wbest = -1
            elif exit_face[w] != 0 and d > dmax:
                dmax = d
                wbest = w
    return contacts
