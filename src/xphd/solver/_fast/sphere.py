"""The sphere on the layer (docs/model.md): f (18a) by its closed form split at the
pole or by quadrature, the closed form's per-point constants (a :class:`Constants`
record), the peak residual P and the force F_S (18).  Dimensionless throughout.

The layer splits at the switch e = 0.2 (1 - s).  Above it (the e region) e resolves
the state and f comes from Gauss-Legendre quadrature of its integrand in e: the closed
form cancels there (trap 2 of docs/model.md), and the quadrature needs no
transcendental function, so Halley steps in e cost a few divisions.  Below it (the t
region) t resolves the gap and f comes from the closed form split at the pole,
f = q(s)^2 ln(u/(1 - s)) + R(H), exact down to gaps far below the double range, or
from Gauss-Legendre quadrature in t where that closed form cancels (large
alpha_bar/sigma0 and H >> sigma0).
"""
import math
from typing import NamedTuple

from numba import prange

from ._jit import helper, helper_py, kernel, parallel_kernel
from .floats import log1p_nonnegative
from .layer import QUADRATURE_LIMIT, from_t, q_at_sigma0
from .quadrature import f_quadrature_e, f_quadrature_t, pole_free_quadrature

# the closed form is used while its terms exceed |f| by at most this factor
_CANCELLATION_LIMIT = 64.0
# above the deep part (u >= s) and with alpha_bar/sigma0 above this, it almost never
# passes that test: f goes straight to the quadrature
_CANCELS_ABOVE = 4.0
_LOG_2_600 = 600.0 * math.log(2.0)
_R_S_CANCELLATION_LIMIT = 4.0


class Constants(NamedTuple):
    """Per-point constants of the closed form (:func:`constants`)."""
    log_one_s: float  # ln(1 - s)
    q_s2: float  # q(s)^2, the integrand's residue at the pole
    k1: float  # K1
    k0: float  # K0
    g2half: float  # gamma^2/2, gamma = 1 - alpha_bar
    a2_s: float  # alpha_bar^2/sigma0
    s: float  # sigma0
    r_s: float  # R(sigma0)


#: stands in for constants() where no tau series needs them
NO_CONSTANTS = Constants(math.nan, math.nan, math.nan, math.nan, math.nan, math.nan, math.nan,
                         math.nan)


@helper
def closed_form_coefficients(s, a):
    """K1, K0, gamma^2/2 and alpha_bar^2/sigma0 of the closed form (gamma = 1 - a)."""
    beta = 1.0 - 2.0 * a
    gamma = 1.0 - a
    k1 = a * (a + 2.0 * s * beta) / (s * s)
    k0 = gamma * (2.0 * beta - gamma * s)
    return k1, k0, 0.5 * gamma * gamma, a * a / s


@helper
def pole_free_closed(s, log_s, k1, k0, g2half, a2_s):
    """R(s) = int_s^1 [q(s)^2 - q^2]/(h - s) dh > 0 by its closed form, to a few
    ulps; NaN where its terms cancel (large sigma0 and alpha_bar): then
    :func:`pole_free_quadrature`.  Arithmetic only, given ln s."""
    one_s = 1.0 - s
    r1 = a2_s * one_s / s
    r2 = -k1 * log_s
    r3 = (k0 - g2half * (1.0 + s)) * one_s
    value = r1 + r2 + r3
    return value if abs(r1) + abs(r2) + abs(r3) <= _R_S_CANCELLATION_LIMIT * abs(value) else math.nan


@helper_py
def constants(s, a):
    """Per-point constants of the closed form: ln(1 - s), q(s)^2, K1, K0,
    gamma^2/2, alpha_bar^2/sigma0, s and R(s)."""
    return constants_given(s, a, math.log1p(-s), math.nan)


@helper
def constants_given(s, a, log_one_s, r_s):
    """:func:`constants` with ln(1 - s) known and R(s) where its closed form
    was taken (else NaN)."""
    q_s = q_at_sigma0(s, a)
    k1, k0, g2half, a2_s = closed_form_coefficients(s, a)
    if r_s != r_s:
        r_s = pole_free_closed(s, math.log(s), k1, k0, g2half, a2_s)
        if r_s != r_s:
            r_s = pole_free_quadrature(s, a, q_s)
    return Constants(log_one_s, q_s * q_s, k1, k0, g2half, a2_s, s, r_s)


@helper_py
def f_closed_terms(t, u, e, h, k):
    """f = q(s)^2 (t - ln(1 - s)) + R(H), R = int_1^H [q^2 - q(s)^2]/(h - s) dh.

    ``k`` is :func:`constants`.  Deep in the layer (u < s) R is taken as
    R(s) + [R(H) - R(s)], the bracket a sum of small terms proportional to u,
    so R keeps the accuracy of R(s) where the root and a deep peak lie.
    Returns f and the sum of the magnitudes of its terms (the cancellation gauge).
    """
    log_one_s, q_s2, k1, k0, g2half, a2_s, s, r_s = k
    pole = q_s2 * (t - log_one_s)
    if u < s:
        d1 = -u * a2_s / (h * s)
        d2 = -k1 * log1p_nonnegative(u / s) if k1 != 0.0 else 0.0
        d3 = (g2half * (h + s) - k0) * u
        size = abs(pole) + abs(r_s) + abs(d1) + abs(d2) + abs(d3)
        return pole + r_s + d1 + d2 + d3, size
    r1 = a2_s * e / h
    r2 = -k1 * math.log(h) if k1 != 0.0 else 0.0
    r3 = (k0 - g2half * (1.0 + h)) * e
    size = abs(pole) + abs(r1) + abs(r2) + abs(r3)
    return pole + r1 + r2 + r3, size


@helper
def f_state(t, u, e, h, s, a, k):
    """f (18a) at a state, to about 1e-14 relative wherever it is evaluated."""
    if e <= QUADRATURE_LIMIT * (1.0 - s):
        return f_quadrature_e(e, s, a)
    if u >= s and a >= _CANCELS_ABOVE * s:  # the closed form would cancel (> 92 % of points)
        return f_quadrature_t(k.log_one_s - t, u, s, a)
    value, size = f_closed_terms(t, u, e, h, k)
    if size <= _CANCELLATION_LIMIT * abs(value):
        return value
    return f_quadrature_t(k.log_one_s - t, u, s, a)


@helper
def f_state_fast(t, u, e, h, s, a, k):
    """(f, exact) for the Newton iterations: the closed form (relative error < 1e-7)
    where only the quadrature in t would be exact (then exact is False and the
    final steps use :func:`f_state`)."""
    if e <= QUADRATURE_LIMIT * (1.0 - s):
        return f_quadrature_e(e, s, a), True
    value, size = f_closed_terms(t, u, e, h, k)
    return value, size <= _CANCELLATION_LIMIT * abs(value)


@kernel
def f_at_h(h, s, a):
    """f at a given H (public f_alpha): u and e straight from H, no rounding trap."""
    u = h - s
    e = 1.0 - h
    if u <= 0.0:
        return -math.inf if u == 0.0 else math.nan
    return f_state(math.log(u), u, e, h, s, a, constants(s, a))


@kernel
def f_at_t(t, s, a):
    """f at t = ln(H - s): the form that stays exact for gaps below 1e-300."""
    t, u, e, h = from_t(t, s)
    return f_state(t, u, e, h, s, a, constants(s, a))


@parallel_kernel
def f_many(h, s, a, out):
    for i in prange(h.size):
        out[i] = f_at_h(h[i], s[i], a[i])


@helper
def peak_residual(u, e, h, v, a, c):
    """P = v (q - 2u q') - c q^3 with dP/dt and d2P/dt2 (t = ln u, v = w/w0).

    P = 0 <=> d ln F_S / dt = 0 (trap 3 of docs/model.md, multiplied by v q / ...);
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


TINY = 2.2250738585072014e-308  # the smallest normal double


@helper
def peak_force_deferred(lift_scale, q, v, u, t):
    """F_S = C q^2 v / u (18), also where u is subnormal or 0, and its logarithm
    where F_S is not a normal double; NaN (ln F_S left to the caller) where it is."""
    if u >= TINY:
        force = lift_scale * q * q * v / u
    else:  # a subnormal gap has lost bits: divide by u 2^600, rebuilt from t (never NaN here)
        force = lift_scale * q * q * v / math.exp(t + _LOG_2_600) * 2.0**600
    if TINY <= force < math.inf:
        return force, math.nan
    if 0.0 < force < TINY:
        return force, math.log(force)
    # the force is past the double range: add the logarithms (t NaN: not yet known)
    t = t if t == t else math.log(u)
    return force, math.log(lift_scale) + 2.0 * math.log(q) - t + math.log(v)


@helper
def peak_force(lift_scale, q, v, u, t):
    """F_S = C q^2 v / u (18) and its logarithm."""
    force, log_force = peak_force_deferred(lift_scale, q, v, u, t)
    return force, log_force if log_force == log_force else math.log(force)
