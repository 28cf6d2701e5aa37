"""Solver physics: Taylor–Green decay, exact single-mode decay, divergence, energy
conservation of the nonlinear term, energy budget, forcing, and the fused step vs numpy."""

import math

import numpy as np
import pytest

from dnsdem import reference
from dnsdem.forcing import LundgrenForcing, lundgren_coefficient
from dnsdem.initial import random_solenoidal, taylor_green
from dnsdem.navier_stokes import FluidConfig
from dnsdem.timestepping import FluidSolver

#: spectralDNS's regression value of this Taylor–Green case (32³, ν = 0.000625, Δt = 0.01,
#: T = 0.1, RK4): ½⟨|u|²⟩ = 0.124953117517 (spectralDNS3D_short / tests, rounded to 1e-12).
TG_REFERENCE = 0.124953117517


def _solver(wisdom_dir, **kw):
    cfg = FluidConfig(**{"N": 16, "forcing": None, **kw})
    return FluidSolver(cfg, backend="pyfftw", planner_effort="FFTW_ESTIMATE",
                       wisdom_dir=wisdom_dir)  # fmt: skip


def _tg_energy(wisdom_dir, scheme, dt, N=32, T=0.1):
    s = _solver(wisdom_dir, N=N, nu=0.000625, dt=dt, scheme=scheme)
    s.set_spectrum(taylor_green(s.plan))
    s.advance(round(T / dt))
    u = s.velocity()
    return 0.5 * float(np.mean(np.sum(u * u, axis=0)))


@pytest.fixture(scope="module")
def tg_converged(wisdom_dir):
    """Converged reference: RK4 with Δt = 0.00125 (its error is ~1e-14 here)."""
    return _tg_energy(wisdom_dir, "rk4", 0.00125)


def test_taylor_green_rk4_matches_independent_reference(wisdom_dir, tg_converged):
    k = _tg_energy(wisdom_dir, "rk4", 0.01)
    assert abs(k - TG_REFERENCE) < 1e-12
    assert abs(tg_converged - TG_REFERENCE) < 1e-11


def test_taylor_green_ab2_second_order(wisdom_dir, tg_converged):
    err1 = abs(_tg_energy(wisdom_dir, "ab2", 0.01) - tg_converged)
    err2 = abs(_tg_energy(wisdom_dir, "ab2", 0.005) - tg_converged)
    assert err1 < 1.5e-6  # measured 7.8e-7 (from the Euler first step)
    assert 3.0 < err1 / err2 < 5.0  # second order: ratio 4


@pytest.mark.parametrize("scheme", ["ab2", "rk4"])
def test_single_mode_decays_exactly(wisdom_dir, scheme):
    """A single Fourier mode (a ⊥ k) is an exact solution: û(t) = û(0) exp(−ν|k|²t)."""
    nu, dt, n = 0.02, 0.01, 40
    s = _solver(wisdom_dir, nu=nu, dt=dt, scheme=scheme)
    uh = s.plan.zeros_spectral(3)
    # k = (1, 2, 0), amplitude a = (2, −1, 0.5) ⊥ k; plus its Hermitian partner in the rfft half
    uh[:, 1, 2, 0] = np.array([2.0, -1.0, 0.5]) * (0.3 + 0.1j)
    uh[:, -1, -2, 0] = np.conj(uh[:, 1, 2, 0])
    s.set_spectrum(uh)
    u0 = s.uh.copy()
    s.advance(n)
    expect = u0 * math.exp(-nu * 5.0 * n * dt)
    tol = 1e-14 if scheme == "ab2" else 1e-9  # IF-AB2 exact; RK4: O(Δt⁴) on the viscous term
    assert np.max(np.abs(s.uh - expect)) < tol * np.max(np.abs(u0))


def test_divergence_free_at_round_off(wisdom_dir):
    s = _solver(wisdom_dir, forcing=LundgrenForcing(q0=0.12), nu=0.01)
    s.initialize_random()
    s.advance(20)
    g = s.grid
    div = g.kx[:, None, None] * s.uh[0] + g.ky[None, :, None] * s.uh[1]
    div = div + g.kz[None, None, :] * s.uh[2]
    scale = np.sqrt(g.k2()).max() * np.abs(s.uh).max()
    assert np.abs(div).max() < 1e-14 * scale


def test_nonlinear_term_conserves_energy(wisdom_dir, plan16, grid16):
    """Σ_k Re(û*·N̂) = ⟨u·(u×ω)⟩ = 0 for the dealiased, projected nonlinear term."""
    s = _solver(wisdom_dir, nu=0.01)
    for seed in (1, 2, 3):
        uh = random_solenoidal(s.plan, s.grid, q0=0.5, k_peak=4.0, seed=seed)
        nh = s.ns.nonlinear_term(uh)
        w = s.grid.weights()
        transfer = float(np.sum(w * np.real(np.conj(uh) * nh)))
        scale = float(np.sqrt(np.sum(w * np.abs(uh) ** 2) * np.sum(w * np.abs(nh) ** 2)))
        assert abs(transfer) < 1e-14 * scale
        assert np.max(np.abs(nh - reference.nonlinear(uh)[0])) < 1e-14 * np.abs(nh).max()


def test_inviscid_unforced_step_conserves_energy(wisdom_dir):
    """ν = 0, no forcing: the energy change per RK4 step is O(Δt⁵), at round-off here."""
    s = _solver(wisdom_dir, nu=1e-300, dt=1e-4, scheme="rk4")  # ν → 0
    s.initialize_random()
    q0 = s.energies[0]
    s.advance(5)
    assert abs(s.energies[0] / q0 - 1.0) < 1e-13


def test_energy_budget_with_particle_force(wisdom_dir):
    """dq/dt = Π_p − ε (no band forcing) within 1 %, with a steady f_P in the slot."""
    s = _solver(wisdom_dir, N=24, nu=0.01, dt=0.002)
    s.initialize_random()
    x, y, z = s.plan.local_coordinates()
    f = s.plan.empty_real(3)
    f[0] = 0.3 * np.sin(y[None, :, None] + 2 * z[None, None, :]) + 0 * x[:, None, None]
    f[1] = 0.3 * np.cos(2 * x[:, None, None] + z[None, None, :]) + 0 * y[None, :, None]
    f[2] = 0.05  # a mean force must be removed by the solver
    s.advance(10, f_P=f)
    qs, rhs = [], []
    for _ in range(3):
        rec = s.step(f_P=f)
        qs.append(rec.q)
        rhs.append(rec.particle_power - rec.eps)
    dqdt = (qs[2] - qs[0]) / (2 * s.config.dt)
    assert abs(rhs[1]) > 1e-3
    assert abs(dqdt - rhs[1]) < 0.01 * abs(rhs[1])
    assert abs(s.uh[:, 0, 0, 0]).max() == 0.0


def test_energy_budget_decaying(wisdom_dir):
    """Unforced, no particles: dq/dt = −ε within 1 % (central difference over two steps)."""
    s = _solver(wisdom_dir, N=24, nu=0.01, dt=0.002)
    s.initialize_random()
    s.advance(5)
    recs = [s.step() for _ in range(3)]
    dqdt = (recs[2].q - recs[0].q) / (2 * s.config.dt)
    assert abs(dqdt + recs[1].eps) < 0.01 * recs[1].eps


def test_forcing_holds_energy(wisdom_dir):
    q0 = 0.1176
    s = _solver(wisdom_dir, N=24, nu=0.01, forcing=LundgrenForcing(q0=q0, k_f=5.0))
    s.initialize_random()
    worst = 0.0
    for _ in range(200):
        rec = s.step()
        worst = max(worst, abs(rec.q / q0 - 1.0))
        assert rec.A > 0
    assert worst < 1e-3


def test_fused_step_matches_numpy_step(wisdom_dir):
    s = _solver(wisdom_dir, nu=0.01, forcing=LundgrenForcing(q0=0.12))
    s.initialize_random()
    s.advance(2)
    uh, nprev = s.uh.copy(), s.nprev.copy()
    rec = s.step()
    new, nh, _ = reference.ab2_step(uh, nprev, 0.01, s.config.dt, rec.A, s.kf2, first=False)
    assert np.max(np.abs(s.uh - new)) < 1e-14 * np.abs(new).max()
    assert np.max(np.abs(s.nprev - nh)) < 1e-13 * np.abs(nh).max()


def test_lundgren_coefficient():
    # dq/dt = 2 A q_f − ε + Π_p + 0 at q = q0 ⇒ A = (ε − Π_p)/(2 q_f)
    assert lundgren_coefficient(0.01, -0.002, 0.1, 0.05, 0.1, 1.0) == pytest.approx(0.12)
    assert lundgren_coefficient(0.01, 0.0, 0.09, 0.05, 0.1, 0.5) == pytest.approx(0.3)
    with pytest.raises(ValueError, match="q0"):
        LundgrenForcing(q0=-1.0)
    with pytest.raises(ValueError, match="tau_r"):
        LundgrenForcing(tau_r=0.0)


def test_config_validation():
    with pytest.raises(ValueError, match="scheme"):
        FluidConfig(scheme="euler")
    with pytest.raises(ValueError, match="dealias"):
        FluidConfig(dealias="3/2")
    with pytest.raises(ValueError, match="nu"):
        FluidConfig(nu=0.0)
    cfg = FluidConfig(N=32, forcing=LundgrenForcing(tau_r=math.inf))
    assert FluidConfig.from_dict(cfg.as_dict()) == cfg


def test_begin_step_exposes_velocity_and_vorticity(wisdom_dir):
    """The DEM coupling point: begin_step() gives (u^n, ω^n) on the nodes; finish_step(f_P)
    then equals one step(f_P) from the same state, bit for bit."""
    s = _solver(wisdom_dir, nu=0.01, forcing=LundgrenForcing(q0=0.12))
    s.initialize_random()
    s.advance(3)
    twin = _solver(wisdom_dir, nu=0.01, forcing=LundgrenForcing(q0=0.12))
    twin.restore(s.uh, s.nprev, s.step_count, s.first, s.energies)
    u_expect = s.velocity()
    w_expect = s.plan.backward(reference.curl(s.uh))
    fields = s.begin_step()
    assert np.max(np.abs(fields[:3] - u_expect)) < 1e-14
    assert np.max(np.abs(fields[3:] - w_expect)) < 1e-13
    f = 0.01 * fields[:3].copy()
    rec = s.finish_step(f)
    rec_twin = twin.step(f)
    assert np.array_equal(s.uh, twin.uh) and rec == rec_twin
    assert rec.particle_power == pytest.approx(0.01 * 2 * rec.q, rel=1e-12)
