"""smolagg — reduced-order agglomeration of adhesive micro-particles in turbulence.

Zhou–Wexler–Wang collision kernels with gyration-radius collision spheres, the sticking law
Θ(Ad_n), stiff Smoluchowski integration and the exponential size-distribution scaling of
Chen, Li & Marshall (2019, Phys. Rev. Fluids 4, 024304). SI units at the public surface.
"""

import os as _os

if not _os.environ.get("NUMBA_CACHE_DIR"):
    from smolagg._jit import install as _install_cache_locator

    _install_cache_locator()

from smolagg.params import Fluid, Particles, Scene, Turbulence
from smolagg.units import PAPER_UNITS, PaperUnits

__version__ = "0.1.0"

__all__ = ["PAPER_UNITS", "Fluid", "PaperUnits", "Particles", "Scene", "Turbulence", "__version__"]
