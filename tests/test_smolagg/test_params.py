"""Parameters and units: Table I, the paper's Stokes numbers, derived quantities, bad input."""

import dataclasses
import math

import pytest

from smolagg.params import Fluid, Particles, Scene, Turbulence, from_mapping, units_of
from smolagg.units import PAPER_UNITS, PaperUnits


def test_paper_units_resolve_the_length_typo():
    u = PAPER_UNITS
    assert u.length == pytest.approx(1e-3, rel=1e-15)
    assert u.mass == pytest.approx(1e-9, rel=1e-15)
    assert u.time == pytest.approx(1e-4, rel=1e-15)
    # nu* = mu/(rho_f L0 U0) must be Table I's 0.001
    assert u.from_si(1e-5 / 1.0, "kinematic_viscosity") == pytest.approx(1e-3, rel=1e-12)
    assert u.scale("surface_energy") == pytest.approx(0.1, rel=1e-12)
    assert u.scale("modulus") == pytest.approx(100.0, rel=1e-12)


def test_unit_round_trip_and_bad_quantity():
    u = PaperUnits(particle_radius=5e-6, velocity_scale=3.0)
    for q in ("kernel", "dissipation_rate", "force", "number_density"):
        assert u.from_si(u.to_si(0.37, q), q) == pytest.approx(0.37, rel=1e-14)
    assert u.to_si(2.0, (1, 0, -1)) == pytest.approx(2.0 * u.velocity)
    with pytest.raises(ValueError, match="quantity"):
        u.scale("furlongs")


def test_table_one_from_the_paper_preset():
    t = Turbulence.paper()
    u = PAPER_UNITS
    assert u.from_si(t.u_rms, "velocity") == pytest.approx(0.28)
    assert u.from_si(t.dissipation_rate, "dissipation_rate") == pytest.approx(0.0105)
    assert u.from_si(t.kolmogorov_length, "length") == pytest.approx(0.0175, rel=0.01)
    assert u.from_si(t.kolmogorov_time, "time") == pytest.approx(0.31, rel=0.01)
    assert u.from_si(t.eddy_turnover_time, "time") == pytest.approx(7.4)
    assert u.from_si(t.u_rms_sq_over_epsilon, "time") == pytest.approx(7.467, rel=1e-3)
    assert t.re_lambda == pytest.approx(93.0, rel=0.01)
    # u'^2/v_k^2 = Re_lambda/sqrt(15)
    assert t.u_rms**2 / t.kolmogorov_velocity**2 == pytest.approx(t.re_lambda / math.sqrt(15))


@pytest.mark.parametrize(
    ("st", "rho", "exact"),
    [
        (0.72, 10, 0.7201),
        (2.9, 40, 2.8803),
        (5.8, 80, 5.7607),
        (12, 160, 11.521),
        (23, 320, 23.043),
    ],
)
def test_paper_stokes_numbers(st, rho, exact):
    s = Scene.paper(St_k=st)
    assert s.particles.density == rho
    assert s.stokes == pytest.approx(exact, rel=1e-3)
    assert round(s.stokes, 1 if st < 10 else 0) == pytest.approx(st, abs=0.11)


def test_paper_scene_derived_quantities():
    s = Scene.paper(St_k=5.8, Ad=64)
    assert s.adhesion == pytest.approx(64.0, rel=1e-12)
    assert PAPER_UNITS.from_si(s.particles.surface_energy, "surface_energy") == pytest.approx(
        64 * 80 * 0.28**2 * 0.01
    )
    assert s.volume_fraction == pytest.approx(6.75e-4, rel=1e-3)
    assert PAPER_UNITS.from_si(s.number_density, "number_density") == pytest.approx(161.2, rel=1e-3)
    assert PAPER_UNITS.from_si(s.saffman_turner_kernel, "kernel") == pytest.approx(
        3.3555e-5, rel=1e-4
    )
    # St_k inverted exactly when not one of the paper's values
    assert Scene.paper(St_k=1.0).stokes == pytest.approx(1.0, rel=1e-12)
    assert Scene.paper(particle_density=123.0).particles.density == 123.0


def test_jkr_scales_and_collision_parameter():
    p = Particles()
    R = p.radius / 2
    assert p.pull_off_force == pytest.approx(3 * math.pi * p.surface_energy * R)
    a0 = p.equilibrium_contact_radius
    assert a0**3 == pytest.approx(9 * math.pi * p.surface_energy * R**2 / p.effective_modulus)
    assert p.critical_overlap == pytest.approx(a0**2 / (2 * 6 ** (1 / 3) * R))
    assert p.effective_modulus == pytest.approx(p.youngs_modulus / (2 * (1 - 0.3**2)))
    v = 0.7
    b_eq19 = (
        2.24
        * (p.effective_modulus / (p.density * v**2)) ** (-1 / 3)
        * (p.surface_energy / (p.density * v**2 * p.radius)) ** (5 / 6)
    )
    assert p.collision_parameter(v) == pytest.approx(b_eq19, rel=1e-3)
    assert p.adhesion_parameter(v) == pytest.approx(
        p.surface_energy / (p.density * v**2 * p.radius)
    )


def test_from_re_lambda_round_trip():
    t = Turbulence.from_re_lambda(150.0, 0.3, 1.5e-5)
    assert t.re_lambda == pytest.approx(150.0, rel=1e-12)
    assert t.eddy_turnover_time == t.u_rms_sq_over_epsilon


@pytest.mark.parametrize(
    ("cls", "kwargs", "name"),
    [
        (Particles, {"radius": -1e-6}, "radius"),
        (Particles, {"radius": 0.0}, "radius"),
        (Particles, {"density": float("nan")}, "density"),
        (Particles, {"poisson_ratio": 0.5}, "poisson_ratio"),
        (Particles, {"poisson_ratio": -1.0}, "poisson_ratio"),
        (Fluid, {"dynamic_viscosity": -1.0}, "dynamic_viscosity"),
        (
            Turbulence,
            {"dissipation_rate": 0.0, "kinematic_viscosity": 1e-5, "u_rms": 1.0},
            "dissipation_rate",
        ),
    ],
)
def test_bad_input_names_the_parameter_and_range(cls, kwargs, name):
    with pytest.raises(ValueError, match=rf"{name} must be .*\(") as info:
        cls(**kwargs)
    assert name in str(info.value)


def test_unknown_keywords_are_errors():
    with pytest.raises(ValueError, match="unknown parameter"):
        from_mapping(Particles, {"radius": 1e-5, "colour": "red"})
    with pytest.raises(ValueError, match="colour"):
        Scene.paper(colour="red")
    with pytest.raises(ValueError, match="unknown or ambiguous"):
        Scene.paper().with_(density=3.0)
    with pytest.raises(ValueError, match="kinematic_viscosity"):
        Scene(fluid=Fluid(dynamic_viscosity=2e-5))


def test_units_metadata_and_replace():
    assert units_of(Particles)["surface_energy"] == "J/m^2"
    assert all(units_of(Turbulence).values())
    s = Scene.paper().with_(damping=0.5, youngs_modulus=2e8)
    assert s.particles.damping == 0.5 and s.particles.youngs_modulus == 2e8
    with pytest.raises(dataclasses.FrozenInstanceError):
        s.number_density = 1.0  # type: ignore[misc]


def test_plausibility_of_the_engineers_scene_and_of_slips():
    import dataclasses as dc

    from smolagg.params import plausibility

    eng = Scene(
        Fluid(1.2, 1.8e-5),
        Particles(radius=5e-6, density=2500.0, surface_energy=0.05),
        Turbulence.from_re_lambda(100.0, 1.0, 1.8e-5 / 1.2),
        number_density=1.6e11,
    )
    assert plausibility(eng) == [] and plausibility(eng, errors_only=True) == []
    big = dc.replace(eng, particles=dc.replace(eng.particles, radius=5.0))
    assert "metres" in plausibility(big, errors_only=True)[0]
    dense = dc.replace(eng, number_density=1e18)
    assert "volume fraction" in plausibility(dense, errors_only=True)[0]
    semi = dc.replace(eng, number_density=1e13)  # φ = 5.2e-3: a warning, not an error
    assert any("not << 1" in w for w in plausibility(semi))
    assert plausibility(semi, errors_only=True) == []
    slow = dc.replace(eng, particles=dc.replace(eng.particles, radius=0.1e-6))
    notes = " ".join(plausibility(slow))
    assert "outside the model's range" in notes and "St_k" in notes
    with pytest.raises(ValueError, match="density"):
        Particles(density=True)


def test_stokes_density_inversion_round_trip_and_paper_lookup():
    from smolagg.params import PAPER_STOKES_DENSITIES, density_for_stokes, stokes_number

    mu, tau_k, r = 1.8e-5, 2.5e-3, 7e-6
    for st in (0.05, 1.0, 40.0):
        rho = density_for_stokes(st, r, mu, tau_k)
        assert stokes_number(rho, r, mu, tau_k) == pytest.approx(st, rel=1e-14)
    # the paper's rounded St_k at its radius give its densities; elsewhere the exact inverse
    for st, rho in PAPER_STOKES_DENSITIES.items():
        assert density_for_stokes(st * 1.02, 0.01, 1e-3, 0.30, paper_radius=0.01) == rho
        assert density_for_stokes(st, 0.02, 1e-3, 0.30, paper_radius=0.01) != rho
    with pytest.raises(ValueError, match="St_k"):
        density_for_stokes(-1.0, r, mu, tau_k)
