"""The end-to-end benchmark runs the committed goal scenes, changing only threads and stepper."""

from benchmarks.bench_end_to_end import SCENES, STEPPER_KEYS, THREADS, scene_for_bench
from dnsdem.config import NumericsSection, load_scene
from validation.reference import DATA_DIR


def test_end_to_end_scenes_are_the_committed_ones_at_two_threads_and_dnsdem_s_stepper():
    defaults = {k: NumericsSection.__dataclass_fields__[k].default for k in STEPPER_KEYS}
    assert defaults == {"isolated_flight": "exact", "settled_agglomerates": "auto"}
    # the rigid crossing of settled agglomerates where it holds: at weak adhesion on the three
    # seeds of its own against the old step's three (case ablation, seeds_against_old_step)
    for seed in ("", "_seed2", "_seed3"):
        folder = f"dem_paper128_St5.8_Ad1.3{seed}_ablation_rigid_settled"
        assert (DATA_DIR / folder / "metadata.json").exists()
    for label, folder in SCENES.items():
        committed_scene = load_scene(DATA_DIR / folder / "scene.toml")
        committed = committed_scene.as_dict()
        bench_scene = scene_for_bench(label)
        bench = bench_scene.as_dict()
        assert committed["numerics"]["isolated_flight"] == "substeps"
        assert committed["numerics"]["settled_agglomerates"] == "soft"
        assert committed_scene.settled_stepping == "soft"
        assert bench_scene.settled_stepping == "rigid"
        assert bench["fluid"]["threads"] == THREADS
        for key, value in defaults.items():
            assert bench["numerics"][key] == value
        changed = {("fluid", "threads"), ("scene", "name")}
        changed |= {("numerics", key) for key in STEPPER_KEYS}
        for table, fields in committed.items():
            for key, value in fields.items():
                if (table, key) not in changed:
                    assert bench[table][key] == value, (folder, table, key)


def test_matrix_projection_prices_free_steps_by_the_interpolation_each_scene_uses():
    from benchmarks.bench_dem import matrix_projection
    from validation.matrix import SCENES

    base = matrix_projection(0.05, 2e-8, 2e-7, 1e-7)
    priced = matrix_projection(0.05, 2e-8, 2e-7, 1e-7, c_free_every_step=1e-6)
    every_step = [SCENES[s].config().numerics.interpolate_every == 1 for s in base["scene"]]
    assert any(every_step) and not all(every_step)
    moved = priced["particles_min"].to_numpy() > base["particles_min"].to_numpy()
    assert list(moved) == every_step
    assert (priced["fluid_min"] == base["fluid_min"]).all()
    # the matrix stepper's runs stepped every particle: the exact flight's cost does not enter
    assert matrix_projection(0.05, 0.0, 2e-7, 1e-7).equals(base)


def test_class_work_prices_isolated_and_rigidly_crossed_steps_as_exact(tmp_path, monkeypatch):
    import json

    import pytest

    import benchmarks.bench_dem as B

    def write(name, contact, counters, flight=None):
        numerics = {"dt_particle": 2.5e-4, "dt_collision": 6.25e-5}
        if flight:
            numerics["isolated_flight"] = flight
        scene = {"physics": {"contact": contact}, "numerics": numerics}
        (tmp_path / name).mkdir()
        meta = {"scene": scene, "counters": counters}
        (tmp_path / name / "metadata.json").write_text(json.dumps(meta))

    # 100 particle steps: 50 free (30 of them isolated), 10 rolled back (40 sub-steps of
    # dt_p/4), 40 in rigid bodies
    keys = ("particle_steps", "free_particle_steps", "collision_particle_substeps",
            "collision_pair_substeps", "isolated_particle_steps")  # fmt: skip
    write("soft", "jkr", dict(zip(keys, (100, 50, 40, 30, 30), strict=True)), "exact")
    write("stepped", "jkr", dict(zip(keys, (100, 90, 40, 30, 0), strict=True)))
    write("ghost", "ghost", dict(zip(keys, (100, 100, 0, 0, 0), strict=True)))
    monkeypatch.setattr(B, "DATA_DIR", tmp_path)
    assert B._class_work("soft") == (70.0, 30.0, 30.0, 6.25e-5)  # 30 isolated + 40 rigid
    assert B._class_work("stepped") == (0.0, 100.0, 30.0, 6.25e-5)
    assert B._class_work("ghost") == (0.0, 100.0, 0.0, 6.25e-5)
    assert B._class_work("ghost", isolated_share=0.25) == (25.0, 75.0, 0.0, 6.25e-5)
    assert B._isolated_share("soft") == pytest.approx(0.3)
    assert B._isolated_share("stepped") is None


def test_the_model_check_reads_the_recorded_walls_of_the_side_by_side_runs():
    import json

    import benchmarks.bench_dem as B
    from validation.reference import DATA_DIR

    costs = {"t_fluid": 0.1, "t_nb": 0.01, "t_sp": 0.02, "c_exact": 8e-8, "c_pair": 2.7e-7,
             "c_iso": 2.2e-7, "c_free": 9.7e-7, "c_indexed": 2e-7}  # fmt: skip
    check = B.model_check(B.matrix_variants(costs))
    assert len(check) == len(B.SIDE_BY_SIDE_RUNS)
    for r in check.itertuples():
        run = json.loads((DATA_DIR / f"dem_{r.run}" / "run.json").read_text())
        assert run["threads"] == 1
        assert r.measured_min == run["wall_time_s"] / 60.0
        assert r.model_min > 4000 * 0.13 / 60.0  # at least its fluid steps
        assert r.measured_over_model == r.measured_min / r.model_min


def test_schedule_wall_takes_the_tasks_in_order_on_the_first_free_worker():
    import pytest

    from benchmarks.bench_dem import schedule_wall

    assert schedule_wall([3.0, 2.0, 2.0, 1.0], 2) == 4.0
    assert schedule_wall([3.0, 2.0, 2.0, 1.0], 1) == 8.0
    assert schedule_wall([1.0, 1.0, 4.0], 2) == 5.0  # in order (longest first would give 4)
    assert schedule_wall([2.0], 3) == 2.0
    with pytest.raises(ValueError, match="workers"):
        schedule_wall([1.0], 0)


def test_the_matrix_spins_up_one_shared_field_with_its_averaging_steps():
    from benchmarks.bench_dem import matrix_spinups
    from validation.matrix import SCENES

    fluid = next(iter(SCENES.values())).config().fluid
    assert matrix_spinups() == [fluid.spinup_steps + fluid.average_steps]


def test_side_by_side_steps_start_every_process_before_waiting_and_read_their_last_line(
    monkeypatch,
):
    import json
    import subprocess

    import pytest

    import benchmarks.bench_dem as B

    started, waited = [], []

    class FakeProcess:
        def __init__(self, cmd, stdout, text, env):
            assert env["NUMBA_NUM_THREADS"] == "1" and cmd[-3] == "--scene-step"
            assert cmd[-1] == str(n_workers)  # the barrier waits for all of them
            self.k = len(started)
            self.returncode = 0
            started.append(self.k)

        def communicate(self):
            waited.append((self.k, len(started)))
            return "compiling\n" + json.dumps({"t_step": 0.1 * (self.k + 1)}) + "\n", None

    n_workers = 3
    monkeypatch.setattr(subprocess, "Popen", FakeProcess)
    assert B.side_by_side_steps(workers=3) == pytest.approx([0.1, 0.2, 0.3])
    assert all(n == 3 for _, n in waited)  # all three running before the first wait

    class Failing(FakeProcess):
        def communicate(self):
            self.returncode = 1
            return "", None

    n_workers = 2
    monkeypatch.setattr(subprocess, "Popen", Failing)
    with pytest.raises(RuntimeError, match="exit code 1"):
        B.side_by_side_steps(workers=2)


def test_the_barrier_waits_for_every_process(tmp_path):
    import pytest

    from benchmarks.bench_dem import _wait_for_all

    _wait_for_all(str(tmp_path), 1)
    assert len(list(tmp_path.glob("ready-*"))) == 1
    (tmp_path / "ready-other").touch()
    _wait_for_all(str(tmp_path), 2)  # this one and the other
    with pytest.raises(TimeoutError, match="fewer than 3 processes"):
        _wait_for_all(str(tmp_path), 3, timeout=0.05)


def test_slow_down_is_the_harmonic_mean_over_the_time_alone():
    import pytest

    from benchmarks.bench_dem import slow_down

    assert slow_down(1.0, [2.0, 2.0]) == pytest.approx(2.0)  # no gain from running two
    assert slow_down(1.0, [1.0, 1.0]) == pytest.approx(1.0)  # twice the throughput
    # rates 1/1 + 1/3 = 4/3 steps per second for two scenes: each 1.5x its time alone
    assert slow_down(1.0, [1.0, 3.0]) == pytest.approx(1.5)
