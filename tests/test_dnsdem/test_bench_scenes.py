"""The end-to-end benchmark runs the committed goal scenes, changing only threads and stepper."""

from benchmarks.bench_end_to_end import SCENES, THREADS, scene_for_bench
from dnsdem.config import NumericsSection, load_scene
from validation.reference import DATA_DIR


def test_end_to_end_scenes_are_the_committed_ones_at_two_threads_and_the_default_stepper():
    default_flight = NumericsSection.__dataclass_fields__["isolated_flight"].default
    assert default_flight == "exact"
    for folder in SCENES.values():
        committed = load_scene(DATA_DIR / folder / "scene.toml").as_dict()
        bench = scene_for_bench(folder).as_dict()
        assert committed["numerics"]["isolated_flight"] == "substeps"
        assert bench["numerics"]["isolated_flight"] == default_flight
        assert bench["fluid"]["threads"] == THREADS
        for table, fields in committed.items():
            for key, value in fields.items():
                if (table, key) not in {
                    ("numerics", "isolated_flight"),
                    ("fluid", "threads"),
                    ("scene", "name"),
                }:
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
