"""A plain reference solver of the impact (eqs. 17, 18), generic over the permeability law.

It knows nothing of the fast kernels (``_fast``): no guess tables, no closed form of
f, no series, no bit-level arithmetic.  It is built on a small model interface, one
branch per permeability law:

* the **integrand** of f (eqs. 17, 18a) written as R(H) / (H - sigma0)^n: the pole order
  n (1 for Kozeny-Carman, whose permeability vanishes with the porosity; 0 for Davies,
  which stays finite) and the regular part R(H) = rho_bar(H)^2 K(H), with its
  logarithmic derivative; K(H) is the layer factor of the law (docs/model.md,
  "A second permeability law");
* the **lift scale** L(sigma0): the lift force at constant velocity is
  F_bar(H) = L R(H) / (H - sigma0)^n (eq. 14), so that v = w/w0 = 1 + c f with
  c = L / M_bar and f = int_1^H R / (H' - sigma0)^n dH' (eqs. 17, 18a).

A new law is a new branch of :func:`_layer_factor` (K and d ln K / dH, derived as in
docs/model.md), of :func:`_pole_order`, :func:`_lift_scale` and
:func:`permeability_over_scale`, and an entry of :data:`LAWS`: the solver below is the
same for all.

Method, in z = ln((H - sigma0) / (1 - sigma0)) <= 0 (the log of the gap, shifted so that
z = 0 is the undeformed layer; near it the stroke 1 - H = -(1 - sigma0) expm1(z) keeps
its digits, and far below it gaps of 1e-700 are ordinary numbers z):

1. f by composite Gauss-Legendre quadrature on panels of length 1 in z.  In z the
   integrand's only singularity (H = 0) lies at Im z = pi, so a panel of length 1 is
   inside a Bernstein ellipse of parameter 12.6 and 10 nodes leave ~1e-22.  Below
   z_flat, where the gap is under 2^-60 sigma0, R(H) equals R(sigma0) to double
   precision and the rest of the integral is exact: R(sigma0) (z_flat - z) for a pole,
   R(sigma0) (u_flat - u) without one.
2. H_mf: v rises with H (dv/dH = F_bar / M_bar > 0), so the panel where v changes
   sign brackets the root, found by Brent's method; below z_flat the root is the exact
   zero of the linear tail.  Without a pole (Davies) v may stay positive down to
   H = sigma0: the ball crushes the layer to a solid mat (reported as a gap of
   exp(-inf) and an infinite force).
3. The peak of F_bar_S = F_bar v (eq. 18): ln F_bar_S on a grid over (H_mf, 1)
   (geometric in z - z_mf, which resolves the peak next to the root, and uniform in
   z, which resolves the stroke), then Brent's method on d ln F_bar_S / dz = 0 in the
   grid cell of the largest value (refined until the derivative brackets a maximum):
   the global maximum to the grid's resolution, not a local one.
4. The maxima over the stroke of the centre pressure (eq. 12 at x = 0) and of the edge
   flux (eqs. 9, 10): the same grid, then golden sections on the value.
"""
import math
from collections import namedtuple
import numpy as np
from . import _environment  # noqa: F401  (before Numba: its settings checked)
from numba import njit

from ..catalogue import PermeabilityLaw, law_named
from ..catalogue import laws as _laws

__all__ = ["PermeabilityLaw", "LAWS", "KOZENY_CARMAN", "DAVIES", "law_named",
           "solve_arrays", "stroke_maxima_arrays", "permeability_over_scale",
           "pole_order", "lift_scale", "layer_factor", "regular_part", "flat_z",
           "stroke_grid"]

#: Integer codes of the permeability laws inside the kernels (the catalogue's records').
KOZENY_CARMAN = _laws.KOZENY_CARMAN.code
DAVIES = _laws.DAVIES.code


#: The laws are declared in the catalogue (xphd.catalogue.laws: name, code, scale, pole
#: order, source); this solver implements each law's code.  ``LAWS`` is a view of the
#: shipped laws (a law a caller registers later is the catalogue's, not in it).
LAWS = {law.name: law for law in (_laws.KOZENY_CARMAN, _laws.DAVIES)}
#: The law codes this solver has a branch for, with each branch's pole order: a record
#: whose code has no branch (or another pole order) is refused, never solved as another.
BRANCHES = {KOZENY_CARMAN: 1, DAVIES: 0}


def implemented(law):
    """``law`` (a catalogue record) if this solver has its branch; ValueError otherwise."""
    if BRANCHES.get(law.code) != law.pole_order:
        raise ValueError(f"permeability = {law.name!r}: the reference solver has no branch "
                         f"for code {law.code} with pole order {law.pole_order} "
                         "(solver/_reference.py: one branch per law)")
    return law


# --- the model interface: one branch per law ----------------------------------------

_kernel = njit(cache=True, error_model="numpy")


@_kernel
def _pole_order(law):
    """n of the integrand R(H) / (H - sigma0)^n [-]."""
    return 1 if law == KOZENY_CARMAN else 0


@_kernel
def _lift_scale(law, s0):
    """L(sigma0) of F_bar = L R(H) / (H - sigma0)^n (eq. 14; Davies: docs/model.md) [-]."""
    if law == KOZENY_CARMAN:
        return math.pi * s0 * s0 / (2.0 * (1.0 - s0) ** 2)
    return math.pi * s0 ** 1.5


@_kernel
def _layer_factor(law, h, e, s0):
    """The law's layer factor K(H) of R = rho_bar^2 K and d ln K / dH [-].

    ``h`` = H and ``e`` = 1 - H are passed apart so that neither loses digits.
    Kozeny-Carman: K = (1 - H)^2.  Davies (docs/model.md), with y = sqrt(H):
    K = (1 - y)^2 [2 (y + 2) / (3 y) + 56 s^3 2 P7(y) / (63 y^7)], the factor (1 - y)^2
    taken out of 4/(3y) - 2 + 2y^2/3 and of 4/(63 y^7) - 2/7 + 2y^2/9 so that nothing
    cancels near H = 1 (1 - y = e / (1 + y)).
    """
    if law == KOZENY_CARMAN:
        return e * e, -2.0 / e
    y = math.sqrt(h)
    one_y = e / (1.0 + y)
    s3 = s0 * s0 * s0
    y3 = y * y * y
    y7 = y3 * y3 * y
    p7 = ((((((7.0 * y + 14.0) * y + 12.0) * y + 10.0) * y + 8.0) * y + 6.0) * y + 4.0) * y \
        + 2.0
    bracket = 2.0 * (y + 2.0) / (3.0 * y) + 112.0 * s3 * p7 / (63.0 * y7)
    # dK/dH = -int_H^1 g / s^1.5 = -(1 - y) [(2/3)(1 + y + y^2)/y^3 + (112/9) s^3 S8(y)/y^9]
    s8 = (((((((y + 1.0) * y + 1.0) * y + 1.0) * y + 1.0) * y + 1.0) * y + 1.0) * y + 1.0) * y \
        + 1.0
    slope = (2.0 / 3.0) * (1.0 + y + y * y) / y3 + (112.0 / 9.0) * s3 * s8 / (y7 * y * y)
    return one_y * one_y * bracket, -slope / (one_y * bracket)


@_kernel
def _regular(law, h, e, s0, a):
    """R(H) = rho_bar^2 K(H) (eq. 2 for rho_bar) and d ln R / dH [-]."""
    rho = 1.0 + a * e / h
    k, dlog_k = _layer_factor(law, h, e, s0)
    return rho * rho * k, dlog_k - 2.0 * a / (h * h * rho)


# --- the solver ---------------------------------------------------------------------

_NODES_X, _NODES_W = np.polynomial.legendre.leggauss(10)
_NODES = 0.5 * (1.0 + _NODES_X)
_WEIGHTS = 0.5 * _NODES_W
#: Below this gap (relative to sigma0) R(H) is R(sigma0) to double precision.
_FLAT_GAP = 2.0 ** -60
#: Grid of the peak search: points per unit of ln(z - z_mf), and uniform points in z.
_GEOMETRIC_PER_E_FOLD = 5.0
_UNIFORM_POINTS = 24
_NEAREST_TO_ROOT = 1e-2  # the grid starts this far (in z - z_mf, times min(1, -z_mf))
_REFINE_POINTS = 12
_MAX_REFINE = 12
_BRENT_ITER = 200
_RTOL = 4.0 * 2.220446049250313e-16

#: One solution in the kernels (the fields of :class:`xphd.ImpactSolution`).
Solution = namedtuple("Solution", ["h_final", "log_gap_final", "h_peak", "force_peak",
                                   "log_force_peak"])


@_kernel
def _state(z, s0):
    """Gap u = H - sigma0, stroke e = 1 - H and H at z [-]."""
    one_s = 1.0 - s0
    u = one_s * math.exp(z)
    e = -one_s * math.expm1(z)
    return u, e, s0 + u


@_kernel
def _weight(law, z, s0, a):
    """The integrand of f per unit z: R(H) u^(1 - n) (dH = u dz) [-]."""
    u, e, h = _state(z, s0)
    r, _ = _regular(law, h, e, s0, a)
    return r if _pole_order(law) == 1 else r * u


@_kernel
def _panel(law, z_lo, z_hi, s0, a):
    """int_{z_lo}^{z_hi} of the integrand by 10-node Gauss-Legendre (z_hi - z_lo <= 1)."""
    width = z_hi - z_lo
    total = 0.0
    for j in range(_NODES.size):
        total += _WEIGHTS[j] * _weight(law, z_lo + width * _NODES[j], s0, a)
    return total * width


@_kernel
def _flat_z(s0):
    """z_flat: the panel boundary (an integer) below which u < 2^-60 sigma0 [-]."""
    return -math.ceil(math.log((1.0 - s0) / s0) - math.log(_FLAT_GAP))


@_kernel
def _tail(law, z, z_flat, s0, a):
    """int_z^{z_flat} of the integrand for z <= z_flat, where R(H) = R(sigma0) [-]."""
    r_pole, _ = _regular(law, s0, 1.0 - s0, s0, a)
    if _pole_order(law) == 1:
        return r_pole * (z_flat - z)
    one_s = 1.0 - s0
    return r_pole * one_s * (math.exp(z_flat) - math.exp(z))


@_kernel
def _f_at(law, z, s0, a, table, z_flat):
    """f(z) = -int_z^0 (eq. 18a): the tabulated f at the panel boundary above z, less one
    panel; below z_flat, f(z_flat) less the exact tail.  ``table[k]`` = f(-k) [-]."""
    if z < z_flat:
        return table[-int(z_flat)] - _tail(law, z, z_flat, s0, a)
    k = int(math.floor(-z))
    return table[k] - _panel(law, z, -float(k), s0, a)


ROOT = 0
PEAK = 1


@_kernel
def _objective(kind, z, law, s0, a, c, table, z_flat):
    """v = 1 + c f (eq. 17) for ROOT; d ln F_bar_S / dz (eq. 18) for PEAK [-]."""
    v = 1.0 + c * _f_at(law, z, s0, a, table, z_flat)
    if kind == ROOT:
        return v
    u, e, h = _state(z, s0)
    r, dlog_r = _regular(law, h, e, s0, a)
    n = _pole_order(law)
    dv = c * (r if n == 1 else r * u)  # dv/dz = c times the integrand per unit z
    return u * dlog_r - n + dv / v


@_kernel
def _log_force(z, law, s0, a, c, table, z_flat):
    """ln F_bar_S = ln L + ln R - n ln u + ln v (eqs. 14, 18); -inf where v <= 0 [-]."""
    v = 1.0 + c * _f_at(law, z, s0, a, table, z_flat)
    if not v > 0.0:
        return -math.inf
    u, e, h = _state(z, s0)
    r, _ = _regular(law, h, e, s0, a)
    log_u = z + math.log1p(-s0)
    return (math.log(_lift_scale(law, s0)) + math.log(r) - _pole_order(law) * log_u
            + math.log(v))


@_kernel
def _brent(kind, lo, hi, f_lo, f_hi, law, s0, a, c, table, z_flat):
    """Brent's method (R. P. Brent, Algorithms for Minimization without Derivatives,
    1973, ch. 4; as scipy's brentq) for the zero of ``_objective`` in [lo, hi], whose
    values at the ends have opposite signs (or one is zero), to 4 ulps of z."""
    x_pre, x_cur, f_pre, f_cur = lo, hi, f_lo, f_hi
    if f_pre == 0.0:
        return x_pre
    if f_cur == 0.0:
        return x_cur
    x_blk = f_blk = s_pre = s_cur = 0.0
    for _ in range(_BRENT_ITER):
        if f_pre != 0.0 and f_cur != 0.0 and (f_pre < 0.0) != (f_cur < 0.0):
            x_blk, f_blk = x_pre, f_pre
            s_pre = s_cur = x_cur - x_pre
        if abs(f_blk) < abs(f_cur):  # keep the best point in x_cur
            x_pre, x_cur, x_blk = x_cur, x_blk, x_cur
            f_pre, f_cur, f_blk = f_cur, f_blk, f_cur
        delta = 0.5 * (1e-300 + _RTOL * abs(x_cur))
        s_bis = 0.5 * (x_blk - x_cur)
        if f_cur == 0.0 or abs(s_bis) < delta:
            return x_cur
        if abs(s_pre) > delta and abs(f_cur) < abs(f_pre):
            if x_pre == x_blk:  # secant
                s_try = -f_cur * (x_cur - x_pre) / (f_cur - f_pre)
            else:  # inverse quadratic interpolation
                d_pre = (f_pre - f_cur) / (x_pre - x_cur)
                d_blk = (f_blk - f_cur) / (x_blk - x_cur)
                s_try = -f_cur * (f_blk * d_blk - f_pre * d_pre) / (
                    d_blk * d_pre * (f_blk - f_pre))
            if 2.0 * abs(s_try) < min(abs(s_pre), 3.0 * abs(s_bis) - delta):
                s_pre, s_cur = s_cur, s_try
            else:
                s_pre = s_cur = s_bis
        else:
            s_pre = s_cur = s_bis
        x_pre, f_pre = x_cur, f_cur
        x_cur += s_cur if abs(s_cur) > delta else (delta if s_bis > 0.0 else -delta)
        f_cur = _objective(kind, x_cur, law, s0, a, c, table, z_flat)
    return x_cur


@_kernel
def _root(law, s0, a, c, table, z_flat):
    """z_mf, the root of v = 0 (eq. 17), filling ``table`` on the way down; -inf when v
    stays positive down to H = sigma0 (no pole: the layer is crushed)."""
    k_flat = -int(z_flat)
    table[0] = 0.0
    for k in range(1, k_flat + 1):
        table[k] = table[k - 1] - _panel(law, -float(k), -float(k - 1), s0, a)
        v_k = 1.0 + c * table[k]
        if v_k <= 0.0:
            v_above = 1.0 + c * table[k - 1]
            return _brent(ROOT, -float(k), -float(k - 1), v_k, v_above, law, s0, a, c,
                          table, z_flat)
    v_flat = 1.0 + c * table[k_flat]
    r_pole, _ = _regular(law, s0, 1.0 - s0, s0, a)
    if _pole_order(law) == 1:  # v is linear in z below z_flat: its exact zero
        return z_flat - v_flat / (c * r_pole)
    # no pole: v = v_flat - c R(sigma0) (u_flat - u), u / (1 - s0) = exp(z)
    below = math.exp(z_flat) - v_flat / (c * r_pole * (1.0 - s0))
    return math.log(below) if below > 0.0 else -math.inf


@_kernel
def _peak_slope(z, law, s0, a, c, table, z_flat, z_mf):
    """d ln F_bar_S / dz, with its limits at the ends: +inf at the root (v = 0), -inf at
    the top (F_bar = 0) [-]."""
    if z == z_mf:
        return math.inf
    if z == 0.0:
        return -math.inf
    return _objective(PEAK, z, law, s0, a, c, table, z_flat)


@_kernel
def _stroke_grid(z_mf):
    """Sorted grid over (z_mf, 0): geometric in z - z_mf (from 0.01 min(1, -z_mf), which
    resolves a peak next to the root) and uniform in z (which resolves the stroke)."""
    span = -z_mf
    nearest = _NEAREST_TO_ROOT * min(1.0, span)
    n_geo = int(math.ceil(_GEOMETRIC_PER_E_FOLD * math.log(span / nearest))) + 1
    n = n_geo + _UNIFORM_POINTS
    zs = np.empty(n)
    for j in range(n_geo):  # up to (not at) the top
        zs[j] = z_mf + nearest * math.exp(j / _GEOMETRIC_PER_E_FOLD)
    for j in range(_UNIFORM_POINTS):
        zs[n_geo + j] = z_mf + span * (j + 0.5) / _UNIFORM_POINTS
    return np.sort(zs[zs < 0.0])


@_kernel
def _peak(law, s0, a, c, table, z_flat, z_mf):
    """z of the largest F_bar_S over (z_mf, 0) (eq. 18), see the module's step 3."""
    zs = _stroke_grid(z_mf)
    lo, hi = z_mf, 0.0  # the cell of the largest value, between its grid neighbours
    for _ in range(_MAX_REFINE):
        best, i_best = -math.inf, -1
        for i in range(zs.size):
            value = _log_force(zs[i], law, s0, a, c, table, z_flat)
            if value > best:
                best, i_best = value, i
        z_best = zs[i_best]
        left = zs[i_best - 1] if i_best > 0 else lo
        right = zs[i_best + 1] if i_best + 1 < zs.size else hi
        r_mid = _objective(PEAK, z_best, law, s0, a, c, table, z_flat)
        if r_mid > 0.0:
            r_right = _peak_slope(right, law, s0, a, c, table, z_flat, z_mf)
            if r_right < 0.0:
                return _brent(PEAK, z_best, right, r_mid, r_right, law, s0, a, c, table,
                              z_flat)
        else:
            r_left = _peak_slope(left, law, s0, a, c, table, z_flat, z_mf)
            if r_left > 0.0:
                return _brent(PEAK, left, z_best, r_left, r_mid, law, s0, a, c, table,
                              z_flat)
        # the derivative does not bracket a maximum in this cell (two extrema inside):
        # a finer grid over it
        lo, hi = left, right
        zs = np.empty(_REFINE_POINTS)
        for j in range(_REFINE_POINTS):
            zs[j] = lo + (hi - lo) * (j + 1.0) / (_REFINE_POINTS + 1.0)
    return z_best


#: The model interface under public names, for the Forchheimer kernels
#: (``xphd.solver._fast.forchheimer``), which use the same laws.
pole_order = _pole_order
lift_scale = _lift_scale
layer_factor = _layer_factor
regular_part = _regular
flat_z = _flat_z
stroke_grid = _stroke_grid

CENTRE_PRESSURE = 0
EDGE_FLUX = 1
_GOLDEN = 0.5 * (math.sqrt(5.0) - 1.0)


@_kernel
def _log_stroke_quantity(kind, z, law, s0, a, c, table, z_flat):
    """ln of a quantity along the stroke; -inf where v <= 0 [-].

    CENTRE_PRESSURE: p_bar(0) v = (rho_bar / 2) int_H^1 g dH' v (eq. 12 at x = 0 with the
    velocity of eq. 17), i.e. -(rho_bar / 2) (L / pi) d/dH [K / u^n] v, as the lift is
    pi rho_bar^2 times the integral of (H' - H) g (docs/model.md, Davies derived).
    EDGE_FLUX: (1 - H) rho_bar v^2, the squared Darcy velocity at the footprint's edge
    over w0^2 rho_i / (2 h0) (eqs. 9, 10): law-independent given v.
    """
    v = 1.0 + c * _f_at(law, z, s0, a, table, z_flat)
    if not v > 0.0:
        return -math.inf
    u, e, h = _state(z, s0)
    rho = 1.0 + a * e / h
    if kind == EDGE_FLUX:
        return math.log(e) + math.log(rho) + 2.0 * math.log(v)
    k, dlog_k = _layer_factor(law, h, e, s0)
    n = _pole_order(law)
    log_u = z + math.log1p(-s0)
    # -d ln(K / u^n)/dH = n/u - d ln K/dH, in logs so that a gap of 1e-700 stays finite
    log_slope = math.log(n - u * dlog_k) - log_u if n > 0 else math.log(-dlog_k)
    return (math.log(0.5 * rho * _lift_scale(law, s0) / math.pi) + math.log(k) - n * log_u
            + log_slope + math.log(v))


@_kernel
def _log_stroke_maximum(kind, law, s0, a, c, table, z_flat, z_mf):
    """The largest ln quantity over (z_mf, 0): the grid of the peak search, then golden
    sections in the best cell down to 4 ulps of z (the value to double precision: it is
    stationary there).  Both quantities vanish at the root and at the top, with one
    maximum between (docs/model.md, max_centre_pressure)."""
    zs = _stroke_grid(z_mf)
    best, i_best = -math.inf, 0
    for i in range(zs.size):
        value = _log_stroke_quantity(kind, zs[i], law, s0, a, c, table, z_flat)
        if value > best:
            best, i_best = value, i
    lo = zs[i_best - 1] if i_best > 0 else z_mf
    hi = zs[i_best + 1] if i_best + 1 < zs.size else 0.0
    x1 = hi - _GOLDEN * (hi - lo)
    x2 = lo + _GOLDEN * (hi - lo)
    f1 = _log_stroke_quantity(kind, x1, law, s0, a, c, table, z_flat)
    f2 = _log_stroke_quantity(kind, x2, law, s0, a, c, table, z_flat)
    for _ in range(_BRENT_ITER):
        if hi - lo <= _RTOL * max(abs(lo), abs(hi)) + 1e-300:
            break
        if f1 < f2:
            lo, x1, f1 = x1, x2, f2
            x2 = lo + _GOLDEN * (hi - lo)
            f2 = _log_stroke_quantity(kind, x2, law, s0, a, c, table, z_flat)
        else:
            hi, x2, f2 = x2, x1, f1
            x1 = hi - _GOLDEN * (hi - lo)
            f1 = _log_stroke_quantity(kind, x1, law, s0, a, c, table, z_flat)
    return max(best, f1, f2)


@njit(cache=True, error_model="numpy")
def _stroke_maxima_many(law, s0, a, mass_bar, log_centre, log_flux):
    """ln of the largest centre pressure p_bar(0) v and edge flux (1 - H) rho_bar v^2
    over the impact, per point; +inf for a layer crushed to a solid mat."""
    for i in range(s0.size):
        c = _lift_scale(law, s0[i]) / mass_bar[i]
        z_flat = _flat_z(s0[i])
        table = np.empty(-int(z_flat) + 1)
        z_mf = _root(law, s0[i], a[i], c, table, z_flat)
        if z_mf == -math.inf:
            log_centre[i] = log_flux[i] = math.inf
            continue
        log_centre[i] = _log_stroke_maximum(CENTRE_PRESSURE, law, s0[i], a[i], c, table,
                                            z_flat, z_mf)
        log_flux[i] = _log_stroke_maximum(EDGE_FLUX, law, s0[i], a[i], c, table, z_flat,
                                          z_mf)


@njit(cache=True, error_model="numpy")
def _solve_one(law, s0, a, mass_bar):
    """The impact of one point: a :data:`Solution` (ln values finite where the gap or
    the force pass the double range)."""
    c = _lift_scale(law, s0) / mass_bar
    z_flat = _flat_z(s0)
    table = np.empty(-int(z_flat) + 1)
    z_mf = _root(law, s0, a, c, table, z_flat)
    log_one_s = math.log1p(-s0)
    if z_mf == -math.inf:  # crushed to a solid mat with speed left: unbounded force
        return Solution(s0, -math.inf, s0, math.inf, math.inf)
    z_p = _peak(law, s0, a, c, table, z_flat, z_mf)
    log_force = _log_force(z_p, law, s0, a, c, table, z_flat)
    one_s = 1.0 - s0
    return Solution(s0 + one_s * math.exp(z_mf), z_mf + log_one_s,
                    s0 + one_s * math.exp(z_p), math.exp(log_force), log_force)


@njit(cache=True, error_model="numpy")
def _solve_many(law, s0, a, mass_bar, h_final, log_gap, h_peak, force, log_force):
    """:func:`_solve_one` over flat arrays, one thread, into the output arrays."""
    for i in range(s0.size):
        sol = _solve_one(law, s0[i], a[i], mass_bar[i])
        h_final[i] = sol.h_final
        log_gap[i] = sol.log_gap_final
        h_peak[i] = sol.h_peak
        force[i] = sol.force_peak
        log_force[i] = sol.log_force_peak


def solve_arrays(law, sigma0, alpha_bar, mass_bar):
    """The reference solution over flat float64 arrays (unchecked: callers validate).

    Parameters
    ----------
    law : PermeabilityLaw
        The permeability law.
    sigma0, alpha_bar, mass_bar : numpy.ndarray
        Flat, C-contiguous float64 arrays of one size [-].

    Returns
    -------
    Solution
        Five arrays: h_final, log_gap_final, h_peak, force_peak, log_force_peak [-].
    """
    outs = [np.empty(sigma0.size) for _ in Solution._fields]
    _solve_many(implemented(law).code, sigma0, alpha_bar, mass_bar, *outs)
    return Solution(*outs)


#: The maxima over the impact of :func:`stroke_maxima_arrays`.
StrokeMaxima = namedtuple("StrokeMaxima", ["log_centre_pressure", "log_edge_flux"])


def stroke_maxima_arrays(law, sigma0, alpha_bar, mass_bar):
    """ln of the largest centre pressure and edge flux over the impact (unchecked).

    Parameters
    ----------
    law : PermeabilityLaw
        The permeability law.
    sigma0, alpha_bar, mass_bar : numpy.ndarray
        Flat, C-contiguous float64 arrays of one size [-].

    Returns
    -------
    StrokeMaxima
        ``log_centre_pressure``: ln max p_centre D / (eta rho_i w0) (eq. 12 at x = 0 with
        the velocity of eq. 17); ``log_edge_flux``: ln max (1 - H_m) rho_bar (w/w0)^2
        (as :func:`xphd.solver.impact.log_max_edge_flux_bar`) [-].
    """
    outs = [np.empty(sigma0.size) for _ in StrokeMaxima._fields]
    _stroke_maxima_many(implemented(law).code, sigma0, alpha_bar, mass_bar, *outs)
    return StrokeMaxima(*outs)


def permeability_over_scale(law, sigma):
    """Phi(sigma) = phi / D of the law at solid fraction ``sigma`` [-]: Kozeny-Carman
    (1 - sigma)^3 / sigma^2 (eq. 6), Davies 1 / (sigma^1.5 (1 + 56 sigma^3))."""
    sigma = np.asarray(sigma, dtype=float)
    if implemented(law).code == KOZENY_CARMAN:
        return (1.0 - sigma) ** 3 / (sigma * sigma)
    return 1.0 / (sigma ** 1.5 * (1.0 + 56.0 * sigma ** 3))
