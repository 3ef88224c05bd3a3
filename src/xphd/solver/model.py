"""The dimensionless XPHD model of the paper, as verified in docs/model.md.

All functions broadcast their arguments (numpy rules) and return float64
arrays (0-d for scalar input).  Every quantity here is dimensionless [-]:
``h_m`` = H_m = h_m/h_0, ``x`` = r / sqrt(2 rho_i h_0), ``sigma0`` the initial
compactness, ``alpha_bar`` the complex parameter of the plastic body (0 = rigid
backing) and ``mass_bar`` = M D w_0 / (eta rho_i^2 h_0^2).
"""
from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from . import _fast
from .validate import check_range, flat_broadcast

__all__ = [
    "equivalent_radius",
    "pressure",
    "lift_force",
    "f_alpha",
    "velocity_ratio",
    "impact_force",
    "lift_scale",
]


def _sigma0(sigma0):
    return check_range("sigma0", sigma0, 0.0, 1.0)


def _alpha_bar(alpha_bar):
    return check_range("alpha_bar", alpha_bar, 0.0, None, low_open=False)


def _h_m(h_m, sigma0=None):
    h = check_range("h_m", h_m, 0.0, 1.0, high_open=False)
    if sigma0 is not None and np.any(h <= sigma0):
        bad = np.broadcast_arrays(h, sigma0)
        first = bad[0][bad[0] <= bad[1]].flat[0]
        raise ValueError(
            f"h_m = {float(first)!r} must exceed sigma0 (the layer cannot be "
            "compacted below its solid fraction)"
        )
    return h


def _checked(h_m, sigma0, alpha_bar):
    """Validated (H_m, sigma0, rho_bar) arrays for the functions of a compressed layer."""
    s = _sigma0(sigma0)
    h = _h_m(h_m, s)
    return h, s, equivalent_radius(h, alpha_bar)


def _mass_bar(mass_bar):
    return check_range("mass_bar", mass_bar, 0.0, None)


def lift_scale(sigma0: ArrayLike) -> np.ndarray | float:
    """C = pi sigma0^2 / (2 (1 - sigma0)^2), the prefactor of eqs. (14) and (18) [-]."""
    s = _sigma0(sigma0)
    return np.pi * s * s / (2.0 * (1.0 - s) ** 2)


def equivalent_radius(h_m: ArrayLike, alpha_bar: ArrayLike) -> np.ndarray | float:
    """Dimensionless equivalent radius rho_bar = rho / rho_i, eq. (2).

    Parameters
    ----------
    h_m : array_like
        Dimensionless minimum layer thickness H_m in (0, 1] [-].
    alpha_bar : array_like
        Dimensionless complex parameter of the plastic body, >= 0 [-].

    Returns
    -------
    numpy.ndarray
        rho_bar = 1 + alpha_bar (1 - H_m) / H_m [-].
    """
    h = _h_m(h_m)
    a = _alpha_bar(alpha_bar)
    return 1.0 + a * (1.0 - h) / h


def pressure(x: ArrayLike, h_m: ArrayLike, sigma0: ArrayLike,
             alpha_bar: ArrayLike) -> np.ndarray | float:
    """Dimensionless pressure p_bar = p D / (eta rho_i w), eq. (12) corrected.

    The paper prints p_bar where rho_bar belongs inside the braces; this is the
    verified form (docs/model.md):
    p_bar = sigma0^2 rho_bar / 4 {rho_bar^2 / [rho_bar (H_m - sigma0) + x^2]^2
    - 1/(1 - sigma0)^2}, zero outside the footprint x > X = sqrt(rho_bar (1 - H_m)).

    Parameters
    ----------
    x : array_like
        Dimensionless radius x = r / sqrt(2 rho_i h_0), >= 0 [-].
    h_m : array_like
        Dimensionless minimum thickness H_m in (sigma0, 1] [-].
    sigma0 : array_like
        Initial compactness in (0, 1) [-].
    alpha_bar : array_like
        Complex parameter of the plastic body, >= 0 [-].

    Returns
    -------
    numpy.ndarray
        p_bar [-]; multiply by eta rho_i w / D for pascals.
    """
    xx = check_range("x", x, 0.0, None, low_open=False)
    h, s, rho = _checked(h_m, sigma0, alpha_bar)
    inner = rho * rho / (rho * (h - s) + xx * xx) ** 2 - 1.0 / (1.0 - s) ** 2
    p = s * s * rho / 4.0 * inner
    return np.where(xx * xx <= rho * (1.0 - h), p, 0.0)


def lift_force(h_m: ArrayLike, sigma0: ArrayLike, alpha_bar: ArrayLike) -> np.ndarray | float:
    """Dimensionless lift force F_bar = F D / (eta rho_i^2 h_0 w), eq. (14).

    Parameters
    ----------
    h_m : array_like
        Dimensionless minimum thickness H_m in (sigma0, 1] [-].
    sigma0 : array_like
        Initial compactness in (0, 1) [-].
    alpha_bar : array_like
        Complex parameter of the plastic body, >= 0 [-].

    Returns
    -------
    numpy.ndarray
        F_bar = pi sigma0^2 / (2 (1 - sigma0)^2) rho_bar^2 (1 - H_m)^2 / (H_m - sigma0) [-].
    """
    h, s, rho = _checked(h_m, sigma0, alpha_bar)
    return lift_scale(s) * rho * rho * (1.0 - h) ** 2 / (h - s)


def f_alpha(h_m: ArrayLike, sigma0: ArrayLike, alpha_bar: ArrayLike) -> np.ndarray | float:
    """The parametric function f(alpha_bar) of eqs. (17a)/(18a) [-].

    f = int_1^H_m rho_bar(s)^2 (1 - s)^2 / (s - sigma0) ds, negative for H_m < 1.
    Evaluated without the cancellation of the printed closed form (near H_m = 1
    and for alpha_bar >> sigma0 it loses all digits): see ``xphd.solver._fast``.

    Parameters
    ----------
    h_m, sigma0, alpha_bar : array_like
        As for :func:`lift_force`: H_m in (sigma0, 1], sigma0 in (0, 1),
        alpha_bar >= 0 [-].

    Returns
    -------
    numpy.ndarray
        f(alpha_bar) [-].
    """
    s = _sigma0(sigma0)
    h = _h_m(h_m, s)
    a = _alpha_bar(alpha_bar)
    shape, (hb, sb, ab) = flat_broadcast(h, s, a)
    out = np.empty(shape)
    _fast.f_many(hb, sb, ab, out.reshape(-1))
    return out


def velocity_ratio(h_m: ArrayLike, sigma0: ArrayLike, alpha_bar: ArrayLike,
                   mass_bar: ArrayLike) -> np.ndarray | float:
    """Velocity ratio w / w_0 during the impact, eq. (17) [-].

    w/w_0 = 1 + pi sigma0^2 / (2 M_bar (1 - sigma0)^2) f(alpha_bar).  The ball
    stops where this reaches 0 (H_m = H_mf, see :func:`xphd.solve_impact`);
    below H_mf the formula goes negative and has no physical meaning.

    Parameters
    ----------
    h_m, sigma0, alpha_bar : array_like
        As for :func:`f_alpha` [-].
    mass_bar : array_like
        Dimensionless mass M_bar = M D w_0 / (eta rho_i^2 h_0^2), > 0 [-].

    Returns
    -------
    numpy.ndarray
        w / w_0 [-].
    """
    m = _mass_bar(mass_bar)
    return 1.0 + lift_scale(sigma0) / m * f_alpha(h_m, sigma0, alpha_bar)


def impact_force(h_m: ArrayLike, sigma0: ArrayLike, alpha_bar: ArrayLike,
                 mass_bar: ArrayLike) -> np.ndarray | float:
    """Dimensionless impact force F_bar_S = F_S D / (eta rho_i^2 h_0 w_0), eq. (18).

    F_bar_S = F_bar(H_m) * w/w_0 (the lift force of eq. (14) at the current
    velocity).  Meaningful for H_mf <= H_m <= 1.

    Parameters
    ----------
    h_m, sigma0, alpha_bar, mass_bar : array_like
        As for :func:`velocity_ratio` [-].

    Returns
    -------
    numpy.ndarray
        F_bar_S [-].
    """
    return lift_force(h_m, sigma0, alpha_bar) * velocity_ratio(h_m, sigma0, alpha_bar, mass_bar)
