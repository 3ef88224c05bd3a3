"""The Head Injury Criterion from the model (issue 15): the level search of the kernels
against a pair search on the continuous curve (tests/hic_reference.py) and a time-domain
ODE; the single-peak property it relies on; vectorised = scalar; the window it reports."""
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import xphd
from xphd.solver import _fast
from xphd.errors import DomainError
from xphd.solver.impact import head_injury_of_impact, solve_impact

from hic_reference import hic_reference

G0 = 9.80665


def _realistic_impacts(n, seed):
    """(sigma0, alpha_bar, M_bar, h0/w0 [s], w0 [m/s], window [s]) over the domain, keeping
    impacts that do not bottom out (final porosity >= 1 %): HIC is meaningful there."""
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < n:
        s = math.exp(rng.uniform(math.log(0.005), math.log(0.95)))
        a = 0.0 if rng.random() < 0.3 else rng.uniform(0.0, 10.0)
        m = 10.0 ** rng.uniform(-8, 3)
        sol = solve_impact(s, a, m)
        if math.exp(float(sol.log_gap_final)) / float(sol.h_final) < 0.01:
            continue
        out.append((s, a, m, 10.0 ** rng.uniform(-4.0, -2.0), rng.uniform(1.0, 10.0),
                    float(rng.choice([0.015, 0.036, 5e-4]))))
    return out


IMPACTS = _realistic_impacts(24, 15)


def _log_force(t, s, a, c):
    """ln(F_bar_S / C) at t = ln(H - s) (eq. 18, the constant C left out)."""
    u = math.exp(t)
    e, h = (1.0 - s) - u, s + u
    v = 1.0 + c * _fast.f_at_t(t, s, a)
    return 2.0 * math.log(e * (1.0 + a * e / h)) - t + math.log(v) if v > 0 else -math.inf


@pytest.mark.parametrize("s", [0.005, 0.03, 0.2, 0.6, 0.95])
@pytest.mark.parametrize("a", [0.0, 0.5, 10.0])
def test_the_force_rises_to_one_peak_and_falls(s, a):
    """The level search needs one peak of the deceleration: check the sign of the slope
    of ln F changes once along the stroke, over M_bar across the domain."""
    for m in np.geomspace(1e-8, 1e3, 7):
        sol = solve_impact(s, a, m)
        t_mf, t_top = float(sol.log_gap_final), math.log1p(-s)
        c = math.pi * s * s / (2 * (1 - s) ** 2) / m
        span = t_top - t_mf
        ts = np.unique(np.concatenate([t_mf + span * np.geomspace(1, 1e-10, 150)[1:],
                                       np.linspace(t_top, t_mf, 150)[1:-1]]))[::-1]
        lf = np.array([_log_force(t, s, a, c) for t in ts])
        slope = np.diff(lf)
        big = np.abs(slope) > 1e-11 * np.max(np.abs(lf[np.isfinite(lf)]))
        changes = np.count_nonzero(np.diff(np.sign(slope[big])) != 0)
        assert changes == 1, (s, a, m, changes)


@pytest.mark.parametrize("impact", IMPACTS, ids=lambda p: f"s{p[0]:.3g}-a{p[1]:.2g}-M{p[2]:.2g}")
def test_level_search_against_a_pair_search(impact):
    s, a, m, ts, w0, window = impact
    got = head_injury_of_impact(s, a, m, ts, w0, window)
    want = hic_reference(sigma0=s, alpha_bar=a, mass_bar=m, time_scale=ts, velocity=w0,
                         window=window)
    # the pair search refines by Nelder-Mead from nodes: it can only fall short
    assert float(got.hic) == pytest.approx(want, rel=1e-9), (float(got.hic), want)
    assert 0.0 <= got.window_start < got.window_end <= got.window_start + window * (1 + 1e-12)


def _time_ode(s, a, m, ts, w0):
    """Independent: M dw/dt = -F, dh/dt = -w in time, F from the lift of eq. (14) at the
    current velocity, dimensionless (h in h0, w in w0, time in h0/w0)."""
    c = math.pi * s * s / (2 * (1 - s) ** 2) / m

    def rhs(t, y):
        h, w = y
        q = (1 - h) * (1 + a * (1 - h) / h)
        return [-w, -c * q * q * w / (h - s)]

    def slow(t, y):
        return y[1] - 1e-9

    slow.terminal = True
    sol = solve_ivp(rhs, (0.0, 1e6), [1.0, 1.0], method="LSODA", rtol=1e-12,
                    atol=[1e-15, 1e-15], dense_output=True, events=slow)
    return sol, rhs


@pytest.mark.parametrize("impact", IMPACTS[:8], ids=lambda p: f"s{p[0]:.3g}-M{p[2]:.2g}")
def test_window_reproduces_hic_in_the_time_domain(impact):
    """At the reported window, the velocities of a time-domain ODE give the same HIC, and
    the deceleration is the same at both ends (or the window is at its longest)."""
    s, a, m, ts, w0, window = impact
    got = head_injury_of_impact(s, a, m, ts, w0, window)
    ode, rhs = _time_ode(s, a, m, ts, w0)
    t1, t2 = float(got.window_start) / ts, float(got.window_end) / ts
    w1, w2 = ode.sol(t1)[1], ode.sol(t2)[1]
    duration = (t2 - t1) * ts
    hic = duration * (w0 * (w1 - w2) / (G0 * duration)) ** 2.5
    assert hic == pytest.approx(float(got.hic), rel=1e-6)
    decel = [rhs(t, ode.sol(t))[1] for t in (t1, t2)]
    at_limit = duration >= window * (1 - 1e-9)
    assert at_limit or decel[0] == pytest.approx(decel[1], rel=1e-5), decel


def test_vectorised_equals_scalar_and_keeps_shape():
    pts = np.array(IMPACTS).T
    many = head_injury_of_impact(*pts)  # > 16 points: Numba threads
    for i, p in enumerate(IMPACTS):
        one = head_injury_of_impact(*p)
        assert many.hic[i] == one.hic and many.window_end[i] == one.window_end
    grid = head_injury_of_impact(pts[0].reshape(4, 6), *(x.reshape(4, 6) for x in pts[1:]))
    assert grid.hic.shape == (4, 6)
    assert np.array_equal(grid.hic.ravel(), many.hic)


def test_design_level_hic_and_evaluate_design_agree():
    kw = dict(sigma0=0.05, thickness=0.02, fibre_diameter=9e-6, mass=5.0, radius=0.09,
              velocity=5.42, viscosity=6e-3, kozeny_k=7.5, alpha_bar=0.0)
    hic = xphd.head_injury_criterion(**kw)
    assert isinstance(hic, float) and 100 < hic < 1e4
    result = xphd.evaluate_design(**kw, hic_window=0.015)
    assert float(result.hic) == hic
    assert math.isnan(float(xphd.evaluate_design(**kw).hic))  # off by default
    arr = xphd.head_injury_criterion(**{**kw, "thickness": np.array([0.01, 0.02])},
                                     window=0.036)
    assert arr.shape == (2,) and arr[1] == xphd.head_injury_criterion(**kw, window=0.036)
    # a thinner layer hurts more
    assert arr[0] > arr[1]
    with_window = xphd.head_injury_criterion(**kw, with_window=True)
    assert with_window.hic == hic and with_window.window_end > with_window.window_start


def test_domain_and_arguments_are_refused():
    with pytest.raises(DomainError):
        head_injury_of_impact(0.001, 0.0, 1.0, 1e-3, 5.0, 0.015)
    with pytest.raises(ValueError, match="window"):
        head_injury_of_impact(0.1, 0.0, 1.0, 1e-3, 5.0, 0.0)
    with pytest.raises(ValueError, match="hic_window"):
        xphd.evaluate_design(sigma0=0.1, thickness=0.01, fibre_diameter=1e-5, mass=5.0,
                             radius=0.09, velocity=5.0, viscosity=1e-3, kozeny_k=7.5,
                             alpha_bar=0.0, hic_window=-1.0)


def test_a_layer_bottomed_out_past_doubles_has_infinite_hic():
    # the gap at the peak is e^-30000: the deceleration spike (and the peak force) overflow
    s, a, m = 0.0733, 0.0, 272.0
    assert math.isinf(float(solve_impact(s, a, m).force_peak))
    got = head_injury_of_impact(s, a, m, 1e-3, 5.0, 0.015)
    assert math.isinf(float(got.hic)) and math.isnan(float(got.window_start))


# --- HIC as a limit and an objective of a study -----------------------------------------

HIC_STUDY = """
name = "hic-two-cases"
[impactor]
mass = "5 kg"
radius = "90 mm"
velocity = "5.42 m/s"
[fluid]
viscosity = "6 mPa*s"
density = "1126 kg/m^3"
[layer]
fibre_density = "1380 kg/m^3"
[backing]
alpha_bar = 0
[design]
sigma0 = [0.03, 0.3]
thickness = ["5 mm", "40 mm"]
fibre_diameter = ["2 um", "60 um"]
[objective]
minimise = "areal_mass"
[constraints]
max_hic = 1000
[search]
trials = 300
seed = 1
[[load_case]]
name = "small"
mass = "3.1 kg"
radius = "79.6 mm"
[[load_case]]
name = "large"
mass = "6.1 kg"
radius = "98.7 mm"
"""


def _worst_hic(study, s, h, d):
    """max over the load cases of HIC15, by the public head_injury_criterion."""
    return np.max([xphd.head_injury_criterion(sigma0=s, thickness=h, fibre_diameter=d,
                                              **{k: v for k, v in c.kwargs.items()
                                                 if k not in ("fibre_density",
                                                              "liquid_density")})
                   for c in study.cases()], axis=0)


def _thinnest_under(study, s, d, limit=1000.0, steps=44):
    """Independent reference: for fixed (sigma0, d) the thinnest layer with HIC15 <= limit
    in every case, by bisection on h0 (HIC falls with thickness), vectorised."""
    lo = np.full(np.shape(s), study.box["thickness"][0])
    hi = np.full(np.shape(s), study.box["thickness"][1])
    top_ok = _worst_hic(study, s, hi, d) <= limit
    for _ in range(steps):
        mid = 0.5 * (lo + hi)
        ok = _worst_hic(study, s, mid, d) <= limit
        hi, lo = np.where(ok, mid, hi), np.where(ok, lo, mid)
    return np.where(top_ok, hi, np.nan)


@pytest.mark.slow
def test_lightest_layer_under_a_hic_limit_in_every_case(tmp_path):
    from scipy.optimize import minimize_scalar

    from xphd.workflows import run_study
    from xphd.study import parse_study

    study = parse_study(HIC_STUDY, str(tmp_path / "hic.toml"))
    assert study.hic_window == 0.015
    record = run_study(study, out_dir=tmp_path, progress=False)
    d = {k: record["design"][k]["value"] for k in ("sigma0", "thickness", "fibre_diameter")}

    def areal(s, h):
        return h * (s * 1380.0 + (1 - s) * 1126.0)

    found = areal(d["sigma0"], d["thickness"])
    assert record["objective"]["value"] == pytest.approx(found, rel=1e-12)
    # reference: a coarse grid of (sigma0, d_f) with the thinnest passing layer each,
    # then the best sigma0 row refined along d_f
    ss, dd = np.meshgrid(np.linspace(0.03, 0.3, 5), np.geomspace(2e-6, 6e-5, 9), indexing="ij")
    mass = areal(ss, _thinnest_under(study, ss, dd))
    i = np.unravel_index(np.nanargmin(mass), mass.shape)
    s0 = float(ss[i])
    assert s0 == 0.03  # the lightest layers are the most porous here

    def at(log_d):
        h = _thinnest_under(study, np.array([s0]), np.array([math.exp(log_d)]))[0]
        return areal(s0, h) if np.isfinite(h) else 1e9

    ld = math.log(float(dd[i]))
    res = minimize_scalar(at, bounds=(ld - 0.4, ld + 0.4), method="bounded",
                          options={"xatol": 1e-7})
    truth = min(float(np.nanmin(mass)), res.fun)
    assert abs(found / truth - 1) <= 1e-4, (found, truth, d)
    # every case passes; the binding HIC is met to 1e-6 and strictly
    assert record["feasible"] and all(c["passes"] for c in record["load_cases"])
    worst = max(c["outputs"]["hic"]["value"] for c in record["load_cases"])
    assert 1000 * (1 - 1e-6) <= worst < 1000
    # best.json's per-case outputs recompute from evaluate_design of one design, to the
    # ulp: numpy's vector exp, sqrt and power (the record evaluates the cases as an array)
    # may round differently from its scalar ones
    for case, stored in zip(study.cases(), record["load_cases"]):
        r = xphd.evaluate_design(**d, **case.kwargs, hic_window=0.015)
        for key, item in stored["outputs"].items():
            value = np.asarray(getattr(r, key)).item()
            if isinstance(value, bool):
                assert item["value"] == value, (case.name, key)
            else:
                np.testing.assert_array_max_ulp(item["value"], value, maxulp=2)
        assert stored["injury"]["hic15"]["value"] == stored["outputs"]["hic"]["value"]


def test_minimise_hic15_finds_the_gentlest_layer(tmp_path):
    from xphd.workflows import run_study
    from xphd.study import parse_study

    text = (HIC_STUDY.replace('minimise = "areal_mass"', 'minimise = "hic15"')
            .replace("max_hic = 1000", "max_areal_mass = 15")
            .replace('fibre_diameter = ["2 um", "60 um"]', 'fibre_diameter = "10 um"')
            .replace("trials = 300", "trials = 60"))
    study = parse_study(text, str(tmp_path / "gentle.toml"))
    record = run_study(study, out_dir=tmp_path, progress=False)
    d = {k: record["design"][k]["value"] for k in ("sigma0", "thickness", "fibre_diameter")}
    assert record["objective"]["name"] == "hic15" and record["feasible"]
    worst = float(_worst_hic(study, d["sigma0"], d["thickness"], d["fibre_diameter"]))
    assert record["objective"]["value"] == pytest.approx(worst, rel=1e-12)
    # no design of a random sample under the same mass limit does better
    rng = np.random.default_rng(3)
    s = rng.uniform(0.03, 0.3, 300)
    h = rng.uniform(5e-3, 40e-3, 300)
    light = h * (s * 1380 + (1 - s) * 1126) <= 15
    sample = _worst_hic(study, s[light], h[light], 1e-5)
    assert worst <= sample.min() * (1 + 1e-9)
    # the areal-mass limit binds: a gentler layer would be heavier
    assert record["load_cases"][0]["limits"][1]["margin"] < 1e-6


@pytest.mark.parametrize("snippet, key", [
    ('[constraints]\nmax_hic = "1000 m"\n', "constraints.max_hic"),
    ('[constraints]\nmax_hic = 1000\nhic_window = "15 m"\n', "constraints.hic_window"),
    ('[constraints]\nmax_hic = 1000\nhic_window = "0 ms"\n', "constraints.hic_window"),
    ('[constraints]\nmax_hic = 1000\nhic_window = "2 s"\n', "constraints.hic_window"),
    ('[constraints]\nhic_window = "15 ms"\n', "constraints.hic_window: sets the window"),
    ('[constraints]\nmax_hic = -5\n', "constraints.max_hic"),
    ('[objective]\nminimise = "hic15"\n[constraints]\nmax_hic = 1000\nhic_window = "36 ms"\n',
     "one HIC window per study"),
])
def test_bad_hic_settings_exit_2_naming_the_key(snippet, key, tmp_path, capsys):
    from xphd.cli import main

    base = HIC_STUDY.split("[objective]")[0]
    path = tmp_path / "bad.toml"
    path.write_text(base + snippet)
    assert main(["run", str(path), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and key in err[0], err
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("name", ["ASTM F1292", "EN 1177"])
def test_playground_presets_limit_hic_and_g_max(name):
    from xphd.study import parse_study

    scenario = HIC_STUDY.split("[objective]")[0].replace('name = "hic-two-cases"', "")
    text = f'name = "pad"\nstandard = "{name}"\n' + scenario
    study = parse_study(text, "pad.toml")
    assert study.constraints["max_hic"] == 1000.0
    assert study.constraints["max_peak_acceleration"] == pytest.approx(200 * G0)
    assert study.hic_window == 0.036
    case = study.cases()[0]
    assert case.kwargs["mass"] == 4.6 and case.kwargs["velocity"] == pytest.approx(5.42)
    assert study.standard.unverified and study.standard.sources


def test_window_start_is_the_time_from_contact():
    """t1 against scipy's adaptive quad of dt = (h0/w0) u/v dtau from the top, on a deep
    impact where the top panel in ln(p_mf - p) alone lost 1e-6 (found in review)."""
    from scipy.integrate import quad

    s, a, m = 0.005, 0.0, 3.29e-4
    got = head_injury_of_impact(s, a, m, 1.0, 1.0, 0.015)
    sol = solve_impact(s, a, m)
    t_mf, log_one_s = float(sol.log_gap_final), math.log1p(-s)
    c = math.pi * s * s / (2 * (1 - s) ** 2) / m
    # the window's start lies where ln F has the level of its end: find that tau
    ode, rhs = _time_ode(s, a, m, 1.0, 1.0)
    want_t1 = float(got.window_start)
    # velocity at t1 from the ODE, then the tau where the model's v equals it
    v1 = float(ode.sol(want_t1)[1])

    def v_at(tau):
        return 1 + c * _fast.f_at_t(log_one_s - tau, s, a)

    from scipy.optimize import brentq
    tau1 = brentq(lambda x: v_at(x) - v1, 0.0, log_one_s - t_mf - 1e-9, xtol=1e-15)
    t1 = quad(lambda x: (1 - s) * math.exp(-x) / v_at(x), 0.0, tau1, epsabs=0,
              epsrel=1e-13, limit=500)[0]
    assert want_t1 == pytest.approx(t1, rel=1e-8)


def test_hic_window_rules():
    from xphd.study import parse_study

    base = HIC_STUDY.replace('minimise = "areal_mass"', 'minimise = "hic36"')
    assert parse_study(base, "s.toml").hic_window == 0.036  # the objective's window
    with pytest.raises(ValueError, match="hic_window"):
        parse_study(base.replace("max_hic = 1000", 'max_hic = 1000\nhic_window = "50 us"'),
                    "s.toml")
