"""The fast path: tabulated guesses (or, deep down, closed forms) and one certified
fifth-order step each for the root and the peak (the reversed Taylor series of the
residual to fourth order; the derivatives of f are closed forms in q).  The step is
kept only where the series certifies it; any other point goes to
solver.solve_iterative, so the table decides the speed, never the result.

Arrays (solve_many) run it in chunks of _CHUNK points, stage by stage: the
coordinates, R(sigma0) and the exps of the guesses as loops that LLVM vectorises
(floats.exp_arith and floats.log_arith, plain arithmetic on the bits), the
interpolation as its own loop (vector code within a point, table.guess), then each
point's steps (_solve_prepared), then the logarithms of the results, vectorised
again.  solve_one runs the same functions for one point: both give the same bits.
Dimensionless throughout.
"""
import math
from typing import NamedTuple

import numpy as np
from numba import prange

from ._jit import helper, helper_py, kernel, parallel_kernel
from .floats import exp_arith, log1p_arith, log_arith
from .layer import (QUADRATURE_LIMIT, from_tau_exp, lift_scale_of, moved_tau_state, q_at,
                    q_at_sigma0)
from .quadrature import f_quadrature_e
from .series import geometric, jaxpy, jeval, jmul, jrecip, jsqr, reversed_step
from .solver import LOG_SWITCH, solve_iterative
from .sphere import (NO_CONSTANTS, closed_form_coefficients, constants_given, f_state,
                     peak_force_deferred, pole_free_closed)
from .table import guess

_LN_HALF_PI = math.log(0.5 * math.pi)
_FAST_STEPS = 2
# where 1/(c q(s)^2) >= this (tau_mf >~ 15) closed forms guess better than the table
# (the root to < 1e-4, the peak to < 2e-4 at the 99th percentile)
_DEEP_GUESS = 15.0


class Series(NamedTuple):
    """Taylor series in the step d (5-tuples, see series.py) at a point x0 + d of the
    stroke (in e or in tau): v = 1 + c f, q, q^2, q - 2u dq/dH; and u, e at x0."""
    v: tuple
    q: tuple
    q2: tuple
    bracket: tuple
    u0: float
    e0: float


class Stepped(NamedTuple):
    """What _certified returns: the point x after the steps, v there (the peak's; NaN
    for the root), whether the last step was certified, and u, e and the step d of the
    last step (the state at x is that state moved by d)."""
    x: float
    v_x: float
    ok: bool
    u: float
    e: float
    d: float


class Coordinates(NamedTuple):
    """What _coordinates returns: ln(1 - s), R(s) (NaN where its closed form cancels),
    the table's coordinates and, deep down, the guess of tau_mf (else NaN)."""
    log_one_s: float
    r_s: float
    x1: float
    x2: float
    x3: float
    deep_tau: float


class Guesses(NamedTuple):
    """What _prepare returns: ln(1 - s), R(s) (or NaN), the guesses tau, tau_p and
    exp(-tau), exp(-tau_p) (NaN where unknown)."""
    log_one_s: float
    r_s: float
    tau: float
    tau_p: float
    x: float
    x_p: float


class Prepared(NamedTuple):
    """What _solve_prepared returns: ok (False where a step is not certified), H_mf,
    ln u_mf, u_mf, H_m and ln u at the peak, peak F_S and its logarithm (the
    logarithms NaN where left to _or_log)."""
    ok: bool
    h_mf: float
    t_mf: float
    u_mf: float
    h_p: float
    t_p: float
    force: float
    log_force: float


@helper
def _v_series(c, f0, descent):
    """Series of v = 1 + c f from f(0) = f0 and the series of -df/dx."""
    return (1.0 + c * f0, -c * descent[0], -0.5 * c * descent[1], -c * descent[2] / 3.0,
            -0.25 * c * descent[3])


@helper
def _series_e(e0, s, a, c):
    """Series in d of v = 1 + c f, q, q^2 and q - 2u dq/dH at e = e0 + d (the e region).

    With H = 1 - e, q = (1 - a) e - a + a/H: its Taylor coefficients beyond the
    first are a/H^(k+1); 1/u is geometric too, so only q^2 and q^2/u need products.
    """
    u0 = (1.0 - s) - e0
    ih, ih6 = geometric(1.0 / (1.0 - e0))
    iu, _ = geometric(1.0 / u0)
    r = ih[0]
    # q and dq/de without cancellation: 1/H^2 - 1 = e (2 - e)/H^2
    q = (e0 * (1.0 + a * e0 * r), 1.0 + a * e0 * (2.0 - e0) * ih[1], a * ih[2], a * ih[3],
         a * ih[4])
    q2 = jsqr(q)
    v = _v_series(c, f_quadrature_e(e0, s, a), jmul(q2, iu))  # -df/de = q^2/u
    # dq/de = -dq/dH as a series; u = u0 - d
    dq = (q[1], 2.0 * q[2], 3.0 * q[3], 4.0 * q[4], 5.0 * a * ih6)
    bracket = (q[0] + 2.0 * u0 * dq[0], q[1] + 2.0 * (u0 * dq[1] - dq[0]),
               q[2] + 2.0 * (u0 * dq[2] - dq[1]), q[3] + 2.0 * (u0 * dq[3] - dq[2]),
               q[4] + 2.0 * (u0 * dq[4] - dq[3]))
    return Series(v, q, q2, bracket, u0, e0)


@helper
def _series_tau(tau0, x0, s, a, c, k):
    """The same at tau = tau0 + d (the t region; f exact, tau = ln(1 - s) - t),
    x0 = exp(-tau0) if known (else NaN)."""
    t, u0, e0, h0 = from_tau_exp(tau0, x0 if x0 == x0 else math.exp(-tau0), s, k.log_one_s)
    u = (u0, -u0, 0.5 * u0, -u0 / 6.0, u0 / 24.0)
    ih = jrecip((h0, -u0, 0.5 * u0, -u0 / 6.0, u0 / 24.0))  # H = s + u
    # q = (1 - a) e - a + a/H; its value and first coefficient without cancellation
    # (dq/dtau = u (1 + a (1/H^2 - 1)), 1/H^2 - 1 = e (1 + H)/H^2); the higher
    # coefficients only shape the step's corrections
    gamma = 1.0 - a
    q = (e0 * (1.0 + a * e0 * ih[0]), u0 * (1.0 + a * e0 * (1.0 + h0) * ih[0] * ih[0]),
         -gamma * u[2] + a * ih[2], -gamma * u[3] + a * ih[3], -gamma * u[4] + a * ih[4])
    q2 = jsqr(q)
    v = _v_series(c, f_state(t, u0, e0, h0, s, a, k), q2)  # -df/dtau = q^2
    dq = jaxpy(-a, jsqr(ih), (-gamma, 0.0, 0.0, 0.0, 0.0))  # dq/dH = -a/H^2 - (1 - a)
    return Series(v, q, q2, jaxpy(-2.0, jmul(u, dq), q), u0, e0)


@helper
def _peak_series(v, q, q2, bracket, c):
    """P = v (q - 2u q') - c q^3 (see peak_residual) as a series, q' = dq/dH."""
    return jaxpy(-c, jmul(q2, q), jmul(v, bracket))


@helper
def _certified(x, x_exp, x_root, s, a, c, k, in_e, peak):
    """Up to _FAST_STEPS fifth-order steps from x on v = 0 (``peak`` False) or on
    P = 0 below the root x_root, in e (``in_e``) or in tau (x_exp = exp(-x) if known,
    else NaN: it serves the first step only).  Returns x, v at x
    (the peak's; NaN for the root), whether the last step was certified, and
    u, e and the step d of the last step (the state at x is that state moved by d)."""
    ok = False
    v_x = u = e = d = math.nan
    for _ in range(_FAST_STEPS):
        if in_e:
            v, q, q2, bracket, u, e = _series_e(x, s, a, c)
        else:
            v, q, q2, bracket, u, e = _series_tau(x, x_exp, s, a, c, k)
            x_exp = math.nan
        if peak:
            # in tau, t_peak is wanted to ~1e-15 max(1, t_peak - t_mf), and tau_p relative
            below = x_root - x
            scale = min(x, below if in_e else max(1.0, below))
            d, ok, close = reversed_step(_peak_series(v, q, q2, bracket, c), scale)
        else:
            d, ok, close = reversed_step(v, x)
        if not close:
            break
        if peak:
            v_x = jeval(v, d)
        x += d
        if ok:
            break
    return Stepped(x, v_x, ok, u, e, d)


@helper
def _coordinates(s, a, mass_bar):
    """ln(1 - s) (to an ulp or two), R(s) by its closed form (NaN where it
    cancels), the table's coordinates x1, x2, x3, and deep down the guess of
    tau_mf (NaN elsewhere, or where R(s) is NaN).  Arithmetic only: vectorises."""
    log_one_s = log1p_arith(-s)
    log_s = log_arith(s)
    x1 = log_s - log_one_s
    k1, k0, g2half, a2_s = closed_form_coefficients(s, a)
    r_s = pole_free_closed(s, log_s, k1, k0, g2half, a2_s)
    c = lift_scale_of(s) / mass_bar
    q_s = q_at_sigma0(s, a)
    # deep down (1/(c q(s)^2) >= _DEEP_GUESS): tau_mf < (1/c + R(s))/q(s)^2, short
    # by R(s) - R(H_mf) ~ u_mf
    deep_tau = (1.0 / c + r_s) / (q_s * q_s) if c * q_s * q_s * _DEEP_GUESS <= 1.0 else math.nan
    return Coordinates(log_one_s, r_s, x1, log_arith(1.0 + a / s),
                       log_arith(mass_bar) - _LN_HALF_PI - 2.0 * x1, deep_tau)


@helper
def _guessed_state(root, gap, deep_tau):
    """tau and tau_p from the interpolated logarithms (or deep down from deep_tau,
    the peak at t_mf + 1 + O(u/s): v grows linearly above the root), with
    exp(-tau) and exp(-tau_p) (NaN beyond 700, where exp_arith would underflow)."""
    nan = math.nan
    deep = deep_tau == deep_tau
    tau = deep_tau if deep else (exp_arith(root) if root == root else nan)
    tau_p = tau - (1.0 if deep else exp_arith(gap))
    return (tau, tau_p, exp_arith(-tau) if tau < 700.0 else nan,
            exp_arith(-tau_p) if tau_p < 700.0 else nan)


@helper
def _stroke_guess(tau, x, one_s):
    """e = -(1 - s) expm1(-tau) from x = exp(-tau), good enough for a guess."""
    small = tau * (1.0 - tau * (0.5 - tau / 6.0))  # relative error < tau^3/24
    return one_s * (small if tau < 1e-2 else 1.0 - x)


@kernel
def _solve_prepared(s, a, mass_bar, log_one_s, r_s, tau, tau_p, x, x_p):
    """One point from its guesses (:func:`_prepare`): ok (False where a step is
    not certified), H_mf, ln u_mf, u_mf, H_m and ln u at the peak, peak F_S and
    its logarithm.  ln u_mf and ln F_S are NaN where they are left to
    :func:`_or_log` (a vectorised loop takes them for a chunk of points)."""
    nan = math.nan
    failed = Prepared(False, nan, nan, nan, nan, nan, nan, nan)
    one_s = 1.0 - s
    lift_scale = lift_scale_of(s)
    c = lift_scale / mass_bar
    tau_sw = -LOG_SWITCH
    q_s = q_at_sigma0(s, a)
    if c * q_s * q_s * _DEEP_GUESS <= 1.0:
        k = constants_given(s, a, log_one_s, r_s)
        if r_s != r_s:  # the deep guess (see _coordinates) with R(s) by quadrature
            tau = (1.0 / c + k.r_s) / k.q_s2
            tau_p = tau - 1.0
            x = x_p = nan
    else:
        if not (tau == tau and tau_p == tau_p):  # outside the table
            return failed
        k = NO_CONSTANTS if tau < tau_sw else constants_given(s, a, log_one_s, r_s)
    # the root and the peak from their guesses, independently (the processor
    # overlaps the two chains); the root only scales the peak's certificate.
    # When the root lies in the e region, so does the peak (above it)
    in_e = tau < tau_sw
    if in_e:
        e_guess = _stroke_guess(tau, x, one_s)
        e_mf, _, ok, _, _, _ = _certified(e_guess, nan, 0.0, s, a, c, k, True, False)
    else:
        tau, _, ok, u_mf, e_mf, d = _certified(tau, x, 0.0, s, a, c, k, False, False)
    peak_in_e = tau_p < tau_sw
    if peak_in_e:
        e_root = e_guess if in_e else -one_s * math.expm1(-tau)
        e_p, v_p, ok_p, _, _, _ = _certified(_stroke_guess(tau_p, x_p, one_s), nan, e_root,
                                             s, a, c, k, True, True)
    else:
        tau_p, v_p, ok_p, u_p, e_p, d_p = _certified(tau_p, x_p, tau, s, a, c, k, False, True)
    if not (ok and ok_p):
        return failed
    if in_e:
        if not 0.0 < e_mf <= QUADRATURE_LIMIT * one_s:
            return failed
        t_mf, u_mf, h_mf = nan, one_s - e_mf, 1.0 - e_mf  # and the peak is in e too
    else:
        if not tau > 0.0:
            return failed
        t_mf = log_one_s - tau
        u_mf, e_mf, h_mf = moved_tau_state(u_mf, e_mf, d, s)
    if peak_in_e:
        if not 0.0 < e_p < e_mf:
            return failed
        t_p, u_p, h_p = math.nan, one_s - e_p, 1.0 - e_p  # the force needs no t here
    else:
        if not 0.0 < tau_p < tau:
            return failed
        t_p = log_one_s - tau_p
        u_p, e_p, h_p = moved_tau_state(u_p, e_p, d_p, s)
    force, log_force = peak_force_deferred(lift_scale, q_at(e_p, h_p, a), v_p, u_p, t_p)
    return Prepared(True, h_mf, t_mf, u_mf, h_p, t_p, force, log_force)


@helper
def _or_log(value, x):
    """value, or ln x where value is NaN and x is not (a logarithm left for later)."""
    return value if value == value or x != x else log_arith(x)


@helper
def _prepare(s, a, mass_bar, table):
    """ln(1 - s), R(s) (or NaN) and the guesses of one point: tau, tau_p, exp(-tau),
    exp(-tau_p)."""
    log_one_s, r_s, x1, x2, x3, deep_tau = _coordinates(s, a, mass_bar)
    root = gap = math.nan
    if deep_tau != deep_tau:  # not deep: the table
        root, gap = guess(x1, x2, x3, table)
    tau, tau_p, x, x_p = _guessed_state(root, gap, deep_tau)
    return Guesses(log_one_s, r_s, tau, tau_p, x, x_p)


@helper_py
def _solve_fast(s, a, mass_bar, table):
    """One point from the tabulated guesses: ok (False where a step is not certified),
    H_mf, ln u_mf, H_m and ln u at the peak, peak F_S, ln(peak F_S)."""
    log_one_s, r_s, tau, tau_p, x, x_p = _prepare(s, a, mass_bar, table)
    ok, h_mf, t_mf, u_mf, h_p, t_p, force, log_force = _solve_prepared(
        s, a, mass_bar, log_one_s, r_s, tau, tau_p, x, x_p)
    return ok, h_mf, _or_log(t_mf, u_mf), h_p, t_p, force, _or_log(log_force, force)


@helper
def _solved(s, a, mass_bar, prepared):
    """H_mf, ln(H_mf - s), u_mf, H_m at peak, peak F_S, ln(peak F_S) from
    :func:`_solve_prepared`'s answer, or the iterations where it has none; the
    logarithms may still be NaN, left to :func:`_or_log`."""
    ok, h_mf, t_mf, u_mf, h_p, _, force, log_force = prepared
    if not ok:  # u_mf is NaN then: _or_log keeps the iterations' ln gap
        h_mf, t_mf, h_p, _, force, log_force, _, _ = solve_iterative(s, a, mass_bar)
    return h_mf, t_mf, u_mf, h_p, force, log_force


@kernel
def solve_one(s, a, mass_bar, table):
    """H_mf, ln(H_mf - s), H_m at peak, peak F_S, ln(peak F_S) for one point."""
    log_one_s, r_s, tau, tau_p, x, x_p = _prepare(s, a, mass_bar, table)
    h_mf, t_mf, u_mf, h_p, force, log_force = _solved(s, a, mass_bar, _solve_prepared(
        s, a, mass_bar, log_one_s, r_s, tau, tau_p, x, x_p))
    return h_mf, _or_log(t_mf, u_mf), h_p, force, _or_log(log_force, force)


# points per chunk of solve_many: the guesses' stages run as loops over a chunk
# (the coordinates' logs and the exps vectorise there; the interpolation runs as
# its own loop), then each point is solved
_CHUNK = 256


@kernel
def _solve_chunk(s, a, mass_bar, table, h_final, log_gap, h_peak, force, log_force):
    n = s.size
    buf = np.empty((8, n))
    log_one_s, r_s, x1, x2, x3, deep_tau, root, gap = (buf[0], buf[1], buf[2], buf[3], buf[4],
                                                        buf[5], buf[6], buf[7])
    for i in range(n):
        log_one_s[i], r_s[i], x1[i], x2[i], x3[i], deep_tau[i] = _coordinates(s[i], a[i],
                                                                             mass_bar[i])
    for i in range(n):
        if deep_tau[i] != deep_tau[i]:  # not deep: the table
            root[i], gap[i] = guess(x1[i], x2[i], x3[i], table)
    # each stage overwrites what it has used
    tau, tau_p, x, x_p = root, gap, x2, x3
    for i in range(n):
        tau[i], tau_p[i], x[i], x_p[i] = _guessed_state(root[i], gap[i], deep_tau[i])
    u_mf = x1
    for i in range(n):
        h_final[i], log_gap[i], u_mf[i], h_peak[i], force[i], log_force[i] = _solved(
            s[i], a[i], mass_bar[i],
            _solve_prepared(s[i], a[i], mass_bar[i], log_one_s[i], r_s[i], tau[i], tau_p[i],
                            x[i], x_p[i]))
    for i in range(n):
        log_gap[i] = _or_log(log_gap[i], u_mf[i])
        log_force[i] = _or_log(log_force[i], force[i])


@parallel_kernel
def solve_many(s, a, mass_bar, table, h_final, log_gap, h_peak, force, log_force):
    n = s.size
    for chunk in prange((n + _CHUNK - 1) // _CHUNK):
        lo = chunk * _CHUNK
        hi = min(lo + _CHUNK, n)
        _solve_chunk(s[lo:hi], a[lo:hi], mass_bar[lo:hi], table, h_final[lo:hi],
                     log_gap[lo:hi], h_peak[lo:hi], force[lo:hi], log_force[lo:hi])
