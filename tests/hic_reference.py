"""A second, independent Head Injury Criterion for the tests: the best pair of a few
hundred nodes along the stroke, then Nelder-Mead on the continuous curve (xphd's own
searches one level of the force instead; tests/test_hic.py compares the two).  It was
xphd's implementation until the level search replaced it (40 ms a design)."""
import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

from xphd.solver import _fast
from xphd.solver.impact import solve_impact

STANDARD_GRAVITY = 9.80665
_GL_NODES = np.array([0.5 * (x + 1.0) for x in np.polynomial.legendre.leggauss(4)[0]])
_GL_WEIGHTS = 0.5 * np.polynomial.legendre.leggauss(4)[1]


@dataclass(frozen=True)
class _Pulse:
    """The impact of one design along t = ln(H_m - sigma0): node values and functions."""

    tau: np.ndarray        # ln gap at the nodes, decreasing from the top [-]
    time: np.ndarray       # time since contact at the nodes [s]
    velocity: np.ndarray   # ball velocity at the nodes [m/s]
    h0: float
    w0: float
    s: float
    a: float
    c: float

    def v(self, tau):
        return 1.0 + self.c * _fast.f_at_t(tau, self.s, self.a)

    def integrand(self, tau):  # d time / d(-tau) [s]
        return (self.h0 / self.w0) * math.exp(tau) / self.v(tau)

    def time_at(self, tau):
        """Time at any tau in the grid's range (4-point Gauss-Legendre from a node)."""
        i = int(np.clip(np.searchsorted(-self.tau, -tau) - 1, 0, len(self.tau) - 2))
        lo, span = self.tau[i], tau - self.tau[i]
        return self.time[i] - span * sum(w * self.integrand(lo + x * span)
                                          for x, w in zip(_GL_NODES, _GL_WEIGHTS))


def _pulse(s, h0, w0, c, a, t_mf, nodes):
    """Nodes from the top of the layer to where w has fallen to 1e-9 of w0 (the time to
    reach H_mf itself is infinite), geometric in the distance to the root t_mf (v grows
    linearly from it) and uniform in t near the top; time by Gauss-Legendre on each
    interval (the integrand u/v is smooth on each)."""
    t_top = math.log1p(-s)
    span = t_top - t_mf
    deep = t_mf + span * np.geomspace(1.0, 1e-12, nodes)
    top = np.linspace(t_top, t_mf + 0.05 * span, nodes // 2)
    tau = np.unique(np.concatenate([deep, top]))[::-1]
    pulse = _Pulse(tau, np.zeros(len(tau)), np.zeros(len(tau)), h0, w0, s, a, c)
    steps = np.empty(len(tau) - 1)
    for i in range(len(tau) - 1):
        lo, width = tau[i], tau[i + 1] - tau[i]
        steps[i] = -width * sum(w * pulse.integrand(lo + x * width)
                                for x, w in zip(_GL_NODES, _GL_WEIGHTS))
    time = np.concatenate([[0.0], np.cumsum(steps)])
    velocity = w0 * np.array([pulse.v(t) for t in tau])
    return _Pulse(tau, time, velocity, h0, w0, s, a, c)


def _hic_of(pulse, window):
    """max over windows t2 - t1 <= window of (t2 - t1) [dv / (g0 (t2 - t1))]^2.5: the best
    pair of nodes, then refined on the continuous curve (the nodes only start it)."""
    t, w = pulse.time, pulse.velocity
    dt = t[None, :] - t[:, None]
    dv = w[:, None] - w[None, :]
    with np.errstate(divide="ignore", invalid="ignore"):
        hic = np.where((dt > 0) & (dt <= window), dv ** 2.5 / (STANDARD_GRAVITY ** 2.5
                                                               * dt ** 1.5), 0.0)
    i, j = np.unravel_index(np.argmax(hic), hic.shape)
    best = float(hic[i, j])
    if best <= 0.0:
        return 0.0
    from scipy.optimize import minimize

    def value(x):
        t1, t2 = x
        if not (pulse.tau[-1] <= t2 < t1 <= pulse.tau[0]):
            return 0.0
        d = pulse.time_at(t2) - pulse.time_at(t1)
        if d <= 0.0:
            return 0.0
        if d > window:  # the window's length caps it: move t2 back onto the limit
            return -1.0 * (d - window)
        dvel = pulse.w0 * (pulse.v(t1) - pulse.v(t2))
        return dvel ** 2.5 / (STANDARD_GRAVITY ** 2.5 * d ** 1.5)

    def on_limit(t1):
        """t2 with t(t2) - t(t1) = window, or the grid's end."""
        target = pulse.time_at(t1) + window
        if pulse.time[-1] <= target:
            return pulse.tau[-1]
        return brentq(lambda x: pulse.time_at(x) - target, pulse.tau[-1], t1,
                      xtol=1e-14, rtol=1e-15)

    lo_i, hi_i = max(i - 8, 0), min(i + 8, len(t) - 1)
    if dt[i, j] > window - (t[min(j + 1, len(t) - 1)] - t[max(j - 1, 0)]):
        # on the window's limit: one variable, t1 (t2 follows)
        from scipy.optimize import minimize_scalar

        res = minimize_scalar(lambda x: -value((x, on_limit(x) + 1e-15 * abs(x))),
                              bounds=(pulse.tau[hi_i], pulse.tau[lo_i]), method="bounded",
                              options={"xatol": 1e-12})
        refined = -res.fun
    else:
        res = minimize(lambda x: -value(x), [pulse.tau[i], pulse.tau[j]],
                       method="Nelder-Mead", options={"xatol": 1e-12, "fatol": 1e-12 * best,
                                                      "maxiter": 400})
        refined = -res.fun
    return max(best, refined)


def hic_reference(*, sigma0, alpha_bar, mass_bar, time_scale, velocity, window, nodes=600):
    """HIC [1] of one impact in the dimensionless groups (time_scale = h0/w0 [s])."""
    s, a = sigma0, alpha_bar
    sol = solve_impact(s, a, mass_bar)
    c = math.pi * s * s / (2.0 * (1.0 - s) ** 2) / mass_bar
    pulse = _pulse(s, time_scale * velocity, velocity, c, a, float(sol.log_gap_final),
                   int(nodes))
    return _hic_of(pulse, window)
