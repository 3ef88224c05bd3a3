"""Truncated Taylor series (5-tuples of coefficients, order 4) and the root of one by
the reversed series, with its certificate.
"""
from ._jit import helper

# a step eps is certified when |eps| <= _STEP_CERT * scale and the reversed
# series' terms fall off as _SERIES_CERT^k: the neglected terms are then below
# ~10 (_SERIES_CERT)^4 |eps| + (|eps|/scale)^5 scale, about 1e-15 scale
_STEP_CERT = 1e-3
_SERIES_CERT = 5e-4


@helper
def jmul(x, y):
    """Product of two truncated Taylor series (order 4)."""
    return (x[0] * y[0],
            x[0] * y[1] + x[1] * y[0],
            x[0] * y[2] + x[1] * y[1] + x[2] * y[0],
            x[0] * y[3] + x[1] * y[2] + x[2] * y[1] + x[3] * y[0],
            x[0] * y[4] + x[1] * y[3] + x[2] * y[2] + x[3] * y[1] + x[4] * y[0])


@helper
def jrecip(x):
    """1/x of a truncated Taylor series: r_k = -(x_1 r_(k-1) + ... + x_k r_0)/x_0."""
    r0 = 1.0 / x[0]
    r1 = -r0 * (x[1] * r0)
    r2 = -r0 * (x[1] * r1 + x[2] * r0)
    r3 = -r0 * (x[1] * r2 + x[2] * r1 + x[3] * r0)
    r4 = -r0 * (x[1] * r3 + x[2] * r2 + x[3] * r1 + x[4] * r0)
    return (r0, r1, r2, r3, r4)


@helper
def jaxpy(alpha, x, y):
    """alpha x + y."""
    return (alpha * x[0] + y[0], alpha * x[1] + y[1], alpha * x[2] + y[2],
            alpha * x[3] + y[3], alpha * x[4] + y[4])


@helper
def jeval(x, d):
    return x[0] + d * (x[1] + d * (x[2] + d * (x[3] + d * x[4])))


@helper
def jsqr(x):
    """Square of a truncated Taylor series."""
    return (x[0] * x[0], 2.0 * (x[0] * x[1]), 2.0 * (x[0] * x[2]) + x[1] * x[1],
            2.0 * (x[0] * x[3] + x[1] * x[2]), 2.0 * (x[0] * x[4] + x[1] * x[3]) + x[2] * x[2])


@helper
def geometric(r):
    """Series of 1/(x0 - d) = sum r^(k+1) d^k, r = 1/x0, and r^6."""
    r2 = r * r
    r4 = r2 * r2
    return (r, r2, r2 * r, r4, r4 * r), r4 * r2


@helper
def reversed_step(r, scale):
    """Root of r0 + r1 d + ... + r4 d^4 by the reversed series to eps^4 (eps = -r0/r1).

    Returns d, whether it is certified (see _STEP_CERT) and whether it is at
    least close enough for a second step.
    """
    inv = 1.0 / r[1]
    eps = -r[0] * inv
    b2 = r[2] * inv
    b3 = r[3] * inv
    b4 = r[4] * inv
    x2 = abs(b2 * eps)
    x3 = abs(b3 * eps * eps)
    x4 = abs(b4 * eps * eps * eps)
    d = eps * (1.0 + eps * (-b2 + eps * ((2.0 * b2 * b2 - b3)
                                          + eps * (5.0 * b2 * (b3 - b2 * b2) - b4))))
    c = _SERIES_CERT
    certified = (abs(eps) <= _STEP_CERT * scale and x2 <= c and x3 <= c * c
                 and x4 <= c * c * c)
    close = x2 <= 0.1 and x3 <= 0.01 and x4 <= 1e-3
    return d, certified, close
