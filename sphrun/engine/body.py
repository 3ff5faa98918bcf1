"""The engine body: every compiled function of a step, for one variant.

sphrun.engine.build generates a module per engine variant from this file,
replacing the marked switch import below with the variant's constants (DIM,
SUMMATION, ENERGY, ...; see sphrun.engine.terms), so numba folds every
disabled term out of the compiled code.  Imported as it is, the body is the
general build of sphrun.engine.switches (every term on, in 3D).  The
neighbour list, the sort by cell, the kicks and drift with the walls, and
the stepping loop itself (advance) come from sphrun.engine.shared, generated
once per geometry (dimension and periodic axes) and shared by its variants:
advance calls this module's parts of a step (evaluate, observed, normals,
limits, at the end) through function pointers (sphrun.engine.driver).

Glossary (the names every pair loop uses, as in sphrun.engine.pairs):
  i, j        the particle and its neighbour (sorted indices); k runs over i's list
  d0, d1, d2  r_ij = x_i - x_j, nearest image along periodic axes (_separation)
  r2, r       |r_ij|^2, |r_ij|
  f           grad_i W_ij = f r_ij (kernel gradient over r)
  u0, u1, u2  u_ij = u_i - u_j from the predicted velocities; udotr = u_ij . r_ij
  pij         p_i/rho_i^2 + p_j/rho_j^2 (+ Pi_ij with artificial viscosity)
  hij, eta2   the pair's smoothing length and (eta h_ij)^2

Serial orchestrators (the parts advance calls, and the functions they call
that are marked inline="always": _evaluate, observe, next_dt, ...) take named
containers
(sphrun.engine.state): S and B (State: the particle state sorted by cell, and
a second buffer the reorder gathers into), K (Scratch), G (GridArrays), W
(WallArrays), X (Pushes); prm is the immutable Params tuple
(sphrun.engine.terms.PARAMS) and counters the counters array (sphrun.engine.codes
C_*).  The neighbour list is ns, nb, xref: particle i's candidates are
nb[ns[i]:_list_end(ns, i)], every particle within support + skin of it when the list
was built from positions xref.  Boundary particles (BOUNDARY_PARTICLES) are the
particles with ids >= prm.n_fluid.  Parallel kernels take plain arrays: numba
0.68 loses prange writes into arrays unpacked from a tuple argument.  Arrays of
a term that is off have length 0.

The orchestrators are inlined into one part each because numba links a copy
of each compiled function's callees into it and emits their machine code
again there: each parallel kernel was emitted into every caller on the way
up to each of two entry points.  Inlined, the funnel's variant compiles in
about a fifth less time (benchmarks/compile_time.py), and computes the same
results bit for bit.  A function pointer links nothing: advance does not
carry the variant's kernels, so it is compiled once for the geometry.
"""
import math

import numpy as np
from numba import njit, prange

from sphrun.engine.codes import (C_HCAPPED, C_HMIN, LIMIT_CONVECTIVE, LIMIT_FIXED, LIMIT_FORCE, LIMIT_MAX,
                                 LIMIT_VISCOUS, O_CMAX, O_EKIN, O_EPOT, O_ETHERM, O_MOM, O_NEIGHBOURS, O_RHO_DEV,
                                 O_UMAX, S_DENSITY, S_DOMAIN, S_NONFINITE, S_OK, S_POSITIVITY, S_WALL)
from sphrun.engine.eos import (IDEAL_GAS, TAIT, ideal_gas_pressure, ideal_gas_sound_speed, tait_density_of_pressure,
                               tait_energy, tait_pressure_and_sound_speed)
from sphrun.engine.grid import nearest_image
from sphrun.engine.jit import internal
from sphrun.engine.kernels import (CUBIC_SPLINE, WENDLAND_C2, cubic_dwdr_over_r_select, kernel_dwdr_over_r, kernel_w,
                                   wendland_dwdr_over_r_in_support)
from sphrun.engine.pairs import (alpha_rate, antuono_correction, conduction, continuity, cullen_dehnen_alpha,
                                 density_diffusion,
                                 hydrostatic_difference, monaghan_pi, morris_viscosity, shifting_weight,
                                 transport_push, transport_stress)
# advance and the list's and steps' kernels are also read from a variant module (sphrun.engine.driver, profile_step)
from sphrun.engine.shared import (  # noqa: F401  # sphrun: geometry module
    BLOCK, _kick_only, _list_end, _moved_apart, _position, _separation, _sort, _step, advance, build_list,
    warm)
from sphrun.engine.switches import *  # noqa: F401,F403  sphrun: variant switches
from sphrun.engine.terms import (AV_SWITCH_CD, AV_SWITCH_NONE, CONDUCTIVITY_NONE, CONDUCTIVITY_PRESSURE,
                                 DIFFUSION_ANTUONO, DIFFUSION_FOURTAKAS, DIFFUSION_NONE)

# Mirror images of a Tait fluid carry the hydrostatic pressure difference to
# their particle (Colagrossi & Landrini 2003): p_j' = p_j + rho_j g . (x_j' - x_j).
# Without it a mirror floor has no pressure gradient across it to hold the fluid up.
MIRROR_HYDROSTATIC = MIRROR and EOS == TAIT

# The pair loops may reassociate sums, fuse multiply-adds and ignore the sign of
# zero (LLVM fast-math flags reassoc, contract, nsz), but keep IEEE NaN and
# infinity semantics, so the non-finite checks still see every NaN.  Each sum
# is still taken in one fixed order per particle: results do not depend on the
# thread count.  In 3D this makes the rates loop a third faster.
PAIR_MATH = {"reassoc", "contract", "nsz"}

# the pair terms need the (predicted) velocity only for these terms
CONTINUITY = not SUMMATION
NEED_VP = AV or VISC or CONTINUITY or ENERGY or TRANSPORT or SHIFTING
# the predicted density is final (no summation, no smoothing lengths from it):
# the equation of state runs in the predictor's loop
EOS_IN_PREDICT = not SUMMATION and not ADAPTIVE_H
# a per-particle alpha of the artificial viscosity (Morris & Monaghan 1997, or Cullen & Dehnen 2010)
SWITCHED_AV = AV and AV_SWITCH != AV_SWITCH_NONE
# alpha set each step from the rate of compression (Cullen & Dehnen 2010), not by its rate
CD_SWITCH = SWITCHED_AV and AV_SWITCH == AV_SWITCH_CD
# artificial conductivity of thermal energy (Price 2008)
CONDUCTION = ENERGY and CONDUCTIVITY != CONDUCTIVITY_NONE
# smoothing lengths solved with the density, and the grad-h terms (Springel & Hernquist 2002)
GRAD_SOLVE = ADAPTIVE_H and GRAD_H
# Newton-Raphson iterations of the grad-h density at most, and their tolerance on |dh| / h
NEWTON_MAX = 30
NEWTON_TOL = 1e-6


@njit(cache=True, inline="always")
def _entry(nb, k):
    """Entry k of the neighbour list as an unsigned index.  numba indexes an
    array with a signed integer through a test for a negative index (x[-1] is
    the last element): a compare, a mask and an add for every array a pair
    reads, in every SIMD lane of the pair loops' emulated gathers.  An unsigned
    index has none, and the 2D rates loop is about 13 % faster (uint32 keeps
    mixed arithmetic with int64 values integral)."""
    return np.uint32(nb[k])


@njit(cache=True, inline="always")
def _kernel_w(q, wn):
    """W at q = r/h for this variant's kernel (sphrun.engine.kernels.kernel_w)."""
    return kernel_w(q, wn, DIM, KERNEL)


@njit(cache=True, inline="always")
def _kernel_f(q, r, gn, hinv):
    """(dW/dr) / r for this variant's kernel: grad_i W_ij = f r_ij."""
    return kernel_dwdr_over_r(q, r, gn, hinv, DIM, KERNEL)


@njit(cache=True, inline="always")
def _wall_distance(xi0, xi1, xi2, mp, mn, w):
    """(x_i - q_w) . n_w: the signed distance of x_i from mirror wall w (positive on the fluid side)."""
    s = (xi0 - mp[w, 0]) * mn[w, 0]
    if DIM >= 2:
        s += (xi1 - mp[w, 1]) * mn[w, 1]
    if DIM >= 3:
        s += (xi2 - mp[w, 2]) * mn[w, 2]
    return s


@njit(cache=True, inline="always")
def _near_image(xi0, xi1, xi2, mp, mn, iw, k, sup2):
    """Can image k (a reflection in one mirror wall, or in two or three
    perpendicular ones at a corner) of any particle reach x_i?  The image lies
    behind each of its walls, at least d_i from x_i; a particle behind a wall
    sees none."""
    for c in range(iw.shape[1]):
        w = iw[k, c]
        if w < 0:
            break
        di = _wall_distance(xi0, xi1, xi2, mp, mn, w)
        if not (di >= 0.0 and di * di < sup2):
            return False
    return True


@njit(cache=True, inline="always")
def _image_separation(xi0, xi1, xi2, x, j, iA, ib, k, L0, L1, L2):
    """r_ij' = x_i - x_j' to image k of particle j, x_j' = A_k x_j + b_k (nearest
    image along periodic axes, which a mirror wall never crosses), and r_ij'^2."""
    xj0, xj1, xj2 = _position(x, j)
    y0 = iA[k, 0, 0] * xj0 + ib[k, 0]
    y1 = 0.0
    y2 = 0.0
    if DIM >= 2:
        y0 += iA[k, 0, 1] * xj1
        y1 = iA[k, 1, 0] * xj0 + iA[k, 1, 1] * xj1 + ib[k, 1]
    if DIM >= 3:
        y0 += iA[k, 0, 2] * xj2
        y1 += iA[k, 1, 2] * xj2
        y2 = iA[k, 2, 0] * xj0 + iA[k, 2, 1] * xj1 + iA[k, 2, 2] * xj2 + ib[k, 2]
    d0 = nearest_image(xi0 - y0, L0, PERIODIC_X)
    d1 = nearest_image(xi1 - y1, L1, PERIODIC_Y) if DIM >= 2 else 0.0
    d2 = nearest_image(xi2 - y2, L2, PERIODIC_Z) if DIM >= 3 else 0.0
    return d0, d1, d2, d0 * d0 + d1 * d1 + d2 * d2


@njit(cache=True, inline="always")
def _mirror_hydrostatic(y0, y1, y2, x, j, pj, rhoj, prj, g0, g1, g2, rho0, p0, inv_gamma, L0, L1, L2):
    """Density and p/rho^2 of an image x_j' = (y0, y1, y2) of Tait particle j with
    the hydrostatic difference to j (Colagrossi & Landrini 2003, sec. 3.2):
        p_j' = p_j + rho_j g . (x_j' - x_j),  rho_j' = rho0 (p_j'/p0 + 1)^(1/gamma),
    p_j' held above -p0 as the boundary particles' is.  Where g . (x_j' - x_j) = 0
    (a wall along gravity, or no gravity) the image is j's state unchanged."""
    dz = g0 * nearest_image(y0 - x[j, 0], L0, PERIODIC_X)
    if DIM >= 2:
        dz += g1 * nearest_image(y1 - x[j, 1], L1, PERIODIC_Y)
    if DIM >= 3:
        dz += g2 * nearest_image(y2 - x[j, 2], L2, PERIODIC_Z)
    if dz == 0.0:
        return rhoj, prj
    pm, rm = tait_density_of_pressure(pj + rhoj * dz, rho0, p0, inv_gamma)
    return rm, pm / (rm * rm)


@njit(cache=True, inline="always")
def _image_velocity(vp, j, iA, k):
    """u_j' = A_k u_j: the velocity of j's image k (each reflection reverses the
    normal component and keeps the tangential ones: free slip)."""
    u0 = iA[k, 0, 0] * vp[j, 0]
    u1 = 0.0
    u2 = 0.0
    if DIM >= 2:
        u0 += iA[k, 0, 1] * vp[j, 1]
        u1 = iA[k, 1, 0] * vp[j, 0] + iA[k, 1, 1] * vp[j, 1]
    if DIM >= 3:
        u0 += iA[k, 0, 2] * vp[j, 2]
        u1 += iA[k, 1, 2] * vp[j, 2]
        u2 = iA[k, 2, 0] * vp[j, 0] + iA[k, 2, 1] * vp[j, 1] + iA[k, 2, 2] * vp[j, 2]
    return u0, u1, u2


N_PART = 16   # partial observables per block


# ------------------------------------------------------------------ SPH sums
@internal(parallel=True, fastmath=PAIR_MATH)
def _summation_density(x, m, rhop, hk, Ep, p, pr, ns, nb, mp, mn, iA, ib, iw, prm):
    """Density by summation, paper eq. (2): rho_i = sum_j m_j W_ij (self included);
    with adaptive smoothing lengths W_ij = (W(r, h_i) + W(r, h_j)) / 2; with mirror
    walls (MIRROR) also over the images of the neighbours and of i itself.
    Pressure-energy formulation (PRESSURE_ENERGY): with the same W_ij also
    y_i = sum_j m_j E_j W_ij, p_i = (gamma - 1) y_i and pr_i = (gamma - 1) E_i / y_i
    (the pair term (gamma-1)^2 E_i E_j / P_i = pr_i E_j; Saitoh & Makino 2013)."""
    gm1 = prm.gamma - 1.0
    hinv = 1.0 / prm.h
    sup2 = prm.support2
    wn = prm.wnorm
    L0 = prm.period_x
    L1 = prm.period_y
    L2 = prm.period_z
    nimg = iA.shape[0] if MIRROR else 0
    for i in prange(x.shape[0]):
        xi0, xi1, xi2 = _position(x, i)
        s = m[i] * _kernel_w(0.0, hk[i, 1] if ADAPTIVE_H else wn)
        y = s * Ep[i] if PRESSURE_ENERGY else 0.0
        for w in range(-1, nimg):  # -1: the particles; w >= 0: their images k = w
            if MIRROR and w >= 0 and not _near_image(xi0, xi1, xi2, mp, mn, iw, w, sup2):
                continue
            for k in range(ns[i] - 1 if MIRROR and w >= 0 else ns[i], _list_end(ns, i)):  # the list (build_list)
                j = _entry(nb, k) if not MIRROR or k >= ns[i] else np.uint32(i)  # (an image pass starts with i's own image)
                if MIRROR and w >= 0:
                    d0, d1, d2, r2 = _image_separation(xi0, xi1, xi2, x, j, iA, ib, w, L0, L1, L2)
                else:
                    d0, d1, d2, r2 = _separation(xi0, xi1, xi2, x, j, L0, L1, L2)
                if r2 < sup2:  # (the list holds no particle twice and not i itself)
                    r = math.sqrt(r2)
                    if ADAPTIVE_H:
                        mw = m[j] * 0.5 * (_kernel_w(r * hk[i, 0], hk[i, 1]) + _kernel_w(r * hk[j, 0], hk[j, 1]))
                    else:
                        mw = m[j] * _kernel_w(r * hinv, wn)
                    s += mw
                    if PRESSURE_ENERGY:
                        y += mw * Ep[j]
        rhop[i] = s
        if PRESSURE_ENERGY:
            p[i] = gm1 * y
            pr[i] = gm1 * Ep[i] / y


@njit(cache=True, inline="always")
def _h_of_volume(vol, hdx):
    """h = hdx V^(1/D): the smoothing length of a particle of volume V = m / rho."""
    return hdx * (vol if DIM == 1 else (math.sqrt(vol) if DIM == 2 else vol ** (1.0 / 3.0)))


@njit(cache=True, inline="always")
def _w_norm(hinv, sig):
    """sigma / h^D from 1/h."""
    wn = sig * hinv
    if DIM >= 2:
        wn *= hinv
    if DIM >= 3:
        wn *= hinv
    return wn


@njit(cache=True, inline="always")
def _store_h(hk, i, h, sig):
    """hk[i] = (1/h, sigma/h^D, sigma/h^(D+1), h)."""
    hinv = 1.0 / h
    wn = _w_norm(hinv, sig)
    hk[i, 0] = hinv
    hk[i, 1] = wn
    hk[i, 2] = wn * hinv
    hk[i, 3] = h


@internal(parallel=True)
def _smoothing_lengths(m, rho, hk, prm):
    """Adaptive smoothing lengths from the density of the last step (lagged, no
    iteration; Monaghan 1992, Price 2012 J. Comput. Phys. 231):
        h_i = hdx (m_i / rho_i)^(1/D),  capped at the grid's h_max.
    hk[i] = (1/h_i, sigma/h_i^D, sigma/h_i^(D+1), h_i).  Returns the number of
    particles held at the cap."""
    hdx = prm.hdx
    hmax = prm.h_max
    sig = prm.sigma
    capped = 0
    for i in prange(m.shape[0]):
        hi = _h_of_volume(m[i] / rho[i], hdx)
        if not hi <= hmax:
            hi = hmax
            capped += 1
        _store_h(hk, i, hi, sig)
    return capped


@internal(parallel=True, fastmath=PAIR_MATH)
def _grad_h_density(x, m, rho, rhop, hk, om, Ep, p, pr, ze, ns, nb, mp, mn, iA, ib, iw, prm):
    """Smoothing length and density solved together (Springel & Hernquist 2002,
    Mon. Not. R. Astron. Soc. 333; Price 2012, J. Comput. Phys. 231):

        rho_i = sum_j m_j W(r_ij, h_i) = m_i (hdx / h_i)^D   (self included, own h only)

    by Newton-Raphson on f(h) = rho(h) - m_i (hdx/h)^D, f'(h) = sum_j m_j dW/dh
    + D m_i (hdx/h)^D / h, dW/dh = -(D W + r dW/dr) / h, from the last step's
    h_i = hdx (m_i / rho_i)^(1/D), until |dh| < 1e-6 h (a step that leaves
    [h/2, 2h] or has f' <= 0 is replaced by the fixed-point step h = hdx (m/rho(h))^(1/D)).
    h is held at h_max where it would exceed it (the list's reach): counted.
    The density, h and the grad-h term are those of the last evaluation:

        Omega_i = 1 - (dh_i/drho_i) sum_j m_j dW_ij(h_i)/dh_i = 1 + h_i / (D rho_i) sum_j m_j dW/dh,

    and Omega_i = 1 where h_i is held at h_max (there dh_i/drho_i = 0).

    Pressure-energy formulation (PRESSURE_ENERGY; Saitoh & Makino 2013, Hopkins
    2013): the same pass sums y_i = sum_j m_j E_j W(r_ij, h_i) and dy_i/dh at the
    solved h_i, and sets p_i = (gamma - 1) y_i and the coefficients of the pair
    terms (gamma-1)^2 E_i E_j f_ij / P_i = A_i E_j - B_i / m_j:

        A_i = (gamma - 1) E_i / y_i (in pr),
        B_i = (gamma - 1) E_i m_i h_i (dy_i/dh) / (D rho_i Omega_i y_i) (in ze; 0 where h is held),

    from Hopkins' f_ij = 1 - m_i h_i (dP_i/dh) / ((gamma - 1) m_j E_j D rho_i Omega_i).

    hk[i] = (1/h_i, sigma/h_i^D, sigma/h_i^(D+1), h_i).  Returns the number of
    particles held at h_max."""
    hdx = prm.hdx
    hmax = prm.h_max
    sig = prm.sigma
    L0 = prm.period_x
    L1 = prm.period_y
    L2 = prm.period_z
    gm1 = prm.gamma - 1.0
    capped = 0
    nimg = iA.shape[0] if MIRROR else 0
    for i in prange(x.shape[0]):
        xi0, xi1, xi2 = _position(x, i)
        mi = m[i]
        h = _h_of_volume(mi / rho[i], hdx)
        if not h <= hmax:
            h = hmax
        s = 0.0
        dsw = 0.0
        y = 0.0
        dy = 0.0
        held = 0
        for it in range(NEWTON_MAX):
            hinv = 1.0 / h
            wn = _w_norm(hinv, sig)
            gn = wn * hinv
            s = mi * _kernel_w(0.0, wn)
            dsw = -DIM * s * hinv  # dW/dh at r = 0: -D W(0) / h
            if PRESSURE_ENERGY:
                y = s * Ep[i]
                dy = dsw * Ep[i]
            sup = 4.0 * h * h
            for w_ in range(-1, nimg):  # -1: the particles; w_ >= 0: their images k = w_
                if MIRROR and w_ >= 0 and not _near_image(xi0, xi1, xi2, mp, mn, iw, w_, sup):
                    continue
                for k in range(ns[i] - 1 if MIRROR and w_ >= 0 else ns[i], _list_end(ns, i)):
                    j = _entry(nb, k) if not MIRROR or k >= ns[i] else np.uint32(i)  # (an image pass starts with i's own image)
                    if MIRROR and w_ >= 0:
                        d0, d1, d2, r2 = _image_separation(xi0, xi1, xi2, x, j, iA, ib, w_, L0, L1, L2)
                    else:
                        d0, d1, d2, r2 = _separation(xi0, xi1, xi2, x, j, L0, L1, L2)
                    if r2 < sup:
                        r = math.sqrt(r2)
                        q = r * hinv
                        w = _kernel_w(q, wn)
                        s += m[j] * w
                        dwdh = (DIM * w + (_kernel_f(q, r, gn, hinv) * r2 if r2 > 0.0 else 0.0)) * hinv
                        dsw -= m[j] * dwdh
                        if PRESSURE_ENERGY:
                            me = m[j] * Ep[j]
                            y += me * w
                            dy -= me * dwdh
            rho_h = mi * wn / sig * hdx ** DIM  # m_i (hdx / h)^D
            dfdh = dsw + DIM * rho_h * hinv
            hn = h - (s - rho_h) / dfdh
            if not (dfdh > 0.0 and hn > 0.5 * h and hn < 2.0 * h):  # fixed-point step instead
                hn = _h_of_volume(mi / s, hdx)
            if hn > hmax:
                hn = hmax
                if h == hmax:
                    held = 1
                    break
            if abs(hn - h) < NEWTON_TOL * h:
                break
            if it < NEWTON_MAX - 1:
                h = hn
        capped += held
        rhop[i] = s  # s, dsw and h are those of the last evaluation
        om[i] = 1.0 + h / (DIM * s) * dsw if held == 0 else 1.0  # held at h_max: h does not follow rho
        if PRESSURE_ENERGY:
            p[i] = gm1 * y
            pr[i] = gm1 * Ep[i] / y
            ze[i] = gm1 * Ep[i] * mi * h * dy / (DIM * s * om[i] * y) if held == 0 else 0.0
        _store_h(hk, i, h, sig)
    return capped


@internal(parallel=True)
def _predict(v, rho, E, a, drho, dE, vp, rhop, Ep, p, c, pr, al, dal, prm, dt):
    """Leap-frog predictor, paper eq. (22): velocity, density and energy at the
    new whole step from the half step and the previous rates; then, where the
    density is not summed (EOS_IN_PREDICT), the equation of state in the same loop.
    The Morris & Monaghan switch's alpha takes a forward Euler step with the
    last rate, kept in [alpha_min, alpha] (its bounds by definition); the Cullen &
    Dehnen switch sets alpha after the rates instead (_cullen_dehnen)."""
    hdt = 0.5 * dt
    a_lo = prm.alpha_min
    a_hi = prm.alpha
    gam = prm.gamma
    rho0 = prm.rho0
    p0 = prm.p0
    c0 = prm.c0
    for i in prange(v.shape[0]):
        if NEED_VP:
            for d in range(DIM):
                vp[i, d] = v[i, d] + hdt * a[i, d]
        if CONTINUITY:
            rhop[i] = rho[i] + hdt * drho[i]
        if ENERGY:
            Ep[i] = E[i] + hdt * dE[i]
        if SWITCHED_AV and not CD_SWITCH:
            al[i] = min(max(al[i] + dt * dal[i], a_lo), a_hi)
        if EOS_IN_PREDICT:
            _eos_at(i, rhop, Ep, p, c, pr, gam, rho0, p0, c0)


@njit(cache=True, inline="always")
def _eos_at(i, rhop, Ep, p, c, pr, gam, rho0, p0, c0):
    """Pressure and sound speed of particle i from its predicted density and
    energy: ideal gas eqs. (10)/(18), or Tait eq. (11) with c^2 = dp/drho; and
    pr = p / rho^2, the particle's share of the pressure term (13)."""
    if EOS == IDEAL_GAS:
        p[i] = ideal_gas_pressure(rhop[i], Ep[i], gam)
        c[i] = ideal_gas_sound_speed(Ep[i], gam)
    else:
        p[i], c[i] = tait_pressure_and_sound_speed(rhop[i], rho0, p0, c0, gam)
    pr[i] = p[i] / (rhop[i] * rhop[i])


@internal(parallel=True)
def _equation_of_state(rhop, Ep, p, c, pr, om, prm):
    """The equation of state (_eos_at) of every particle, after a summed density;
    with the grad-h terms pr = p / (Omega rho^2).  In the pressure-energy
    formulation the density pass has set p and pr (_grad_h_density): here the
    sound speed c = sqrt(gamma (gamma - 1) E) only."""
    gam = prm.gamma
    rho0 = prm.rho0
    p0 = prm.p0
    c0 = prm.c0
    for i in prange(rhop.shape[0]):
        if PRESSURE_ENERGY:
            c[i] = ideal_gas_sound_speed(Ep[i], gam)
            continue
        _eos_at(i, rhop, Ep, p, c, pr, gam, rho0, p0, c0)
        if GRAD_SOLVE:
            pr[i] = pr[i] / om[i]


@internal(parallel=True, fastmath=PAIR_MATH)
def _boundary_pressure(x, vp, rhop, m, ids, p, c, pr, bn, inwall, ns, nb, prm):
    """Pressure of the boundary particles extrapolated from the fluid (Adami, Hu &
    Adams 2012, J. Comput. Phys. 231, eq. 27), for a wall at rest:
        p_w = (sum_f p_f W_wf + g . sum_f rho_f r_wf W_wf) / sum_f W_wf,  r_wf = r_w - r_f,
    rho_w from the inverse Tait EOS, u_w = 0 (no-slip).  A boundary particle with
    no fluid neighbour gets p = 0.  With free slip (FREE_SLIP) p_w >= 0: a wall
    pushes the fluid and never pulls it.

    The walls' check: a fluid particle within dx of boundary particle w and behind
    its normal, (r_f - r_w) . n_w < 0 (_boundary_normals), is inside the wall;
    inwall[w] <- 1 + the first such particle (0: none)."""
    hinv = 1.0 / prm.h
    dx2 = prm.dx * prm.dx
    sup2 = prm.support2
    wn = prm.wnorm
    g0 = prm.g_x
    g1 = prm.g_y
    g2 = prm.g_z
    rho0 = prm.rho0
    p0 = prm.p0
    c0 = prm.c0
    gam = prm.gamma
    inv_gam = 1.0 / gam
    nf = prm.n_fluid
    L0 = prm.period_x
    L1 = prm.period_y
    L2 = prm.period_z
    for i in prange(x.shape[0]):
        if ids[i] < nf:
            continue
        xi0, xi1, xi2 = _position(x, i)
        nw0 = bn[i, 0]
        nw1 = bn[i, 1] if DIM >= 2 else 0.0
        nw2 = bn[i, 2] if DIM >= 3 else 0.0
        intruder = 0
        sw = 0.0
        spw = 0.0
        for k in range(ns[i], _list_end(ns, i)):  # the neighbour list (build_list)
            j = _entry(nb, k)
            if ids[j] >= nf:
                continue
            d0, d1, d2, r2 = _separation(xi0, xi1, xi2, x, j, L0, L1, L2)
            if r2 >= sup2:
                continue
            if intruder == 0 and r2 < dx2 and d0 * nw0 + d1 * nw1 + d2 * nw2 > 0.0:
                intruder = j + 1  # r_wf . n_w > 0: the fluid particle is behind the wall's face
            wij = _kernel_w(math.sqrt(r2) * hinv, wn)
            sw += wij
            spw += (p[j] + rhop[j] * (g0 * d0 + g1 * d1 + g2 * d2)) * wij
        inwall[i] = intruder
        pw = spw / sw if sw > 0.0 else 0.0
        if FREE_SLIP:  # free-surface flows: a wall pushes the fluid and never pulls it (no sticking films)
            pw = max(pw, 0.0)
        pw, rw = tait_density_of_pressure(pw, rho0, p0, inv_gam)
        p[i] = pw
        rhop[i] = rw
        c[i] = c0 * (rw / rho0) ** (0.5 * (gam - 1.0))
        pr[i] = pw / (rw * rw)
        if NEED_VP:
            for d in range(DIM):
                vp[i, d] = 0.0


@internal(parallel=True, fastmath=PAIR_MATH)
def _boundary_normals(x, m, ids, bn, ns, nb, prm):
    """The unit normal of each boundary particle, away from the other boundary
    particles: n_w ~ -sum_b grad_w W_wb m_b/rho0 (towards the fluid for the layers
    that face it; 0 for an isolated boundary particle and where the sum is below
    0.05/h, inside a thick wall, where it has no direction; 0 for fluid particles).
    Boundary particles do not move: computed again only where the list is built
    (the order changes)."""
    hinv = 1.0 / prm.h
    h2 = prm.h * prm.h
    sup2 = prm.support2
    gn = prm.gnorm
    inv_rho0 = 1.0 / prm.rho0
    nf = prm.n_fluid
    L0 = prm.period_x
    L1 = prm.period_y
    L2 = prm.period_z
    for i in prange(x.shape[0]):
        n0 = 0.0
        n1 = 0.0
        n2 = 0.0
        if ids[i] >= nf:
            xi0, xi1, xi2 = _position(x, i)
            for k in range(ns[i], _list_end(ns, i)):  # the neighbour list (build_list)
                j = _entry(nb, k)
                if ids[j] < nf:
                    continue
                d0, d1, d2, r2 = _separation(xi0, xi1, xi2, x, j, L0, L1, L2)
                if r2 >= sup2 or r2 == 0.0:
                    continue
                r = math.sqrt(r2)
                fm = _kernel_f(r * hinv, r, gn, hinv) * m[j] * inv_rho0
                n0 -= fm * d0
                n1 -= fm * d1
                n2 -= fm * d2
        nn = n0 * n0 + n1 * n1 + n2 * n2
        nn = 1.0 / math.sqrt(nn) if nn * h2 > 0.0025 else 0.0  # |sum| ~ 1/h at a wall's face
        bn[i, 0] = n0 * nn
        if DIM >= 2:
            bn[i, 1] = n1 * nn
        if DIM >= 3:
            bn[i, 2] = n2 * nn


@internal(parallel=True, fastmath=PAIR_MATH)
def _transport(x, rhop, m, ns, nb, ab, prm):
    """Transport-velocity acceleration (Adami, Hu & Adams 2013, J. Comput. Phys. 241, eq. 13):
        ab_i = -(p_b/m_i) sum_j (V_i^2 + V_j^2) grad_i W_ij,  V = m/rho.
    The particles are advected with u + dt/2 ab (see _kick_drift): a constant
    background pressure p_b pushes them from crowded to sparse places."""
    hinv = 1.0 / prm.h
    sup2 = prm.support2
    gn = prm.gnorm
    pb = prm.pb
    L0 = prm.period_x
    L1 = prm.period_y
    L2 = prm.period_z
    for i in prange(x.shape[0]):
        xi0, xi1, xi2 = _position(x, i)
        Vi2 = (m[i] / rhop[i]) ** 2
        b0 = 0.0
        b1 = 0.0
        b2 = 0.0
        for k in range(ns[i], _list_end(ns, i)):  # the neighbour list (build_list)
            j = _entry(nb, k)
            d0, d1, d2, r2 = _separation(xi0, xi1, xi2, x, j, L0, L1, L2)
            if r2 >= sup2 or r2 == 0.0:
                continue
            r = math.sqrt(r2)
            kb = transport_push(Vi2, m[j], rhop[j], _kernel_f(r * hinv, r, gn, hinv))
            b0 -= kb * d0
            b1 -= kb * d1
            b2 -= kb * d2
        kb = pb / m[i]
        ab[i, 0] = kb * b0
        if DIM >= 2:
            ab[i, 1] = kb * b1
        if DIM >= 3:
            ab[i, 2] = kb * b2


@internal(parallel=True, fastmath=PAIR_MATH)
def _density_gradient(x, rhop, m, ids, ns, nb, gr, prm):
    """Renormalised density gradient of each fluid particle (Antuono et al. 2010;
    Randles & Libersky 1996), for density diffusion of kind antuono:
        <grad rho>_i = L_i sum_j (rho_j - rho_i) grad_i W_ij V_j,
        L_i = [sum_j r_ji (x) grad_i W_ij V_j]^-1,  V_j = m_j / rho_j,
    over every neighbour (boundary particles carry the extrapolated density).
    L_i makes the gradient exact for a linear field.  Where the matrix is close to
    singular (det below 1e-3 of the full-support value 1: a particle with a few
    neighbours on one side) the plain gradient is kept."""
    hinv = 1.0 / prm.h
    sup2 = prm.support2
    gn = prm.gnorm
    nf = prm.n_fluid
    L0 = prm.period_x
    L1 = prm.period_y
    L2 = prm.period_z
    for i in prange(x.shape[0]):
        if BOUNDARY_PARTICLES and ids[i] >= nf:
            for d in range(DIM):
                gr[i, d] = 0.0
            continue
        xi0, xi1, xi2 = _position(x, i)
        rhoi = rhop[i]
        g0 = 0.0
        g1 = 0.0
        g2 = 0.0
        m00 = 0.0
        m01 = 0.0
        m02 = 0.0
        m11 = 0.0
        m12 = 0.0
        m22 = 0.0
        for k in range(ns[i], _list_end(ns, i)):  # the neighbour list (build_list)
            j = _entry(nb, k)
            d0, d1, d2, r2 = _separation(xi0, xi1, xi2, x, j, L0, L1, L2)
            if r2 >= sup2 or r2 == 0.0:
                continue
            r = math.sqrt(r2)
            fv = _kernel_f(r * hinv, r, gn, hinv) * m[j] / rhop[j]  # grad_i W_ij V_j = fv r_ij
            dr = (rhop[j] - rhoi) * fv
            g0 += dr * d0
            g1 += dr * d1
            g2 += dr * d2
            m00 -= fv * d0 * d0  # r_ji (x) grad_i W_ij V_j = -fv r_ij (x) r_ij (symmetric)
            m01 -= fv * d0 * d1
            m02 -= fv * d0 * d2
            m11 -= fv * d1 * d1
            m12 -= fv * d1 * d2
            m22 -= fv * d2 * d2
        if DIM == 1:
            det = m00
            if abs(det) > 1e-3:
                g0 = g0 / m00
        elif DIM == 2:
            det = m00 * m11 - m01 * m01
            if abs(det) > 1e-3:
                a0 = (m11 * g0 - m01 * g1) / det
                g1 = (m00 * g1 - m01 * g0) / det
                g0 = a0
        else:
            c00 = m11 * m22 - m12 * m12
            c01 = m02 * m12 - m01 * m22
            c02 = m01 * m12 - m02 * m11
            det = m00 * c00 + m01 * c01 + m02 * c02
            if abs(det) > 1e-3:
                c11 = m00 * m22 - m02 * m02
                c12 = m01 * m02 - m00 * m12
                c22 = m00 * m11 - m01 * m01
                a0 = (c00 * g0 + c01 * g1 + c02 * g2) / det
                a1 = (c01 * g0 + c11 * g1 + c12 * g2) / det
                g2 = (c02 * g0 + c12 * g1 + c22 * g2) / det
                g0 = a0
                g1 = a1
        gr[i, 0] = g0
        if DIM >= 2:
            gr[i, 1] = g1
        if DIM >= 3:
            gr[i, 2] = g2


@internal(parallel=True, fastmath=PAIR_MATH)
def _rates(x, vp, rhop, Ep, T, m, ids, pr, ze, p, c, hk, ns, nb, a, drho, dE, nnb, ab, gr, ds, bn, al, dal, dc,
           flo, fhi, ft0, ft1, facc, mp, mn, iA, ib, iw, prm, t, dt):
    """Rates of change by gathering over each particle's neighbours.

    Momentum, eq. (14), with the symmetric pressure term (13) and Monaghan's
    artificial viscosity (17, pairs.monaghan_pi):
        a_i = -sum_j m_j (p_i/rho_i^2 + p_j/rho_j^2 + Pi_ij) grad_i W_ij
    Continuity, eq. (15) (pairs.continuity):  drho_i/dt = sum_j m_j u_ij . grad_i W_ij,
        plus density diffusion (delta-SPH, pairs.density_diffusion) between fluid particles
    Energy, eq. (16):      dE_i/dt = 1/2 sum_j m_j (p_i/rho_i^2 + p_j/rho_j^2 + Pi_ij) u_ij . grad_i W_ij,
        or (ENERGY_ASYMMETRIC, Monaghan 1992) dE_i/dt = sum_j m_j (p_i/rho_i^2 + Pi_ij/2) u_ij . grad_i W_ij:
        both conserve the total energy with the symmetric momentum equation;
        the asymmetric form is the first law of each particle, dE_i = p_i/rho_i^2 drho_i.
    Pressure-energy formulation (PRESSURE_ENERGY; Saitoh & Makino 2013, Hopkins 2013):
        p_i/rho_i^2 -> (gamma-1)^2 E_i E_j f_ij / P_i (pr_i E_j - ze_i / m_j) and p_j/rho_j^2 -> (gamma-1)^2
        E_i E_j f_ji / P_j in momentum and energy, P and the coefficients from the density pass
        (_summation_density: f_ij = 1; _grad_h_density: Hopkins' grad-h f_ij).
    Artificial conductivity (CONDUCTION, Price 2008, pairs.conduction):
        dE_i/dt += sum_j m_j alpha_u v_sig (E_i - E_j)/rhobar_ij r^_ij . grad_i W_ij,
        v_sig = sqrt(|p_i - p_j|/rhobar_ij) (Price 2008) or |u_ij . r^_ij| (Wadsley et al. 2008).
    Viscosity switch (SWITCHED_AV, Morris & Monaghan 1997): Pi_ij with alpha_ij = (alpha_i + alpha_j)/2,
        beta alpha_ij / alpha, and d alpha_i/dt = -(alpha_i - alpha_min)/tau_i + max(-div u_i, 0)(alpha - alpha_i),
        tau_i = h_i/(C c_i), div u_i = -1/rho_i sum_j m_j u_ij . grad_i W_ij (pairs.alpha_rate);
        or (CD_SWITCH, Cullen & Dehnen 2010) div u_i and |curl u_i|, curl u_i = -1/rho_i sum_j m_j u_ij x grad_i W_ij,
        into dc for _cullen_dehnen.
    Viscosity, eq. (19) in the form of Morris, Fox & Zhu 1997 (pairs.morris_viscosity),
        with its dissipation added to dE_i/dt so total energy is kept.
    Transport velocity (Adami, Hu & Adams 2013, pairs.transport_stress): the
        artificial stress of advecting with u~ = u + dt/2 ab (ab from _transport).
    Free slip (FREE_SLIP): no physical viscosity between fluid and boundary
        particles, and the artificial viscosity of such a pair sees the approach
        along the wall's normal only, u_ij . r_ij -> (u_i . n_j)(r_ij . n_j), so it
        damps an impact without a drag along the wall.

    Shifting (Lind et al. 2012; Skillen et al. 2013): the shifting velocity
        ds_i = -A h |u_i| grad C_i, grad C_i = sum_j [1 + R (W_ij/W(dx))^n] grad_i W_ij m_j/rho0,
        only its part along the surface where the divergence of the position
        -sum_j r_ij . grad_i W_ij m_j/rho0 is below the threshold (normal n along
        -sum_j grad_i W_ij m_j/rho0, the plain concentration gradient; Lind et al. 2012);
        the concentration counts particles (V_j = m_j / rho0), so a density summed
        low at a free surface does not make its outer rows weigh more;
        the next drift adds dt ds_i, and the particle's velocity and density follow
        the Taylor expansion (Lind et al. 2012): du_i/dt += (ds_i . grad) u_i,
        drho_i/dt += ds_i . grad rho_i, with the SPH gradients sum_j (q_j - q_i) grad_i W_ij V_j.
    Body forces: gravity g (a runtime value: 0 where a scene has none); buoyancy
        eq. (20) (Foster & Metaxas 1997) a_i += -beta_T (T_i - T0) g, T = E / cv;
        scripted pushes in a box and time window (a loop over none where a scene has none).
    Mirror walls (MIRROR): the images of the neighbours and of i itself act as
        particles, their velocity reflected (_image_velocity); for a Tait fluid an
        image carries its particle's pressure plus the hydrostatic difference
        (Colagrossi & Landrini 2003, J. Comput. Phys. 191, sec. 3.2):
        p_j' = p_j + rho_j g . (x_j' - x_j), rho_j' from the inverse Tait EOS, so a
        mirror floor holds a column at rest (_mirror_hydrostatic).
    Each particle sums its own pairs (gather) over its Verlet list: no atomics,
    results independent of the thread count.  With a fixed h the pair terms
    have no branch on the distance or the approach: entries beyond the support
    get grad W = 0, receding pairs mu = 0.  Disordered flows make those branches
    random, and mispredicting them cost more than the arithmetic they skipped.
    """
    h = prm.h
    hinv = 1.0 / h
    sup2 = prm.support2
    gn = prm.gnorm
    alpha = prm.alpha
    beta = prm.beta
    eta2 = prm.eta2
    eta_f2 = prm.eta2 / (h * h)  # (eta / h)^2, for per-pair smoothing lengths
    nu = prm.nu
    alpha_u = prm.alpha_u
    a_min = prm.alpha_min
    a_decay = prm.av_decay
    b_per_a = prm.beta_per_alpha
    diffusion = prm.diffusion
    rho0 = prm.rho0
    hydro_k = prm.hydro_k
    inv_gamma = 1.0 / prm.gamma
    inv_rho0 = 1.0 / rho0
    p0 = prm.p0
    wn = prm.wnorm
    sh_a = prm.shift_a * h
    sh_r = prm.shift_r
    sh_n = prm.shift_n
    sh_surf = prm.shift_surface
    w_dx_inv = prm.w_dx_inv
    g0 = prm.g_x
    g1 = prm.g_y
    g2 = prm.g_z
    bb = prm.buoy_beta
    T0 = prm.T0
    cv = prm.cv
    nf = prm.n_fluid
    L0 = prm.period_x
    L1 = prm.period_y
    L2 = prm.period_z
    nimg = iA.shape[0] if MIRROR else 0
    for i in prange(x.shape[0]):
        xi0, xi1, xi2 = _position(x, i)
        vi0 = vp[i, 0] if NEED_VP else 0.0
        vi1 = vp[i, 1] if NEED_VP and DIM >= 2 else 0.0
        vi2 = vp[i, 2] if NEED_VP and DIM >= 3 else 0.0
        if BOUNDARY_PARTICLES and ids[i] >= nf:  # boundary particle: no motion, no rates
            for d in range(DIM):
                a[i, d] = 0.0
            if CONTINUITY:
                drho[i] = 0.0
            if ENERGY:
                dE[i] = 0.0
            if SHIFTING:
                for d in range(DIM):
                    ds[i, d] = 0.0
            if SWITCHED_AV and not CD_SWITCH:
                dal[i] = 0.0
            if CD_SWITCH:
                dc[i, 0] = 0.0
                dc[i, 1] = 0.0
            nnb[i] = 0
            continue
        rhoi = rhop[i]
        pri = pr[i]
        zei = ze[i] if PRESSURE_ENERGY and GRAD_SOLVE else 0.0
        inv_mi = 1.0 / m[i] if PRESSURE_ENERGY and GRAD_SOLVE else 0.0
        ci = c[i]
        a0 = 0.0
        a1 = 0.0
        a2 = 0.0
        dr = 0.0
        de = 0.0
        b0 = 0.0
        b1 = 0.0
        b2 = 0.0
        Vi2 = (m[i] / rhoi) ** 2 if TRANSPORT else 0.0
        s0 = 0.0  # shifting: grad C_i, its plain sum (the surface normal) and the divergence of the position
        s1 = 0.0
        s2 = 0.0
        q0 = 0.0
        q1 = 0.0
        q2 = 0.0
        divr = 0.0
        u00 = 0.0  # shifting: grad u_i (u00 = du_x/dx, u01 = du_x/dy, ...) and grad rho_i, for the
        u01 = 0.0  # Taylor correction of the shifted particle's velocity and density
        u02 = 0.0
        u10 = 0.0
        u11 = 0.0
        u12 = 0.0
        u20 = 0.0
        u21 = 0.0
        u22 = 0.0
        gr0 = 0.0
        gr1 = 0.0
        gr2 = 0.0
        dv = 0.0  # viscosity switch: sum_j m_j u_ij . grad_i W_ij = -rho_i div u_i
        w0 = 0.0  # Cullen & Dehnen switch: sum_j m_j u_ij x grad_i W_ij = -rho_i curl u_i
        w1 = 0.0
        w2 = 0.0
        ali = al[i] if SWITCHED_AV else alpha
        Ei = Ep[i] if ENERGY else 0.0
        pi_ = p[i] if CONDUCTIVITY == CONDUCTIVITY_PRESSURE else 0.0
        cnt = 0
        for w in range(-1, nimg):  # -1: the particles; w >= 0: their images k = w
            if MIRROR and w >= 0 and not _near_image(xi0, xi1, xi2, mp, mn, iw, w, sup2):
                continue
            for k in range(ns[i] - 1 if MIRROR and w >= 0 else ns[i], _list_end(ns, i)):  # the list (build_list)
                j = _entry(nb, k) if not MIRROR or k >= ns[i] else np.uint32(i)  # (an image pass starts with i's own image)
                if MIRROR and w >= 0:
                    if BOUNDARY_PARTICLES and ids[j] >= nf:
                        continue  # boundary particles have no images
                    d0, d1, d2, r2 = _image_separation(xi0, xi1, xi2, x, j, iA, ib, w, L0, L1, L2)
                    if r2 == 0.0:
                        continue  # i on the wall: its own image coincides and adds nothing
                    vj0, vj1, vj2 = _image_velocity(vp, j, iA, w) if NEED_VP else (0.0, 0.0, 0.0)
                else:
                    d0, d1, d2, r2 = _separation(xi0, xi1, xi2, x, j, L0, L1, L2)
                    vj0 = vp[j, 0] if NEED_VP else 0.0
                    vj1 = vp[j, 1] if NEED_VP and DIM >= 2 else 0.0
                    vj2 = vp[j, 2] if NEED_VP and DIM >= 3 else 0.0
                if ADAPTIVE_H:
                    if r2 >= sup2:
                        continue
                    hm = max(hk[i, 3], hk[j, 3])  # the pair's support is 2 max(h_i, h_j)
                    if r2 >= 4.0 * hm * hm:
                        continue
                    cnt += 1
                    if r2 == 0.0:
                        continue  # coincident particles: grad W = 0 by symmetry
                else:
                    # No branch on the distance (random in a disordered flow): a list entry
                    # beyond the support gets f = 0 below, so it adds nothing; coincident
                    # particles (r = 0) have r_ij = 0 and add nothing either.
                    inside = r2 < sup2
                    cnt += inside
                r = math.sqrt(r2)
                u0 = vi0 - vj0
                u1 = vi1 - vj1
                u2 = vi2 - vj2
                udotr = u0 * d0 + u1 * d1 + u2 * d2
                rhoj = rhop[j]
                prj = pr[j]
                if MIRROR_HYDROSTATIC and w >= 0:
                    rhoj, prj = _mirror_hydrostatic(xi0 - d0, xi1 - d1, xi2 - d2, x, j, p[j], rhoj, prj,
                                                    g0, g1, g2, rho0, p0, inv_gamma, L0, L1, L2)
                pij = pri + prj
                if ADAPTIVE_H:  # grad W_ij = (grad W(h_i) + grad W(h_j)) / 2, h_ij = (h_i + h_j) / 2
                    fi_ = _kernel_f(r * hk[i, 0], r, hk[i, 2], hk[i, 0])  # grad W(h_i) / r, grad W(h_j) / r
                    fj_ = _kernel_f(r * hk[j, 0], r, hk[j, 2], hk[j, 0])
                    f = 0.5 * (fi_ + fj_)
                    hij = 0.5 * (hk[i, 3] + hk[j, 3])
                    eta2 = eta_f2 * hij * hij
                else:
                    hij = h
                    if KERNEL == WENDLAND_C2:  # grad_i W_ij = f * r_ij
                        f = wendland_dwdr_over_r_in_support(r * hinv, gn, hinv, DIM)
                    elif KERNEL == CUBIC_SPLINE:  # both pieces computed and one selected
                        f = cubic_dwdr_over_r_select(r * hinv, 1.0 / r, gn, hinv)
                    else:
                        f = _kernel_f(r * hinv, r, gn, hinv)
                    f = f if inside else 0.0
                    fi_ = f
                    fj_ = f
                if AV:
                    ur = udotr
                    if FREE_SLIP and ids[j] >= nf:  # against the wall: the normal approach only
                        nj0 = bn[j, 0]
                        nj1 = bn[j, 1] if DIM >= 2 else 0.0
                        nj2 = bn[j, 2] if DIM >= 3 else 0.0
                        ur = (vi0 * nj0 + vi1 * nj1 + vi2 * nj2) * (d0 * nj0 + d1 * nj1 + d2 * nj2)
                    if SWITCHED_AV:
                        aij = 0.5 * (ali + al[j])
                        piv = monaghan_pi(r2, eta2, rhoi, rhoj, hij, ur, ci, c[j], aij, b_per_a * aij)
                    else:
                        piv = monaghan_pi(r2, eta2, rhoi, rhoj, hij, ur, ci, c[j], alpha, beta)
                    pij += piv
                else:
                    piv = 0.0
                if PRESSURE_ENERGY:  # m_j (gamma-1)^2 E_i E_j f_ij / P_i and f_ji / P_j (_grad_h_density)
                    if GRAD_SOLVE:
                        mti = m[j] * pri * Ep[j] - zei
                        mtj = m[j] * (prj * Ei - ze[j] * inv_mi)
                        gi = fi_
                        gj = fj_
                    else:  # f_ij = 1, grad W_ij the pair's (_summation_density)
                        mti = m[j] * pri * Ep[j]
                        mtj = m[j] * prj * Ei
                        gi = f
                        gj = f
                    fac = mti * gi + mtj * gj + m[j] * piv * f
                elif GRAD_SOLVE:  # each particle's pressure with its own h (pr = p / (Omega rho^2))
                    fac = m[j] * (pri * fi_ + prj * fj_ + piv * f)
                else:
                    fac = m[j] * pij * f
                a0 -= fac * d0
                a1 -= fac * d1
                a2 -= fac * d2
                if CONTINUITY:
                    dr += continuity(m[j], f, udotr)
                    if DENSITY_DIFFUSION != DIFFUSION_NONE:
                        rij = rhoi - rhoj
                        if DENSITY_DIFFUSION == DIFFUSION_ANTUONO:
                            gi_r = gr[i, 0] * d0 + (gr[i, 1] * d1 if DIM >= 2 else 0.0) + (gr[i, 2] * d2 if DIM >= 3 else 0.0)
                            gj_r = gr[j, 0] * d0 + (gr[j, 1] * d1 if DIM >= 2 else 0.0) + (gr[j, 2] * d2 if DIM >= 3 else 0.0)
                            rij -= antuono_correction(gi_r, gj_r)
                        elif DENSITY_DIFFUSION == DIFFUSION_FOURTAKAS:
                            rij -= hydrostatic_difference(rho0, hydro_k, g0 * d0 + g1 * d1 + g2 * d2, inv_gamma)
                        ddr = density_diffusion(diffusion, rij, m[j], rhoj, f, r2, eta2)
                        if BOUNDARY_PARTICLES:  # between fluid particles only
                            ddr = ddr if ids[j] < nf else 0.0
                        dr += ddr
                if ENERGY:
                    if ENERGY_ASYMMETRIC and PRESSURE_ENERGY:
                        de += (mti * gi + 0.5 * m[j] * piv * f) * udotr
                    elif ENERGY_ASYMMETRIC and GRAD_SOLVE:
                        de += m[j] * (pri * fi_ + 0.5 * piv * f) * udotr
                    elif ENERGY_ASYMMETRIC:
                        de += m[j] * (pri + 0.5 * piv) * f * udotr
                    else:
                        de += 0.5 * fac * udotr
                    if CONDUCTION:
                        de += conduction(m[j], alpha_u, Ei, Ep[j], rhoi, rhoj, pi_, p[j], udotr, r,
                                         f, CONDUCTIVITY, 0.5 * (ci + c[j]))
                if SWITCHED_AV:
                    dv += m[j] * f * udotr
                if CD_SWITCH:
                    mf = m[j] * f
                    w2 += mf * (u0 * d1 - u1 * d0)
                    if DIM >= 3:
                        w0 += mf * (u1 * d2 - u2 * d1)
                        w1 += mf * (u2 * d0 - u0 * d2)
                if TRANSPORT:
                    abi_r = ab[i, 0] * d0 + (ab[i, 1] * d1 if DIM >= 2 else 0.0) + (ab[i, 2] * d2 if DIM >= 3 else 0.0)
                    abj_r = ab[j, 0] * d0 + (ab[j, 1] * d1 if DIM >= 2 else 0.0) + (ab[j, 2] * d2 if DIM >= 3 else 0.0)
                    kb, abi_g, abj_g = transport_stress(Vi2, m[j], rhoj, m[i], dt, abi_r, abj_r, f, rhoi)
                    b0 += kb * (vi0 * abi_g + vp[j, 0] * abj_g)
                    if DIM >= 2:
                        b1 += kb * (vi1 * abi_g + vp[j, 1] * abj_g)
                    if DIM >= 3:
                        b2 += kb * (vi2 * abi_g + vp[j, 2] * abj_g)
                if SHIFTING:
                    # the particle concentration counts particles: V_j = m_j / rho0 (a summed density
                    # is low at a free surface, and m_j / rho_j would make the outer rows weigh more)
                    fc = f * m[j] * inv_rho0
                    sw = shifting_weight(_kernel_w(r * hinv, wn) if inside else 0.0, w_dx_inv, sh_r, sh_n) * fc
                    s0 += sw * d0
                    s1 += sw * d1
                    s2 += sw * d2
                    q0 += fc * d0
                    q1 += fc * d1
                    q2 += fc * d2
                    divr -= fc * r2
                    fv = f * m[j] / rhoj  # grad_i W_ij V_j = fv r_ij, V_j = m_j / rho_j
                    # grad u_i = sum_j (u_j - u_i) (x) grad_i W_ij V_j, with u_j - u_i = -u_ij
                    u00 -= u0 * fv * d0
                    u01 -= u0 * fv * d1
                    u02 -= u0 * fv * d2
                    u10 -= u1 * fv * d0
                    u11 -= u1 * fv * d1
                    u12 -= u1 * fv * d2
                    u20 -= u2 * fv * d0
                    u21 -= u2 * fv * d1
                    u22 -= u2 * fv * d2
                    if CONTINUITY:
                        drj = (rhoj - rhoi) * fv
                        gr0 += drj * d0
                        gr1 += drj * d1
                        gr2 += drj * d2
                if VISC:
                    kv = morris_viscosity(m[j], nu, rhoi, rhoj, f, r2, eta2)
                    if FREE_SLIP:
                        kv = kv if ids[j] < nf else 0.0
                    a0 += kv * u0
                    a1 += kv * u1
                    a2 += kv * u2
                    if ENERGY:
                        de -= 0.5 * kv * (u0 * u0 + u1 * u1 + u2 * u2)
        if TRANSPORT:
            a0 += b0
            a1 += b1
            a2 += b2
        if SHIFTING:
            k_s = -sh_a * math.sqrt(vi0 * vi0 + vi1 * vi1 + vi2 * vi2)
            s0 *= k_s
            s1 *= k_s
            s2 *= k_s
            if divr < sh_surf:  # near the free surface: only the part along it
                qq = q0 * q0 + q1 * q1 + q2 * q2
                if qq > 0.0:  # the normal n = -sum_j grad_i W_ij V_j / |.|: remove (s . n) n
                    qn = 1.0 / math.sqrt(qq)
                    n0 = q0 * qn
                    n1 = q1 * qn
                    n2 = q2 * qn
                    sn = s0 * n0 + s1 * n1 + s2 * n2
                    s0 -= sn * n0
                    s1 -= sn * n1
                    s2 -= sn * n2
            ds[i, 0] = s0
            if DIM >= 2:
                ds[i, 1] = s1
            if DIM >= 3:
                ds[i, 2] = s2
            # the particle moves by dt ds relative to the flow: its velocity and (with the
            # continuity equation) its density follow the Taylor expansion, du/dt += (ds . grad) u
            a0 += s0 * u00 + s1 * u01 + s2 * u02
            a1 += s0 * u10 + s1 * u11 + s2 * u12
            a2 += s0 * u20 + s1 * u21 + s2 * u22
            if CONTINUITY:
                dr += s0 * gr0 + s1 * gr1 + s2 * gr2
        a0 += g0  # gravity: a runtime value, 0 where a scene has none
        a1 += g1
        a2 += g2
        if BUOYANCY:
            Ti = Ep[i] / cv if ENERGY else T[i]
            bf = -bb * (Ti - T0)
            a0 += bf * g0
            a1 += bf * g1
            a2 += bf * g2
        for k in range(ft0.shape[0]):  # scripted pushes (none: no iteration)
            if t >= ft0[k] and t <= ft1[k]:
                inside = xi0 >= flo[k, 0] and xi0 <= fhi[k, 0]
                if DIM >= 2:
                    inside = inside and xi1 >= flo[k, 1] and xi1 <= fhi[k, 1]
                if DIM >= 3:
                    inside = inside and xi2 >= flo[k, 2] and xi2 <= fhi[k, 2]
                if inside:
                    a0 += facc[k, 0]
                    if DIM >= 2:
                        a1 += facc[k, 1]
                    if DIM >= 3:
                        a2 += facc[k, 2]
        a[i, 0] = a0
        if DIM >= 2:
            a[i, 1] = a1
        if DIM >= 3:
            a[i, 2] = a2
        if CONTINUITY:
            drho[i] = dr
        if ENERGY:
            dE[i] = de
        if CD_SWITCH:
            dc[i, 0] = -dv / rhoi
            dc[i, 1] = math.sqrt(w0 * w0 + w1 * w1 + w2 * w2) / rhoi
        elif SWITCHED_AV:
            hi_ = hk[i, 3] if ADAPTIVE_H else h
            dal[i] = alpha_rate(ali, a_min, alpha, dv / rhoi, hi_, a_decay * ci)
        nnb[i] = cnt


@internal(parallel=True)
def _cullen_dehnen(al, dal, dc, c, hk, ids, prm, dt):
    """The Cullen & Dehnen (2010) switch, after the rates (pairs.cullen_dehnen_alpha):
    alpha_i from the rate of compression d(div u_i)/dt = (div u_i - dal_i)/dt, where
    dal_i holds div u_i of the last evaluation; then dal_i <- div u_i.  A loop of its
    own, so the rates read every neighbour's alpha of the same step.  dt = 0 (the
    start, a restore) leaves alpha as it is."""
    a_min = prm.alpha_min
    a_max = prm.alpha
    decay = prm.av_decay
    h = prm.h
    nf = prm.n_fluid
    for i in prange(al.shape[0]):
        if BOUNDARY_PARTICLES and ids[i] >= nf:
            continue
        if dt > 0.0:
            hi_ = hk[i, 3] if ADAPTIVE_H else h
            al[i] = cullen_dehnen_alpha(al[i], a_min, a_max, dc[i, 0], dal[i], dc[i, 1], hi_, c[i], decay, dt)
        dal[i] = dc[i, 0]


@njit(cache=True, inline="always")
def _before_rates(S, K, W, ns, nb, prm, counters, dt):
    """Step 4 up to the rates: the predictor, the smoothing lengths and density,
    the equation of state, and what the rates read besides (transport velocity,
    boundary particles' pressure, density gradient)."""
    _predict(S.v, S.rho, S.E, S.a, S.drho, S.dE, K.vp, K.rhop, K.Ep, K.p, K.c, K.pr, S.al, S.dal, prm, dt)
    if ADAPTIVE_H:
        if GRAD_SOLVE:
            capped = _grad_h_density(S.x, S.m, S.rho, K.rhop, K.hk, K.om, K.Ep, K.p, K.pr, K.ze, ns, nb,
                                     W.mirror_point, W.mirror_normal, W.image_map, W.image_shift, W.image_walls,
                                     prm)
        else:
            capped = _smoothing_lengths(S.m, S.rho, K.hk, prm)
        counters[C_HCAPPED] += capped
        counters[C_HMIN] = np.min(K.hk[:, 3])
    if SUMMATION:
        if not GRAD_SOLVE:
            _summation_density(S.x, S.m, K.rhop, K.hk, K.Ep, K.p, K.pr, ns, nb, W.mirror_point, W.mirror_normal,
                               W.image_map, W.image_shift, W.image_walls, prm)
        for i in range(K.rhop.shape[0]):   # (a loop, not a slice copy: numba's shape check of that costs 2.6 s to compile)
            S.rho[i] = K.rhop[i]
    if not EOS_IN_PREDICT:
        _equation_of_state(K.rhop, K.Ep, K.p, K.c, K.pr, K.om, prm)
    if TRANSPORT:
        _transport(S.x, K.rhop, S.m, ns, nb, K.ab, prm)
    if BOUNDARY_PARTICLES:
        _boundary_pressure(S.x, K.vp, K.rhop, S.m, S.ids, K.p, K.c, K.pr, K.bn, K.inwall, ns, nb, prm)
    if DENSITY_DIFFUSION == DIFFUSION_ANTUONO:
        _density_gradient(S.x, K.rhop, S.m, S.ids, ns, nb, K.gr, prm)


@njit(cache=True, inline="always")
def _all_rates(S, K, W, X, ns, nb, prm, t, dt):
    """Step 4's pair loop: the rates of every term (_rates)."""
    _rates(S.x, K.vp, K.rhop, K.Ep, S.T, S.m, S.ids, K.pr, K.ze, K.p, K.c, K.hk, ns, nb, S.a, S.drho, S.dE, K.nnb,
           K.ab, K.gr, K.ds, K.bn, S.al, S.dal, K.dc,
           X.lo, X.hi, X.t_start, X.t_end, X.acceleration, W.mirror_point, W.mirror_normal, W.image_map,
           W.image_shift, W.image_walls, prm, t, dt)


@njit(cache=True, inline="always")
def _after_rates(S, K, prm, dt):
    """Step 4 after the rates: the Cullen & Dehnen switch's alpha."""
    if CD_SWITCH:
        _cullen_dehnen(S.al, S.dal, K.dc, K.c, K.hk, S.ids, prm, dt)


@njit(cache=True, inline="always")
def _evaluate(S, K, G, W, X, ns, nb, prm, counters, t, dt):
    """Predict, then density, EOS and rates at time t on the sorted state.

    dt is the step that led to t (0 at the start: the predictor is the identity).
    """
    _before_rates(S, K, W, ns, nb, prm, counters, dt)
    _all_rates(S, K, W, X, ns, nb, prm, t, dt)
    _after_rates(S, K, prm, dt)


# ------------------------------------------------------------ observables
@internal(parallel=True)
def _reduce_blocks(x, v, rho, E, m, ids, a, c, nnb, inwall, part, lo, hi, prm):
    """Per-block partial observables and first offending particle per check
    (fixed blocks: the sums do not depend on the thread count)."""
    n = x.shape[0]
    nblk = part.shape[0]
    g0 = prm.g_x
    g1 = prm.g_y
    g2 = prm.g_z
    rho0 = prm.rho0
    p0 = prm.p0
    gam = prm.gamma
    rf = prm.rho_factor
    for b in prange(nblk):
        ek = 0.0
        et = 0.0
        ep = 0.0
        m0 = 0.0
        m1 = 0.0
        m2 = 0.0
        u2max = 0.0
        cmax = 0.0
        a2max = 0.0
        rdev = 0.0
        nsum = 0.0
        bad_nf = -1
        bad_dom = -1
        bad_rho = -1
        bad_wall = -1
        bad_pos = -1
        for i in range(b * BLOCK, min(n, (b + 1) * BLOCK)):
            u2 = 0.0
            aa = 0.0
            for d in range(DIM):
                u2 += v[i, d] * v[i, d]
                aa += a[i, d] * a[i, d]
                if bad_nf < 0 and not (math.isfinite(x[i, d]) and math.isfinite(v[i, d])):
                    bad_nf = i
                if bad_dom < 0 and (x[i, d] < lo[d] or x[i, d] > hi[d]):
                    bad_dom = i
            mi = m[i]
            ek += 0.5 * mi * u2
            if ENERGY:
                et += mi * E[i]
                if bad_nf < 0 and not math.isfinite(E[i]):
                    bad_nf = i
                if EOS == IDEAL_GAS and bad_pos < 0 and E[i] <= 0.0:  # then p = (gamma - 1) rho E <= 0
                    bad_pos = i
            elif EOS == TAIT and not (BOUNDARY_PARTICLES and ids[i] >= prm.n_fluid):
                if rho[i] > 0.0:
                    et += mi * tait_energy(rho[i], rho0, p0, gam)
            # gravity is a runtime value: 0 where a scene has none
            ep -= mi * (g0 * x[i, 0] + (g1 * x[i, 1] if DIM >= 2 else 0.0)
                        + (g2 * x[i, 2] if DIM >= 3 else 0.0))
            m0 += mi * v[i, 0]
            if DIM >= 2:
                m1 += mi * v[i, 1]
            if DIM >= 3:
                m2 += mi * v[i, 2]
            u2max = max(u2max, u2)
            a2max = max(a2max, aa)
            cmax = max(cmax, c[i])
            rdev = max(rdev, abs(rho[i] - rho0) / rho0)
            nsum += nnb[i]
            if bad_nf < 0 and not math.isfinite(rho[i]):
                bad_nf = i
            if bad_rho < 0:
                if rho[i] <= 0.0 or (rf > 0.0 and (rho[i] > rf * rho0 or rho[i] * rf < rho0)):
                    bad_rho = i
            if BOUNDARY_PARTICLES and bad_wall < 0 and inwall[i] > 0:
                bad_wall = inwall[i] - 1  # the fluid particle behind boundary particle i
        part[b, 0] = ek
        part[b, 1] = et
        part[b, 2] = ep
        part[b, 3] = m0
        part[b, 4] = m1
        part[b, 5] = m2
        part[b, 6] = u2max
        part[b, 7] = cmax
        part[b, 8] = a2max
        part[b, 9] = rdev
        part[b, 10] = nsum
        part[b, 11] = bad_nf
        part[b, 12] = bad_dom
        part[b, 13] = bad_rho
        part[b, 14] = bad_wall
        part[b, 15] = bad_pos


@njit(cache=True, inline="always")
def observe(S, K, G, prm, obs, row):
    """Fill obs[row] (all but time, dt, limit, CFL); return (status, particle, |a|max).

    Checks, in order: non-finite values, particles outside the domain, density
    out of bounds, fluid particles inside a wall (boundary particles), a non-positive thermal
    energy (ideal gas).  The CFL check is done by the caller, which knows dt.
    """
    part = K.part
    _reduce_blocks(S.x, S.v, S.rho, S.E, S.m, S.ids, S.a, K.c, K.nnb, K.inwall, part, G.lo, G.hi, prm)
    nblk = part.shape[0]
    ek = 0.0
    et = 0.0
    ep = 0.0
    m0 = 0.0
    m1 = 0.0
    m2 = 0.0
    u2max = 0.0
    cmax = 0.0
    a2max = 0.0
    rdev = 0.0
    nsum = 0.0
    for b in range(nblk):
        ek += part[b, 0]
        et += part[b, 1]
        ep += part[b, 2]
        m0 += part[b, 3]
        m1 += part[b, 4]
        m2 += part[b, 5]
        u2max = max(u2max, part[b, 6])
        cmax = max(cmax, part[b, 7])
        a2max = max(a2max, part[b, 8])
        rdev = max(rdev, part[b, 9])
        nsum += part[b, 10]
    status = S_OK
    bad = -1
    for code, col in ((S_NONFINITE, 11), (S_DOMAIN, 12), (S_DENSITY, 13), (S_WALL, 14), (S_POSITIVITY, 15)):
        if status == S_OK:
            for b in range(nblk):
                if part[b, col] >= 0:
                    status = code
                    bad = int(part[b, col])
                    break
    obs[row, O_EKIN] = ek
    obs[row, O_ETHERM] = et
    obs[row, O_EPOT] = ep
    obs[row, O_MOM] = m0
    obs[row, O_MOM + 1] = m1
    obs[row, O_MOM + 2] = m2
    obs[row, O_UMAX] = math.sqrt(u2max)
    obs[row, O_CMAX] = cmax
    obs[row, O_RHO_DEV] = rdev
    obs[row, O_NEIGHBOURS] = nsum / S.x.shape[0]
    return status, bad, math.sqrt(a2max)


@njit(cache=True, inline="always")
def next_dt(prm, counters, umax, cmax, amax):
    """Time step from the named limits (Monaghan 1992; Morris et al. 1997):
    convective C h/(c + |u|)max, force C_f sqrt(h/|a|max), viscous C_v h^2/nu,
    capped at dt_max (adaptive h: the smallest h).  Returns (dt, limit code)."""
    if prm.dt_fixed > 0.0:
        return prm.dt_fixed, LIMIT_FIXED
    h = counters[C_HMIN] if ADAPTIVE_H else prm.h
    dt = np.inf
    lim = LIMIT_CONVECTIVE
    if cmax + umax > 0.0:
        dt = prm.cfl * h / (cmax + umax)
    if amax > 0.0:
        dtf = prm.force_c * math.sqrt(h / amax)
        if dtf < dt:
            dt = dtf
            lim = LIMIT_FORCE
    if VISC and prm.nu > 0.0:
        dtv = prm.visc_c * h * h / prm.nu
        if dtv < dt:
            dt = dtv
            lim = LIMIT_VISCOUS
    if dt > prm.dt_max:
        dt = prm.dt_max
        lim = LIMIT_MAX
    return dt, lim


# ------------------------------------------------- the variant's parts of a step
# advance (the geometry module's, sphrun.engine.shared) is compiled once for a
# geometry and calls these through function pointers (sphrun.engine.driver): a
# new variant compiles its own parts and kernels, not the stepping loop again.
@njit(cache=True)
def evaluate(S, K, G, W, X, ns, nb, prm, counters, t, dt):
    """Step 4 of advance: predict, density, EOS and rates at time t (_evaluate)."""
    _evaluate(S, K, G, W, X, ns, nb, prm, counters, t, dt)


@internal(cache=False)
def warm_rates(S, K, G, W, X, ns, nb, prm, counters, t, dt):
    """Never run nor compiled: typing it (sphrun.engine.jit.type_calls) compiles,
    and caches, the rates' kernel (_rates) with the argument types evaluate gives
    it.  sphrun.precompile types it in one process while the other types
    warm_kernels, and compiles evaluate after both (sphrun.engine.driver.AFTER),
    so that evaluate loads its kernels from numba's cache and links them into its
    code as its own compile of them would."""
    if prm.h < 0.0:   # a test numba cannot fold away, so that the calls are typed (and their kernels compiled)
        _all_rates(S, K, W, X, ns, nb, prm, t, dt)


@internal(cache=False)
def warm_kernels(S, K, G, W, X, ns, nb, prm, counters, t, dt):
    """Never run nor compiled: typing it compiles, and caches, evaluate's kernels
    but the rates' (see warm_rates): the predictor, density, equation of state
    and the others."""
    if prm.h < 0.0:
        _before_rates(S, K, W, ns, nb, prm, counters, dt)
        _after_rates(S, K, prm, dt)


@njit(cache=True)
def observed(S, K, G, prm, obs, row):
    """Step 6 of advance: obs[row] and the checks (observe); (status, particle, |a|max)."""
    return observe(S, K, G, prm, obs, row)


@njit(cache=True)
def normals(x, m, ids, bn, ns, nb, prm):
    """The boundary particles' normals after a list build (_boundary_normals); nothing
    in a variant without boundary particles."""
    if BOUNDARY_PARTICLES:
        _boundary_normals(x, m, ids, bn, ns, nb, prm)


@njit(cache=True)
def limits(prm, counters, umax, cmax, amax):
    """(next dt, its limit, the h of the Courant number): next_dt and the smallest
    h where it varies (counters[C_HMIN], set by _evaluate), else prm.h."""
    dt, lim = next_dt(prm, counters, umax, cmax, amax)
    return dt, lim, counters[C_HMIN] if ADAPTIVE_H else prm.h
