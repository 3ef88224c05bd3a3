"""The Head Injury Criterion of one impact (hic_one, hic_many): ln HIC [-] and the start
and end of its window [s].
"""
import math

from numba import prange

from ...catalogue import STANDARD_GRAVITY
from ._jit import helper, kernel, out_of_line, parallel_kernel
from .layer import QUADRATURE_LIMIT, lift_scale_of, q_at, stroke_state
from .quadrature import GL8_NODES, GL8_WEIGHTS
from .roots import GOLDEN, bracket_point, brent_next, brent_start, brent_tell, illinois
from .solver import solve_iterative
from .sphere import constants, f_state

# --- the Head Injury Criterion of one impact -----------------------------------------
#
# HIC = max over t1 < t2, t2 - t1 <= W, of (t2 - t1)^-1.5 (int_t1^t2 a dt / g0)^2.5.
# The deceleration a = F/M rises to one peak and falls (checked on a grid over the
# verified domain in tests/test_hic.py), so for a window of any length the largest
# int a dt lies between the two times where a takes one value (d/dt1 = d/dt2 = 0 of
# int a dt at fixed t2 - t1 gives a(t1) = a(t2)).  HIC is then the largest
# phi = 2.5 ln(dv / g0) - 1.5 ln(t2 - t1) over levels lambda = ln(F_peak / F) > 0
# whose window is at most W: one variable, mu = ln(lambda).  Points of the stroke are
# p = tau = ln(1 - s) - t, or p = e (the stroke itself) when the whole impact lies in
# the e region (tau would lose its digits there); dv = w0 (v(p1) - v(p2)) and
# t2 - t1 = (h0/w0) int_p1^p2 (de/dp) / v dp, in y = ln(p_mf - p): v vanishes
# linearly at the root p_mf, so the integrand is smooth in y (panels of Gauss-Legendre).

_HIC_PANEL = 1.0  # panel length in y = ln(p_mf - p) (8 nodes each)
_HIC_MAX_PANELS = 4000
_HIC_MU_MAX = math.log(100.0)  # levels below F_peak e^-100: no pulse left to add
_HIC_MU_MIN = -60.0  # levels within F_peak (1 - 1e-26): the window is a point
_HIC_SCAN = 14  # levels scanned, one unit of mu apart, below the window's limit
_HIC_BRENT_ITER = 60  # Brent's steps at most (about 10 reach the tolerance below)
_HIC_MU_TOL = 1e-9  # absolute tolerance of Brent's search in mu: phi to ~1e-18
_HIC_ROOT_ITER = 200
_HIC_DEEPEST = 700.0  # tau at the peak past which the gap u = (1 - s) e^-tau underflows
_G0 = STANDARD_GRAVITY  # [m/s^2], the "g" of injury criteria (a global: frozen by Numba)


@helper
def v_log_force(p, shallow, s, a, c, k):
    """v = w/w0, ln(F_S / C) = 2 ln q - ln u + ln v (-inf where v <= 0) and de/dp at p."""
    t, u, e, h, jac = stroke_state(p, shallow, s, k.log_one_s)
    v = 1.0 + c * f_state(t, u, e, h, s, a, k)
    q = q_at(e, h, a)
    if v <= 0.0 or q <= 0.0:
        return v, -math.inf, jac
    return v, 2.0 * math.log(q) - t + math.log(v), jac


@helper
def _side_point(z, side, p_mf):
    """p at z = ln(distance from the top) (side 0) or ln(distance from the root) (1)."""
    return math.exp(z) if side == 0 else p_mf - math.exp(z)


@out_of_line
def _level_point(level, side, p_peak, p_mf, shallow, s, a, c, k):
    """p on one side of the peak (0: between the top and the peak, 1: between the peak
    and the root) where ln(F_S / C) = level, below its peak value.  In z = ln(distance
    from the top or the root), where ln F_S is about linear (slope 2 or 1): a bracket
    from that slope, then secant steps with the Illinois rule and bisection."""
    z_hi = math.log(p_peak if side == 0 else p_mf - p_peak)
    g_hi = v_log_force(_side_point(z_hi, side, p_mf), shallow, s, a, c, k)[1] - level
    if not g_hi > 0.0:
        return _side_point(z_hi, side, p_mf)
    step = g_hi / (2.0 if side == 0 else 1.0) + 1.0
    while True:
        z_lo = max(z_hi - step, -745.0)
        g_lo = v_log_force(_side_point(z_lo, side, p_mf), shallow, s, a, c, k)[1] - level
        if g_lo <= 0.0 or z_lo == -745.0:
            break
        step *= 2.0
    if g_lo > 0.0:
        return _side_point(z_lo, side, p_mf)
    last = 0
    for _ in range(_HIC_ROOT_ITER):
        if z_hi - z_lo <= 1e-15 * max(1.0, abs(z_lo)):
            break
        z = bracket_point(z_lo, g_lo, z_hi, g_hi)
        if not z_lo < z < z_hi:
            break
        g = v_log_force(_side_point(z, side, p_mf), shallow, s, a, c, k)[1] - level
        if g == 0.0:
            return _side_point(z, side, p_mf)
        z_lo, g_lo, z_hi, g_hi, last = illinois(z, g, z_lo, g_lo, z_hi, g_hi, last)
    return _side_point(0.5 * (z_lo + z_hi), side, p_mf)


@helper
def _stroke_time(p_a, p_b, p_mf, shallow, s, a, c, k):
    """int_p_a^p_b (de/dp) / v dp (time in units of h0/w0) for p_a < p_b < p_mf: panels of
    8-point Gauss-Legendre uniform in p over the upper half of the stroke (where v is far
    from 0 and the integrand smooth in p) and uniform in y = ln(p_mf - p) below it (where
    v vanishes linearly at p_mf and the integrand is smooth in y)."""
    split = 0.5 * p_mf
    total = 0.0
    top_end = min(p_b, split)
    if top_end > p_a:  # upper half: 8 panels over p_mf / 2 at most
        n = min(max(int(math.ceil(8.0 * (top_end - p_a) / split)), 1), 8)
        width = (top_end - p_a) / n
        for i in range(n):
            lo = p_a + i * width
            for j in range(GL8_NODES.size):
                v, _, jac = v_log_force(lo + width * GL8_NODES[j], shallow, s, a, c, k)
                total += GL8_WEIGHTS[j] * width * jac / v
    p_a = max(p_a, split)
    if p_b <= p_a:
        return total
    y_a = math.log(p_mf - p_a)
    y_b = math.log(max(p_mf - p_b, 2.220446049250313e-16 * p_mf))
    span = y_a - y_b
    if not span > 0.0:
        return total
    n = min(max(int(math.ceil(span / _HIC_PANEL)), 1), _HIC_MAX_PANELS)
    width = span / n
    for i in range(n):
        lo = y_b + i * width
        for j in range(GL8_NODES.size):
            d = math.exp(lo + width * GL8_NODES[j])
            v, _, jac = v_log_force(p_mf - d, shallow, s, a, c, k)
            total += GL8_WEIGHTS[j] * width * jac * d / v
    return total


@helper
def _hic_level(mu, peak, p_peak, p_mf, shallow, s, a, c, k, time_scale, w0_g):
    """phi = ln HIC of the window between the two points where ln F = peak - exp(mu),
    its length [s] and its ends p1 < p2."""
    level = peak - math.exp(mu)
    p1 = _level_point(level, 0, p_peak, p_mf, shallow, s, a, c, k)
    p2 = _level_point(level, 1, p_peak, p_mf, shallow, s, a, c, k)
    v1 = v_log_force(p1, shallow, s, a, c, k)[0]
    v2 = v_log_force(p2, shallow, s, a, c, k)[0]
    duration = time_scale * _stroke_time(p1, p2, p_mf, shallow, s, a, c, k)
    if not v1 > v2:
        return -math.inf, duration, p1, p2
    if not duration > 0.0:  # the velocity drops within a gap below doubles: a spike
        return math.inf, duration, p1, p2
    return 2.5 * math.log(w0_g * (v1 - v2)) - 1.5 * math.log(duration), duration, p1, p2


@kernel
def hic_one(s, a, mass_bar, time_scale, w0, window):
    """ln HIC, and the start and end of its window [s], for one impact: time_scale =
    h0 / w0 [s], w0 [m/s], window = the longest t2 - t1 [s]."""
    c = lift_scale_of(s) / mass_bar
    k = constants(s, a)
    one_s = 1.0 - s
    _, t_mf, _, t_p, _, _, e_mf, e_p = solve_iterative(s, a, mass_bar)
    shallow = e_mf <= QUADRATURE_LIMIT * one_s
    if shallow:
        p_mf, p_peak = e_mf, e_p
    else:
        p_mf = k.log_one_s - t_mf
        p_peak = -math.log1p(-e_p / one_s) if e_p < 0.5 * one_s else k.log_one_s - t_p
    if not shallow and p_peak > _HIC_DEEPEST:
        # the peak lies where the gap underflows: bottomed out, past any mat, its
        # deceleration spike (like the peak force) beyond doubles
        return math.inf, math.nan, math.nan
    # a peak that coincides with the root in doubles (bottomed out): one ulp apart
    p_peak = min(p_peak, p_mf * (1.0 - 2.220446049250313e-16))
    peak = v_log_force(p_peak, shallow, s, a, c, k)[1]
    w0_g = w0 / _G0
    # the level whose window lasts W: ln(t2 - t1) grows with mu; from F_peak / e, by
    # unit steps to a bracket (a step to a deeper level adds panels to the time)
    mu = 0.0
    g = math.log(_hic_level(mu, peak, p_peak, p_mf, shallow, s, a, c, k, time_scale,
                            w0_g)[1] / window)
    mu_lo, g_lo, mu_hi, g_hi = mu, g, mu, g
    while g > 0.0 and mu > _HIC_MU_MIN:
        mu_hi, g_hi = mu, g
        mu = max(mu - 1.0, _HIC_MU_MIN)
        g = math.log(_hic_level(mu, peak, p_peak, p_mf, shallow, s, a, c, k, time_scale,
                                w0_g)[1] / window)
        mu_lo, g_lo = mu, g
    while g <= 0.0 and mu < _HIC_MU_MAX:
        mu_lo, g_lo = mu, g
        mu = min(mu + 1.0, _HIC_MU_MAX)
        g = math.log(_hic_level(mu, peak, p_peak, p_mf, shallow, s, a, c, k, time_scale,
                                w0_g)[1] / window)
        mu_hi, g_hi = mu, g
    if g_hi <= 0.0:  # windows to F_peak e^-100 are all within W: no limit below that
        mu_w = mu_hi
    elif g_lo > 0.0:  # even the narrowest window is longer than W
        mu_w = mu_lo
    else:
        last = 0
        for _ in range(_HIC_ROOT_ITER):
            if mu_hi - mu_lo <= 1e-13 * max(1.0, abs(mu_lo)):
                break
            mu = bracket_point(mu_lo, g_lo, mu_hi, g_hi)
            if not mu_lo < mu < mu_hi:
                break
            g = math.log(_hic_level(mu, peak, p_peak, p_mf, shallow, s, a, c, k,
                                    time_scale, w0_g)[1] / window)
            mu_lo, g_lo, mu_hi, g_hi, last = illinois(mu, g, mu_lo, g_lo, mu_hi, g_hi, last)
        mu_w = mu_lo  # the side whose window is within W
    # scan levels below the limit, then golden sections around the best
    best_j = 0
    best_phi = -math.inf
    for j in range(_HIC_SCAN):
        phi = _hic_level(mu_w - j, peak, p_peak, p_mf, shallow, s, a, c, k, time_scale,
                         w0_g)[0]
        if phi > best_phi:
            best_j, best_phi = j, phi
    # Brent's search for the largest phi (the smallest -phi) around the best level
    lo = mu_w - min(best_j + 1, _HIC_SCAN - 1)
    hi = mu_w - max(best_j - 1, 0)
    x = lo + GOLDEN * (hi - lo)
    st = brent_start(lo, hi, x, -_hic_level(x, peak, p_peak, p_mf, shallow, s, a, c, k,
                                             time_scale, w0_g)[0])
    for _ in range(_HIC_BRENT_ITER):
        u, done, st = brent_next(st, _HIC_MU_TOL)
        if done:
            break
        st = brent_tell(st, u, -_hic_level(u, peak, p_peak, p_mf, shallow, s, a, c, k,
                                            time_scale, w0_g)[0])
    mu_best = mu_w - best_j
    if -st.fx > best_phi:
        mu_best, best_phi = st.x, -st.fx
    phi, duration, p1, _ = _hic_level(mu_best, peak, p_peak, p_mf, shallow, s, a, c, k,
                                      time_scale, w0_g)
    start = time_scale * _stroke_time(0.0, p1, p_mf, shallow, s, a, c, k)
    return phi, start, start + duration


@parallel_kernel
def hic_many(s, a, mass_bar, time_scale, w0, window, log_hic, start, end):
    for i in prange(s.size):
        log_hic[i], start[i], end[i] = hic_one(s[i], a[i], mass_bar[i], time_scale[i],
                                                w0[i], window[i])
