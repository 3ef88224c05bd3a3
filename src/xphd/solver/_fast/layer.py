"""The layer's state and its density profile q (docs/model.md), in the kernels'
coordinates: t = ln u (u = H - s, the gap), e = 1 - H (the stroke done),
tau = ln(1 - s) - t; q(H) = rho_bar (1 - H).  All dimensionless.
"""
import math
from typing import NamedTuple

from ._jit import helper, helper_py

#: the e/t switch: e <= QUADRATURE_LIMIT (1 - s) is the e region (see sphere.f_state)
QUADRATURE_LIMIT = 0.2


class State(NamedTuple):
    """A point of the stroke: t = ln u, the gap u = H - s, the stroke e = 1 - H, and H."""
    t: float
    u: float
    e: float
    h: float


@helper
def q_at(e, h, a):
    """q = rho_bar (1 - H) = e (1 + a e / H), no cancellation near H = 1."""
    return e * (1.0 + a * e / h)


@helper
def q_at_sigma0(s, a):
    """q(s) = (1 - s)(a + (1 - a) s)/s, the integrand's residue at the pole is q(s)^2."""
    return (1.0 - s) * (a + (1.0 - a) * s) / s


@helper
def lift_scale_of(s):
    """C = pi sigma0^2 / (2 (1 - sigma0)^2) of (14)."""
    one_s = 1.0 - s
    return math.pi * s * s / (2.0 * one_s * one_s)


@helper
def dq_at(h, a):
    """dq/dH = -a/H^2 - (1 - a)."""
    return -a / (h * h) - (1.0 - a)


@helper_py
def from_t(t, s):
    u = math.exp(t)
    return State(t, u, (1.0 - s) - u, s + u)


@helper
def from_tau(tau, s, log_one_s):
    """State at tau = ln(1 - s) - t = -ln(1 - e/(1 - s)) > 0: u and e both exact."""
    return from_tau_exp(tau, math.exp(-tau), s, log_one_s)


@helper
def from_tau_exp(tau, x, s, log_one_s):
    """The same with x = exp(-tau) known (to an ulp or two)."""
    one_s = 1.0 - s
    u = one_s * x
    e = one_s * (1.0 - x) if x < 0.5 else -one_s * math.expm1(-tau)
    return State(log_one_s - tau, u, e, s + u if u < e else 1.0 - e)


@helper
def from_e(e, s):
    """State (t, u, e, H) at a stroke e in the e region (u is not small there)."""
    u = (1.0 - s) - e
    return State(math.log(u), u, e, 1.0 - e)


@helper_py
def moved_tau_state(u0, e0, d, s):
    """u, e and H at tau0 + d from those at tau0: u = u0 exp(-d), no exp for small d."""
    if abs(d) < 1e-2:  # -expm1(-d) by its series (truncation < d^7/8! relative)
        em = d * (1.0 - d * (0.5 - d * (1.0 / 6.0 - d * (1.0 / 24.0 - d * (
            1.0 / 120.0 - d * (1.0 / 720.0 - d / 5040.0))))))
    else:
        em = -math.expm1(-d)
    u = u0 - u0 * em
    e = e0 + u0 * em
    return u, e, s + u if u < e else 1.0 - e


@helper
def stroke_state(p, shallow, s, log_one_s):
    """(t, u, e, H) and de/dp at the point p of the stroke (p = e if shallow, else tau)."""
    if shallow:
        t, u, e, h = from_e(p, s)
        return t, u, e, h, 1.0
    t, u, e, h = from_tau(p, s, log_one_s)
    return t, u, e, h, u
