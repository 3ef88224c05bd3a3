"""The design variables a search chooses, each declared once: its unit, and whether it is
searched, gridded and polished on a log scale."""
import math
from dataclasses import dataclass

import numpy as np

__all__ = ["DesignVariable", "DESIGN", "log_scaled", "design_axis", "unit_position",
           "from_unit_position"]


@dataclass(frozen=True)
class DesignVariable:
    """A design variable.

    Attributes
    ----------
    name : str
        Its name in study files (``[design]``), records and datasets.
    unit : str
        Its SI unit.
    log_scale : bool
        Searched, gridded and polished in its logarithm (it spans decades).
    """

    name: str
    unit: str
    log_scale: bool = False


#: name -> variable, in the order of every record and dataset.
DESIGN = {v.name: v for v in (
    DesignVariable("sigma0", "1"),
    DesignVariable("thickness", "m"),
    # 2-60 um in the shipped boxes: a linear grid would put 29 of 30 points above 4 um
    DesignVariable("fibre_diameter", "m", log_scale=True),
)}


def log_scaled(name):
    """Whether the design variable ``name`` lives on a log scale."""
    return DESIGN[name].log_scale


def design_axis(name, low, high, points):
    """``points`` values of ``name`` over [low, high]: geometric for a log-scaled
    variable, else uniform; the one value ``low`` when low == high [SI]."""
    if low == high:
        return np.array([low])
    return (np.geomspace if log_scaled(name) else np.linspace)(low, high, points)


def unit_position(name, low, high, x):
    """A value's position in [0, 1] along [low, high] (in logarithms when log-scaled)."""
    if log_scaled(name):
        return (math.log(x) - math.log(low)) / (math.log(high) - math.log(low))
    return (x - low) / (high - low)


def from_unit_position(name, low, high, z):
    """Inverse of :func:`unit_position` (unclamped; ``z`` a float or an array)."""
    if not log_scaled(name):
        return low + z * (high - low)
    exponent = math.log(low) + z * (math.log(high) - math.log(low))
    # libm's exp for one value, numpy's for an array: each the bits its caller had before
    return np.exp(exponent) if isinstance(z, np.ndarray) else math.exp(exponent)
