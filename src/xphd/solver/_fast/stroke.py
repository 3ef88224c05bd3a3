"""Maxima over the impact (stroke_maximum, stroke_maximum_many): ln of the largest
centre pressure p(0) D / (eta rho_i w0) or edge flux e rho_bar v^2 [-].
"""
import math

from numba import prange

from ._jit import helper, kernel, parallel_kernel
from .layer import QUADRATURE_LIMIT, lift_scale_of, stroke_state
from .roots import GOLDEN
from .solver import solve_iterative
from .sphere import constants, f_state

# --- maxima over the impact: the centre pressure, the flow at the footprint's edge -----
#
# Eq. (12) at x = 0 with the velocity w = w0 v of eq. (17):
# p_centre D / (eta rho_i w0) = (sigma0^2 / 4) rho_bar [1/u^2 - 1/(1 - s)^2] v, with
# 1/u^2 - 1/(1 - s)^2 = e (2 (1 - s) - e) / (u (1 - s))^2 (no cancellation near the top).
# The Darcy velocity at the footprint's edge, where h = h0 (eq. 10: u_m = r w / (2 h)),
# is R* w / (2 h0) with R*^2 = 2 rho_i h0 e rho_bar (eq. 9): its square goes as
# e rho_bar v^2.  Each vanishes at the top (e = 0) and at the bottom (v = 0), with one
# maximum between (checked over the domain in tests/test_pressure.py and
# tests/test_validity.py), found in y = ln(p_mf - p) on the stroke coordinates of the
# HIC's search: a scan, then golden sections.

_PRESSURE_SCAN = 24  # scan points of y, from ln(p_mf) down to ln(1e-16 p_mf)
_PRESSURE_GOLDEN = 60  # golden-section steps: y to 1e-11, the maximum to ~1e-16
CENTRE_PRESSURE, EDGE_FLUX = 0, 1  # what stroke_maximum maximises


@helper
def _log_stroke_quantity(kind, p, shallow, s, a, c, k):
    """ln[(sigma0^2/4) rho_bar (1/u^2 - 1/(1 - s)^2) v] (CENTRE_PRESSURE) or
    ln[e rho_bar v^2] (EDGE_FLUX) at the point p of the stroke; -inf where either is 0."""
    t, u, e, h, _ = stroke_state(p, shallow, s, k.log_one_s)
    v = 1.0 + c * f_state(t, u, e, h, s, a, k)
    if not (v > 0.0 and e > 0.0):
        return -math.inf
    if kind == EDGE_FLUX:
        return math.log(e) + math.log1p(a * e / h) + 2.0 * math.log(v)
    one_s = 1.0 - s
    return (2.0 * math.log(s) - math.log(4.0) + math.log1p(a * e / h) + math.log(e)
            + math.log(2.0 * one_s - e) - 2.0 * (t + k.log_one_s) + math.log(v))


@kernel
def stroke_maximum(kind, s, a, mass_bar):
    """The largest over the impact of ln _log_stroke_quantity (dimensionless)."""
    c = lift_scale_of(s) / mass_bar
    k = constants(s, a)
    one_s = 1.0 - s
    _, t_mf, _, _, _, _, e_mf, _ = solve_iterative(s, a, mass_bar)
    shallow = e_mf <= QUADRATURE_LIMIT * one_s
    p_mf = e_mf if shallow else k.log_one_s - t_mf
    y_top = math.log(p_mf)
    y_low = y_top + math.log(1e-16)
    step = (y_top - y_low) / (_PRESSURE_SCAN - 1)
    best_j, best = 0, -math.inf
    for j in range(_PRESSURE_SCAN):
        value = _log_stroke_quantity(kind, p_mf - math.exp(y_top - j * step), shallow, s, a,
                                     c, k)
        if value > best:
            best_j, best = j, value
    lo = y_top - min(best_j + 1, _PRESSURE_SCAN - 1) * step
    hi = y_top - max(best_j - 1, 0) * step
    x1 = lo + GOLDEN * (hi - lo)
    x2 = hi - GOLDEN * (hi - lo)
    f1 = _log_stroke_quantity(kind, p_mf - math.exp(x1), shallow, s, a, c, k)
    f2 = _log_stroke_quantity(kind, p_mf - math.exp(x2), shallow, s, a, c, k)
    for _ in range(_PRESSURE_GOLDEN):
        if f1 >= f2:
            hi, x2, f2 = x2, x1, f1
            x1 = lo + GOLDEN * (hi - lo)
            f1 = _log_stroke_quantity(kind, p_mf - math.exp(x1), shallow, s, a, c, k)
        else:
            lo, x1, f1 = x1, x2, f2
            x2 = hi - GOLDEN * (hi - lo)
            f2 = _log_stroke_quantity(kind, p_mf - math.exp(x2), shallow, s, a, c, k)
    return max(best, f1, f2)


@parallel_kernel
def stroke_maximum_many(kind, s, a, mass_bar, out):
    for i in prange(s.size):
        out[i] = stroke_maximum(kind, s[i], a[i], mass_bar[i])
