"""Numba kernels of the impact solution.  Private: plain float64, no validation.

fastmath stays off and division follows numpy's rules (error_model="numpy"), so
NaN and inf propagate instead of raising inside parallel loops.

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

# Gauss-Legendre rules on [-1, 1] for the integrand in e, used for
# e <= 0.2 (1 - s): the pole at H = s then lies on a Bernstein ellipse of
# parameter >= 19.9 (8 nodes: error < 3e-15 measured); for e <= 0.04 (1 - s)
# the parameter is >= 98 and 5 nodes leave < 1e-19.
_GL8_X, _GL8_W = np.polynomial.legendre.leggauss(8)
_GL5_X, _GL5_W = np.polynomial.legendre.leggauss(5)
_GL8_NODES, _GL8_WEIGHTS = 0.5 * (1.0 + _GL8_X), 0.5 * _GL8_W
_GL5_NODES, _GL5_WEIGHTS = 0.5 * (1.0 + _GL5_X), 0.5 * _GL5_W
_QUADRATURE_LIMIT = 0.2
_SHORT_QUADRATURE_LIMIT = 0.04
# Gauss-Legendre rules for the integrand in t, whose only singularity (H = 0)
# sits at Im t = pi: on a panel of length L the ellipse parameter is about
# 2 pi/L + sqrt(1 + (2 pi/L)^2), so 6 nodes serve L <= 0.5, 8 nodes L <= 1 and
# 10 nodes L <= 2 (error below 1e-16 each); longer intervals take panels.
_T6_X, _T6_W = np.polynomial.legendre.leggauss(6)
_T8_X, _T8_W = np.polynomial.legendre.leggauss(8)
_T10_X, _T10_W = np.polynomial.legendre.leggauss(10)
_T6_NODES, _T6_WEIGHTS = 0.5 * (1.0 + _T6_X), 0.5 * _T6_W
_T8_NODES, _T8_WEIGHTS = 0.5 * (1.0 + _T8_X), 0.5 * _T8_W
_T10_NODES, _T10_WEIGHTS = 0.5 * (1.0 + _T10_X), 0.5 * _T10_W
_T_PANEL = 2.0
# the closed form is used while its terms exceed |f| by at most this factor
_CANCELLATION_LIMIT = 64.0
_LOG3 = math.log(3.0)
_MAX_ITER = 60
# Halley's method converges cubically with a relative constant of order one:
# after a relative step below 1e-5 the iterate is good to ~1e-15.
_FAST_TOL = 1e-5
_EXACT_TOL = 1e-9


@njit(cache=True, error_model="numpy")
def _q(e, h, a):
    """q = rho_bar (1 - H) = e (1 + a e / H), no cancellation near H = 1."""
    return e * (1.0 + a * e / h)


@njit(cache=True, error_model="numpy")
def _dq(h, a):
    """dq/dH = -a/H^2 - (1 - a)."""
    return -a / (h * h) - (1.0 - a)


@njit(cache=True, error_model="numpy")
def _f_quadrature_e(e, s, a):
    """f = -int_0^e eps^2 (1 + a eps/(1 - eps))^2 / (1 - s - eps) d eps (18a)."""
    one_s = 1.0 - s
    if e <= _SHORT_QUADRATURE_LIMIT * one_s:
        nodes, weights = _GL5_NODES, _GL5_WEIGHTS
    else:
        nodes, weights = _GL8_NODES, _GL8_WEIGHTS
    total = 0.0
    for i in range(nodes.size):
        eps = e * nodes[i]
        h = 1.0 - eps
        # q^2/(1 - s - eps) with q = eps (h + a eps)/h: one division
        qh = eps * (h + a * eps)
        total += weights[i] * qh * qh / (h * h * (one_s - eps))
    return -e * total


@njit(cache=True, error_model="numpy")
def _t_panel(start, width, s, a, nodes, weights):
    one_s = 1.0 - s
    total = 0.0
    for i in range(nodes.size):
        u = math.exp(start + width * nodes[i])
        e = one_s - u
        q = _q(e, s + u, a)
        total += weights[i] * q * q
    return width * total


@njit(cache=True, error_model="numpy")
def _f_quadrature_t(t, s, a):
    """f = -int_t^ln(1-s) q(s + exp(tau))^2 d tau (18a in the gap's logarithm)."""
    length = math.log1p(-s) - t
    if length <= 0.5:
        return -_t_panel(t, length, s, a, _T6_NODES, _T6_WEIGHTS)
    if length <= 1.0:
        return -_t_panel(t, length, s, a, _T8_NODES, _T8_WEIGHTS)
    panels = int(math.ceil(length / _T_PANEL))
    width = length / panels
    total = 0.0
    for k in range(panels):
        total += _t_panel(t + k * width, width, s, a, _T10_NODES, _T10_WEIGHTS)
    return -total


@njit(cache=True, error_model="numpy")
def _constants(s, a):
    """Per-point constants of the closed form: ln(1 - s), q(s)^2, K1, K0, gamma^2/2."""
    beta = 1.0 - 2.0 * a
    gamma = 1.0 - a
    q_s = (1.0 - s) * (a + (1.0 - a) * s) / s
    k1 = a * (a + 2.0 * s * beta) / (s * s)
    k0 = gamma * (2.0 * beta - gamma * s)
    return math.log1p(-s), q_s * q_s, k1, k0, 0.5 * gamma * gamma, a * a / s


@njit(cache=True, error_model="numpy")
def _f_closed_terms(t, e, h, k):
    """f = q(s)^2 (t - ln(1 - s)) + R(H), R = int_1^H [q^2 - q(s)^2]/(h - s) dh.

    ``k`` is :func:`_constants`.  Returns f and the sum of the magnitudes of
    its terms (the cancellation gauge).
    """
    log_one_s, q_s2, k1, k0, g2half, a2_s = k
    pole = q_s2 * (t - log_one_s)
    r1 = a2_s * e / h
    r2 = -k1 * math.log(h) if k1 != 0.0 else 0.0
    r3 = (k0 - g2half * (1.0 + h)) * e
    size = abs(pole) + abs(r1) + abs(r2) + abs(r3)
    return pole + r1 + r2 + r3, size


@njit(cache=True, error_model="numpy")
def _f_closed(t, e, h, k):
    return _f_closed_terms(t, e, h, k)[0]


@njit(cache=True, error_model="numpy")
def _f(t, e, h, s, a, k):
    """f (18a) at a state, to about 1e-14 relative wherever it is evaluated."""
    if e <= _QUADRATURE_LIMIT * (1.0 - s):
        return _f_quadrature_e(e, s, a)
    value, size = _f_closed_terms(t, e, h, k)
    if size <= _CANCELLATION_LIMIT * abs(value):
        return value
    return _f_quadrature_t(t, s, a)


@njit(cache=True, error_model="numpy")
def _f_fast(t, e, h, s, a, k):
    """(f, exact) for the Newton iterations: the closed form (relative error < 1e-7)
    where only the quadrature in t would be exact (then exact is False and the
    final steps use :func:`_f`)."""
    if e <= _QUADRATURE_LIMIT * (1.0 - s):
        return _f_quadrature_e(e, s, a), True
    value, size = _f_closed_terms(t, e, h, k)
    return value, size <= _CANCELLATION_LIMIT * abs(value)


@njit(cache=True, error_model="numpy")
def _from_t(t, s):
    u = math.exp(t)
    return t, u, (1.0 - s) - u, s + u


@njit(cache=True, error_model="numpy")
def _from_e(e, s):
    u = (1.0 - s) - e
    return math.log(u), u, e, 1.0 - e


@njit(cache=True, error_model="numpy")
def _in_e_mode(e, s):
    return e <= _QUADRATURE_LIMIT * (1.0 - s)


@njit(cache=True, error_model="numpy")
def _f_at_h(h, s, a):
    """f at a given H (public f_alpha): u and e straight from H, no rounding trap."""
    u = h - s
    e = 1.0 - h
    if u <= 0.0:
        return -math.inf if u == 0.0 else math.nan
    return _f(math.log(u), e, h, s, a, _constants(s, a))


@njit(cache=True, error_model="numpy")
def _state_from_e(e, s):
    """State for a stroke e, carried by e where e resolves it, else by t."""
    if _in_e_mode(e, s):
        return _from_e(e, s)
    return _from_t(math.log((1.0 - s) - e), s)


@njit(cache=True, error_model="numpy")
def _halley_step(t, u, e, h, r, r_t, r_tt, s, lo_t, hi_t):
    """One Halley step on a residual r with t-derivatives r_t, r_tt, in e or t by
    the state's mode (Newton's step where Halley's denominator degenerates).

    The new point is clamped into [lo_t, hi_t] (t).  Returns the new state, the
    size of the step before clamping (relative to e in e mode, absolute in t
    mode; callers scale it) and whether its target fell outside.
    """
    if _in_e_mode(e, s):
        r_e = -r_t / u  # dt/de = -1/u, du/de = -1
        r_ee = (r_tt - r_t) / (u * u)
        den = r_e * r_e - 0.5 * r * r_ee
        delta = -r * r_e / den if den > 0.25 * r_e * r_e else -r / r_e
        e_hi = (1.0 - s) - math.exp(lo_t)  # lo_t is the deep end: the largest stroke
        e_lo = (1.0 - s) - math.exp(hi_t)
        target = e + delta
        clamped = not (e_lo <= target <= e_hi)
        step = abs(delta) / e
        t, u, e, h = _state_from_e(min(max(target, e_lo), e_hi), s)
    else:
        den = r_t * r_t - 0.5 * r * r_tt
        delta = -r * r_t / den if den > 0.25 * r_t * r_t else -r / r_t
        target = t + delta
        clamped = not (lo_t <= target <= hi_t)
        step = abs(delta)
        t, u, e, h = _from_t(min(max(target, lo_t), hi_t), s)
    return t, u, e, h, step, clamped


@njit(cache=True, error_model="numpy")
def _scaled(step, e, s, scale):
    """A step from _halley_step made relative: e-mode steps already are."""
    return step if _in_e_mode(e, s) else step / scale


@njit(cache=True, error_model="numpy")
def _from_tau(tau, s, log_one_s):
    """State at tau = ln(1 - s) - t = -ln(1 - e/(1 - s)) > 0: u and e both exact."""
    one_s = 1.0 - s
    x = math.exp(-tau)
    u = one_s * x
    e = one_s * (1.0 - x) if x < 0.5 else -one_s * math.expm1(-tau)
    return log_one_s - tau, u, e, s + u if u < e else 1.0 - e


@njit(cache=True, error_model="numpy")
def _final_gap(s, a, c, k):
    """Root of v = 1 + c f = 0 (H_mf).  Returns the state (t, u, e, H).

    Solved as L(z) = ln(-f) = ln(1/c) in z = ln(tau), tau = ln(1 - s) - t:
    L is linear in z with slope 3 near the undeformed layer (f ~ -e^3) and
    slope 1 deep down (f ~ q(s)^2 (t - ln(1 - s))), smooth in between, so
    Halley's method converges in a few steps from either asymptote.  Iterates
    use the fast f; when it differs from the exact f, steps with the exact f
    (usually one) polish the root.
    """
    one_s = 1.0 - s
    log_c = math.log(c)
    r_s = _f_closed(math.log(one_s), one_s, s, k)  # = R(s): the pole term vanishes
    # upper bounds on tau: the deep asymptote (R frozen at R(s) >= R(H)) and the
    # shallow one, f ~ -e^3/(3(1-s)) (1 + 3/4 e (2a + 1/(1-s)) + ...)
    tau = (1.0 / c + r_s) / k[1]
    # (cube roots through exp/log: libm's cbrt costs several exps here)
    e1 = math.exp((_LOG3 + k[0] - log_c) / 3.0)
    e0 = e1 * math.exp(-math.log(1.0 + 0.75 * e1 * (2.0 * a + 1.0 / one_s)) / 3.0)
    if e0 < one_s:
        tau = min(tau, -math.log1p(-e0 / one_s))
    exact = True
    for _ in range(_MAX_ITER):
        t, u, e, h = _from_tau(tau, s, k[0])
        f, exact = _f_fast(t, e, h, s, a, k)
        dz = _halley_dz(tau, f, e, h, u, a, log_c)
        tau = _times_exp(tau, dz)
        if abs(dz) <= _FAST_TOL:
            break
    if not exact:
        for _ in range(3):
            t, u, e, h = _from_tau(tau, s, k[0])
            dz = _halley_dz(tau, _f(t, e, h, s, a, k), e, h, u, a, log_c)
            tau = _times_exp(tau, dz)
            if abs(dz) <= _EXACT_TOL:
                break
    return _from_tau(tau, s, k[0])


@njit(cache=True, error_model="numpy")
def _times_exp(x, dz):
    """x exp(dz), by the series for the small last steps of an iteration."""
    if abs(dz) < 1e-4:  # series error < dz^4/24 < 5e-18
        return x * (1.0 + dz * (1.0 + dz * (0.5 + dz / 6.0)))
    return x * math.exp(dz)


@njit(cache=True, error_model="numpy")
def _halley_dz(tau, f, e, h, u, a, log_c):
    """Halley step in z = ln(tau) on L(z) = ln(-f) + ln(c) = 0 (f < 0).

    L_z = tau q^2 / (-f) and L_zz = L_z (1 - L_z - 2 tau u q'(H) / q).
    """
    if not f < 0.0:  # at the top (tau underflowed): step down the layer
        return 1.0
    q = _q(e, h, a)
    res = math.log(-f) + log_c
    lz = tau * q * q / (-f)
    lzz = lz * (1.0 - lz - 2.0 * tau * u * _dq(h, a) / q)
    den = lz * lz - 0.5 * res * lzz
    if den > 0.25 * lz * lz:
        return -res * lz / den
    return -res / lz


@njit(cache=True, error_model="numpy")
def _peak_residual(t, u, e, h, v, s, a, c):
    """P = v (q - 2u q') - c q^3 with dP/dt and d2P/dt2 (t = ln u, v = w/w0).

    P = 0 <=> d ln F_S / dt = 0 (trap 3 of MODEL.md, multiplied by v q / ...);
    primes are d/dH, and d/dt = u d/dH.
    """
    inv_h = 1.0 / h
    a_h2 = a * inv_h * inv_h
    q = e * (1.0 + a * e * inv_h)
    dq = -a_h2 - (1.0 - a)
    d2q = 2.0 * a_h2 * inv_h
    d3q = -3.0 * d2q * inv_h
    g1 = q - 5.0 * u * dq
    g2 = dq + 2.0 * u * d2q
    p = v * (q - 2.0 * u * dq) - c * q * q * q
    dp = c * q * q * g1 - v * u * g2
    dg1 = -4.0 * u * dq - 5.0 * u * u * d2q
    dg2 = 3.0 * u * d2q + 2.0 * u * u * d3q
    d2p = c * (2.0 * q * dq * u * g1 + q * q * dg1) - u * g2 * (c * q * q + v) - v * u * dg2
    return p, dp, d2p


@njit(cache=True, error_model="numpy")
def _solve_one(s, a, mass_bar):
    """H_mf, ln(H_mf - s), H_m at peak, peak F_S, ln(peak F_S) for one point."""
    one_s = 1.0 - s
    lift_scale = math.pi * s * s / (2.0 * one_s * one_s)  # C of (14)
    c = lift_scale / mass_bar
    k = _constants(s, a)
    t_mf, u_mf, e_mf, h_mf = _final_gap(s, a, c, k)

    # P < 0 on the deep side of the peak, > 0 towards the top: keep a bracket
    lo_t, hi_t = t_mf, math.log(one_s)
    # deep guess: t_mf + 1 (u = e u_mf); shallow guess: e_p = (2/5)^(1/3) e_mf
    e_guess = 0.7368062997280773 * e_mf
    t_guess = math.log(one_s - e_guess)
    if t_mf + 1.0 < t_guess:
        t, u, e, h = _from_t(t_mf + 1.0, s)
    else:
        t, u, e, h = _state_from_e(e_guess, s)
    # the peak needs t - t_mf resolved, not t: scale steps by that distance
    # (floored at the resolution of t itself for gaps far below 1e-300)
    floor = 4.0 * 2.2e-16 * abs(t_mf)
    exact = True
    v = 1.0
    for _ in range(_MAX_ITER):
        f, exact = _f_fast(t, e, h, s, a, k)
        v = 1.0 + c * f
        p, dp, d2p = _peak_residual(t, u, e, h, v, s, a, c)
        if p < 0.0:
            lo_t = t
        else:
            hi_t = t
        t_old, e_old = t, e
        t, u, e, h, step, clamped = _halley_step(t, u, e, h, p, dp, d2p, s, lo_t, hi_t)
        converged = _scaled(step, e_old, s, max(1.0, abs(t - t_mf))) <= _FAST_TOL
        if clamped and converged:  # the target is the current point, up to rounding
            t, u, e, h = _from_t(t_old, s) if not _in_e_mode(e_old, s) \
                else _state_from_e(e_old, s)
            break
        if clamped:  # Newton left the bracket: bisect instead
            if _in_e_mode(e_old, s):
                e_lo, e_hi = (1.0 - s) - math.exp(hi_t), (1.0 - s) - math.exp(lo_t)
                t, u, e, h = _state_from_e(0.5 * (e_lo + e_hi), s)
            else:
                t, u, e, h = _from_t(0.5 * (lo_t + hi_t), s)
        elif converged or abs(t - t_old) <= floor:
            break
    if not exact:
        # the bracket came from the fast f: reopen it for the exact one
        lo_t, hi_t = t_mf, math.log(one_s)
        for _ in range(3):
            v = 1.0 + c * _f(t, e, h, s, a, k)
            p, dp, d2p = _peak_residual(t, u, e, h, v, s, a, c)
            t_old, e_old, q_old = t, e, _q(e, h, a)
            t, u, e, h, step, _ = _halley_step(t, u, e, h, p, dp, d2p, s, lo_t, hi_t)
            v += c * q_old * q_old * (t - t_old)  # v at the new point, dv/dt = c q^2
            scale = max(1.0, abs(t - t_mf))
            if _scaled(step, e_old, s, scale) <= _EXACT_TOL or abs(t - t_old) <= floor:
                break
    else:
        v = 1.0 + c * _f_fast(t, e, h, s, a, k)[0]
    q = _q(e, h, a)
    force = lift_scale * q * q * v / u if u > 0.0 else math.inf
    if 0.0 < force < math.inf:
        log_force = math.log(force)
    else:  # the force is past the double range: add the logarithms
        log_force = math.log(lift_scale) + 2.0 * math.log(q) - t + math.log(v)
    return h_mf, t_mf, h, force, log_force


@njit(cache=True, parallel=True, error_model="numpy")
def _solve_many(s, a, mass_bar, h_final, log_gap, h_peak, force, log_force):
    for i in prange(s.size):
        h_final[i], log_gap[i], h_peak[i], force[i], log_force[i] = _solve_one(
            s[i], a[i], mass_bar[i]
        )


@njit(cache=True, parallel=True, error_model="numpy")
def _f_many(h, s, a, out):
    for i in prange(h.size):
        out[i] = _f_at_h(h[i], s[i], a[i])


@njit(cache=True, error_model="numpy")
def _f_at_t(t, s, a):
    """f at t = ln(H - s): the form that stays exact for gaps below 1e-300."""
    t, u, e, h = _from_t(t, s)
    return _f(t, e, h, s, a, _constants(s, a))

