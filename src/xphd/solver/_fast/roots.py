"""Generic one-variable searches: Halley's step with its safeguards, a bracketed secant
with the Illinois rule, Brent's minimisation one step at a time (:class:`BrentState`).
"""
import math
from typing import NamedTuple

from ._jit import helper

GOLDEN = 0.3819660112501051  # (3 - sqrt(5)) / 2


@helper
def halley_delta(r, d1, d2):
    """Halley's step for r + d1 x + d2 x^2 / 2 = 0 (Newton's where it degenerates)."""
    den = d1 * d1 - 0.5 * r * d2
    return -r * d1 / den if den > 0.25 * d1 * d1 else -r / d1


@helper
def safeguarded_halley(x, r, d1, d2, lo, hi, rising, guard, tol):
    """One Halley step on r(x) towards its root in the bracket (lo, hi).

    ``rising``: r increases with x.  The bracket shrinks to the current point
    first.  A step that points uphill, or (``guard``) comes from a point where
    the quadratic model is untrustworthy (|r r''| > r'^2, as near an extremum
    of a residual that is not monotone), is replaced by bisection; so is one
    that leaves the bracket.  Returns the new x, lo, hi and whether the step was
    below ``tol`` (then x is the root to about tol^3).
    """
    above = (r < 0.0) == rising  # the root lies at larger x
    if above:
        lo = x
    else:
        hi = x
    delta = halley_delta(r, d1, d2)
    if (delta > 0.0) != above or (guard and abs(r * d2) > d1 * d1):
        return 0.5 * (lo + hi), lo, hi, False
    target = x + delta
    if abs(delta) <= tol:
        return min(max(target, lo), hi), lo, hi, True
    return (target if lo < target < hi else 0.5 * (lo + hi)), lo, hi, False


@helper
def bracket_point(z_lo, g_lo, z_hi, g_hi):
    """Next point of a bracketed root search (g_lo < 0 < g_hi): the secant, or the
    midpoint where the secant is undefined or leaves the bracket's inner 98 %."""
    mid = 0.5 * (z_lo + z_hi)
    if not (abs(g_lo) < math.inf and abs(g_hi) < math.inf):
        return mid
    z = z_lo - g_lo * (z_hi - z_lo) / (g_hi - g_lo)
    margin = 0.01 * (z_hi - z_lo)
    if not (z_lo + margin < z < z_hi - margin):
        return mid
    return z


@helper
def illinois(z, g, z_lo, g_lo, z_hi, g_hi, last):
    """The bracket after a point (z, g): the side it replaces moves; the Illinois rule
    halves the kept end's value when the same side moved twice (no one-sided stall)."""
    if g > 0.0:
        return z_lo, g_lo * 0.5 if last == 1 else g_lo, z, g, 1
    return z, g, z_hi, g_hi * 0.5 if last == -1 else g_hi, -1


# Brent's minimisation (Brent 1973, "Algorithms for minimization without derivatives",
# ch. 5, procedure localmin), one step at a time so that the caller evaluates the
# function (a kernel call with many arguments) between steps.  The state is a record:
# the bracket [lo, hi], the best point x, the second and previous best w and v,
# their values, and the last two steps d and e.


class BrentState(NamedTuple):
    lo: float
    hi: float
    x: float
    w: float
    v: float
    fx: float
    fw: float
    fv: float
    d: float
    e: float


@helper
def brent_start(lo, hi, x, f_x):
    """The state after the first evaluation, f_x at x = lo + GOLDEN (hi - lo)."""
    return BrentState(lo, hi, x, x, x, f_x, f_x, f_x, 0.0, 0.0)


@helper
def brent_next(st, tol):
    """(the next point to evaluate, done): a parabolic step through x, w, v where it is
    trusted (finite values, inside the bracket, shorter than half the step before last),
    else a golden section; done when the bracket is within 2 tol of x."""
    mid = 0.5 * (st.lo + st.hi)
    tol2 = 2.0 * tol
    if abs(st.x - mid) <= tol2 - 0.5 * (st.hi - st.lo):
        return st.x, True, st
    d, e = st.d, st.e
    golden = True
    if abs(e) > tol and math.isfinite(st.fx) and math.isfinite(st.fw) and \
            math.isfinite(st.fv):
        r = (st.x - st.w) * (st.fx - st.fv)
        q = (st.x - st.v) * (st.fx - st.fw)
        p = (st.x - st.v) * q - (st.x - st.w) * r
        q = 2.0 * (q - r)
        if q > 0.0:
            p = -p
        q = abs(q)
        if abs(p) < abs(0.5 * q * e) and p > q * (st.lo - st.x) and p < q * (st.hi - st.x):
            e = d
            d = p / q
            u = st.x + d
            if u - st.lo < tol2 or st.hi - u < tol2:
                d = tol if st.x < mid else -tol
            golden = False
    if golden:
        e = (st.hi - st.x) if st.x < mid else (st.lo - st.x)
        d = GOLDEN * e
    u = st.x + d if abs(d) >= tol else st.x + (tol if d > 0.0 else -tol)
    return u, False, BrentState(st.lo, st.hi, st.x, st.w, st.v, st.fx, st.fw, st.fv, d, e)


@helper
def brent_tell(st, u, f_u):
    """The state after f_u = f(u) (minimised)."""
    lo, hi, x, w, v, fx, fw, fv = st.lo, st.hi, st.x, st.w, st.v, st.fx, st.fw, st.fv
    if f_u <= fx:
        if u < x:
            hi = x
        else:
            lo = x
        v, fv, w, fw, x, fx = w, fw, x, fx, u, f_u
    else:
        if u < x:
            lo = u
        else:
            hi = u
        if f_u <= fw or w == x:
            v, fv, w, fw = w, fw, u, f_u
        elif f_u <= fv or v == x or v == w:
            v, fv = u, f_u
    return BrentState(lo, hi, x, w, v, fx, fw, fv, st.d, st.e)
