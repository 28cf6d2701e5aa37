"""Former location of the compiled loops, now :mod:`smolagg.pbe.numba_kernels`. These
re-exports are kept for one release."""

from smolagg.pbe.numba_kernels import *  # noqa: F403
from smolagg.pbe.numba_kernels import __all__  # noqa: F401
