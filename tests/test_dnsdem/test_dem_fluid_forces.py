"""Fluid forces: Stokes relaxation with τ_p, Di Felice factor, rotational drag, lift signs."""

import math

import numpy as np
import pytest

from dnsdem.dem import fluid_forces as ff


def test_di_felice_factor_limits_and_log_base():
    assert ff.di_felice_exponent(0.0, False) == 3.7
    # ζ minimum 3.05 at log Re_p = 1.5 in either base
    assert abs(ff.di_felice_exponent(math.exp(1.5), False) - 3.05) < 1e-14
    assert abs(ff.di_felice_exponent(10**1.5, True) - 3.05) < 1e-14
    assert ff.crowding_factor(0.0, 3.0, False) == 1.0
    phi = 6.8e-4
    assert abs(ff.crowding_factor(phi, 0.0, False) - (1 - phi) ** -2.7) < 1e-15


def test_mei_coefficient():
    assert ff.mei_coefficient(0.0, 1.0) == 1.0
    re_p, re_w = 2.0, 0.5
    sb = 0.3314 * math.sqrt(re_w / (2 * re_p))
    assert abs(ff.mei_coefficient(re_p, re_w) - ((1 - sb) * math.exp(-0.2) + sb)) < 1e-15
    assert abs(ff.mei_coefficient(50.0, 10.0) - 0.0524 * math.sqrt(0.1 * 50.0)) < 1e-15


@pytest.mark.numba
def test_particle_in_uniform_flow_relaxes_with_tau_p():
    m = ff.FluidForceModel(volume_fraction=0.0, saffman=False, magnus=False)
    rho_p = 80.0
    tau = m.response_time(rho_p)
    assert abs(tau - 2 * 80 * 1e-4 / 9e-3) < 1e-12  # 1.778, St_k 5.76 with τ_k = 0.3086
    mass = 4 / 3 * math.pi * rho_p * m.radius**3
    u = np.array([[0.3, -0.1, 0.2]])
    v = np.zeros((1, 3))
    dt = tau / 2000
    n = 2000
    for _ in range(n):
        f, _ = ff.fluid_forces(m, v, np.zeros((1, 3)), u, np.zeros((1, 3)))
        v += dt * f / mass
    expected = u * (1 - (1 - dt / tau) ** n)  # the explicit-Euler discrete twin
    assert np.max(np.abs(v - expected)) < 1e-13
    assert np.max(np.abs(v - u * (1 - math.exp(-1.0)))) < 1e-3 * 0.3  # the continuous law


def test_rotational_drag_and_lift_directions():
    m = ff.FluidForceModel(volume_fraction=0.0)
    mu, d = m.viscosity, 2 * m.radius
    v = np.array([[0.0, 0.0, 0.0]])
    w = np.array([[0.0, 0.0, 3.0]])
    u = np.array([[0.0, 0.0, 0.0]])
    om = np.array([[0.0, 0.0, 2.0]])
    _, t = ff.fluid_forces(m, v, w, u, om)
    assert np.allclose(t, -math.pi * mu * d**3 * (w - 0.5 * om), rtol=1e-14, atol=0)
    # Saffman: shear u_x = G y (ω_z = −G) and a particle lagging the flow (v_x < u_x) at y = 0
    # is pushed towards the faster streamlines (+y)
    ms = ff.FluidForceModel(volume_fraction=0.0, magnus=False)
    f, _ = ff.fluid_forces(
        ms, np.array([[-0.05, 0, 0]]), np.array([[0, 0, -0.5]]), np.zeros((1, 3)),
        np.array([[0, 0, -1.0]]),
    )  # fmt: skip
    assert f[0, 1] > 0
    # Magnus: backspin on a sphere moving along +x in still fluid lifts it (+y)
    mm = ff.FluidForceModel(volume_fraction=0.0, saffman=False)
    f, _ = ff.fluid_forces(
        mm, np.array([[0.1, 0, 0]]), np.array([[0, 0, 5.0]]), np.zeros((1, 3)), np.zeros((1, 3))
    )
    drag_x = -3 * math.pi * mu * d * 0.1
    assert abs(f[0, 0] - drag_x) < 1e-15
    assert abs(f[0, 1] - math.pi * m.radius**3 * 5.0 * 0.1) < 1e-15


def test_model_validates():
    with pytest.raises(ValueError, match="log_base"):
        ff.FluidForceModel(log_base="log2")
    with pytest.raises(ValueError, match="volume_fraction"):
        ff.FluidForceModel(volume_fraction=0.7)
