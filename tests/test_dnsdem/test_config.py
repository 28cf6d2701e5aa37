"""Scene TOML: defaults, unknown keys, presets of the paper matrix and the lean variants."""

import math

import pytest

from dnsdem import config


def test_defaults_are_the_paper_scene():
    s = config.SceneConfig()
    assert s.scene.n_particles == 40_000 and s.fluid.N == 128
    assert s.scene.density == 80.0  # St_k 5.8 → the paper's ρ_p
    assert abs(s.scene.surface_energy - 64 * 80 * 0.28**2 * 0.01) < 1e-12
    assert abs(s.material.youngs_modulus - 1e6) < 1e-6  # 100 MPa in paper units
    assert (s.material.poisson_ratio, s.material.damping) == (0.3, 0.2)
    assert (s.material.friction, s.material.rolling_angle) == (0.3, 0.01)
    assert (s.numerics.dt_fluid, s.numerics.dt_particle, s.numerics.dt_collision) == (
        0.005, 2.5e-4, 6.25e-6)  # fmt: skip
    assert s.numerics.isolated_flight == "exact"  # checked against the substeps at Ad 1.3–64


def test_toml_round_trip_and_unknown_keys(tmp_path):
    s = config.preset("lean32-St2.9-Ad13", physics={"contact": "ghost", "lift": False})
    p = tmp_path / "scene.toml"
    p.write_text(s.to_toml())
    assert config.load_scene(p) == s
    p.write_text('[physics]\ncontact = "jkr"\nlubricate = true\n')
    with pytest.raises(ValueError, match=r"unknown key.*lubricate"):
        config.load_scene(p)
    p.write_text("[phys]\n")
    with pytest.raises(ValueError, match="unknown scene table"):
        config.load_scene(p)
    p.write_text("[scene\n")
    with pytest.raises(ValueError, match="not valid TOML"):
        config.load_scene(p)
    with pytest.raises(ValueError, match="contact"):
        config.parse_scene({"physics": {"contact": "sticky"}})
    with pytest.raises(ValueError, match="n_particles"):
        config.parse_scene({"scene": {"n_particles": 1.5}})
    with pytest.raises(ValueError, match="cannot read"):
        config.load_scene(tmp_path / "missing.toml")


def test_presets_cover_the_matrix_and_lean_variants_keep_n0_gamma0():
    names = config.preset_names()
    assert len(names) == 3 * 5 * 6
    paper = config.preset("paper-St5.8-Ad64")
    assert paper.scene.n_particles == 40_000 and paper.scene.radius == 0.01
    assert paper.scene.density == 80.0

    def n0_gamma0_tau_k(s):  # n0 Γ0 τ_k = (N/V)(8π/15)^{1/2}(2r_p)³
        return s.scene.n_particles / (2 * math.pi) ** 3 * math.sqrt(8 * math.pi / 15) * (
            2 * s.scene.radius) ** 3  # fmt: skip

    for variant, grid in (("lean64", 64), ("lean32", 32)):
        lean = config.preset(f"{variant}-St5.8-Ad64")
        assert lean.fluid.N == grid
        assert abs(n0_gamma0_tau_k(lean) / n0_gamma0_tau_k(paper) - 1) < 1e-12
        tau_p = 2 * lean.scene.density * lean.scene.radius**2 / (9 * 1e-3)
        tau_p0 = 2 * 80.0 * 0.01**2 / (9 * 1e-3)
        assert abs(tau_p / tau_p0 - 1) < 1e-12  # same St_k
        assert abs(lean.scene.surface_energy / lean.scene.density / lean.scene.radius
                   - 64 * 0.28**2) < 1e-12  # same Ad  # fmt: skip
    with pytest.raises(ValueError, match="unknown preset"):
        config.preset("paper-5.8-64")
    with pytest.raises(ValueError, match="paper matrix"):
        config.preset("paper-St5-Ad64")


def test_hit_and_stick_scenes_have_no_lubrication():
    # rigid agglomerates do not resolve the approach: lubrication off, explicit true rejected
    s = config.preset("lean32-St5.8-Ad64", physics={"contact": "hit-and-stick"})
    assert s.physics.lubrication is False and s.physics.lubrication_in_contact is False
    assert config.parse_scene(s.as_dict()) == s
    assert config.preset("lean32-St5.8-Ad64").physics.lubrication is True  # jkr default kept
    for key in ("lubrication", "lubrication_in_contact"):
        with pytest.raises(ValueError, match="hit-and-stick"):
            config.parse_scene({"physics": {"contact": "hit-and-stick", key: True}})
    with pytest.raises(ValueError, match="lubrication"):
        config.PhysicsSection(contact="hit-and-stick")


@pytest.mark.parametrize(
    ("tables", "match"),
    [
        ({"scene": {"t_end": 0.004}}, "no fluid step"),
        ({"numerics": {"dt_fluid": 1.0, "dt_particle": 0.05, "dt_collision": 0.05}}, "unstable"),
        ({"numerics": {"dt_particle": 3e-4}}, "dt_fluid/dt_particle"),
        ({"scene": {"St_k": 0.72}, "fluid": {"N": 8},
          "numerics": {"dt_fluid": 0.3, "dt_particle": 0.3, "dt_collision": 0.3}}, "response time"),
        ({"fluid": {"N": 33}}, "even"),
    ],
)  # fmt: skip
def test_scenes_that_cannot_run_are_refused(tables, match):
    with pytest.raises(ValueError, match=match):
        config.parse_scene(tables)
