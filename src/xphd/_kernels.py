"""Numba kernels of the impact solution.  Private: plain float64, no validation.

Notation (MODEL.md): s = sigma0, a = alpha_bar, H = H_m, u = H - s (the gap),
t = ln u, e = 1 - H (the stroke done), q(H) = rho_bar(H) (1 - H).

Every kernel carries the state of a point as (t, u, e, H) and fills in the
members from whichever of t or e is the well-conditioned one: near full
compaction (u -> 0) only t resolves the gap; near the undeformed layer
(e -> 0) only e resolves the stroke.  The function f (18a) is evaluated

* by Gauss-Legendre quadrature of its integrand in e when e <= 0.2 (1 - s):
  the closed form cancels there (trap 2 of MODEL.md), the quadrature does not;
* by the closed form split at the pole, f = q(s)^2 ln(u/(1 - s)) + R(H),
  otherwise: R is smooth, so f stays exact down to gaps far below the double
  range (t stays finite);
* by Gauss-Legendre quadrature in t where that closed form cancels (large
  alpha_bar/sigma0 and H >> sigma0: its pole term is (H/sigma0)^2 times f).
"""
import math

import numpy as np
from numba import njit, prange

# 8-point Gauss-Legendre rule on [-1, 1] for the integrand in e, used for
# e <= 0.2 (1 - s): the pole at H = s then lies on a Bernstein ellipse of
# parameter >= 19.9 and the pole at H = 0 farther still (measured error < 3e-15).
_GL_X, _GL_W = np.polynomial.legendre.leggauss(8)
_GL_NODES = 0.5 * (1.0 + _GL_X)
_GL_WEIGHTS = 0.5 * _GL_W
_QUADRATURE_LIMIT = 0.2
# 10-point rule for the integrand in t, whose only singularity (H = 0) sits at
# Im t = pi: on panels of length <= 2 the ellipse parameter is >= 6.4, error < 1e-16.
_TX, _TW = np.polynomial.legendre.leggauss(10)
_T_NODES = 0.5 * (1.0 + _TX)
_T_WEIGHTS = 0.5 * _TW
_T_PANEL = 2.0
# the closed form is used while its terms exceed |f| by at most this factor
_CANCELLATION_LIMIT = 64.0
_MAX_ITER = 60
_STEP_TOL = 1e-13


@njit(cache=True)
def _q(e, h, a):
    """q = rho_bar (1 - H) = e (1 + a e / H), no cancellation near H = 1."""
    return e * (1.0 + a * e / h)


@njit(cache=True)
def _dq(h, a):
    """dq/dH = -a/H^2 - (1 - a)."""
    return -a / (h * h) - (1.0 - a)


@njit(cache=True)
def _f_quadrature_e(e, s, a):
    """f = -int_0^e eps^2 (1 + a eps/(1 - eps))^2 / (1 - s - eps) d eps (18a)."""
    one_s = 1.0 - s
    total = 0.0
    for i in range(_GL_NODES.size):
        eps = e * _GL_NODES[i]
        q = _q(eps, 1.0 - eps, a)
        total += _GL_WEIGHTS[i] * q * q / (one_s - eps)
    return -e * total


@njit(cache=True)
def _f_quadrature_t(t, s, a):
    """f = -int_t^ln(1-s) q(s + exp(tau))^2 d tau (18a in the gap's logarithm)."""
    one_s = 1.0 - s
    t_top = math.log(one_s)
    panels = max(1, int(math.ceil((t_top - t) / _T_PANEL)))
    width = (t_top - t) / panels
    total = 0.0
    for k in range(panels):
        start = t + k * width
        for i in range(_T_NODES.size):
            u = math.exp(start + width * _T_NODES[i])
            e = one_s - u
            q = _q(e, s + u, a)
            total += _T_WEIGHTS[i] * q * q
    return -width * total


@njit(cache=True)
def _f_closed_terms(t, e, h, s, a):
    """f = q(s)^2 (t - ln(1 - s)) + R(H), R = int_1^H [q^2 - q(s)^2]/(h - s) dh.

    Returns f and the sum of the magnitudes of its terms (cancellation gauge).
    """
    beta = 1.0 - 2.0 * a
    gamma = 1.0 - a
    q_s = (1.0 - s) * (a + (1.0 - a) * s) / s
    k1 = a * (a + 2.0 * s * beta) / (s * s)
    k0 = gamma * (2.0 * beta - gamma * s)
    pole = q_s * q_s * (t - math.log1p(-s))
    r1 = a * a * e / (s * h)
    r2 = -k1 * math.log(h)
    r3 = (k0 - 0.5 * gamma * gamma * (1.0 + h)) * e
    size = abs(pole) + abs(r1) + abs(r2) + abs(r3)
    return pole + r1 + r2 + r3, size


@njit(cache=True)
def _f_closed(t, e, h, s, a):
    return _f_closed_terms(t, e, h, s, a)[0]


@njit(cache=True)
def _f(t, e, h, s, a):
    """f (18a) at a state, to about 1e-14 relative wherever it is evaluated."""
    if e <= _QUADRATURE_LIMIT * (1.0 - s):
        return _f_quadrature_e(e, s, a)
    value, size = _f_closed_terms(t, e, h, s, a)
    if size <= _CANCELLATION_LIMIT * abs(value):
        return value
    return _f_quadrature_t(t, s, a)


@njit(cache=True)
def _from_t(t, s):
    u = math.exp(t)
    return t, u, (1.0 - s) - u, s + u


@njit(cache=True)
def _from_e(e, s):
    u = (1.0 - s) - e
    return math.log(u), u, e, 1.0 - e


@njit(cache=True)
def _in_e_mode(e, s):
    return e <= _QUADRATURE_LIMIT * (1.0 - s)


@njit(cache=True)
def _f_at_h(h, s, a):
    """f at a given H (public f_alpha): u and e straight from H, no rounding trap."""
    u = h - s
    e = 1.0 - h
    if u <= 0.0:
        return -math.inf if u == 0.0 else math.nan
    return _f(math.log(u), e, h, s, a)


@njit(cache=True)
def _final_gap(s, a, c):
    """Root of v = 1 + c f = 0 (H_mf).  Returns the state (t, u, e, H).

    v is increasing and concave in t (dv/dt = c q^2, q decreasing in H), so
    Newton iterates approach the root from the deep side after the first step;
    t_deep (f with R frozen at R(s) >= R(H)) is a guaranteed lower bound.
    """
    one_s = 1.0 - s
    t_top = math.log(one_s)
    q_s = one_s * (a + (1.0 - a) * s) / s
    r_s = _f_closed(t_top, one_s, s, s, a)  # = R(s), since the pole term vanishes
    t_deep = t_top - (1.0 / c + r_s) / (q_s * q_s)
    u_deep = math.exp(t_deep)
    # shallow guess from f ~ -e^3/(3(1-s)) [1 + 3/4 e (2a + 1/(1-s))]
    e1 = (3.0 * one_s / c) ** (1.0 / 3.0)
    e0 = e1 / (1.0 + 0.75 * e1 * (2.0 * a + 1.0 / one_s)) ** (1.0 / 3.0)
    if e0 < one_s and one_s - e0 > u_deep:
        if _in_e_mode(e0, s):
            t, u, e, h = _from_e(e0, s)
        else:
            t, u, e, h = _from_t(math.log(one_s - e0), s)
    else:
        t, u, e, h = _from_t(t_deep, s)
    e_max = one_s - u_deep
    for _ in range(_MAX_ITER):
        v = 1.0 + c * _f(t, e, h, s, a)
        q = _q(e, h, a)
        slope = c * q * q  # dv/dt
        if _in_e_mode(e, s):
            step = v * u / slope  # Newton in e: de = -v / (dv/de), dv/de = -slope/u
            e_new = min(e + step, e_max)
            done = abs(e_new - e) <= _STEP_TOL * e
            if _in_e_mode(e_new, s):
                t, u, e, h = _from_e(e_new, s)
            else:
                t, u, e, h = _from_t(math.log(one_s - e_new), s)
        else:
            t_new = min(max(t - v / slope, t_deep), t_top)
            done = abs(t_new - t) <= _STEP_TOL * max(1.0, abs(t))
            t, u, e, h = _from_t(t_new, s)
        if done:
            break
    return t, u, e, h


@njit(cache=True)
def _peak_residual(t, u, e, h, s, a, c):
    """P = v (q - 2u q') - c q^3 and dP/dt; P = 0 <=> d ln F_S / dt = 0 (trap 3)."""
    v = 1.0 + c * _f(t, e, h, s, a)
    q = _q(e, h, a)
    dq = _dq(h, a)
    d2q = 2.0 * a / (h * h * h)
    p = v * (q - 2.0 * u * dq) - c * q * q * q
    dp = c * q * q * (q - 5.0 * u * dq) - v * u * (dq + 2.0 * u * d2q)
    return p, dp, v, q


@njit(cache=True)
def _solve_one(s, a, mass_bar):
    """H_mf, ln(H_mf - s), H_m at peak, peak F_S, ln(peak F_S) for one point."""
    one_s = 1.0 - s
    lift_scale = math.pi * s * s / (2.0 * one_s * one_s)  # C of (14)
    c = lift_scale / mass_bar
    t_mf, u_mf, e_mf, h_mf = _final_gap(s, a, c)

    # bracket [deep end (P < 0), top (P > 0)], kept in both t and e
    lo_t, lo_e = t_mf, e_mf
    hi_t, hi_e = math.log(one_s), 0.0
    # deep guess: t_mf + 1; shallow guess: e_p = (2/5)^(1/3) e_mf
    e_guess = 0.7368062997280773 * e_mf
    t_guess = math.log(one_s - e_guess)
    if t_mf + 1.0 < t_guess:
        t, u, e, h = _from_t(t_mf + 1.0, s)
    elif _in_e_mode(e_guess, s):
        t, u, e, h = _from_e(e_guess, s)
    else:
        t, u, e, h = _from_t(t_guess, s)
    for _ in range(_MAX_ITER):
        p, dp, v, q = _peak_residual(t, u, e, h, s, a, c)
        if p < 0.0:
            lo_t, lo_e = t, e
        else:
            hi_t, hi_e = t, e
        if _in_e_mode(e, s):
            e_new = e + p * u / dp if dp != 0.0 else -1.0
            if not (hi_e < e_new < lo_e):
                e_new = 0.5 * (lo_e + hi_e) if _in_e_mode(lo_e, s) else -1.0
            if e_new >= 0.0:
                done = abs(e_new - e) <= _STEP_TOL * e
                if _in_e_mode(e_new, s):
                    t, u, e, h = _from_e(e_new, s)
                else:
                    t, u, e, h = _from_t(math.log(one_s - e_new), s)
                if done:
                    break
                continue
            t_new = 0.5 * (lo_t + hi_t)
        else:
            t_new = t - p / dp if dp != 0.0 else lo_t
            if not (lo_t < t_new < hi_t):
                t_new = 0.5 * (lo_t + hi_t)
        done = abs(t_new - t) <= _STEP_TOL * max(1.0, abs(t))
        t, u, e, h = _from_t(t_new, s)
        if done:
            break
    v = 1.0 + c * _f(t, e, h, s, a)
    q = _q(e, h, a)
    log_force = math.log(lift_scale) + 2.0 * math.log(q) - t + math.log(v)
    if u > 0.0:
        force = lift_scale * q * q * v / u
    else:
        force = math.inf
    return h_mf, t_mf, h, force, log_force


@njit(cache=True, parallel=True)
def _solve_many(s, a, mass_bar, h_final, log_gap, h_peak, force, log_force):
    for i in prange(s.size):
        h_final[i], log_gap[i], h_peak[i], force[i], log_force[i] = _solve_one(
            s[i], a[i], mass_bar[i]
        )


@njit(cache=True)
def _solve_serial(s, a, mass_bar, h_final, log_gap, h_peak, force, log_force):
    for i in range(s.size):
        h_final[i], log_gap[i], h_peak[i], force[i], log_force[i] = _solve_one(
            s[i], a[i], mass_bar[i]
        )


@njit(cache=True, parallel=True)
def _f_many(h, s, a, out):
    for i in prange(h.size):
        out[i] = _f_at_h(h[i], s[i], a[i])


@njit(cache=True)
def _f_at_t(t, s, a):
    """f at t = ln(H - s): the form that stays exact for gaps below 1e-300."""
    t, u, e, h = _from_t(t, s)
    return _f(t, e, h, s, a)


@njit(cache=True, parallel=True)
def _f_many_t(t, s, a, out):
    for i in prange(t.size):
        out[i] = _f_at_t(t[i], s[i], a[i])
