"""The kernels' own arithmetic: bit-level exp and log, the short series, the
range check; the chunked array path against the one-point path."""
import math

import mpmath as mp
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import xphd
from xphd.solver import _fast
from xphd.solver._fast import floats, layer
from conftest import _cases, kernel_solve

mp.mp.dps = 40


def _ulps(got, want):
    """|got - want| in units of the last place of want (a 40-digit value)."""
    want_f = float(want)
    return float(abs(mp.mpf(got) - want) / np.spacing(abs(want_f)))


# bounds: the reduction, the polynomial and the final sum each round once or twice
def test_exp_arith_within_two_and_a_half_ulps():
    rng = np.random.default_rng(1)
    xs = np.concatenate([rng.uniform(-708, 709, 3000), rng.uniform(-1, 1, 1000),
                         [0.0, -708.0, 709.0, 1e-300, -1e-17]])
    worst = max(_ulps(floats.exp_arith(x), mp.exp(mp.mpf(x))) for x in xs)
    assert worst <= 2.5, worst


def test_log_arith_within_two_and_a_half_ulps():
    rng = np.random.default_rng(2)
    xs = np.concatenate([np.exp(rng.uniform(-700, 700, 3000)), rng.uniform(0.5, 2.0, 1000),
                         [1.0, 2.0, 0.5, 2.2250738585072014e-308, 1.7e308, 1e-310, 5e-324,
                          2.2250738585072009e-308]])
    worst = 0.0
    for x in xs:
        want = mp.log(mp.mpf(x))
        got = floats.log_arith(x)
        if want == 0:
            assert got == 0.0
            continue
        worst = max(worst, _ulps(got, want))
    assert worst <= 2.5, worst


def test_log1p_arith_of_minus_sigma0():
    # ln(1 - sigma0) enters ln gap = ln(1 - sigma0) - tau
    s = np.concatenate([np.exp(np.random.default_rng(3).uniform(np.log(1e-6), np.log(0.999), 3000)),
                        [0.5, 0.005, 0.95, 1e-17]])
    worst = max(_ulps(floats.log1p_arith(-x), mp.log1p(-mp.mpf(x))) for x in s)
    assert worst <= 2.5, worst


@settings(max_examples=300, deadline=None)
@given(st.floats(0.0, 2e-3))
def test_log1p_series_for_the_deep_gap(y):
    got = floats.log1p_nonnegative(y)
    want = mp.log1p(mp.mpf(y))
    assert abs(got - want) <= 2.3e-16 * abs(want)


@settings(max_examples=300, deadline=None)
@given(st.floats(-2e-2, 2e-2), st.floats(1e-300, 1.0), st.floats(0.005, 0.95))
def test_moved_tau_state_series(d, u0, s):
    # the state at tau0 + d: u = u0 exp(-d), by the series for |d| < 1e-2
    e0 = 0.5
    u, e, _ = layer.moved_tau_state(u0, e0, d, s)
    want = mp.mpf(u0) * mp.exp(-mp.mpf(d))
    assert abs(u - want) <= 4.5e-16 * want
    assert abs(e - (e0 + (mp.mpf(u0) - want))) <= 4.5e-16 * e0


@pytest.mark.parametrize("low, high, low_open, high_open, values, bad", [
    (0.0, 1.0, True, True, [0.5, 1e-300, 1 - 1e-16], 0),
    (0.0, 1.0, True, True, [0.5, 0.0, 1.0, math.nan, math.inf], 4),
    (0.0, math.inf, False, True, [0.0, 5.0, math.inf, -math.inf, -1e-300], 3),
    (0.0, 1.0, True, False, [1.0, 0.3], 0),
    (-math.inf, math.inf, True, True, [math.nan, 1e308, -1e308], 1),
])
def test_count_outside(low, high, low_open, high_open, values, bad):
    x = np.array(values)
    assert _fast.count_outside(x, low, high, low_open, high_open) == bad


def test_chunked_array_path_is_the_one_point_path():
    # _solve_many runs its points in chunks, stage by stage (vectorised loops);
    # _solve_one runs the same functions for one point: the results are the same
    # bits, over all regions and the iterations' fallback (outside the table)
    cases = _cases(3000, 5) + [(0.003, 2.0, 1e-3), (0.985, 1.0, 10.0), (0.5, 3.0, 1e12)]
    s, a, m = (np.array(x) for x in zip(*cases))
    sol = kernel_solve(s, a, m)  # three cases lie outside the verified domain
    table = _fast.guess_table()
    for i, case in enumerate(cases):
        one = _fast.solve_one(*case, table)
        got = (sol.h_final[i], sol.log_gap_final[i], sol.h_peak[i], sol.force_peak[i],
               sol.log_force_peak[i])
        assert one == got, (case, one, got)


def test_small_arrays_go_point_by_point_with_the_same_bits():
    # up to 16 points skip Numba's thread pool (milliseconds to wake): the same bits
    cases = _cases(16, 9)
    s, a, m = (np.array(x) for x in zip(*cases))
    small = xphd.solve_impact(s, a, m)
    chunked = kernel_solve(s, a, m)
    for name in ("h_final", "log_gap_final", "h_peak", "force_peak", "log_force_peak"):
        assert np.array_equal(getattr(small, name), getattr(chunked, name)), name
