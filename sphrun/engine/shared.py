"""The part of the engine that depends on the dimension and the periodic axes
alone: the neighbour list and its test, the reordering by cell, the
leap-frog's kicks and drift with the walls, and the stepping loop (advance),
which takes a variant's parts of a step as function pointers
(sphrun.engine.driver).

sphrun.engine.build generates one module per geometry from this file (its
marked switch import replaced by DIM and PERIODIC_X/Y/Z) and the variants
import it, so every variant of a geometry shares these kernels and their
numba cache: a new combination of terms does not compile them again.  The
terms these kernels touch are told by their arrays, which have length 0 where
a variant does not carry them.  Imported as it is, it is the general build's
(sphrun.engine.switches).

The list layout (build_list): particle i's candidates are
nb[ns[i]:_list_end(ns, i)], every particle within support + skin of it when
the list was built from positions xref.
"""
import math

import numpy as np
from numba import njit, prange

from sphrun.engine.codes import (C_DT_NEXT, C_E0, C_E_SCALE, C_LIMIT_NEXT, C_TIME, DT_FLOOR, LIMIT_END, O_CFL,
                                 O_CMAX, O_COURANT, O_DT, O_EKIN, O_EPOT, O_ETHERM, O_LIMIT, O_REBUILT, O_TIME,
                                 O_UMAX, S_CFL, S_ENERGY, S_NONFINITE, S_OK, S_DT)
from sphrun.engine.collide import collide_particle, touches_no_wall
from sphrun.engine.grid import bin_particles, cell_coords, nearest_image, row_span
from sphrun.engine.jit import internal
from sphrun.engine.switches import DIM, PERIODIC_X, PERIODIC_Y, PERIODIC_Z  # noqa: F401  sphrun: geometry switches

PERIODIC = PERIODIC_X or PERIODIC_Y or PERIODIC_Z
BLOCK = 512   # particles per reduction block (fixed: sums do not depend on threads)
NEAR_GROUPS = 1024  # groups of blocks at most in the local test of _moved_apart (its cost: their square)


# ------------------------------------------------------------------ positions
@njit(cache=True, inline="always")
def _separation(xi0, xi1, xi2, x, j, L0, L1, L2):
    """r_ij = x_i - x_j (nearest image along periodic axes) and r_ij^2, given x_i."""
    d0 = nearest_image(xi0 - x[j, 0], L0, PERIODIC_X)
    d1 = nearest_image(xi1 - x[j, 1], L1, PERIODIC_Y) if DIM >= 2 else 0.0
    d2 = nearest_image(xi2 - x[j, 2], L2, PERIODIC_Z) if DIM >= 3 else 0.0
    return d0, d1, d2, d0 * d0 + d1 * d1 + d2 * d2


@njit(cache=True, inline="always")
def _period(prm, d):
    """The period of axis d."""
    if d == 0:
        return prm.period_x
    return prm.period_y if d == 1 else prm.period_z


@njit(cache=True, inline="always")
def _periodic(d):
    """Whether axis d is periodic (this geometry's PERIODIC_X/Y/Z)."""
    return (d == 0 and PERIODIC_X) or (d == 1 and PERIODIC_Y) or (d == 2 and PERIODIC_Z)


@njit(cache=True, inline="always")
def _position(x, i):
    """x_i, padded with zeros to three components."""
    return x[i, 0], x[i, 1] if DIM >= 2 else 0.0, x[i, 2] if DIM >= 3 else 0.0


# ------------------------------------------------------------------ reordering
@internal(parallel=True)
def _gather(order, x, v, rho, E, T, m, ids, a, drho, dE, cell, al, dal,
            x2, v2, rho2, E2, T2, m2, ids2, a2, drho2, dE2, cell2, al2, dal2):
    """Copy the state into the second buffer in cell order: slot k <- particle
    order[k].  The optional arrays (density rate, energy, temperature, alpha)
    are copied where the variant carries them: their length is 0 otherwise, a
    test LLVM takes out of the loop."""
    for k in prange(x.shape[0]):
        o = np.uint32(order[k])  # (unsigned: no test for a negative index in each copy)
        for d in range(DIM):
            x2[k, d] = x[o, d]
            v2[k, d] = v[o, d]
            a2[k, d] = a[o, d]
        rho2[k] = rho[o]
        m2[k] = m[o]
        ids2[k] = ids[o]
        cell2[k] = cell[o]
        if drho.shape[0] > 0:  # (each optional array has length 0 where the variant does not carry it)
            drho2[k] = drho[o]
        if E.shape[0] > 0:
            E2[k] = E[o]
            dE2[k] = dE[o]
        if T.shape[0] > 0:
            T2[k] = T[o]
        if al.shape[0] > 0:
            al2[k] = al[o]
            dal2[k] = dal[o]


@njit(cache=True, inline="always")
def _sort(S, B, G):
    """Counting sort by cell into B (the caller then swaps S and B)."""
    bin_particles(S.x, G.lo, G.inv_cell, G.ncell, S.cell, G.cell_start, G.fill, G.order)
    _gather(G.order, S.x, S.v, S.rho, S.E, S.T, S.m, S.ids, S.a, S.drho, S.dE, S.cell, S.al, S.dal,
            B.x, B.v, B.rho, B.E, B.T, B.m, B.ids, B.a, B.drho, B.dE, B.cell, B.al, B.dal)


@njit(cache=True, inline="always")
def _identity(n):
    """0, 1, ..., n - 1 (np.arange's values, without compiling numba's np.arange: 0.3 s)."""
    order = np.empty(n, np.int64)
    for k in range(n):
        order[k] = k
    return order


@njit(cache=True, inline="always")
def _hand_back(S, B):
    """B <- S in the same order (once per call to advance, to hand the state back)."""
    _gather(_identity(S.x.shape[0]), S.x, S.v, S.rho, S.E, S.T, S.m, S.ids, S.a, S.drho, S.dE, S.cell, S.al,
            S.dal, B.x, B.v, B.rho, B.E, B.T, B.m, B.ids, B.a, B.drho, B.dE, B.cell, B.al, B.dal)


# ------------------------------------------------------------ neighbour list
@njit(cache=True, inline="always")
def _list_end(ns, i):
    """One past the last entry of particle i's list: its entries are
    nb[ns[i]:_list_end(ns, i)] (ns holds N + 1 starts, then N ends and a flag;
    see build_list)."""
    return ns[ns.shape[0] // 2 + i]


@njit(cache=True, inline="always")
def _walk(i, x, cell, cell_start, ncell, nb, k, lim, rad2, L0, L1, L2):
    """Particle i's candidates within sqrt(rad2) (itself excluded), walking the
    cell rows (sphrun.engine.grid.row_span) from slot k: returns k plus their
    number.  Each is written to nb[min(k, lim)] and the slot advanced only for
    one in range (no branch), so the slot lim is spare and a list that would
    run past it leaves k > lim (overflow) with the count still exact."""
    ry = ncell[3] if DIM >= 2 else 0
    rz = ncell[3] if DIM >= 3 else 0
    xi0, xi1, xi2 = _position(x, i)
    si = np.int64(i)
    cx, cy, cz = cell_coords(cell[i], ncell)
    for oz in range(-rz, rz + 1):
        for oy in range(-ry, ry + 1):
            j0, j1, j2, j3 = row_span(cx, cy + oy, cz + oz, ncell, cell_start, PERIODIC_X, PERIODIC_Y, PERIODIC_Z)
            for jj in range(j0, j1 + j3 - j2):
                j = jj
                if PERIODIC and jj >= j1:
                    j = jj - j1 + j2  # the wrapped part of a periodic row
                # unsigned indices (see body._entry: no test for a negative index), and j != i
                # between two int64 (numba compares an int64 with the parfor's uint64 index as floats)
                d0, d1, d2, r2 = _separation(xi0, xi1, xi2, x, np.uint32(j), L0, L1, L2)
                nb[np.uint64(k if k < lim else lim)] = j
                k += (r2 < rad2) & (j != si)
    return k


@internal(parallel=True)
def _candidates(x, cell, cell_start, ncell, ns, nb, prm):
    """The particles within support + skin of each particle (:func:`_walk`), in
    the order of the cell rows, so each list runs through memory in order:
    ns[N + 1 + i] holds the last slot of i's room (spare), and nb[ns[i]:end] <-
    the list, ns[N + 1 + i] <- end; an end past the room marks a list that did
    not fit (its count is exact all the same).  A particle whose ns[N + 1 + i]
    is negative is skipped (build_list's second pass)."""
    rad2 = prm.list2
    L0 = prm.period_x
    L1 = prm.period_y
    L2 = prm.period_z
    n = x.shape[0]
    for i in prange(n):
        lim = ns[n + 1 + i]
        if lim >= 0:
            ns[n + 1 + i] = _walk(i, x, cell, cell_start, ncell, nb, ns[i], lim, rad2, L0, L1, L2)


@internal()
def _open_rooms(ns, nb, order, seeded):
    """Room in nb for each list (build_list): ``seeded``, the previous list's
    count (ends - starts, in the old order: new index k was old order[k]) plus
    an eighth and two; otherwise none, so that every list with a candidate
    outgrows it and _rehouse gives it its exact count.  The room's last slot is
    spare and its index goes into the ends as the limit.  Returns nb, replaced
    by a larger array where the rooms outgrow it."""
    n = order.shape[0]
    e = n + 1
    room = np.empty(n, np.int64)
    for k in range(n):
        room[k] = 1  # (the spare slot)
    if seeded:
        for k in range(n):
            o = order[k]
            c = ns[e + o] - ns[o]
            room[k] = c + c // 8 + 3
    ns[0] = 0
    for k in range(n):
        ns[k + 1] = ns[k] + room[k]
    if ns[n] > nb.shape[0]:
        nb = np.empty(ns[n] + ns[n] // 4 + 16, np.int32)
    for i in range(n):
        ns[e + i] = ns[i + 1] - 1
    return nb


@internal()
def _rehouse(ns, nb):
    """After a filling pass: each list that outgrew its room (its end, an exact
    count all the same, lies past the room) gets room after the others, and
    every other list is marked done (its end stored as -1 - end) for a second
    pass that walks the outgrown alone.  Returns (nb, grown larger where needed;
    whether a second pass is needed)."""
    n = (ns.shape[0] - 2) // 2
    e = n + 1
    tail = ns[n]
    need = tail
    for i in range(n):
        if ns[e + i] > ns[i + 1] - 1:
            need += ns[e + i] - ns[i] + 1
    if need == tail:
        return nb, False
    if need > nb.shape[0]:
        grown = np.empty(need + need // 4 + 16, np.int32)
        for k in range(tail):   # (a loop, not a slice copy: numba's shape check of that costs 2.6 s to compile)
            grown[k] = nb[k]
        nb = grown
    for i in range(n):
        if ns[e + i] > ns[i + 1] - 1:  # (ns[i + 1] is still the next room's start)
            c = ns[e + i] - ns[i]
            ns[i] = tail
            ns[e + i] = tail + c
            tail += c + 1
        else:
            ns[e + i] = -1 - ns[e + i]
    return nb, True


@internal()
def _close_list(ns, x, xref):
    """The list is whole: ends unmarked (_rehouse), the flag set, xref <- x."""
    n = x.shape[0]
    e = n + 1
    for i in range(n):
        if ns[e + i] < 0:
            ns[e + i] = -1 - ns[e + i]
    ns[e + n] = 1
    for i in range(n):  # (x may be xref itself: see _relist)
        for d in range(DIM):
            xref[i, d] = x[i, d]


@njit(cache=True, inline="always")
def build_list(x, cell, G, ns, nb, xref, prm, seeded):
    """Verlet list (Verlet 1967, Phys. Rev. 159) of positions x, binned and
    sorted by cell: every particle within r_l = support + skin of particle i
    in nb[ns[i]:_list_end(ns, i)]; xref <- x.  While no two particles have moved
    a skin relative to each other since (:func:`_moved_apart`), every pair within
    the support is still in the list, so the pair loops need not search the
    grid again.

    ns (2N + 2 entries): starts ns[0:N], the end of the rooms ns[N], ends
    ns[N+1:2N+1], and ns[2N+1] = 1 once it holds a list.  ``seeded`` (a
    rebuild right after _sort, whose G.order maps each new index to the old
    one): each particle gets room for its previous count plus an eighth and
    two, and one pass fills them.  The lists that outgrew their room (their
    counts are exact all the same) get room after the others and a second pass
    fills those alone (_rehouse).  Built from nothing (or ``seeded`` False),
    every list starts with no room, so the first pass counts and the second
    fills.  Which slots a list occupies never changes what it holds or its
    order, so results are the same either way, bit for bit.  Returns nb,
    replaced by a larger array when the list outgrows it.

    One compiled _candidates and _open_rooms serve every call: the flag is
    combined with ``&``, not ``and``, so that a constant ``seeded`` does not
    reach _open_rooms as a literal (numba compiles a function once for each
    literal argument it is called with)."""
    seed = seeded & (ns[ns.shape[0] - 1] == 1)
    nb = _open_rooms(ns, nb, G.order, seed)
    _candidates(x, cell, G.cell_start, G.ncell, ns, nb, prm)
    nb, again = _rehouse(ns, nb)
    if again:
        _candidates(x, cell, G.cell_start, G.ncell, ns, nb, prm)
    _close_list(ns, x, xref)
    return nb


@njit(cache=True, inline="always")
def _relist(S, G, ns, nb, xref, prm):
    """The list again from xref, exactly as it was built: the state is still in
    the cell order of xref (it is sorted only where the list is rebuilt), so
    binning xref gives back the same cells and the walk the same candidates in
    the same order.  A resumed run therefore repeats the uninterrupted one bit
    for bit."""
    bin_particles(xref, G.lo, G.inv_cell, G.ncell, S.cell, G.cell_start, G.fill, G.order)
    return build_list(xref, S.cell, G, ns, nb, xref, prm, False)


@internal(parallel=True)
def _moved_apart(x, xref, prm):
    """A bound on how far any two particles have moved relative to each other
    since the list was built, max_ij |d_i - d_j| with d_i = x_i - xref_i (nearest
    image along periodic axes): the smaller of

      |d|_(1) + |d|_(2)  (the two largest displacements; |d_i - d_j| <= |d_i| + |d_j|)
      |max_i d_i - min_i d_i|  (the diagonal of the displacements' bounding box,
                              which holds every d_i, so every difference)

    A pair that was farther apart than support + skin is still beyond the
    support while the bound is below the skin, so the list holds every pair
    within the support (Verlet 1967; the two-largest form as in Allen &
    Tildesley, Computer Simulation of Liquids, 2nd ed., sec. 5.3).  The box
    makes the test Galilean: a block that moves as one (or a flow over walls at
    rest, whose box spans the fluid's displacement once, not twice) keeps its
    list, where the largest displacement alone rebuilt it every skin/2.
    Blocks of BLOCK particles in parallel; maxima, minima and the two largest
    values do not depend on the order, so neither does the bound.

    Where that bound reaches the skin, a local one follows
    (:func:`_near_blocks_apart`): a pair missing from the list and now within
    the support lies in two blocks whose positions' bounding boxes are now
    within the support of each other, so the largest diagonal of the union of
    two such blocks' displacement boxes bounds its |d_i - d_j| too.  Blocks
    are runs of the cell order, so a block is a patch of space: in a shear flow
    the layers far apart have moved far relative to each other, but those that
    can meet have not, and the list lasts many times longer.  Returns the
    smaller bound."""
    n = x.shape[0]
    nb = (n + BLOCK - 1) // BLOCK
    top = np.zeros((nb, 2))
    lo = np.full((nb, DIM), np.inf)
    hi = np.full((nb, DIM), -np.inf)
    plo = np.full((nb, DIM), np.inf)  # each block's positions' bounding box
    phi = np.full((nb, DIM), -np.inf)
    for b in prange(nb):
        s1 = 0.0
        s2 = 0.0
        for i in range(b * BLOCK, min(n, (b + 1) * BLOCK)):
            s = 0.0
            for d in range(DIM):
                e = x[i, d] - xref[i, d]
                if _periodic(d):
                    e = nearest_image(e, _period(prm, d), True)
                s += e * e
                if e < lo[b, d]:
                    lo[b, d] = e
                if e > hi[b, d]:
                    hi[b, d] = e
                if x[i, d] < plo[b, d]:
                    plo[b, d] = x[i, d]
                if x[i, d] > phi[b, d]:
                    phi[b, d] = x[i, d]
            if s > s1:
                s2 = s1
                s1 = s
            elif s > s2:
                s2 = s
        top[b, 0] = s1
        top[b, 1] = s2
    s1 = 0.0
    s2 = 0.0
    for b in range(nb):
        for k in range(2):
            s = top[b, k]
            if s > s1:
                s2 = s1
                s1 = s
            elif s > s2:
                s2 = s
    box = 0.0
    for d in range(DIM):
        lo_d = np.inf
        hi_d = -np.inf
        for b in range(nb):
            lo_d = min(lo_d, lo[b, d])
            hi_d = max(hi_d, hi[b, d])
        if hi_d > lo_d:
            box += (hi_d - lo_d) ** 2
    bound = min(np.sqrt(s1) + np.sqrt(s2), np.sqrt(box))
    if bound < prm.skin or nb == 1:
        return bound
    return min(bound, _near_blocks_apart(lo, hi, plo, phi, prm))


@njit(cache=True, inline="always")
def _interval_gap(a0, a1, b0, b1, d, prm):
    """The distance between the intervals [a0, a1] and [b0, b1] of axis d (with
    their nearest images along a periodic axis, whose positions lie in one
    period); at most the distance of any point of one to any point of the other."""
    gap = max(b0 - a1, a0 - b1, 0.0)
    if _periodic(d):
        length = _period(prm, d)
        gap = min(gap, max(b0 + length - a1, a0 - b1 - length, 0.0), max(b0 - length - a1, a0 - b1 + length, 0.0))
    return gap


@internal(parallel=True)
def _near_blocks_apart(dlo, dhi, plo, phi, prm):
    """The local bound of :func:`_moved_apart`: the largest diagonal of the union
    of two groups' displacement boxes (dlo, dhi) over the pairs of groups
    whose position boxes (plo, phi) are within the list's radius of each other
    (a margin of a skin over the support).  A group is a run of consecutive
    blocks, as few as keep the groups at most NEAR_GROUPS (the pairs cost their
    square; larger groups give a looser bound, never a wrong one)."""
    nb = dlo.shape[0]
    per = (nb + NEAR_GROUPS - 1) // NEAR_GROUPS
    ng = (nb + per - 1) // per
    glo = np.full((ng, DIM), np.inf)
    ghi = np.full((ng, DIM), -np.inf)
    qlo = np.full((ng, DIM), np.inf)
    qhi = np.full((ng, DIM), -np.inf)
    for g in prange(ng):
        for b in range(g * per, min(nb, (g + 1) * per)):
            for d in range(DIM):
                glo[g, d] = min(glo[g, d], dlo[b, d])
                ghi[g, d] = max(ghi[g, d], dhi[b, d])
                qlo[g, d] = min(qlo[g, d], plo[b, d])
                qhi[g, d] = max(qhi[g, d], phi[b, d])
    rad2 = prm.list2
    worst = np.zeros(ng)
    for g in prange(ng):
        w = 0.0
        for c in range(g, ng):
            gap2 = 0.0
            for d in range(DIM):
                gap = _interval_gap(qlo[g, d], qhi[g, d], qlo[c, d], qhi[c, d], d, prm)
                gap2 += gap * gap
            if gap2 < rad2:
                diag2 = 0.0
                for d in range(DIM):
                    e = max(ghi[g, d], ghi[c, d]) - min(glo[g, d], glo[c, d])
                    diag2 += e * e
                w = max(w, diag2)
        worst[g] = w
    most = 0.0
    for g in range(ng):   # np.max's reduction, NaN kept, without compiling numba's np.max (0.6 s)
        if worst[g] > most or worst[g] != worst[g]:
            most = worst[g]
            if most != most:
                break
    return np.sqrt(most)


# ------------------------------------------------------------ time stepping
@njit(cache=True, inline="always")
def _kick_at(i, v, rho, E, a, drho, dE, hdt):
    """Leap-frog half kick of particle i, paper eq. (21): u, rho, E advanced by
    hdt = dt/2 with their rates."""
    for d in range(DIM):
        v[i, d] += hdt * a[i, d]
    if drho.shape[0] > 0:  # the continuity equation's density (length 0 where the density is summed)
        rho[i] += hdt * drho[i]
    if dE.shape[0] > 0:  # the energy equation's (length 0 without it)
        E[i] += hdt * dE[i]


@internal(parallel=True)
def _kick(v, rho, E, a, drho, dE, ids, nf, dt):
    """The second half kick of a step (boundary particles, ids >= nf, stay at rest)."""
    hdt = 0.5 * dt
    for i in prange(v.shape[0]):
        if ids[i] >= nf:
            continue
        _kick_at(i, v, rho, E, a, drho, dE, hdt)


@internal(parallel=True)
def _kick_drift(x, v, rho, E, a, drho, dE, xo, ab, ds, ids, wp, wnrm, wnv, wv, wr, wf, w2, ws, we, dt, gap, lo,
                prm):
    """The first half kick, then positions advanced a whole step with the
    half-step velocity (plus dt/2 ab with the transport velocity, Adami et al.
    2013, and the shifting velocity ds of the last evaluation), then walls;
    along a periodic axis a particle leaving [lo, lo + L) re-enters at the
    other side.  Boundary particles do not move.  One loop for both: each
    parallel loop costs microseconds to start, which small scenes feel.

    Which of these a scene has is told by its arrays (xo, ab, ds and the
    rates of _kick_at have length 0 where it has no walls, transport
    velocity, shifting, continuity or energy equation): a branch that goes
    the same way for every particle, so every variant of a geometry shares
    this kernel.  Each combination computes exactly what its own compiled form would."""
    nf = prm.n_fluid
    hdt = 0.5 * dt
    walls = xo.shape[0] > 0
    transport = ab.shape[0] > 0
    shifting = ds.shape[0] > 0
    for i in prange(x.shape[0]):
        if ids[i] >= nf:
            continue
        _kick_at(i, v, rho, E, a, drho, dE, hdt)
        for d in range(DIM):
            if walls:
                xo[i, d] = x[i, d]
            if transport and shifting:
                x[i, d] += dt * (v[i, d] + 0.5 * dt * ab[i, d] + ds[i, d])
            elif transport:
                x[i, d] += dt * (v[i, d] + 0.5 * dt * ab[i, d])
            elif shifting:
                x[i, d] += dt * (v[i, d] + ds[i, d])
            else:
                x[i, d] += dt * v[i, d]
        if walls and not touches_no_wall(i, x, xo, wp, wnrm, wnv, ws):
            # (an int64 index: the parfor's own index is unsigned, and numba would compile
            # collide_particle once for each index type)
            collide_particle(np.int64(i), x, xo, v, wp, wnrm, wnv, wv, wr, wf, w2, ws, we, gap)
        if PERIODIC:
            for d in range(DIM):
                if _periodic(d):
                    length = _period(prm, d)
                    f = (x[i, d] - lo[d]) / length
                    if f < 0.0 or f >= 1.0:
                        x[i, d] -= length * math.floor(f)
                        if x[i, d] >= lo[d] + length:  # rounding of a position just below lo
                            x[i, d] = lo[d]


@njit(cache=True, inline="always")
def _step(S, K, G, W, prm, dt, gap):
    """Steps 1 and 2 of advance: the first half kick, the drift and the walls."""
    _kick_drift(S.x, S.v, S.rho, S.E, S.a, S.drho, S.dE, K.xo, K.ab, K.ds, S.ids, W.point, W.normal, W.nvert,
                W.verts, W.restitution, W.friction, W.two_sided, W.solid, W.exit_face, dt, gap, G.lo, prm)


@njit(cache=True, inline="always")
def _kick_only(S, prm, dt):
    """Step 5 of advance: the second half kick."""
    _kick(S.v, S.rho, S.E, S.a, S.drho, S.dE, S.ids, prm.n_fluid, dt)


# ------------------------------------------------------------ stepping
@njit(cache=True, inline="always")
def _fastest(v, umax):
    """Index of the first particle moving at the maximum speed."""
    for i in range(v.shape[0]):
        u2 = 0.0
        for d in range(DIM):
            u2 += v[i, d] * v[i, d]
        if math.sqrt(u2) >= umax:
            return i
    return 0


@internal(cache=False)
def warm(S, B, G, xref, prm):
    """Never run nor compiled: typing it (sphrun.engine.jit.type_calls) compiles,
    and caches, the kernels that advance's compile reaches last (the list's
    test, the sort's gather, the second kick), with the argument types advance
    gives them.  sphrun.precompile types it in a second process while the first
    compiles advance from its start, so that advance finds these in numba's
    cache, loads them and links them into its code as it would its own compile
    of them (sphrun.engine.driver)."""
    if prm.h < 0.0:   # a test numba cannot fold away, so that the calls are typed (and their kernels compiled)
        _moved_apart(S.x, xref, prm)
        _sort(S, B, G)
        _kick_only(S, prm, 0.0)


@njit(cache=True)
def advance(S, B, K, G, W, X, ns, nb, xref, relist, prm, counters, t_stop, max_steps, obs, wrn, first,
            evaluate, observe, normals, limits):
    """Kick-drift-kick leap-frog steps until time t_stop or max_steps; with
    ``first``, instead, the state at t = counters[C_TIME] and the first dt,
    and no step: the loop's body once with dt = 0 and no kicks, drift or
    checks, the list built from nothing (obs[0] describes the state, with the
    first dt's limit).  One call site per function keeps numba's work small:
    each inlined orchestrator is typed and lowered once for each place it is
    called from.

    Per step (paper eqs. 21-22):
      1. kick:    u, rho, E += dt/2 * rates(t)
      2. drift:   x += dt * u(t + dt/2); boundary collisions
      3. if two particles that can meet may have moved a skin apart since
         the neighbour list was built (_moved_apart):
         sort particles by cell (counting sort, into the second buffer) and
         build the list again (after a restore, relist first rebuilds the
         list the checkpointed run had, see _relist)
      4. predict u, rho, E at t + dt (eq. 22); density, EOS, rates at t + dt
      5. kick:    u, rho, E += dt/2 * rates(t + dt)
      6. observables and stability checks; next dt from the limits (a dt below
         DT_FLOOR of the end time stops the run: it would not get there)
    The counters (time, next dt and its limit, energy scale) are updated in
    place; the state is handed back in S.  A check set to warn (bit ``code`` of
    prm.warn) does not stop the run: wrn[code] counts its violations and keeps
    the first time and particle (its id).  Returns (steps taken, status code, sorted
    index at fault or -1);
    obs[k] holds step k's observables.  The neighbour list array nb is returned
    as a fourth value: it is replaced where the list outgrows it.

    What depends on the variant's terms comes as compiled functions, called
    through pointers (numba FunctionType arguments, sphrun.engine.driver): the
    variant module's ``evaluate`` (step 4), ``observe`` (step 6, its ``observed``),
    ``normals`` (the boundary particles' normals after a list build) and
    ``limits`` (the next dt, its limit and the Courant number's h).  So this
    loop is compiled once for a geometry and its state's types, and every
    variant of that geometry calls it.
    """
    steps = 0
    status = S_OK
    bad = -1
    t_end = prm.t_end
    gap = 1e-6 * prm.h  # wall clearance after a contact
    cur = S
    buf = B
    flipped = False
    if relist:  # the state was restored (or changed) since the list was built
        nb = _relist(cur, G, ns, nb, xref, prm)
        normals(cur.x, cur.m, cur.ids, K.bn, ns, nb, prm)
    warn = int(prm.warn)
    while first or (steps < max_steps and counters[C_TIME] < t_stop * (1.0 - 1e-12) and status == S_OK):
        t = counters[C_TIME]
        dt = 0.0
        lim = LIMIT_END
        if not first:
            dt = counters[C_DT_NEXT]
            lim = counters[C_LIMIT_NEXT]
            if t + dt >= t_end * (1.0 - 1e-12):
                dt = t_end - t
                lim = LIMIT_END
            _step(cur, K, G, W, prm, dt, gap)           # 1, 2
        rebuilt = first or _moved_apart(cur.x, xref, prm) >= prm.skin
        if rebuilt:
            _sort(cur, buf, G)                      # 3
            cur, buf = buf, cur
            flipped = not flipped
            nb = build_list(cur.x, cur.cell, G, ns, nb, xref, prm, not first)
            normals(cur.x, cur.m, cur.ids, K.bn, ns, nb, prm)
        evaluate(cur, K, G, W, X, ns, nb, prm, counters, t + dt, dt)  # 4
        if not first:
            _kick_only(cur, prm, dt)                # 5
            t = t + dt if lim != LIMIT_END else t_end
            counters[C_TIME] = t
        status, bad, amax = observe(cur, K, G, prm, obs, steps)  # 6
        umax = obs[steps, O_UMAX]
        cfl = umax * dt / prm.dx
        dtn, limn, h_now = limits(prm, counters, umax, obs[steps, O_CMAX], amax)  # (reads no counter set below)
        obs[steps, O_TIME] = t
        obs[steps, O_DT] = dt
        obs[steps, O_CFL] = 0.0 if first else cfl
        obs[steps, O_COURANT] = 0.0 if first else (obs[steps, O_CMAX] + umax) * dt / h_now
        if not first:
            obs[steps, O_REBUILT] = 1.0 if rebuilt else 0.0
            if status == S_OK and not cfl <= prm.cfl_max:
                status = S_CFL
                bad = _fastest(cur.v, umax)
            if status == S_OK and prm.e_growth > 0.0:
                ek = obs[steps, O_EKIN]
                if ek > counters[C_E_SCALE]:
                    counters[C_E_SCALE] = ek
                growth = (ek + obs[steps, O_ETHERM] + obs[steps, O_EPOT] - counters[C_E0]) / counters[C_E_SCALE]
                if not growth <= prm.e_growth:
                    status = S_ENERGY
                    bad = -1
            if status != S_OK and status != S_NONFINITE and (warn >> status) & 1:
                if wrn[status, 0] == 0:
                    wrn[status, 1] = counters[C_TIME]
                    wrn[status, 2] = cur.ids[bad] if bad >= 0 else -1  # its id: the order changes
                wrn[status, 0] += 1
                status = S_OK
                bad = -1
        counters[C_DT_NEXT] = dtn
        counters[C_LIMIT_NEXT] = limn
        if first:  # obs[0] describes the state at t and the first dt's limit
            obs[0, O_LIMIT] = limn
            break
        obs[steps, O_LIMIT] = lim
        if status == S_OK and t < t_end and not dtn > DT_FLOOR * t_end:  # time would not advance: stop
            status = S_DT
            bad = -1
        steps += 1
    if flipped:
        _hand_back(cur, buf)
    return steps, status, bad, nb
