"""The dimensionless model functions against MODEL.md, mpmath and quadrature."""
import math

import mpmath as mp
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import quad, solve_ivp

import xphd
from mp_reference import _f18a


def test_model_md_pointwise_values():
    # MODEL.md, "Pointwise"
    assert math.isclose(xphd.lift_force(0.5, 0.1, 0.0), 0.0121203420277384, rel_tol=1e-14)
    assert math.isclose(xphd.lift_force(0.3, 0.2, 0.0), 0.481056375080937, rel_tol=1e-14)
    assert math.isclose(xphd.lift_force(0.4, 0.1, 1.0), 0.145444104332861, rel_tol=1e-14)
    assert math.isclose(xphd.f_alpha(0.4, 0.1, 0.5), -0.381479306236481, rel_tol=1e-14)
    assert math.isclose(xphd.f_alpha(0.6, 0.05, 2.0), -0.125730435634831, rel_tol=1e-14)


def test_equivalent_radius():
    assert xphd.equivalent_radius(0.5, 0.0) == 1.0  # rigid backing
    assert xphd.equivalent_radius(1.0, 3.0) == 1.0  # undeformed layer
    assert math.isclose(xphd.equivalent_radius(0.25, 2.0), 1 + 2 * 0.75 / 0.25)


@pytest.mark.parametrize("s", [0.005, 0.1, 0.5, 0.95])
@pytest.mark.parametrize("a", [0.0, 0.3, 10.0])
def test_f_alpha_against_mpmath(s, a):
    # from the printed closed form (18a) at 50 digits, over the stroke and near H = 1
    y = np.concatenate([np.geomspace(1e-7, 0.1, 12), np.linspace(0.15, 0.999, 25)])
    h = 1.0 - y * (1.0 - s)
    got = xphd.f_alpha(h, s, a)
    with mp.workdps(50):
        for hi, gi in zip(h, got):
            want = _f18a(mp.log(mp.mpf(hi) - mp.mpf(s)), mp.mpf(s), mp.mpf(a))
            assert abs(gi - want) <= 1e-13 * abs(want), (hi, gi, want)


@settings(max_examples=200, deadline=None)
@given(st.floats(0.005, 0.95), st.floats(0.0, 10.0), st.floats(1e-3, 0.999))
def test_f_alpha_is_the_integral(s, a, frac):
    # MODEL.md: f = int_1^H rho_bar^2 (1 - x)^2 / (x - s) dx
    h = s + (1 - s) * frac

    def integrand(x):
        rho = 1 + a * (1 - x) / x
        return rho * rho * (1 - x) ** 2 / (x - s)

    want = -quad(integrand, h, 1.0, epsabs=0, epsrel=1e-13, limit=200)[0]
    assert math.isclose(xphd.f_alpha(h, s, a), want, rel_tol=1e-10, abs_tol=1e-300)


@pytest.mark.parametrize("s, a, h", [(0.1, 0.0, 0.5), (0.05, 1.0, 0.3), (0.3, 5.0, 0.8)])
def test_pressure_solves_eq_11(s, a, h):
    # integrate dp/dx (11, corrected) inward from p(X) = 0
    rho = float(xphd.equivalent_radius(h, a))
    big_x = math.sqrt(rho * (1 - h))

    def rhs(x, p):
        return [-(s * s) * rho**3 * x / (rho * (h - s) + x * x) ** 3]

    xs = np.linspace(big_x, 0.0, 30)
    sol = solve_ivp(rhs, (big_x, 0.0), [0.0], t_eval=xs, rtol=1e-12, atol=1e-16)
    assert np.allclose(xphd.pressure(xs, h, s, a), sol.y[0], rtol=1e-9, atol=1e-14)
    assert xphd.pressure(big_x * 1.01, h, s, a) == 0.0


@pytest.mark.parametrize("s, a, h", [(0.1, 0.0, 0.5), (0.05, 1.0, 0.3), (0.3, 5.0, 0.8)])
def test_lift_force_integrates_the_pressure(s, a, h):
    # (13): F_bar = 4 pi int_0^X p_bar x dx
    rho = float(xphd.equivalent_radius(h, a))
    big_x = math.sqrt(rho * (1 - h))
    integral = quad(lambda x: float(xphd.pressure(x, h, s, a)) * x, 0, big_x, epsrel=1e-13)[0]
    assert math.isclose(4 * math.pi * integral, xphd.lift_force(h, s, a), rel_tol=1e-11)


def test_special_cases_19():
    # (19a)-(19c): alpha_bar = 0 and 1 forms of the same formula
    s, h, m = 0.15, np.linspace(0.2, 0.99, 20), 0.05
    f0 = (1 - s) ** 2 * np.log((h - s) / (1 - s)) + (1 - h) * (2 - s - 0.5 * (1 + h))
    f1 = ((1 - s) ** 2 * np.log((h - s) / (1 - s)) - (1 - 2 * s) * np.log(h)
          + (1 - h) * s / h) / s**2
    c = math.pi * s**2 / (2 * (1 - s) ** 2)
    f19a = c * (1 - h) ** 2 / (h - s) * (1 + c / m * f0)
    f19b = c * (1 - h) ** 2 / ((h - s) * h**2) * (1 + c / m * f1)
    assert np.allclose(xphd.impact_force(h, s, 0.0, m), f19a, rtol=1e-10)
    assert np.allclose(xphd.impact_force(h, s, 1.0, m), f19b, rtol=1e-10)


@settings(max_examples=100, deadline=None)
@given(st.floats(0.01, 0.9), st.floats(0.0, 10.0), st.floats(-4.0, 2.0))
def test_velocity_ratio_is_the_momentum_balance(s, a, log_m):
    # M dw = -F dt with dt = -h0 dH/w  =>  d(w/w0)/dH = F_bar / M_bar, w = w0 at H = 1
    m = 10.0**log_m
    h, dh = s + 0.6 * (1 - s), 1e-5
    c = math.pi * s**2 / (2 * (1 - s) ** 2)
    df = (xphd.f_alpha(h + dh, s, a) - xphd.f_alpha(h - dh, s, a)) / (2 * dh)
    assert math.isclose(c / m * df, xphd.lift_force(h, s, a) / m, rel_tol=1e-6)
    assert math.isclose(xphd.velocity_ratio(h, s, a, m), 1 + c / m * xphd.f_alpha(h, s, a))
    assert xphd.velocity_ratio(1.0, s, a, m) == 1.0


@settings(max_examples=100, deadline=None)
@given(st.floats(0.01, 0.9), st.floats(0.0, 10.0), st.floats(0.0, 0.98))
def test_lift_force_grows_with_compression_and_alpha(s, a, frac):
    h = s + (1 - s) * (0.01 + frac)
    h2 = s + (h - s) * 0.9
    assert xphd.lift_force(h2, s, a) > xphd.lift_force(h, s, a)
    assert xphd.lift_force(h, s, a + 0.5) >= xphd.lift_force(h, s, a)


@pytest.mark.parametrize(
    "call, word",
    [
        (lambda: xphd.lift_force(0.05, 0.1, 0.0), "h_m"),
        (lambda: xphd.lift_force(1.5, 0.1, 0.0), "h_m"),
        (lambda: xphd.f_alpha(0.5, 1.0, 0.0), "sigma0"),
        (lambda: xphd.pressure(-1.0, 0.5, 0.1, 0.0), "x"),
        (lambda: xphd.equivalent_radius(0.5, -0.1), "alpha_bar"),
        (lambda: xphd.velocity_ratio(0.5, 0.1, 0.0, float("nan")), "mass_bar"),
    ],
)
def test_bad_input(call, word):
    with pytest.raises(ValueError, match=word):
        call()


def _takes_t_quadrature(t, s, a):
    """Whether f at t = ln(H - s) comes from the quadrature in t (the closed form cancels)."""
    from xphd.solver._fast import layer, sphere

    k = sphere.constants(s, a)
    t, u, e, h = layer.from_t(t, s)
    if e <= layer.QUADRATURE_LIMIT * (1.0 - s):
        return False
    value, size = sphere.f_closed_terms(t, u, e, h, k)
    return size > sphere._CANCELLATION_LIMIT * abs(value)


def test_f_alpha_where_the_closed_form_cancels():
    # panels in t plus the top in e (MODEL.md trap 2 territory: large alpha_bar/sigma0),
    # up to the panel edges (tau = ln(1 - s) - t near integers), vs (18a) at 60 digits
    rng = np.random.default_rng(5)
    worst, count = 0.0, 0
    while count < 150:
        s = math.exp(rng.uniform(math.log(0.005), math.log(0.95)))
        a = rng.uniform(0.0, 10.0) if count % 2 else rng.uniform(5.0, 10.0)
        tau = rng.uniform(0.2, 6.0) if count % 3 else rng.integers(1, 6) + rng.uniform(-0.03, 0.03)
        t = math.log1p(-s) - tau
        if not _takes_t_quadrature(t, s, a):
            continue
        count += 1
        got = xphd.f_alpha(s + math.exp(t), s, a)
        with mp.workdps(60):
            want = _f18a(mp.log(mp.mpf(s + math.exp(t)) - mp.mpf(s)), mp.mpf(s), mp.mpf(a))
            worst = max(worst, float(abs(got - want) / abs(want)))
    assert worst <= 5e-15


@pytest.mark.parametrize("s", [0.004, 0.05, 0.3, 0.95])
@pytest.mark.parametrize("a", [0.0, 2.0, 10.0])
def test_quadrature_in_t_deep_down(s, a):
    # the quadrature's deep tail (beyond tau = 45 the integrand is q(s)^2) and its
    # many panels, against the pole-split closed form, exact there (no cancellation)
    from xphd.solver._fast import quadrature, sphere

    for tau in (30.0, 44.0, 46.0, 60.0, 599.0, 800.0):
        t = math.log1p(-s) - tau
        got = quadrature.f_quadrature_t(tau, math.exp(t), s, a)
        want = sphere.f_at_t(t, s, a)
        assert abs(got - want) <= 3e-15 * abs(want), (tau, got, want)
