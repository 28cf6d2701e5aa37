"""The end-to-end benchmark runs the committed goal scenes, changing only threads and stepper."""

from benchmarks.bench_end_to_end import SCENES, STEPPERS, THREADS, scene_for_bench
from dnsdem.config import NumericsSection, load_scene
from validation.reference import DATA_DIR


def test_end_to_end_scenes_are_the_committed_ones_at_two_threads_and_the_bench_stepper():
    default_flight = NumericsSection.__dataclass_fields__["isolated_flight"].default
    assert default_flight == "exact"
    assert set(STEPPERS) == set(SCENES)
    # the rigid crossing of settled agglomerates where it holds: at weak adhesion on the three
    # seeds of its own against the old step's three (case ablation, seeds_against_old_step)
    for label in SCENES:
        assert STEPPERS[label] == {"settled_agglomerates": "rigid"}
    for seed in ("", "_seed2", "_seed3"):
        folder = f"dem_paper128_St5.8_Ad1.3{seed}_ablation_rigid_settled"
        assert (DATA_DIR / folder / "metadata.json").exists()
    for label, folder in SCENES.items():
        committed = load_scene(DATA_DIR / folder / "scene.toml").as_dict()
        bench = scene_for_bench(label).as_dict()
        assert committed["numerics"]["isolated_flight"] == "substeps"
        assert bench["numerics"]["isolated_flight"] == default_flight
        assert bench["fluid"]["threads"] == THREADS
        assert committed["numerics"]["settled_agglomerates"] == "soft"
        for key, value in STEPPERS[label].items():
            assert bench["numerics"][key] == value
        changed = {("numerics", "isolated_flight"), ("fluid", "threads"), ("scene", "name")}
        changed |= {("numerics", key) for key in STEPPERS[label]}
        for table, fields in committed.items():
            for key, value in fields.items():
                if (table, key) not in changed:
                    assert bench[table][key] == value, (folder, table, key)


def test_matrix_projection_prices_free_steps_by_the_interpolation_each_scene_uses():
    from benchmarks.bench_dem import matrix_projection
    from validation.matrix import SCENES

    base = matrix_projection(0.05, 2e-7, 1e-7)
    priced = matrix_projection(0.05, 2e-7, 1e-7, c_free_every_step=1e-6)
    every_step = [SCENES[s].config().numerics.interpolate_every == 1 for s in base["scene"]]
    assert any(every_step) and not all(every_step)
    moved = priced["particles_min"].to_numpy() > base["particles_min"].to_numpy()
    assert list(moved) == every_step
    assert (priced["fluid_min"] == base["fluid_min"]).all()


def test_class_work_counts_rigidly_crossed_agglomerate_steps_as_free_steps(tmp_path, monkeypatch):
    import json

    import benchmarks.bench_dem as B

    def write(name, contact, counters):
        scene = {"physics": {"contact": contact},
                 "numerics": {"dt_particle": 2.5e-4, "dt_collision": 6.25e-5}}  # fmt: skip
        (tmp_path / name).mkdir()
        meta = {"scene": scene, "counters": counters}
        (tmp_path / name / "metadata.json").write_text(json.dumps(meta))

    # 100 particle steps: 50 free, 10 rolled back (40 sub-steps of dt_p/4), 40 in rigid bodies
    keys = ("particle_steps", "free_particle_steps", "collision_particle_substeps",
            "collision_pair_substeps")  # fmt: skip
    write("soft", "jkr", dict(zip(keys, (100, 50, 40, 30), strict=True)))
    write("ghost", "ghost", dict(zip(keys, (100, 100, 0, 0), strict=True)))
    monkeypatch.setattr(B, "DATA_DIR", tmp_path)
    assert B._class_work("soft") == (90.0, 30.0, 6.25e-5)
    assert B._class_work("ghost") == (100.0, 0.0, 6.25e-5)
