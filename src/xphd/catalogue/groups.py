"""The model's dimensionless groups and scales, written once (plain arithmetic on floats
or numpy arrays, SI; unchecked: the callers check their inputs).

The paper's nomenclature and eq. (18); the shapes': docs/impactors.md, eqs. I8-I9.
"""

__all__ = ["permeability_scale", "sphere_mass_bar", "sphere_force_scale", "shape_mass_bar"]


def permeability_scale(fibre_diameter, kozeny_k):
    """D = d_f^2 / (16 k) of eq. (6), Kozeny-Carman's permeability scale [m^2]
    (fibre_diameter [m], kozeny_k [-]); a law without a free factor passes the k its
    record declares (``scale_kozeny_k``)."""
    return fibre_diameter * fibre_diameter / (16.0 * kozeny_k)


def sphere_mass_bar(mass, velocity, viscosity, radius, thickness, permeability_d):
    """M_bar = M D w0 / (eta rho_i^2 h0^2) (the paper's nomenclature) [-] (SI inputs)."""
    return mass * permeability_d * velocity / (viscosity * radius * radius * thickness
                                               * thickness)


def sphere_force_scale(viscosity, radius, thickness, velocity, permeability_d):
    """eta rho_i^2 h0 w0 / D of eq. (18): F_S = scale * F_bar_S [N] (SI inputs)."""
    return viscosity * radius * radius * thickness * velocity / permeability_d


def shape_mass_bar(mass, velocity, thickness, force_scale):
    """M_bar = M w0 / (h0 G0) of a disc, strip or cylinder (eq. I9) [-]; ``force_scale``
    is G0 of F = G0 w g(H) (eq. I8) [N s/m]."""
    return mass * velocity / (thickness * force_scale)
