"""Fluid tracers (St_k → 0) counted as ghosts: motion along the streamlines of a frozen field,
Smoluchowski's shear collision rate (its analytic twin), the scene switches, and a DNS run that
writes the tables and resumes bit for bit."""

import json
import math

import numpy as np
import pandas as pd
import pytest

from dnsdem import config
from dnsdem.dem.events import EVENT_BROKEN, EVENT_FORMED
from dnsdem.dem.simulation import Simulation
from dnsdem.dem.state import ParticleState
from dnsdem.dem.tracers import TracerIntegrator
from dnsdem.interpolation import interpolate, interpolate_gradient

BOX = 2.0 * math.pi


def _shear_field(n: int, amplitude: float) -> np.ndarray:
    # u = (A sin y, 0, 0), ω = (0, 0, −A cos y): x-velocity constant along every streamline
    y = np.arange(n) * BOX / n
    f = np.zeros((6, n, n, n))
    f[0] = amplitude * np.sin(y)[None, :, None]
    f[5] = -amplitude * np.cos(y)[None, :, None]
    return f


def _tracers(x: np.ndarray, field: np.ndarray) -> ParticleState:
    u = interpolate(field, x)
    return ParticleState(x, u[:, :3].copy(), 0.5 * u[:, 3:].copy())


def test_tracers_follow_the_streamlines_of_the_frozen_field():
    field = _shear_field(16, 0.8)
    x0 = np.random.default_rng(3).uniform(0, BOX, (500, 3))
    ps = _tracers(x0.copy(), field)
    integ = TracerIntegrator(0.01, dt_fluid=0.05)
    pairs = integ.pairs(ps)
    u0 = interpolate(field, x0)[:, 0]  # depends on y only, and y does not change
    for k in range(10):
        pairs = integ.pairs(ps, pairs)
        integ.fluid_step(ps, pairs, field, 0.05 * k)
    expect = np.mod(x0[:, 0] + 0.5 * u0, BOX)
    np.testing.assert_allclose(ps.position[:, 1:], x0[:, 1:], atol=1e-12)
    gap = np.abs(ps.position[:, 0] - expect)
    assert np.all(np.minimum(gap, BOX - gap) < 1e-10)
    np.testing.assert_allclose(ps.velocity[:, 0], u0, atol=1e-12)
    np.testing.assert_allclose(ps.angular_velocity[:, 2], 0.5 * interpolate(field, x0)[:, 5])
    assert integ.counters.particle_steps == 5000 and integ.counters.wall_kernel > 0


def test_overlap_count_in_a_shear_is_smoluchowskis_rate():
    # β = (4/3)|S|R³ per pair in a linear shear (Smoluchowski); here S(y) = A cos y varies
    # slowly over R = 2r_p, so the rate is (4/3)R³⟨|∂u_x/∂y|⟩ of the interpolated field.
    n, r, amp, dt, steps = 20_000, 0.05, 1.0, 0.02, 150
    field = _shear_field(16, amp)
    x = np.random.default_rng(11).uniform(0, BOX, (n, 3))
    ps = _tracers(x, field)
    integ = TracerIntegrator(r, dt_fluid=dt)
    pairs = integ.pairs(ps)
    d = x[pairs.j] - x[pairs.i]
    d -= BOX * np.floor(d / BOX + 0.5)
    pairs.contact[np.sqrt((d * d).sum(axis=1)) < 2 * r] = 1  # steady state: uniform inside too
    formed = broken = 0
    for k in range(steps):
        pairs = integ.pairs(ps, pairs)
        b = integ.fluid_step(ps, pairs, field, k * dt)
        formed += int(np.sum(b.kind == EVENT_FORMED))
        broken += int(np.sum(b.kind == EVENT_BROKEN))
        assert np.all(b.normal_velocity[b.kind == EVENT_FORMED] >= 0.0)  # approaching pairs
    probe = np.random.default_rng(5).uniform(0, BOX, (4000, 3))
    shear = np.mean(np.abs(interpolate_gradient(field, probe)[:, 0, 1]))
    expect = 0.5 * n * (n / BOX**3) * (4.0 / 3.0) * (2 * r) ** 3 * shear * steps * dt
    assert abs(formed / expect - 1.0) < 0.08, (formed, expect)  # ~2 % counting noise
    assert abs(broken / expect - 1.0) < 0.1
    assert integ.counters.formations == formed and integ.next_event_id == formed


def test_tracer_speed_above_v_max_stops_the_run():
    from dnsdem.dem.integrator import IntegrationError

    field = _shear_field(16, 3.0)
    x = np.random.default_rng(1).uniform(0, BOX, (200, 3))
    ps = _tracers(x, field)
    integ = TracerIntegrator(0.01, dt_fluid=0.01, v_max=1.5)
    with pytest.raises(IntegrationError, match="v_max"):
        integ.fluid_step(ps, integ.pairs(ps), field, 0.0)


def test_tracer_scene_switches():
    sc = config.parse_scene({"physics": {"motion": "tracer"}})
    ph = sc.physics
    assert (ph.contact, ph.coupling, ph.lift, ph.lubrication) == ("ghost", "one-way", False, False)
    with pytest.raises(ValueError, match="contact = 'jkr'"):
        config.parse_scene({"physics": {"motion": "tracer", "contact": "jkr"}})
    with pytest.raises(ValueError, match="coupling = 'two-way'"):
        config.PhysicsSection(motion="tracer", contact="ghost", lift=False, lubrication=False)
    with pytest.raises(ValueError, match="motion"):
        config.PhysicsSection(motion="brownian")
    # τ_p does not bound dt_p for tracers (no drag is integrated)
    slow = {"scene": {"St_k": 0.01}, "numerics": {"dt_particle": 0.005}}
    with pytest.raises(ValueError, match="tau_p"):
        config.parse_scene(slow)
    assert config.parse_scene({**slow, "physics": {"motion": "tracer"}}).physics.motion == "tracer"


def _tracer_scene():
    return config.parse_scene({
        "scene": {"name": "tracers", "n_particles": 3000, "radius": 0.1, "t_end": 0.2,
                  "output_every": 0.1},
        "fluid": {"N": 16, "spinup_steps": 20, "average_steps": 0, "threads": 1},
        "physics": {"motion": "tracer"},
    })  # fmt: skip


def test_tracer_run_writes_the_ghost_tables_and_resumes_bit_identically(tmp_path):
    cache = tmp_path / "spinup"
    sc = _tracer_scene()
    full = Simulation(sc, tmp_path / "a", cache_dir=cache, progress=False).run()
    assert full.complete and full.collisions >= 1 and full.largest == 1
    Simulation(sc, tmp_path / "b", cache_dir=cache, progress=False).run(stop_after_steps=13)
    rest = Simulation(sc, tmp_path / "b", cache_dir=cache, progress=False).run()
    assert rest.summary == full.summary
    for name in ("collisions.parquet", "kernel.parquet", "pair_statistics.parquet"):
        assert (tmp_path / "a" / name).read_bytes() == (tmp_path / "b" / name).read_bytes()
    col = pd.read_parquet(tmp_path / "a" / "collisions.parquet")
    assert len(col) == full.collisions and np.all(col["v_cn"] >= 0)
    meta = json.loads((tmp_path / "a" / "metadata.json").read_text())
    assert meta["scene"]["physics"]["motion"] == "tracer" and math.isnan(
        meta["summary"]["sticking_fraction"]
    )
    assert meta["counters"]["collision_particle_substeps"] == 0


def test_a_checkpoint_without_a_later_scene_key_still_resumes():
    # checkpoints written before a key existed store no value for it: its default applies
    from dnsdem.dem.simulation import _physics_of

    sc = _tracer_scene().as_dict()
    inertial = config.parse_scene({**sc, "physics": {}}).as_dict()
    old = json.loads(json.dumps(inertial))
    del old["physics"]["motion"]
    assert _physics_of(old) == _physics_of(inertial)
    assert _physics_of(old) != _physics_of(sc)
    old["physics"]["unknown_key"] = 1  # not a scene of this version: never equal
    assert _physics_of(old) != _physics_of(inertial)
