"""dnsdem's units: the seed paper's nondimensionalisation, owned by :mod:`smolagg.units`.

dnsdem works in L0 = 100 r_p = 1 mm, U0 = 10 m/s, M0 = ρ_f L0³, T0 = L0/U0 (seed §II.A.1,
``docs/dem-models.md``, units). This module only re-exports the converters and names the fluid
constants of Table I, so the DEM and the validation code convert in one place.
"""

from __future__ import annotations

from smolagg.units import DIMENSIONS, PAPER_UNITS, PaperUnits

#: Kinematic viscosity ν* = μ/(ρ_f L0 U0) = 1e-5/(1e-3 · 10) = 0.001 (Table I).
NU_PAPER = 0.001
#: Fluid time step Δt_F* = 0.005 (seed §II.A.1).
DT_FLUID_PAPER = 0.005
#: Box side 2π.
BOX = 6.283185307179586

__all__ = ["BOX", "DIMENSIONS", "DT_FLUID_PAPER", "NU_PAPER", "PAPER_UNITS", "PaperUnits"]
