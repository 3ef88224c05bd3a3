"""The solver room: the only package that imports Numba.

Private kernels (the package ``_fast``) behind validated wrappers (``impact``), the reference
solver generic over the permeability law (``_reference``), the dimensionless model
functions (``model``), the disc, strip and cylinder impactors (``impactors``, numpy) and
the argument checks (``validate``).
"""
