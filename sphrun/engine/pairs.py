r"""Pair terms: what one neighbour j adds to particle i's sums.

Each function is the pair body of one term, inlined into the fused loops of
:mod:`sphrun.engine.body` under that term's switch.  They use the pair
quantities the body names once for every loop (its glossary):

    r_ij = x_i - x_j (nearest image), r2 = |r_ij|^2, grad_i W_ij = f r_ij,
    u_ij = u_i - u_j (predicted velocities), udotr = u_ij . r_ij,
    eta2 = (eta h)^2, the regulariser of 1/r^2.

The functions are plain arithmetic on scalars (no switches, no arrays), so a
term's formula reads here as its reference writes it.
"""

import math

from numba import njit


@njit(cache=True, inline="always")
def monaghan_pi(r2, eta2, rhoi, rhoj, hij, udotr, ci, cj, alpha, beta):
    """Monaghan artificial viscosity (paper eq. 17; Monaghan 1992, Annu. Rev.
    Astron. Astrophys. 30), added to the pair's p_i/rho_i^2 + p_j/rho_j^2:

        Pi_ij = (-alpha cbar_ij mu_ij + beta mu_ij^2) / rhobar_ij,
        mu_ij = h_ij min(u_ij . r_ij, 0) / (r_ij^2 + eta^2).

    No branch on the approach: mu = 0 for receding pairs.  One reciprocal gives
    both 1/(r^2 + eta^2) and 1/rhobar = 2/(rho_i + rho_j)."""
    e2 = r2 + eta2
    rs = rhoi + rhoj
    inv = 1.0 / (e2 * rs)
    mu = hij * min(udotr, 0.0) * rs * inv
    return mu * (beta * mu - alpha * 0.5 * (ci + cj)) * 2.0 * e2 * inv


@njit(cache=True, inline="always")
def continuity(mj, f, udotr):
    """Continuity equation (paper eq. 15): drho_i/dt += m_j u_ij . grad_i W_ij."""
    return mj * f * udotr


@njit(cache=True, inline="always")
def morris_viscosity(mj, nu, rhoi, rhoj, f, r2, eta2):
    """Physical viscosity in the form of Morris, Fox & Zhu 1997 (J. Comput. Phys.
    136; paper eq. 19), mu = rho nu:

        du_i/dt += K u_ij,  K = m_j (mu_i + mu_j)/(rho_i rho_j) r_ij . grad_i W_ij / (r_ij^2 + eta^2).

    Returns K; with the energy equation its dissipation -K |u_ij|^2 / 2 goes
    into dE_i/dt, so total energy is kept."""
    return mj * nu * (rhoi + rhoj) / (rhoi * rhoj) * f * r2 / (r2 + eta2)


@njit(cache=True, inline="always")
def density_diffusion(coef, drho_ij, mj, rhoj, f, r2, eta2):
    """Density diffusion (delta-SPH) of one pair; Molteni & Colagrossi 2009
    (Comput. Phys. Commun. 180, their eq. 9) and its corrected forms:

        drho_i/dt += delta h c0 sum_j psi_ij . grad_i W_ij V_j,
        psi_ij = 2 (rho_j - rho_i + correction_ij) r_ji / |r_ij|^2,  V_j = m_j / rho_j,

    which with grad_i W_ij = f r_ij is 2 delta h c0 drho_ij f r^2/(r^2 + eta^2) V_j,
    drho_ij = rho_i - rho_j - correction_ij (``coef`` = delta h c0).  Molteni:
    no correction; Antuono et al. 2010 (Comput. Phys. Commun. 181): the
    renormalised gradient, :func:`antuono_correction`; Fourtakas et al. 2019
    (Comput. Fluids 190): the hydrostatic part, :func:`hydrostatic_difference`.
    Antisymmetric in i, j, so sum_i V_i drho_i/dt is unchanged."""
    return 2.0 * coef * drho_ij * f * r2 / (r2 + eta2) * mj / rhoj


@njit(cache=True, inline="always")
def antuono_correction(gi_r, gj_r):
    """Antuono et al. 2010 (eq. 5; Marrone et al. 2011, Comput. Methods Appl.
    Mech. Engrg. 200, eq. 4): the part of rho_i - rho_j a linear density field
    explains, (<grad rho>_i + <grad rho>_j)/2 . r_ij, given <grad rho>_i . r_ij
    and <grad rho>_j . r_ij (the renormalised gradients, body._density_gradient)."""
    return 0.5 * (gi_r + gj_r)


@njit(cache=True, inline="always")
def hydrostatic_difference(rho0, k, g_r, inv_gamma):
    """Fourtakas et al. 2019 (eq. 14): the hydrostatic density difference of a
    pair, rho^H_ij = rho0 ((1 + rho0 g . r_ij / p0)^(1/gamma) - 1), from the
    inverse Tait law and p_i - p_j = rho0 g . r_ij at rest (``k`` = rho0 / p0,
    ``g_r`` = g . r_ij)."""
    return rho0 * ((1.0 + k * g_r) ** inv_gamma - 1.0)


@njit(cache=True, inline="always")
def shifting_weight(wij, w_dx_inv, tensile, n):
    """The tensile factor of the concentration gradient (Monaghan 2000, J. Comput.
    Phys. 159; as in Skillen et al. 2013): 1 + R (W_ij / W(dx))^n, so particles
    closer than dx push apart harder."""
    return 1.0 + tensile * (wij * w_dx_inv) ** n


@njit(cache=True, inline="always")
def transport_push(Vi2, mj, rhoj, f):
    """Transport-velocity acceleration (Adami, Hu & Adams 2013, J. Comput. Phys.
    241, eq. 13), per unit -p_b/m_i r_ij:

        a_b,i = -(p_b/m_i) sum_j (V_i^2 + V_j^2) grad_i W_ij,  V = m/rho."""
    return (Vi2 + (mj / rhoj) ** 2) * f


@njit(cache=True, inline="always")
def transport_stress(Vi2, mj, rhoj, mi, dt, abi_r, abj_r, f, rhoi):
    """Artificial stress of advecting with u~ = u + dt/2 a_b (Adami, Hu & Adams
    2013, eq. 10): a_i += 1/m_i sum_j (V_i^2 + V_j^2) (A_i + A_j)/2 . grad_i W_ij,
    A = rho u (u~ - u).  Given abi_r = a_b,i . r_ij and abj_r = a_b,j . r_ij, it
    returns (k, gi, gj): the term is k (u_i gi + u_j gj)."""
    gi = abi_r * f * rhoi
    gj = abj_r * f * rhoj
    return 0.25 * dt * (Vi2 + (mj / rhoj) ** 2) / mi, gi, gj


@njit(cache=True, inline="always")
def conduction(mj, alpha_u, Ei, Ej, rhoi, rhoj, pi, pj, udotr, r, f, signal, cbar):
    """Artificial conductivity of thermal energy (Price 2008, J. Comput. Phys. 227):

        dE_i/dt += m_j alpha_u v_sig (E_i - E_j) / rhobar_ij  r^_ij . grad_i W_ij,
        v_sig = sqrt(|p_i - p_j| / rhobar_ij)   (signal 1, pressure; Price 2008)
              = |u_ij . r^_ij|                  (signal 2, velocity; Wadsley et al. 2008, for flows with gravity)
              = cbar_ij = (c_i + c_j) / 2       (signal 3, sound; the heat flux of Noh 1987 and ADKE's
                                                 g1 h c term, Sigalotti et al. 2006: it also acts where
                                                 the pressure is even, as at a wall-heated gas, and
                                                 so widens contacts),

    with r^_ij . grad_i W_ij = f r (negative: energy flows from the hotter
    particle).  The pair's term is antisymmetric in i and j, so sum_i m_i dE_i
    gets nothing from it: the total energy is kept."""
    rbar = 0.5 * (rhoi + rhoj)
    if signal == 1:
        vsig = (abs(pi - pj) / rbar) ** 0.5
    elif signal == 2:
        vsig = abs(udotr) / max(r, 1e-300)  # coincident particles: udotr = 0
    else:
        vsig = cbar
    return mj * alpha_u * vsig * (Ei - Ej) / rbar * f * r


@njit(cache=True, inline="always")
def alpha_rate(alpha_i, alpha_min, alpha_max, sum_mu_grad, h_i, decay_c):
    """Rate of a particle's artificial-viscosity alpha (Morris & Monaghan 1997,
    J. Comput. Phys. 136, with the source factor of Rosswog et al. 2000):

        d alpha_i/dt = -(alpha_i - alpha_min) / tau_i + max(-div u_i, 0) (alpha_max - alpha_i),
        tau_i = h_i / (C c_i),  div u_i = -1/rho_i sum_j m_j u_ij . grad_i W_ij.

    ``sum_mu_grad`` is -div u_i = 1/rho_i sum_j m_j u_ij . grad_i W_ij and
    ``decay_c`` is C c_i: alpha decays to alpha_min over a few sound-crossing
    times of a smoothing length and rises where the flow converges."""
    return -(alpha_i - alpha_min) * decay_c / h_i + max(sum_mu_grad, 0.0) * (alpha_max - alpha_i)


@njit(cache=True, inline="always")
def cullen_dehnen_alpha(alpha_i, alpha_min, alpha_max, div, div_last, curl, h_i, c_i, decay, dt):
    """A particle's artificial-viscosity alpha after a step dt (Cullen & Dehnen 2010,
    Mon. Not. R. Astron. Soc. 408), with d(div u)/dt as the difference of the last
    two steps (as in SPHENIX, Borrow et al. 2022) and a shear limiter from the curl:

        A_i = xi_i max(-(div u_i - div u_i^last) / dt, 0),
        xi_i = (div u_i)^2 / ((div u_i)^2 + |curl u_i|^2 + 1e-4 c_i^2 / h_i^2),
        alpha_loc = alpha_max h_i^2 A_i / (h_i^2 A_i + c_i^2),
        alpha_i -> alpha_loc                                        if alpha_loc > alpha_i,
                   alpha_loc + (alpha_i - alpha_loc) exp(-dt / tau_i) otherwise,
        tau_i = h_i / (C c_i), and at least alpha_min.

    The source is the rate at which the flow *starts* to converge, so alpha is
    already high as a shock arrives, and is not raised by a steady compression
    or behind the shock; the limiter keeps it down in shear (rotation, vortices)."""
    d2 = div * div
    den = d2 + curl * curl + 1e-4 * c_i * c_i / (h_i * h_i)
    xi = d2 / den if den > 0.0 else 0.0      # a particle at rest in a cold gas: no source
    hA = h_i * h_i * xi * max(-(div - div_last) / dt, 0.0)
    a_loc = alpha_max * hA / (hA + c_i * c_i) if hA > 0.0 else 0.0
    if a_loc > alpha_i:
        new = a_loc
    else:
        new = a_loc + (alpha_i - a_loc) * math.exp(-dt * decay * c_i / h_i)
    return min(max(new, alpha_min), alpha_max)
