"""Physical constants, declared once (numba-free, numpy-free: every room may read them)."""

__all__ = ["STANDARD_GRAVITY"]

#: Standard gravity g0 [m/s^2]: 3rd CGPM (1901), the "g" of test standards, injury
#: criteria (the HIC's a / g0) and test limits ("250 g").
STANDARD_GRAVITY = 9.80665
