"""solve_impact against MODEL.md's table and a 60-digit mpmath reference."""
import math
import warnings

import mpmath as mp
import numba
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import xphd
from xphd.solver import _fast
from xphd.solver._fast import fastpath, solver
from conftest import _cases, kernel_solve
from mp_reference import reference

FIELDS = ("h_final", "log_gap_final", "h_peak", "force_peak", "log_force_peak")

# MODEL.md, "Reference values (50-digit computation)"
MODEL_TABLE = [
    (0.1, 0, 0.001, 0.55829924502108, -0.780232934814958, 0.651332792001457, 0.0024218341824575, -6.02323009925956),
    (0.1, 0, 0.01, 0.244647245726343, -1.93345728869293, 0.338545121717945, 0.0175327503405368, -4.04368469899912),
    (0.2, 0, 0.01, 0.501049900810538, -1.2004792445501, 0.594295384003059, 0.02249655860237, -3.79439293247574),
    (0.05, 0, 0.01, 0.0672199954638806, -4.06168404340415, 0.0918399748638068, 0.0281841041217316, -3.56899714359395),
    (0.1, 1, 0.01, 0.426031051979508, -1.12076265068068, 0.491335407074829, 0.0267185939859985, -3.62239555198268),
    (0.1, 10, 0.01, 0.653698438812116, -0.591135074712698, 0.697347054728089, 0.0449879365865985, -3.10136090100394),
    (0.05, 0, 0.1, 0.0500000000018495, -27.0160841890869, 0.0500000000050276, 30673375.7976217, 17.2389055984266),
    (0.1, 0.5, 0.1, 0.180345296727422, -2.52142172332925, 0.216451913138095, 0.34784615393566, -1.05599498334844),
    (0.02, 0, 1.0, 0.02, -1593.06963362627, 0.02, math.inf, 1577.32470701514),
    (0.25, 2, 1e-05, 0.952615976360102, -0.35294480049618, 0.964213776384045, 0.00021278461623641, -8.45523009523212),
]


def _rel_error(name, got, want):
    want = float(want) if not mp.isinf(want) and abs(want) < 1.7e308 else math.inf
    if math.isinf(want):
        return 0.0 if got == want else math.inf
    scale = max(1.0, abs(want)) if name.startswith("log") else abs(want)
    return abs(got - want) / scale


@pytest.mark.parametrize("row", MODEL_TABLE, ids=lambda r: f"s{r[0]}-a{r[1]}-m{r[2]}")
def test_model_table(row):
    s, a, m, *expected = row
    sol = xphd.solve_impact(s, a, m)
    for name, want in zip(FIELDS, expected):
        # the table has 15 significant digits
        assert _rel_error(name, float(getattr(sol, name)), want) < 2e-14, name


def _worst(cases):
    s, a, m = (np.array(x) for x in zip(*cases))
    sol = xphd.solve_impact(s, a, m)
    worst = {name: (0.0, None) for name in FIELDS}
    for i, case in enumerate(cases):
        ref = reference(*case)
        for name in FIELDS:
            err = _rel_error(name, float(getattr(sol, name)[i]), ref[name])
            if err > worst[name][0]:
                worst[name] = (err, case)
    return worst


def test_against_mpmath(reference_cases):
    worst = _worst(reference_cases)
    for name, (err, case) in worst.items():
        assert err < 1e-12, (name, err, case)


@pytest.mark.slow
def test_against_mpmath_many(many_reference_cases):
    worst = _worst(many_reference_cases)
    for name, (err, case) in worst.items():
        assert err < 1e-12, (name, err, case)


# Points where the peak residual has an extremum between the root and the top:
# an earlier kernel settled on that extremum and reported a peak force 2.8x too
# low (found by the dense-grid check below on 1e6 benchmark points).
NON_MONOTONE_PEAK = [
    (0.028444338531357374, 3.715564814661496, 0.012686296739845355),
    (0.12770134552685355, 9.995811917442529, 1.490277388601958),
    (0.035270726313933215, 9.296770872579405, 0.06390918020878947),
    (0.027953181546390003, 6.563880825638534, 0.02392696656924937),
    (0.027658712197666028, 3.7348064942214743, 0.012014439905385671),
    (0.04576930881588033, 5.590048388236894, 0.05685649886755831),
]
# Deep points: s ~ 0.93 with large alpha_bar, where the closed form's R(H) cancels
# (R(sigma0) now by quadrature: errors were 5e-13..1e-12), and gaps of 1e-312,
# subnormal, where the finite peak force lost 2.7e-12 to the division by u.
DEEP_PEAK = [
    (0.9270536, 7.44, 112.0),
    (0.9404822255811124, 3.5840634775187286, 33.83638923058797),
    (0.9474197380302342, 9.5468061325511, 284.82601667506583),
    (0.06916649719597813, 0.006069653098551564, 6.310375610306265),
    (0.5713290522010256, 0.2473648102370074, 515.1945424115054),
]


@pytest.mark.parametrize("cases", [NON_MONOTONE_PEAK, DEEP_PEAK], ids=["non-monotone", "deep"])
def test_hard_cases(cases):
    s, a, m = (np.array(x) for x in zip(*cases))
    sol = xphd.solve_impact(s, a, m)
    for i, case in enumerate(cases):
        ref = reference(*case)
        for name in FIELDS:
            err = _rel_error(name, float(getattr(sol, name)[i]), ref[name])
            # F ~ 1/u = exp(-t): a double t carries |t| ulps of relative error
            limit = max(1e-13, 4 * abs(float(ref["log_gap_final"])) * 2.2e-16) \
                if name == "force_peak" else 1e-13
            assert err < limit, (name, err, case)


def _fast_path_taken(s, a, m, table):
    return fastpath._solve_fast(s, a, m, table)[0]


def _iterative(s, a, m):
    h_mf, t_mf, h_p, _, force, log_force, _, _ = solver.solve_iterative(s, a, m)
    return h_mf, t_mf, h_p, force, log_force


def test_fast_path_agrees_with_the_iterations():
    # the tabulated guesses and the certified fifth-order steps against the
    # bracketed iterations from free guesses (both ~1e-15 from mpmath)
    cases = _cases(20000, 11)
    table = _fast.guess_table()
    taken = np.mean([_fast_path_taken(*case, table) for case in cases])
    assert taken > 0.99  # the table covers the model's domain
    s, a, m = (np.array(x) for x in zip(*cases))
    sol = xphd.solve_impact(s, a, m)
    for i, case in enumerate(cases):
        for name, want in zip(FIELDS, _iterative(*case)):
            err = _rel_error(name, float(getattr(sol, name)[i]), want)
            assert err < (1e-12 if name == "force_peak" else 2e-14), (name, err, case)


# Outside the guess table (sigma0 beyond 0.0037..0.98, alpha_bar/sigma0 above
# ~4900, ln(1/c) beyond -32..22) the iterations start from their own guesses;
# deep points (1/(c q(s)^2) >= 15) need no table: closed forms guess them.
OUTSIDE_TABLE = [
    (0.003, 2.0, 1e-3),
    (0.985, 1.0, 10.0),
    (0.002, 10.0, 1e-4),
    (0.3, 0.5, 1e-15),
]
DEEP_BEYOND_TABLE = [(0.5, 3.0, 1e12), (0.05, 0.0, 1e9)]


def test_outside_the_guess_table():
    # most of these lie outside the verified domain too: the kernels, not the wrapper
    table = _fast.guess_table()
    cases = OUTSIDE_TABLE + DEEP_BEYOND_TABLE
    s, a, m = (np.array(x, dtype=float) for x in zip(*cases))
    sol = kernel_solve(s, a, m)
    for i, case in enumerate(cases):
        assert _fast_path_taken(*case, table) == (case in DEEP_BEYOND_TABLE), case
        ref = reference(*case)
        for name in FIELDS:
            err = _rel_error(name, float(getattr(sol, name)[i]), ref[name])
            assert err < 1e-13, (name, err, case)


@numba.njit(parallel=True)
def _grid_log_force_max(s, a, m, t_mf, samples):
    """Largest ln F_S per point on a grid over (H_mf, 1), alternately uniform in t and e."""
    out = np.empty(s.size)
    for i in numba.prange(s.size):
        one_s = 1.0 - s[i]
        c = math.pi * s[i] ** 2 / (2.0 * m[i] * one_s**2)
        top = math.log(one_s)
        best = -math.inf
        for j in range(1, samples):
            if j % 2 == 0:
                t = t_mf[i] + (top - t_mf[i]) * j / samples
            else:
                t = math.log(one_s - (one_s - math.exp(t_mf[i])) * j / samples)
            v = 1.0 + c * _fast.f_at_t(t, s[i], a[i])
            if v > 0.0:
                h = s[i] + math.exp(t)
                q = (1.0 - h) * (1.0 + a[i] * (1.0 - h) / h)
                best = max(best, math.log(c * m[i] * q * q * v) - t)
        out[i] = best
    return out


@pytest.mark.slow
def test_peak_is_the_global_maximum():
    # the regime of NON_MONOTONE_PEAK (the old kernel failed there on 1e-4 of the
    # points), sampled densely: no grid point may beat the reported peak
    rng = np.random.default_rng(11)
    n = 40_000
    s = np.exp(rng.uniform(np.log(0.02), np.log(0.05), n))
    a = rng.uniform(3.0, 10.0, n)
    m = 10.0 ** rng.uniform(-2.0, -1.1, n)
    sol = xphd.solve_impact(s, a, m)
    excess = _grid_log_force_max(s, a, m, sol.log_gap_final, 600) - sol.log_force_peak
    assert excess.max() < 1e-12, (excess.argmax(), excess.max())


def test_scalar_and_array_paths_agree(reference_cases):
    s, a, m = (np.array(x) for x in zip(*reference_cases[:20]))
    arr = xphd.solve_impact(s, a, m)
    for i in range(len(s)):
        one = xphd.solve_impact(float(s[i]), float(a[i]), float(m[i]))
        for name in FIELDS:
            assert getattr(one, name) == getattr(arr, name)[i]


def test_broadcasting_shape():
    sol = xphd.solve_impact(np.array([0.1, 0.2, 0.3]), 0.5, np.array([[0.01], [1.0]]))
    assert sol.h_final.shape == (2, 3)
    assert sol.h_final[1, 2] == xphd.solve_impact(0.3, 0.5, 1.0).h_final


def test_underflowing_gap():
    # MODEL.md trap 1: the gap is 1e-692, below double precision
    sol = xphd.solve_impact(0.02, 0.0, 1.0)
    assert sol.h_final == 0.02 and math.isinf(sol.force_peak)
    assert math.isfinite(sol.log_gap_final) and math.isfinite(sol.log_force_peak)


@pytest.mark.parametrize(
    "kwargs, word",
    [
        (dict(sigma0=1.2, alpha_bar=0, mass_bar=1), "sigma0"),
        (dict(sigma0=0.0, alpha_bar=0, mass_bar=1), "sigma0"),
        (dict(sigma0=0.1, alpha_bar=-1, mass_bar=1), "alpha_bar"),
        (dict(sigma0=0.1, alpha_bar=0, mass_bar=0), "mass_bar"),
        (dict(sigma0=float("nan"), alpha_bar=0, mass_bar=1), "sigma0"),
        (dict(sigma0=[0.1, 0.2], alpha_bar=0, mass_bar=[1, -2]), "mass_bar"),
    ],
)
def test_bad_input(kwargs, word):
    with pytest.raises(ValueError, match=word):
        xphd.solve_impact(**kwargs)


@pytest.mark.parametrize("name, inside, outside", [
    ("sigma0", (0.005, 0.95), (0.0049999, 0.9500001, 1e-300)),
    ("alpha_bar", (0.0, 10.0), (10.000001, 1e300)),
    ("mass_bar", (1e-8, 1e3), (0.99e-8, 1000.001, 1e16)),
])
def test_domain_edges(name, inside, outside):
    # the verified domain is closed: its edges are answered, a hair beyond is refused
    # in one line naming the group and the range (issue 13: mass_bar 1e16 gave ln F
    # = -inf, alpha_bar 1e300 and sigma0 1e-300 NaN)
    base = dict(sigma0=0.1, alpha_bar=0.5, mass_bar=0.1)
    for value in inside:
        for arg in (value, np.array([value, value])):
            sol = xphd.solve_impact(**dict(base, **{name: arg}))
            assert np.all(np.isfinite(sol.log_force_peak)) and np.all(sol.h_final > 0)
    for value in outside:
        for arg in (value, np.array([base[name], value])):
            with pytest.raises(xphd.DomainError, match=f"{name} = .* verified domain") as err:
                xphd.solve_impact(**dict(base, **{name: arg}))
            assert "\n" not in str(err.value) and isinstance(err.value, ValueError)


# --- properties --------------------------------------------------------------

sig = st.floats(0.01, 0.9)
alp = st.floats(0.0, 10.0)
mas = st.floats(-6.0, 2.0).map(lambda x: 10.0**x)


@settings(max_examples=200, deadline=None)
@given(sig, alp, mas)
def test_solution_is_consistent(s, a, m):
    sol = xphd.solve_impact(s, a, m)
    assert s <= sol.h_final <= sol.h_peak < 1.0
    # the ball stops at H_mf: w/w0 vanishes there (to the gap's resolution)
    if sol.log_gap_final > -8:  # H_m itself resolves the gap to ~1e-12
        v = xphd.velocity_ratio(sol.h_final, s, a, m)
        assert abs(v) < 1e-9
        # and the peak is a maximum of eq. (18)
        hp = float(sol.h_peak)
        for h in (hp + 1e-4 * (1 - hp), hp - 1e-4 * (hp - sol.h_final)):
            assert xphd.impact_force(h, s, a, m) <= sol.force_peak * (1 + 1e-12)
        assert math.isclose(xphd.impact_force(hp, s, a, m), sol.force_peak, rel_tol=1e-11)


@settings(max_examples=100, deadline=None)
@given(sig, alp, mas)
def test_heavier_ball_goes_deeper(s, a, m):
    light, heavy = xphd.solve_impact(s, a, m), xphd.solve_impact(s, a, 2 * m)
    assert heavy.log_gap_final < light.log_gap_final


@settings(max_examples=100, deadline=None)
@given(sig, st.floats(0.0, 9.5), mas)  # a + 0.5 stays in the verified domain
def test_plastic_backing_stops_higher(s, a, m):
    # Fig. 9: H_mf rises with alpha_bar
    lo, hi = xphd.solve_impact(s, a, m), xphd.solve_impact(s, a + 0.5, m)
    assert hi.log_gap_final > lo.log_gap_final


def test_small_mass_limit():
    # M_bar -> 0: v ~ 1 - c e^3 / (3 (1 - s)), so 1 - H_mf -> (3 (1 - s) / c)^(1/3)
    s, m = 0.3, 1e-8
    c = math.pi * s**2 / (2 * m * (1 - s) ** 2)
    sol = xphd.solve_impact(s, 0.0, m)
    assert math.isclose(1 - sol.h_final, (3 * (1 - s) / c) ** (1 / 3), rel_tol=1e-2)
    # and the peak sits at (2/5)^(1/3) of that stroke
    assert math.isclose((1 - sol.h_peak) / (1 - sol.h_final), 0.4 ** (1 / 3), rel_tol=1e-2)


def test_large_mass_limit():
    # deep regime: ln gap ~ -1/(c (1 - s)^2) and the peak at u = e u_mf (MODEL.md)
    s, m = 0.05, 100.0
    c = math.pi * s**2 / (2 * m * (1 - s) ** 2)
    sol = xphd.solve_impact(s, 0.0, m)
    assert math.isclose(sol.log_gap_final, -1 / (c * (1 - s) ** 2), rel_tol=1e-3)
    assert math.isclose(math.log(sol.h_peak - s) if sol.h_peak > s else sol.log_gap_final + 1,
                        sol.log_gap_final + 1, rel_tol=1e-6)


def test_broadcast_and_read_only_inputs_are_quiet():
    # numpy warns when Numba inspects a broadcast view; read-only arrays would need
    # a second compilation: the wrapper hands the kernel fresh contiguous copies
    ro = np.array([0.1, 0.2])
    ro.flags.writeable = False
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        sol = xphd.solve_impact(ro, 0.5, ro)
        one = xphd.solve_impact(np.array([0.1]), 0.5, 0.1)  # a broadcast view of length 1
    assert sol.h_final[0] == one.h_final[0] == xphd.solve_impact(0.1, 0.5, 0.1).h_final
    # one compiled variant of the kernel serves all of them (no read-only twin)
    assert len(_fast.solve_many.signatures) == 1
