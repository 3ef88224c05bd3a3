"""xphd: design of liquid-imbibed, highly compressible porous shock absorbers.

The heuristic XPHD model of a rigid sphere squeezing an imbibed porous layer
on a plastic body (docs/model.md), solved by Numba kernels,
searched by optuna, swept into labelled xarray datasets.  SI units throughout.
"""
from importlib.metadata import PackageNotFoundError, version

from .errors import DomainError, InputError, StorageError, XphdError

try:
    __version__ = version("xphd")
except PackageNotFoundError:  # running from a source tree without installing
    __version__ = "0.0.0+unknown"

# Public names, imported on first use (PEP 562) so that the command line starts
# fast: the Numba kernels and scipy load only when a computation needs them.
_LAZY = {
    **dict.fromkeys(("equivalent_radius", "pressure", "lift_force", "f_alpha", "velocity_ratio",
                     "impact_force"), "solver.model"),
    **dict.fromkeys(("solve_impact", "ImpactSolution", "HeadInjury", "head_injury_of_impact"),
                    "solver.impact"),
    **dict.fromkeys(("evaluate_design", "impact_history", "DesignResult", "ImpactHistory",
                     "head_injury_criterion", "mass_bar", "permeability_d"), "design"),
    "MODEL_DOMAIN": "domain", "BOTTOM_OUT_POROSITY": "domain",
    "diagnose": "validity", "davies_kozeny_k": "validity",
    "Impactor": "shapes", "disc_optimum": "solver.impactors",
    # the workflow, as the command line runs it
    "load_study": "study", "parse_study": "study", "run_study": "workflows",
    "run_sweep": "store.sweep", "open_sweep": "store.sweep", "fit_backing": "search.fit",
    "exact_front": "search.pareto", "run_sensitivity": "search.sensitivity",
    "recommend": "workflows", "run_pareto": "workflows", "write_sensitivity": "workflows",
}

__all__ = ["__version__", "XphdError", "InputError", "DomainError", "StorageError", *_LAZY]


def __getattr__(name):
    if name in _LAZY:
        import importlib

        value = getattr(importlib.import_module(f".{_LAZY[name]}", __name__), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'xphd' has no attribute {name!r}")


def __dir__():
    return sorted(__all__)
