"""dnsdem — a lean DNS-DEM: pseudospectral forced isotropic turbulence with four-way-coupled
adhesive DEM particles, in the seed paper's nondimensional units. Produces smolagg's reference
data."""

__version__ = "0.1.0"
