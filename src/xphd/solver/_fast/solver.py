"""The bracketed iterations (:func:`solve_iterative`), for any point of the domain.

One evaluation of f at the switch tells in which region the root of v = w/w0 (H_mf)
and the force peak lie, so each is solved in one variable with a fixed bracket.  The
peak residual P is not monotone everywhere (it can have an extremum between the root
and the top): a Halley step that points uphill or comes from a point where the
quadratic model is untrustworthy is replaced by bisection, so the iteration cannot
settle on an extremum of P.  Dimensionless throughout.
"""
import math
from typing import NamedTuple

from ._jit import helper, kernel
from .floats import times_exp
from .layer import QUADRATURE_LIMIT, dq_at, from_e, from_t, from_tau, lift_scale_of, q_at
from .quadrature import f_quadrature_e
from .roots import halley_delta, safeguarded_halley
from .sphere import constants, f_state, f_state_fast, peak_force, peak_residual

_MAX_ITER = 60
# Halley's method converges cubically with a relative constant of order one:
# after a relative step below 1e-5 the iterate is good to ~1e-15.
_FAST_TOL = 1e-5
LOG_SWITCH = math.log1p(-QUADRATURE_LIMIT)  # t at the e/t switch, minus ln(1 - s)
_SHALLOW_PEAK = 0.7368062997280773  # (2/5)^(1/3): e_peak/e_mf as e_mf -> 0


class Iterated(NamedTuple):
    """What :func:`solve_iterative` returns."""
    h_mf: float  # H_mf
    t_mf: float  # ln(H_mf - s)
    h_p: float  # H_m at the peak
    t_p: float  # ln(H_m - s) at the peak
    force: float  # peak F_S
    log_force: float  # ln(peak F_S)
    e_mf: float  # 1 - H_mf (exact also where H rounds it away)
    e_p: float  # 1 - H_m at the peak


@helper
def _halley_dz(tau, f, e, h, u, a, log_c):
    """Halley step in z = ln(tau) on L(z) = ln(-f) + ln(c) = 0 (f < 0).

    L_z = tau q^2 / (-f) and L_zz = L_z (1 - L_z - 2 tau u q'(H) / q).
    """
    if not f < 0.0:  # at the top (tau underflowed): step down the layer
        return 1.0
    q = q_at(e, h, a)
    res = math.log(-f) + log_c
    lz = tau * q * q / (-f)
    lzz = lz * (1.0 - lz - 2.0 * tau * u * dq_at(h, a) / q)
    den = lz * lz - 0.5 * res * lzz
    if den > 0.25 * lz * lz:
        return -res * lz / den
    return -res / lz


@helper
def _in_e(d1, d2, u):
    """First and second t-derivatives as e-derivatives (dt/de = -1/u, d2t/de2 = -1/u^2)."""
    iu = 1.0 / u
    return -d1 * iu, (d2 - d1) * iu * iu


@helper
def _v_in_e(e, h, u, a, c):
    """dv/de and d2v/de2 (dv/dt = c q^2, d2v/dt2 = 2 c q q' u)."""
    q = q_at(e, h, a)
    return _in_e(c * q * q, 2.0 * c * q * dq_at(h, a) * u, u)


@helper
def _root_e(s, a, c, e, lo, hi):
    """H_mf in the e region (e <= 0.2 (1 - s)): Halley in e on v = 1 + c f, f by
    quadrature in e.  No transcendental function per step.  Returns e_mf."""
    one_s = 1.0 - s
    for _ in range(_MAX_ITER):
        u = one_s - e
        h = 1.0 - e
        r = 1.0 + c * f_quadrature_e(e, s, a)
        d1, d2 = _v_in_e(e, h, u, a, c)
        e, lo, hi, done = safeguarded_halley(e, r, d1, d2, lo, hi, False, False, _FAST_TOL * e)
        if done:
            break
    return e


@helper
def _root_t(s, a, c, log_c, k, tau):
    """H_mf in the t region: Halley in z = ln(tau), tau = ln(1 - s) - t, on
    L = ln(-f) + ln c (linear in z at both asymptotes).  Returns tau_mf."""
    exact = True
    for _ in range(_MAX_ITER):
        t, u, e, h = from_tau(tau, s, k.log_one_s)
        f, exact = f_state_fast(t, u, e, h, s, a, k)
        dz = _halley_dz(tau, f, e, h, u, a, log_c)
        tau = times_exp(tau, dz)
        if abs(dz) <= _FAST_TOL:
            break
    if not exact:
        for _ in range(3):
            t, u, e, h = from_tau(tau, s, k.log_one_s)
            dz = _halley_dz(tau, f_state(t, u, e, h, s, a, k), e, h, u, a, log_c)
            tau = times_exp(tau, dz)
            if abs(dz) <= _FAST_TOL:
                break
    return tau


@helper
def _peak_e(s, a, c, e, lo, hi):
    """Peak in the e region: Halley in e on P (see peak_residual).  Returns e, v."""
    one_s = 1.0 - s
    v = 1.0
    for _ in range(_MAX_ITER):
        u = one_s - e
        h = 1.0 - e
        v = 1.0 + c * f_quadrature_e(e, s, a)
        p, dp, d2p = peak_residual(u, e, h, v, a, c)
        d1, d2 = _in_e(dp, d2p, u)
        # P < 0 on the deep side (larger e); P need not be monotone: guarded
        new, lo, hi, done = safeguarded_halley(e, p, d1, d2, lo, hi, False, True, _FAST_TOL * e)
        if done:  # v at the new point from its e-derivatives
            v_e, v_ee = _v_in_e(e, h, u, a, c)
            step = new - e
            return new, v + v_e * step + 0.5 * v_ee * step * step
        e = new
    return e, v


@helper
def _peak_t(s, a, c, k, t, lo, hi, t_mf):
    """Peak in the t region: Halley in t on P, fast f, then exact steps."""
    floor = 4.0 * 2.2e-16 * abs(t_mf)
    exact = True
    v = 1.0
    for _ in range(_MAX_ITER):
        t, u, e, h = from_t(t, s)
        f, exact = f_state_fast(t, u, e, h, s, a, k)
        v = 1.0 + c * f
        p, dp, d2p = peak_residual(u, e, h, v, a, c)
        # P < 0 on the deep side; the peak needs t - t_mf resolved, not t
        tol = max(_FAST_TOL * max(1.0, abs(t - t_mf)), floor)
        new, lo, hi, done = safeguarded_halley(t, p, dp, d2p, lo, hi, True, True, tol)
        if done:
            if exact:
                q = q_at(e, h, a)
                step = new - t
                return new, v + c * q * (q + u * dq_at(h, a) * step) * step
            t = new
            break
        t = new
    for _ in range(3):
        t, u, e, h = from_t(t, s)
        v = 1.0 + c * f_state(t, u, e, h, s, a, k)
        p, dp, d2p = peak_residual(u, e, h, v, a, c)
        delta = halley_delta(p, dp, d2p)
        q = q_at(e, h, a)
        v += c * q * (q + u * dq_at(h, a) * delta) * delta
        t += delta
        if abs(delta) <= _FAST_TOL * max(1.0, abs(t - t_mf)) or abs(delta) <= floor:
            break
    return t, v


@helper
def _peak_guess_e(s, a, c, e_mf, u_mf, h_mf):
    """One Halley step in e on P from the root (v = 0 there): error < 2 %."""
    p, dp, d2p = peak_residual(u_mf, e_mf, h_mf, 0.0, a, c)
    d1, d2 = _in_e(dp, d2p, u_mf)
    delta = halley_delta(p, d1, d2)
    return min(max(e_mf + delta, 0.5 * _SHALLOW_PEAK * e_mf), e_mf)


@kernel
def solve_iterative(s, a, mass_bar):
    """The bracketed iterations from free guesses, for any point:
    H_mf, ln(H_mf - s), H_m at peak, ln(H_m - s) at peak, peak F_S, ln(peak F_S),
    and the strokes e = 1 - H at the root and at the peak (exact also where H
    rounds them away)."""
    one_s = 1.0 - s
    lift_scale = lift_scale_of(s)  # C of (14)
    c = lift_scale / mass_bar
    # the e/t switch decides where the root and the peak lie
    e_sw = QUADRATURE_LIMIT * one_s
    f_sw = f_quadrature_e(e_sw, s, a)
    v_sw = 1.0 + c * f_sw
    if v_sw <= 0.0:
        # shallow: f ~ -e^3 (A + B e + C e^2) with the Taylor coefficients
        # A = 1/(3(1-s)), B = A (3/4)(2a + 1/(1-s)) and C from f at the switch;
        # two Newton steps on that model from its cubic root (error < 2 %)
        A = 1.0 / (3.0 * one_s)
        B = 0.75 * A * (2.0 * a + 1.0 / one_s)
        C = (-f_sw / (e_sw * e_sw * e_sw) - A - B * e_sw) / (e_sw * e_sw)
        e0 = min(math.exp(math.log(3.0 * one_s / c) / 3.0), e_sw)
        for _ in range(2):
            g = c * e0 * e0 * e0 * (A + e0 * (B + C * e0)) - 1.0
            gp = c * e0 * e0 * (3.0 * A + e0 * (4.0 * B + 5.0 * C * e0))
            e0 = min(max(e0 - g / gp, 0.5 * e0), e_sw)
        t_mf, u_mf, e_mf, h_mf = from_e(_root_e(s, a, c, e0, 0.0, e_sw), s)
        e_p, v_p = _peak_e(s, a, c, _peak_guess_e(s, a, c, e_mf, u_mf, h_mf), 0.0, e_mf)
        t_p, u_p, e_p, h_p = from_e(e_p, s)
    else:
        k = constants(s, a)  # the closed form's (the e region needs none)
        log_one_s = k.log_one_s
        # one Halley step in z = ln(tau) from the switch, where f is known
        # (median error 2 %), kept within the bounds that -f = q(s)^2 tau - R(H),
        # 0 < R(H) < R(s), gives: 1/(c q(s)^2) < tau < (1/c + R(s))/q(s)^2
        tau_sw = -LOG_SWITCH
        tau_deep = (1.0 / c + k.r_s) / k.q_s2
        tau_low = max(1.0 / (c * k.q_s2), tau_sw)
        log_c = math.log(c)
        dz = _halley_dz(tau_sw, f_sw, e_sw, 1.0 - e_sw, one_s - e_sw, a, log_c)
        tau = tau_sw * math.exp(dz)
        # deep down (or where that step falls short of the lower bound) the deep
        # bound itself is the better guess: its error is R(s) - R(H) ~ exp(-tau)
        tau = tau_deep if tau <= tau_low or tau_low >= 4.0 else min(tau, tau_deep)
        tau = _root_t(s, a, c, log_c, k, tau)
        t_mf, u_mf, e_mf, h_mf = from_tau(tau, s, log_one_s)
        # the peak: P < 0 on the deep side
        t_sw = log_one_s + LOG_SWITCH
        u_sw = one_s - e_sw
        p_sw = peak_residual(u_sw, e_sw, 1.0 - e_sw, v_sw, a, c)[0]
        if p_sw < 0.0:
            e_p, v_p = _peak_e(s, a, c, min(_SHALLOW_PEAK * e_mf, 0.9 * e_sw), 0.0, e_sw)
            t_p, u_p, e_p, h_p = from_e(e_p, s)
        else:
            # one Halley step on P from the root, where v = 0 (error < 3 %)
            p, dp, d2p = peak_residual(u_mf, e_mf, h_mf, 0.0, a, c)
            t0 = min(max(t_mf + halley_delta(p, dp, d2p), t_mf), t_sw)
            t_p, v_p = _peak_t(s, a, c, k, t0, t_mf, t_sw, t_mf)
            t_p, u_p, e_p, h_p = from_t(t_p, s)
    force, log_force = peak_force(lift_scale, q_at(e_p, h_p, a), v_p, u_p, t_p)
    return Iterated(h_mf, t_mf, h_p, t_p, force, log_force, e_mf, e_p)
