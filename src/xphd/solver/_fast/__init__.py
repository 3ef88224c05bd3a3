"""The fast kernels of the impact solution (Numba).  Private to the solver room: plain
float64, no validation; dimensionless unless a function says otherwise.

One job per module: _jit (the Numba settings), floats (bit tricks, vectorisable exp and
log), layer (the state and q), quadrature, sphere (f, its closed form, the force),
roots (Halley, Illinois, Brent), series (truncated Taylor series), solver (the
bracketed iterations), table (the guess table), fastpath (guesses and certified steps:
solve_one, solve_many), hic (hic_one, hic_many), stroke (maxima over the impact),
forchheimer (the Darcy-Forchheimer kernels) and stamp (clears the package's Numba cache
when any of its sources changes: checked here, before any kernel is loaded).
"""
from .. import _environment  # noqa: F401  (before Numba: its settings checked)
from . import stamp  # noqa: E402

stamp.check()

from .fastpath import solve_many, solve_one  # noqa: E402
from .floats import count_outside  # noqa: E402
from .hic import hic_many, hic_one  # noqa: E402
from .sphere import f_at_t, f_many  # noqa: E402
from .stroke import CENTRE_PRESSURE, EDGE_FLUX, stroke_maximum, stroke_maximum_many  # noqa: E402
from .table import guess_table  # noqa: E402

__all__ = ["CENTRE_PRESSURE", "EDGE_FLUX", "count_outside", "f_at_t", "f_many",
           "guess_table", "hic_many", "hic_one", "solve_many", "solve_one",
           "stroke_maximum", "stroke_maximum_many"]
