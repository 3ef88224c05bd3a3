"""Gauss-Legendre quadratures of f (18a), in e and in t = ln u, and of R(sigma0) where
its closed form cancels (dimensionless).
"""
import math

import numpy as np

from ._jit import helper, helper_py
from .layer import q_at_sigma0

# Gauss-Legendre rules on [-1, 1] for the integrand in e, used for
# e <= 0.2 (1 - s): the pole at H = s then lies on a Bernstein ellipse of
# parameter >= 19.9 (8 nodes: error < 3e-15 measured); for e <= 0.04 (1 - s)
# the parameter is >= 98 and 5 nodes leave < 1e-19.
_GL8_X, _GL8_W = np.polynomial.legendre.leggauss(8)
_GL5_X, _GL5_W = np.polynomial.legendre.leggauss(5)
GL8_NODES, GL8_WEIGHTS = 0.5 * (1.0 + _GL8_X), 0.5 * _GL8_W
_GL5_NODES, _GL5_WEIGHTS = 0.5 * (1.0 + _GL5_X), 0.5 * _GL5_W
_SHORT_QUADRATURE_LIMIT = 0.04
# Gauss-Legendre rules for the integrand in t = ln u, whose only singularity
# (H = 0) sits at Im t = pi: on panels of length 1 the ellipse parameter is
# 2 pi + sqrt(1 + 4 pi^2) = 12.6 and 8 nodes leave ~1e-17.  The panels start at
# the point and have a fixed length, so their nodes are u exp(p) C_j with constant
# C_j: no exp per node.  They stop short of the top by less than 1 in t; the rest,
# a stroke below (1 - s)(1 - 1/e), is integrated in e with 16 nodes: the pole
# (e = 1 - s) then lies on an ellipse of parameter >= 4.1.  Measured against (18a)
# at 60 digits where this rule is used: < 4e-15 (2-panel / 14-node variants: 3e-13).
_T_PANEL = 1.0
_TP_X, _TP_W = np.polynomial.legendre.leggauss(8)
_TP_SCALE, _TP_WEIGHTS = np.exp(0.5 * _T_PANEL * (1.0 + _TP_X)), 0.5 * _T_PANEL * _TP_W
_T_STRIDE = math.exp(_T_PANEL)
_GL16_X, _GL16_W = np.polynomial.legendre.leggauss(16)
_GL16_NODES, _GL16_WEIGHTS = 0.5 * (1.0 + _GL16_X), 0.5 * _GL16_W
# deeper than this in tau = ln(1 - s) - t the integrand is q(s)^2: the rest,
# 2 q(s) q'(s) u, changes f by < 1e-18 (|q'/q| < 1/s); fewer panels, less rounding
_T_DEEPEST = 45.0

# Gauss-Legendre rule for R(sigma0) where its closed form cancels (sigma0 >~ 0.45
# with alpha_bar >~ 2): the integrand's only pole (H = 0) then lies on a
# Bernstein ellipse of parameter >= 5 around [sigma0, 1], so 12 nodes leave < 1e-17.
_GL12_X, _GL12_W = np.polynomial.legendre.leggauss(12)
_GL12_NODES, _GL12_WEIGHTS = 0.5 * (1.0 + _GL12_X), 0.5 * _GL12_W


@helper
def _e_integral(e, s, a, nodes, weights):
    """int_0^e eps^2 (1 + a eps/(1 - eps))^2 / (1 - s - eps) d eps by the rule given
    (any sign of e).  q^2/u = [eps (H + a eps)]^2 / (H^2 u): pairs of nodes share a
    division, (w1 n1 d2 + w2 n2 d1)/(d1 d2)."""
    one_s = 1.0 - s
    total = 0.0
    for i in range(0, nodes.size - 1, 2):
        eps1 = e * nodes[i]
        eps2 = e * nodes[i + 1]
        h1 = 1.0 - eps1
        h2 = 1.0 - eps2
        n1 = eps1 * (h1 + a * eps1)
        n2 = eps2 * (h2 + a * eps2)
        d1 = h1 * h1 * (one_s - eps1)
        d2 = h2 * h2 * (one_s - eps2)
        total += (weights[i] * (n1 * n1) * d2 + weights[i + 1] * (n2 * n2) * d1) / (d1 * d2)
    if nodes.size % 2:
        eps = e * nodes[-1]
        h = 1.0 - eps
        n = eps * (h + a * eps)
        total += weights[-1] * (n * n) / (h * h * (one_s - eps))
    return e * total


@helper
def f_quadrature_e(e, s, a):
    """f = -int_0^e eps^2 (1 + a eps/(1 - eps))^2 / (1 - s - eps) d eps (18a)."""
    if e <= _SHORT_QUADRATURE_LIMIT * (1.0 - s):
        return -_e_integral(e, s, a, _GL5_NODES, _GL5_WEIGHTS)
    return -_e_integral(e, s, a, GL8_NODES, GL8_WEIGHTS)


@helper_py
def f_quadrature_t(tau, u, s, a):
    """f = -int_t^ln(1-s) q(s + exp(t'))^2 dt' (18a in the gap's logarithm), at
    tau = ln(1 - s) - t, u = exp(t): panels in t from the point, the rest in e."""
    one_s = 1.0 - s
    deep = 0.0
    if tau > _T_DEEPEST:
        q_s = q_at_sigma0(s, a)
        deep = q_s * q_s * (tau - _T_DEEPEST)
        tau = _T_DEEPEST
        u = one_s * math.exp(-_T_DEEPEST)
    total = 0.0
    base = u
    for _ in range(int(tau / _T_PANEL)):
        # q^2 = [e (H + a e)]^2 / H^2, two nodes per division
        for j in range(0, _TP_SCALE.size, 2):
            u1 = base * _TP_SCALE[j]
            u2 = base * _TP_SCALE[j + 1]
            e1 = one_s - u1
            e2 = one_s - u2
            h1 = s + u1
            h2 = s + u2
            n1 = e1 * (h1 + a * e1) * h2
            n2 = e2 * (h2 + a * e2) * h1
            d = h1 * h2
            total += (_TP_WEIGHTS[j] * (n1 * n1) + _TP_WEIGHTS[j + 1] * (n2 * n2)) / (d * d)
        base *= _T_STRIDE
    # from the panels' top (gap base) to the top of the layer, in e
    return -(deep + total + _e_integral(one_s - base, s, a, _GL16_NODES, _GL16_WEIGHTS))


@helper
def pole_free_quadrature(s, a, q_s):
    """R(s) with the integrand written without cancellation as (q(s) + q)(a/(h s) + 1 - a)
    (q(s) - q = (h - s)(a/(h s) + 1 - a) exactly)."""
    one_s = 1.0 - s
    total = 0.0
    for i in range(_GL12_NODES.size):
        h = s + one_s * _GL12_NODES[i]
        q = (1.0 - h) * (1.0 + a * (1.0 - h) / h)
        total += _GL12_WEIGHTS[i] * (q_s + q) * (a / (h * s) + 1.0 - a)
    return one_s * total
