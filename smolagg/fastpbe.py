"""Former location of the low-rank FFT solver, now :mod:`smolagg.pbe.lowrank` (and
:mod:`smolagg.pbe.newton`); its result is the common :class:`smolagg.pbe.result.PBEResult`.
These re-exports are kept for one release."""

from smolagg.pbe import lowrank
from smolagg.pbe.lowrank import *  # noqa: F403
from smolagg.pbe.result import PBEResult as FastPBEResult

__all__ = [*lowrank.__all__, "FastPBEResult"]
