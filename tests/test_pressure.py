"""The pressure at the contact centre (eq. 12 at x = 0) and its maximum over the impact:
the closed form against an mpmath integration of the pressure gradient (eq. 11) and the
lift force (eq. 14); the maximum against a bounded search on the same physics; the
single maximum the kernel relies on; and the mean pressure documented for what it is."""
import math

import mpmath as mp
import numpy as np
import pytest
from scipy.optimize import minimize_scalar

import xphd
from xphd.solver import _fast
from xphd.solver.impact import log_max_centre_pressure_bar, solve_impact
from xphd.solver.model import f_alpha

mp.mp.dps = 30


@pytest.mark.parametrize("s, a, h", [(0.1, 0.0, 0.5), (0.05, 2.0, 0.3), (0.6, 0.5, 0.9)])
def test_centre_pressure_is_the_integral_of_the_gradient_and_gives_the_lift(s, a, h):
    s, a, h = mp.mpf(s), mp.mpf(a), mp.mpf(h)
    rho = 1 + a * (1 - h) / h
    edge = mp.sqrt((1 - h) * rho)  # X of eq. (9), where p = 0

    def dpdx(x):  # eq. (11), corrected (docs/model.md)
        return -s ** 2 * rho ** 3 * x / (rho * (h - s) + x ** 2) ** 3

    def p_bar(x):  # eq. (12), corrected
        return s ** 2 * rho / 4 * (rho ** 2 / (rho * (h - s) + x ** 2) ** 2 - 1 / (1 - s) ** 2)

    assert abs(p_bar(edge)) < mp.mpf(10) ** -25
    centre = -mp.quad(dpdx, [0, edge])
    closed = s ** 2 / 4 * rho * (1 / (h - s) ** 2 - 1 / (1 - s) ** 2)
    assert abs(centre / closed - 1) < mp.mpf(10) ** -25
    # F = int p 2 pi r dr with r = x sqrt(2 rho_i h0): F_bar = 2 int p_bar 2 pi x dx
    lift = 2 * mp.quad(lambda x: 2 * mp.pi * x * p_bar(x), [0, edge])
    eq14 = mp.pi * s ** 2 / (2 * (1 - s) ** 2) * rho ** 2 * (1 - h) ** 2 / (h - s)
    assert abs(lift / eq14 - 1) < mp.mpf(10) ** -25


def _log_centre_at(e, log_u, s, a, c, v):
    """ln[(s^2/4) rho_bar (1/u^2 - 1/(1-s)^2) v], straight from the formulas."""
    if not (v > 0 and e > 0):
        return -math.inf
    h = 1 - e
    return (math.log(s * s / 4 * (1 + a * e / h)) + math.log(e * (2 * (1 - s) - e))
            - 2 * math.log(1 - s) - 2 * log_u + math.log(v))


def _profile(s, a, m):
    """y -> ln centre pressure at distance e^y from the bottom of the stroke: in the gap's
    logarithm t (deep impacts) or in the stroke e itself (shallow ones, where t near
    ln(1 - s) keeps few digits of e)."""
    sol = solve_impact(s, a, m)
    t_mf = float(sol.log_gap_final)
    c = math.pi * s * s / (2 * (1 - s) ** 2) / m
    e_mf = (1 - s) - math.exp(t_mf)
    if e_mf <= 0.2 * (1 - s):  # shallow: the stroke itself
        def at(y):
            e = e_mf - math.exp(y)
            h = 1 - e
            return _log_centre_at(1 - h, math.log(h - s), s, a, c,
                                  1 + c * float(f_alpha(h, s, a)))
        return at, math.log(e_mf)

    def at(y):
        t = t_mf + math.exp(y)
        u = math.exp(t)
        return _log_centre_at((1 - s) - u, t, s, a, c, 1 + c * _fast.f_at_t(t, s, a))
    return at, math.log(math.log1p(-s) - t_mf)


def _cases():
    rng = np.random.default_rng(12)
    out = [(0.1, 0.5, 0.01), (0.03, 0.0, 6e-4), (0.9, 10.0, 100.0)]
    while len(out) < 20:
        s = math.exp(rng.uniform(math.log(0.005), math.log(0.95)))
        out.append((s, 0.0 if rng.random() < 0.3 else rng.uniform(0, 10),
                    10 ** rng.uniform(-8, 3)))
    return out


@pytest.mark.parametrize("s, a, m", _cases())
def test_max_centre_pressure_against_a_bounded_search(s, a, m):
    at, y_top = _profile(s, a, m)
    # a dense scan in y, then a bounded Brent search around its best point
    ys = np.linspace(y_top - 30, y_top, 400)[:-1]
    vals = [at(y) for y in ys]
    j = int(np.argmax(vals))
    # one maximum: the scan rises to it and falls after it
    d = np.diff(np.array(vals)[np.isfinite(vals)])
    assert np.count_nonzero(np.diff(np.sign(d[np.abs(d) > 1e-10])) != 0) <= 1
    res = minimize_scalar(lambda y: -at(y),
                          bounds=(ys[max(j - 1, 0)], ys[min(j + 1, len(ys) - 1)]),
                          method="bounded", options={"xatol": 1e-10})
    want = max(-res.fun, vals[j])
    got = float(log_max_centre_pressure_bar(s, a, m))
    # the kernel resolves the stroke where t loses digits: never below the search
    assert got == pytest.approx(want, abs=1e-9 * max(1.0, abs(want)))


def test_design_level_pressures():
    kw = dict(sigma0=0.05, thickness=0.02, fibre_diameter=9e-6, mass=5.0, radius=0.09,
              velocity=5.42, viscosity=6e-3, kozeny_k=7.5, alpha_bar=0.0)
    r = xphd.evaluate_design(**kw)
    assert r.units["max_centre_pressure"] == "Pa"
    d = 9e-6 ** 2 / (16 * 7.5)
    mbar = float(r.mass_bar)
    want = 6e-3 * 0.09 * 5.42 / d * math.exp(float(log_max_centre_pressure_bar(0.05, 0.0, mbar)))
    assert float(r.max_centre_pressure) == pytest.approx(want, rel=1e-14)
    # the centre pressure is what indents a backing: several times the mean at the peak
    assert 2 < r.max_centre_pressure / r.peak_mean_pressure < 10
    # the mean pressure is the one at the moment of peak force
    hp = float(r.h_peak)
    area = 2 * math.pi * 0.09 * 0.02 * (1 - hp)
    assert float(r.peak_mean_pressure) == pytest.approx(float(r.peak_force) / area, rel=1e-14)
    off = xphd.evaluate_design(**kw, stroke_maxima=False)
    assert math.isnan(float(off.max_centre_pressure))
    assert float(off.peak_force) == float(r.peak_force)
    many = xphd.evaluate_design(**{**kw, "thickness": np.linspace(0.01, 0.03, 40)})
    assert many.max_centre_pressure[20] == pytest.approx(float(xphd.evaluate_design(
        **{**kw, "thickness": np.linspace(0.01, 0.03, 40)[20]}).max_centre_pressure),
        rel=0, abs=0)
