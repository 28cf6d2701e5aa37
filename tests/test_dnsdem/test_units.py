"""dnsdem.units: the Table I viscosity follows from the SI inputs of the seed paper."""

import math

import pytest

from dnsdem.units import BOX, DT_FLUID_PAPER, NU_PAPER, PAPER_UNITS


def test_paper_viscosity_and_time_step():
    assert PAPER_UNITS.from_si(1.0e-5, "kinematic_viscosity") == pytest.approx(NU_PAPER, 1e-12)
    assert PAPER_UNITS.to_si(DT_FLUID_PAPER, "time") == pytest.approx(5e-7, rel=1e-12)
    assert BOX == 2 * math.pi
