r"""Exact Riemann solver for the 1D Euler equations of an ideal gas.

Toro, "Riemann Solvers and Numerical Methods for Fluid Dynamics", 3rd ed.
(Springer 2009), chapter 4.  The initial data are two constant primitive states
W_L = (rho_L, u_L, p_L) for x < x0 and W_R = (rho_R, u_R, p_R) for x > x0; the
solution is self-similar, W(x, t) = W((x - x0)/t), made of a left wave (shock or
rarefaction), a contact at u* and a right wave, with the star region between
them (p*, u*, rho*_L left of the contact, rho*_R right of it).

With a_K = sqrt(gamma p_K / rho_K), K = L, R:

1. Star pressure (eqs. 4.5-4.7): p* is the root of

       f(p) = f_L(p, W_L) + f_R(p, W_R) + (u_R - u_L) = 0,

       f_K = (p - p_K) [A_K / (p + B_K)]^(1/2)                    if p > p_K (shock)
       f_K = 2 a_K/(gamma - 1) [(p/p_K)^((gamma-1)/(2 gamma)) - 1]  if p <= p_K (rarefaction)

       A_K = 2 / ((gamma + 1) rho_K),   B_K = (gamma - 1)/(gamma + 1) p_K,

   found by Newton-Raphson (sect. 4.3.2) from the adaptive guess of sect. 4.3.2
   (PVRS, two-rarefaction or two-shock approximation) and stopped on the
   relative change CHA = |p_k - p_{k-1}| / (0.5 (p_k + p_{k-1})) < tol
   (eq. 4.48).  f is monotone and concave, so p* exists and is unique iff the
   pressure positivity condition (eq. 4.40) holds:

       (du)_crit = 2 a_L/(gamma - 1) + 2 a_R/(gamma - 1) > u_R - u_L;

   otherwise the data generate vacuum and :func:`star_state` raises.
2. Star velocity (eq. 4.9): u* = (u_L + u_R)/2 + (f_R(p*) - f_L(p*))/2.
3. Star densities: shock (eqs. 4.50, 4.57)

       rho*_K = rho_K [p*/p_K + (gamma-1)/(gamma+1)] / [(gamma-1)/(gamma+1) p*/p_K + 1],

   rarefaction, isentropic (eqs. 4.53, 4.60): rho*_K = rho_K (p*/p_K)^(1/gamma).
4. Sampling at S = (x - x0)/t (sect. 4.5, fig. 4.14), see :func:`sample`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

SHOCK = "shock"
RAREFACTION = "rarefaction"


@dataclass(frozen=True)
class State:
    """A primitive state (density, velocity, pressure) of an ideal gas."""

    rho: float
    u: float
    p: float


@dataclass(frozen=True)
class StarState:
    """The star region between the two nonlinear waves.

    ``p`` and ``u`` are continuous across the contact; ``rho_left`` and
    ``rho_right`` are the densities on its left and right.  ``left_wave`` and
    ``right_wave`` are ``"shock"`` (p* > p_K) or ``"rarefaction"`` (p* <= p_K).
    """

    p: float
    u: float
    rho_left: float
    rho_right: float
    left_wave: str
    right_wave: str


def _check(left: State, right: State, gamma: float) -> None:
    """Refuse data the ideal-gas solver has no meaning for."""
    if not (math.isfinite(gamma) and gamma > 1.0):
        raise ValueError(f"gamma must be a finite number > 1, got {gamma!r}")
    for name, s in (("left", left), ("right", right)):
        for field in ("rho", "u", "p"):
            if not math.isfinite(getattr(s, field)):
                raise ValueError(f"{name} state: {field} must be finite, got {getattr(s, field)!r}")
        if s.rho <= 0.0:
            raise ValueError(f"{name} state: density must be > 0, got {s.rho!r}")
        if s.p <= 0.0:
            raise ValueError(f"{name} state: pressure must be > 0, got {s.p!r}")


def _sound_speed(s: State, gamma: float) -> float:
    """a = sqrt(gamma p / rho)."""
    return math.sqrt(gamma * s.p / s.rho)


def _pressure_function(p: float, s: State, a: float, gamma: float) -> tuple[float, float]:
    """f_K(p) and its derivative f_K'(p) (Toro eqs. 4.6-4.7 and sect. 4.3.1).

    shock (p > p_K):        f_K  = (p - p_K) sqrt(A_K / (p + B_K)),
                            f_K' = sqrt(A_K / (p + B_K)) [1 - (p - p_K) / (2 (B_K + p))];
    rarefaction (p <= p_K): f_K  = 2 a_K/(gamma-1) [(p/p_K)^((gamma-1)/(2 gamma)) - 1],
                            f_K' = (p/p_K)^(-(gamma+1)/(2 gamma)) / (rho_K a_K).
    """
    if p > s.p:
        a_k = 2.0 / ((gamma + 1.0) * s.rho)
        b_k = (gamma - 1.0) / (gamma + 1.0) * s.p
        q = math.sqrt(a_k / (p + b_k))
        return (p - s.p) * q, q * (1.0 - 0.5 * (p - s.p) / (b_k + p))
    ratio = p / s.p
    f = 2.0 * a / (gamma - 1.0) * (ratio ** ((gamma - 1.0) / (2.0 * gamma)) - 1.0)
    df = ratio ** (-(gamma + 1.0) / (2.0 * gamma)) / (s.rho * a)
    return f, df


def _initial_guess(left: State, right: State, a_l: float, a_r: float, gamma: float) -> float:
    """Adaptive starting pressure for Newton (Toro sect. 4.3.2).

    PVRS (linearised, primitive variables):
        p_PV = (p_L + p_R)/2 - (u_R - u_L)(rho_L + rho_R)(a_L + a_R)/8, clipped at 0.
    It is used when p_max/p_min <= 2 and p_min <= p_PV <= p_max.  Otherwise, if
    p_PV < p_min (two rarefactions expected), the two-rarefaction value
        p_TR = [(a_L + a_R - (gamma-1)/2 (u_R - u_L)) / (a_L/p_L^z + a_R/p_R^z)]^(1/z),
        z = (gamma - 1)/(2 gamma),
    (exact when both waves are rarefactions); else the two-shock value
        p_TS = (g_L p_L + g_R p_R - (u_R - u_L)) / (g_L + g_R),
        g_K = [A_K / (p_0 + B_K)]^(1/2),  p_0 = p_PV.
    """
    du = right.u - left.u
    p_min, p_max = min(left.p, right.p), max(left.p, right.p)
    p_pv = max(0.0, 0.5 * (left.p + right.p) - 0.125 * du * (left.rho + right.rho) * (a_l + a_r))
    if p_max / p_min <= 2.0 and p_min <= p_pv <= p_max:
        return p_pv
    if p_pv < p_min:
        z = (gamma - 1.0) / (2.0 * gamma)
        num = a_l + a_r - 0.5 * (gamma - 1.0) * du
        return (num / (a_l / left.p**z + a_r / right.p**z)) ** (1.0 / z)
    g = []
    for s in (left, right):
        a_k = 2.0 / ((gamma + 1.0) * s.rho)
        b_k = (gamma - 1.0) / (gamma + 1.0) * s.p
        g.append(math.sqrt(a_k / (p_pv + b_k)))
    return (g[0] * left.p + g[1] * right.p - du) / (g[0] + g[1])


def _star_density(p_star: float, s: State, gamma: float) -> tuple[float, str]:
    """rho*_K and the wave type.

    shock (p* > p_K, eqs. 4.50/4.57):
        rho*_K = rho_K [p*/p_K + (gamma-1)/(gamma+1)] / [(gamma-1)/(gamma+1) p*/p_K + 1];
    rarefaction (isentropic, eqs. 4.53/4.60): rho*_K = rho_K (p*/p_K)^(1/gamma).
    """
    ratio = p_star / s.p
    if p_star > s.p:
        g = (gamma - 1.0) / (gamma + 1.0)
        return s.rho * (ratio + g) / (g * ratio + 1.0), SHOCK
    return s.rho * ratio ** (1.0 / gamma), RAREFACTION


def star_state(left: State, right: State, gamma: float, tol: float = 1e-12, max_iter: int = 100) -> StarState:
    """Solve for the star region (p*, u*, rho*_L, rho*_R and the wave types).

    Steps (Toro ch. 4):
      1. check rho_K > 0, p_K > 0, gamma > 1 and the pressure positivity
         condition 2 (a_L + a_R)/(gamma - 1) > u_R - u_L (eq. 4.40), else
         ``ValueError`` (the last one mentions vacuum);
      2. p_0 from the adaptive guess (sect. 4.3.2, :func:`_initial_guess`);
      3. Newton-Raphson on f(p) = f_L + f_R + (u_R - u_L) (eqs. 4.5-4.7):
         p_k = p_{k-1} - f(p_{k-1}) / f'(p_{k-1}); a non-positive p_k is
         replaced by p_{k-1}/2 (positivity clamp); stop when
         CHA = |p_k - p_{k-1}| / (0.5 (p_k + p_{k-1})) < tol (eq. 4.48);
         ``RuntimeError`` after ``max_iter`` iterations;
      4. u* = (u_L + u_R)/2 + (f_R(p*) - f_L(p*))/2 (eq. 4.9);
      5. rho*_L, rho*_R from the shock or isentropic relations
         (eqs. 4.50, 4.53, 4.57, 4.60).
    """
    _check(left, right, gamma)
    a_l, a_r = _sound_speed(left, gamma), _sound_speed(right, gamma)
    du = right.u - left.u
    du_crit = 2.0 * (a_l + a_r) / (gamma - 1.0)
    if du_crit <= du:  # 1
        raise ValueError(
            f"initial data generate vacuum: pressure positivity condition (Toro eq. 4.40) fails, "
            f"u_R - u_L = {du!r} >= 2 (a_L + a_R)/(gamma - 1) = {du_crit!r}"
        )
    p = _initial_guess(left, right, a_l, a_r, gamma)  # 2
    if not p > 0.0:
        p = tol * min(left.p, right.p)
    for _ in range(max_iter):  # 3
        f_l, df_l = _pressure_function(p, left, a_l, gamma)
        f_r, df_r = _pressure_function(p, right, a_r, gamma)
        p_new = p - (f_l + f_r + du) / (df_l + df_r)
        if p_new <= 0.0:
            p_new = 0.5 * p
        change = abs(p_new - p) / (0.5 * (p_new + p))
        p = p_new
        if change < tol:
            break
    else:
        raise RuntimeError(f"Newton-Raphson for p* did not converge in {max_iter} iterations")
    f_l, _ = _pressure_function(p, left, a_l, gamma)  # 4
    f_r, _ = _pressure_function(p, right, a_r, gamma)
    u = 0.5 * (left.u + right.u) + 0.5 * (f_r - f_l)
    rho_l, wave_l = _star_density(p, left, gamma)  # 5
    rho_r, wave_r = _star_density(p, right, gamma)
    return StarState(p=p, u=u, rho_left=rho_l, rho_right=rho_r, left_wave=wave_l, right_wave=wave_r)


def shock_speed(state: State, p_star: float, gamma: float, sign: float) -> float:
    """Speed of the shock into ``state`` (Toro sect. 4.4), sign -1 for the left
    wave and +1 for the right one:
        S_K = u_K + sign a_K [(gamma+1)/(2 gamma) p*/p_K + (gamma-1)/(2 gamma)]^(1/2)."""
    z = (gamma - 1.0) / (2.0 * gamma)
    a = _sound_speed(state, gamma)
    return state.u + sign * a * math.sqrt((gamma + 1.0) / (2.0 * gamma) * p_star / state.p + z)


def sample(
    left: State, right: State, gamma: float, x: np.ndarray, t: float, x0: float = 0.0
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """rho, u, p of the exact solution at positions ``x`` and time ``t > 0``.

    Toro sect. 4.5 (fig. 4.14), at S = (x - x0)/t, with a*_K = a_K (p*/p_K)^((gamma-1)/(2 gamma)):

    left of the contact (S <= u*):
      shock, speed S_L = u_L - a_L [(gamma+1)/(2 gamma) p*/p_L + (gamma-1)/(2 gamma)]^(1/2):
        W_L for S <= S_L, W*_L otherwise;
      rarefaction, head S_HL = u_L - a_L, tail S_TL = u* - a*_L:
        W_L for S <= S_HL, W*_L for S >= S_TL, in the fan (eq. 4.56)
          rho = rho_L [2/(gamma+1) + (gamma-1)/((gamma+1) a_L) (u_L - S)]^(2/(gamma-1)),
          u   = 2/(gamma+1) [a_L + (gamma-1)/2 u_L + S],
          p   = p_L [2/(gamma+1) + (gamma-1)/((gamma+1) a_L) (u_L - S)]^(2 gamma/(gamma-1));
    right of the contact (S > u*), mirrored:
      shock, S_R = u_R + a_R [(gamma+1)/(2 gamma) p*/p_R + (gamma-1)/(2 gamma)]^(1/2):
        W_R for S >= S_R, W*_R otherwise;
      rarefaction, head S_HR = u_R + a_R, tail S_TR = u* + a*_R:
        W_R for S >= S_HR, W*_R for S <= S_TR, in the fan (eq. 4.63)
          rho = rho_R [2/(gamma+1) - (gamma-1)/((gamma+1) a_R) (u_R - S)]^(2/(gamma-1)),
          u   = 2/(gamma+1) [-a_R + (gamma-1)/2 u_R + S],
          p   = p_R [2/(gamma+1) - (gamma-1)/((gamma+1) a_R) (u_R - S)]^(2 gamma/(gamma-1)).

    Vectorised over ``x`` with numpy masks; the star state comes from
    :func:`star_state` (which raises for vacuum or invalid data).
    """
    if not (math.isfinite(t) and t > 0.0):
        raise ValueError(f"t must be a finite number > 0, got {t!r}")
    star = star_state(left, right, gamma)
    s = (np.asarray(x, dtype=float) - x0) / t
    rho = np.empty_like(s)
    u = np.empty_like(s)
    p = np.empty_like(s)
    g1 = (gamma - 1.0) / (gamma + 1.0)
    z = (gamma - 1.0) / (2.0 * gamma)
    on_left = s <= star.u
    for side, state, rho_star, wave, sign in (
        (on_left, left, star.rho_left, star.left_wave, -1.0),
        (~on_left, right, star.rho_right, star.right_wave, 1.0),
    ):
        # sign = -1 for the left wave, +1 for the right one: outward is sign * S
        a = _sound_speed(state, gamma)
        if wave == SHOCK:
            speed = shock_speed(state, star.p, gamma, sign)
            outside = side & (sign * s >= sign * speed)
            fan = np.zeros_like(side)
        else:
            head = state.u + sign * a
            tail = star.u + sign * a * (star.p / state.p) ** z
            outside = side & (sign * s >= sign * head)
            fan = side & ~outside & (sign * s > sign * tail)
        inner = side & ~outside & ~fan
        rho[outside], u[outside], p[outside] = state.rho, state.u, state.p
        rho[inner], u[inner], p[inner] = rho_star, star.u, star.p
        if fan.any():
            sf = s[fan]
            base = 2.0 / (gamma + 1.0) - sign * g1 / a * (state.u - sf)
            rho[fan] = state.rho * base ** (2.0 / (gamma - 1.0))
            u[fan] = 2.0 / (gamma + 1.0) * (-sign * a + 0.5 * (gamma - 1.0) * state.u + sf)
            p[fan] = state.p * base ** (2.0 * gamma / (gamma - 1.0))
    return rho, u, p


def sod(x: np.ndarray, t: float, x0: float = 0.0, gamma: float = 1.4) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Sod's shock tube (Toro Test 1 data): left (rho, u, p) = (1, 0, 1),
    right (0.125, 0, 0.1); returns rho, u, p at ``x``, time ``t``."""
    return sample(State(1.0, 0.0, 1.0), State(0.125, 0.0, 0.1), gamma, x, t, x0)
