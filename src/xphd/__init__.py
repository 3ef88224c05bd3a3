"""xphd: design of liquid-imbibed, highly compressible porous shock absorbers.

The heuristic XPHD model of a rigid sphere squeezing an imbibed porous layer
on a plastic body (paper.md, verified in MODEL.md), solved by Numba kernels,
searched by optuna, swept into labelled xarray datasets.  SI units throughout.
"""
from importlib.metadata import PackageNotFoundError, version

from .design import (
    BOTTOM_OUT_POROSITY,
    DesignResult,
    ImpactHistory,
    evaluate_design,
    impact_history,
    mass_bar,
    permeability_d,
)
from .impact import MODEL_DOMAIN, ImpactSolution, solve_impact
from .model import (
    equivalent_radius,
    f_alpha,
    impact_force,
    lift_force,
    pressure,
    velocity_ratio,
)

try:
    __version__ = version("xphd")
except PackageNotFoundError:  # running from a source tree without installing
    __version__ = "0.0.0+unknown"

__all__ = [
    "__version__",
    "equivalent_radius",
    "pressure",
    "lift_force",
    "f_alpha",
    "velocity_ratio",
    "impact_force",
    "solve_impact",
    "ImpactSolution",
    "MODEL_DOMAIN",
    "evaluate_design",
    "impact_history",
    "DesignResult",
    "ImpactHistory",
    "mass_bar",
    "permeability_d",
    "BOTTOM_OUT_POROSITY",
]
