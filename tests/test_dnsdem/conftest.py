"""Shared fixtures of the dnsdem tests (small grids, FFTW wisdom in a temporary folder, a
smooth frozen flow)."""

import math

import numpy as np
import pytest

from dnsdem.fft import make_plan
from dnsdem.grid import SpectralGrid
from dnsdem.initial import random_solenoidal


@pytest.fixture(scope="session")
def wisdom_dir(tmp_path_factory):
    return tmp_path_factory.mktemp("wisdom")


@pytest.fixture(scope="session")
def plan16(wisdom_dir):
    return make_plan(16, 1, "pyfftw", planner_effort="FFTW_ESTIMATE", wisdom_dir=wisdom_dir)


@pytest.fixture(scope="session")
def grid16(plan16):
    return SpectralGrid.from_plan(plan16)


@pytest.fixture
def random_uh16(plan16, grid16):
    return random_solenoidal(plan16, grid16, q0=0.12, k_peak=3.0, seed=7)


@pytest.fixture
def rng():
    return np.random.default_rng(12345)


def _smooth_flow(n: int) -> np.ndarray:
    # a smooth periodic (6, n, n, n) field of velocity and vorticity on (2π)³
    g = np.arange(n) * 2 * math.pi / n
    X, Y, Z = np.meshgrid(g, g, g, indexing="ij")
    field = np.zeros((6, n, n, n))
    for c in range(6):
        field[c] = 0.3 * np.sin((c + 1) * X + Y) * np.cos(Z - c)
    return field


@pytest.fixture
def smooth_flow():
    """The function n → a smooth (6, n, n, n) velocity and vorticity field on (2π)³."""
    return _smooth_flow
