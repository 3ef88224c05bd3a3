"""Independent high-precision reference for the impact solution (mpmath, 60 digits).

It uses the paper's own closed form (18a) for f(alpha_bar) and the peak condition of
MODEL.md (d ln F_S / dt = 0 with t = ln(H_m - sigma0)), solved by bracketing root
finders in mpmath: none of the kernel's formulation is reused.
"""
import functools

import mpmath as mp

DIGITS = 60


def _f18a(t, s, a):
    """Eq. (18a) as printed (rho_bar-free), with ln((H - s)/(1 - s)) = t - ln(1 - s)."""
    h = s + mp.exp(t)
    return (
        (1 - s) ** 2 * (1 + a * (1 - s) / s) ** 2 * (t - mp.log(1 - s))
        - a / s**2 * (2 * s + a * (1 - 4 * s)) * mp.log(h)
        + (1 - h)
        * (
            2 * (1 - a) * (1 - 2 * a)
            - s * (1 - a) ** 2
            - (1 + h) * (1 - a) ** 2 / 2
            + a**2 / (h * s)
        )
    )


def _bisect(fn, lo, hi, tol):
    """Plain bisection to an interval below tol; fn(lo) < 0 < fn(hi).  Slow, sure."""
    flo, fhi = fn(lo), fn(hi)
    assert flo < 0 < fhi, (lo, hi, flo, fhi)
    while hi - lo > tol * max(1, abs(lo)):
        mid = (lo + hi) / 2
        if fn(mid) < 0:
            lo = mid
        else:
            hi = mid
    return (lo + hi) / 2


@functools.lru_cache(maxsize=None)
def reference(sigma0, alpha_bar, mass_bar):
    """Return dict of h_final, log_gap_final, h_peak, log_force_peak, force_peak (mpf)."""
    with mp.workdps(DIGITS):
        s, a, m = mp.mpf(sigma0), mp.mpf(alpha_bar), mp.mpf(mass_bar)
        c = mp.pi * s**2 / (2 * m * (1 - s) ** 2)
        top = mp.log(1 - s)

        def v(t):
            return 1 + c * _f18a(t, s, a)

        lo = mp.mpf(-1)
        while v(top + lo) > 0:
            lo *= 2
        tol = mp.mpf(10) ** (-45)
        t_mf = _bisect(v, top + lo, top, tol)

        def dlogf(t):  # MODEL.md, trap 3
            u = mp.exp(t)
            h = s + u
            rho = 1 + a * (1 - h) / h
            drho = -a / h**2
            vv = v(t)
            dv = c * rho**2 * (1 - h) ** 2
            return -(u * (2 * drho / rho - 2 / (1 - h)) - 1 + dv / vv)

        span = top - t_mf
        eps = span * mp.mpf(10) ** (-40)
        t_p = _bisect(dlogf, t_mf + eps, top - eps, tol)
        u_p = mp.exp(t_p)
        h_p = s + u_p
        rho = 1 + a * (1 - h_p) / h_p
        lift = mp.pi * s**2 / (2 * (1 - s) ** 2) * rho**2 * (1 - h_p) ** 2 / u_p
        force = lift * v(t_p)
        return {
            "h_final": s + mp.exp(t_mf),
            "log_gap_final": t_mf,
            "h_peak": h_p,
            "force_peak": force,
            "log_force_peak": mp.log(force),
        }
