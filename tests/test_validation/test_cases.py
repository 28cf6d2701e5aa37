"""Every validation case runs on the committed data and keeps its required checks."""

import json
import math

import numpy as np
import pytest

from smolagg.distribution import beta_of_kappa
from validation.__main__ import main
from validation.case import Check, markdown_table
from validation.cases import case_names, load_case
from validation.metrics import distribution_metrics, max_abs_relative_error
from validation.reference import load_run, paper_runs, smolagg_scene
from validation.report import markdown_to_html


@pytest.mark.parametrize("name", case_names())
def test_case_keeps_its_required_checks(name):
    mod = load_case(name)
    result = mod.run(mod.Settings(fast=True))
    assert result.checks, f"{name} checks nothing"
    failed = [(c.name, c.measured, c.describe_target()) for c in result.failed_required]
    assert not failed, failed
    assert result.figures and result.text


def test_check_statuses():
    assert Check("a", 10.5, 10.0, 0.1).status == "pass"
    assert Check("a", 12.0, 10.0, 0.1).status == "FAIL"
    assert Check("a", 12.0, 10.0, 0.1, required=False).status == "open"
    assert Check("a", 0.3, 0.0, 0.2, kind="at-most").status == "FAIL"
    assert Check("a", 1.2, 1.0, 0.25, kind="absolute").passed
    assert not Check("a", math.nan, 1.0, 0.25).passed
    with pytest.raises(ValueError, match="kind"):
        Check("a", 1.0, 1.0, 0.1, kind="bogus")


def test_metrics_recover_an_exact_exponential():
    """Analytic twin: n(A)/n0 = β(κ)e^{−A/κ} gives κ back from both estimators."""
    a = np.arange(1, 400)
    rows = np.array([beta_of_kappa(k) * np.exp(-a / k) for k in (0.3, 0.8, 1.5)])
    m = distribution_metrics(np.array([1.0, 2.0, 3.0]), rows)
    np.testing.assert_allclose(m["kappa_fit"], [0.3, 0.8, 1.5], rtol=1e-8)
    np.testing.assert_allclose(m["kappa_m0"], [0.3, 0.8, 1.5], rtol=1e-8)
    np.testing.assert_allclose(m["in_agglomerates"], 1 - rows[:, 0])
    assert max_abs_relative_error([1.1, 2.0, np.nan], [1.0, 2.0, 3.0]) == pytest.approx(0.1)


def test_reference_scene_keeps_gamma0_and_time_origin():
    for run in paper_runs():
        scene = smolagg_scene(run)
        g0_si = run.gamma0 * 1e-9 / 1e-4  # L0³/T0 → m³/s
        assert scene.saffman_turner_kernel == pytest.approx(g0_si, rel=1e-9)
        if run.contact != "ghost":
            assert scene.adhesion == pytest.approx(run.adhesion, rel=1e-9)
            assert scene.particles.density == pytest.approx(run.density, rel=1e-12)
            # the quoted St_k are rounded (12 stands for ρ_p = 160, St_k = 11.6)
            assert scene.stokes == pytest.approx(run.stokes, rel=0.04)
    with pytest.raises(FileNotFoundError, match="not a DNS-DEM run folder"):
        load_run("no_such_run")


def test_markdown_helpers():
    import pandas as pd

    text = "# T\n\nsome `code`\n\n" + markdown_table(pd.DataFrame({"a": [1.0], "b": ["x"]}))
    page = markdown_to_html(text)
    assert "<h1>T</h1>" in page and "<code>code</code>" in page
    assert "<td>1</td><td>x</td>" in page
    piped = markdown_table(pd.DataFrame({"check": ["⟨|w_r|⟩ vs ghost"], "v": [2.0]}))
    assert piped.splitlines()[2].count("|") - piped.splitlines()[2].count("\\|") == 3
    assert "<td>⟨|w_r|⟩ vs ghost</td><td>2</td>" in markdown_to_html(piped)


def test_validation_cli(tmp_path, capsys):
    assert main(["--out", str(tmp_path), "--fast", "table1_fluid", "fig6_theta"]) == 0
    md = (tmp_path / "report.md").read_text(encoding="utf-8")
    assert md.index("Pass/fail") < md.index("Table I")
    assert (tmp_path / "table1_fluid_deviation.png").exists()
    page = (tmp_path / "report.html").read_text(encoding="utf-8")
    assert "data:image/png;base64," in page and 'src="table1' not in page
    with pytest.raises(SystemExit) as e:
        main(["--out", str(tmp_path), "nonexistent"])
    assert e.value.code == 2
    assert "unknown case" in capsys.readouterr().err
    assert main(["cases"]) == 0


def test_shipped_calibration_refits_from_the_committed_data():
    from smolagg.calibration import load_kernel_calibration
    from validation.calibration import calibrate_stokes, calibration_runs

    cal = load_kernel_calibration()
    tab = cal.stokes_table
    runs = calibration_runs()
    # the highest sticking fraction; of ties (all stick) the lowest Ad
    assert runs[5.8] == "dem_paper128_St5.8_Ad64" and runs[12.0] == "dem_paper128_St12_Ad64"
    assert len(tab["stokes"]) == len(runs)
    for n, label in enumerate(sorted(runs)):
        c = calibrate_stokes(label)
        assert c.stokes == pytest.approx(tab["stokes"][n], abs=2e-6)
        assert c.fit.kernel_scale == pytest.approx(tab["kernel_scale"][n], abs=2e-6)
        assert c.fit.collision_radius_factor == pytest.approx(
            tab["collision_radius_factor"][n], abs=2e-6
        )
        assert c.velocity_factor == pytest.approx(tab["collision_velocity_factor"][n], abs=2e-6)
        assert c.gamma_shape == pytest.approx(tab["impact_gamma_shape"][n], abs=2e-6)
        np.testing.assert_allclose(
            c.gengamma_shapes,
            (tab["impact_gengamma_a"][n], tab["impact_gengamma_c"][n]),
            atol=2e-6,
        )
        assert c.fit.rms_log_residual < 0.1
        assert c.velocity_factor > 1.0
        if label < 1.0:
            # lubrication keeps weakly inertial particles apart: ~1/30 of the ZWW rate, and
            # many impacts creep in at almost no speed (a gamma shape well below 1)
            assert c.fit.kernel_scale < 0.1 and 0.1 < c.gamma_shape < 0.5
        else:
            assert 0.5 < c.fit.kernel_scale < 2.0 and 1.0 < c.gamma_shape < 3.0
        if label == 5.8:  # the top-level values are the paper scene's
            assert c.fit.kernel_scale == pytest.approx(cal.options["kernel_scale"], abs=2e-6)
            assert c.velocity_factor == pytest.approx(cal.collision_velocity_factor, abs=2e-6)
    from validation.calibration import ghost_runs, ingredient_table

    tab = ingredient_table([load_run(n) for n in ghost_runs()])
    assert cal.ingredient_options["g11_table"] == [tab["stokes"], tab["g11"]]
    assert cal.ingredient_options["velocity_table"] == [tab["stokes"], tab["velocity_ratio"]]


def test_impact_gamma_shape_fit_recovers_a_known_shape():
    import dataclasses

    import pandas as pd

    from validation.calibration import impact_gamma_shape

    run = load_run("dem_paper128_St5.8_Ad64")
    v = np.random.default_rng(2).gamma(2.5, 0.1, 20_000)
    fake = pd.DataFrame({"time": np.full(v.size, 5.0), "v_cn": v, "intra": False})

    class Fake:
        def primary_collisions(self, t_min):
            return fake

    assert impact_gamma_shape([Fake()]) == pytest.approx(2.5, rel=0.03)
    assert dataclasses.is_dataclass(run)


def test_calibration_fit_recovers_known_factors(monkeypatch):
    """Analytic twin: Γ(i, j) generated by the model with (c, k) = (1.2, 1.4) fits back."""
    import pandas as pd

    import validation.calibration as cal

    run = load_run(cal.calibration_runs()[5.8])
    ii, jj = np.triu_indices(4)
    synthetic = pd.DataFrame(
        {
            "i": ii + 1,
            "j": jj + 1,
            "collisions": 100,
            "dns": cal.model_ratio(run, ii + 1, jj + 1, 1.2, 1.4),
        }
    )
    monkeypatch.setattr(cal, "measured_kernel", lambda *a, **k: synthetic)
    fit = cal.fit_calibration([run])
    assert fit.kernel_scale == pytest.approx(1.2, rel=1e-6)
    assert fit.collision_radius_factor == pytest.approx(1.4, rel=1e-6)


def test_shipped_validation_summary_is_current():
    """smolagg's validated region and errors match a recomputation from the committed data."""
    from smolagg.validity import validation_summary
    from validation.ship import summary

    shipped, fresh = validation_summary(), summary()
    assert shipped["region"] == fresh["region"]
    assert len(shipped["errors"]) == len(fresh["errors"])
    for a, b in zip(shipped["errors"], fresh["errors"], strict=True):
        assert a["run"] == b["run"] and a["kernel"] == b["kernel"]
        assert a["err_kappa_fit"] == pytest.approx(b["err_kappa_fit"], abs=1e-5)


def test_reference_matrix_scenes_are_valid_and_refresh_cli(tmp_path, capsys):
    import json

    from validation.matrix import SCENES
    from validation.refresh import import_run, is_complete
    from validation.refresh import main as refresh

    assert len(SCENES) >= 20
    for s in SCENES.values():
        cfg = s.config()
        every = 1 if s.name.endswith("interpolate_every_step") else 20
        assert cfg.scene.name == s.name and cfg.numerics.interpolate_every == every
        if s.name.endswith("ghost"):
            assert cfg.physics.contact == "ghost" and not cfg.physics.lubrication
        if s.name.endswith("rigid"):
            assert cfg.physics.contact == "hit-and-stick" and not cfg.physics.lubrication
    assert SCENES["paper128_St5.8_Ad64_rigid"].config().scene.Ad == 64
    assert SCENES["paper128_St5.8_Ad13"].config().physics.stiffness_scale == 1 / 32
    assert refresh(["--list", "--data", str(tmp_path)]) == 0
    assert "missing" in capsys.readouterr().out
    for bad in (["no_such_scene"], [], ["--threads", "0", "paper128_St5.8_Ad13"]):
        with pytest.raises(SystemExit) as e:
            refresh(bad)
        assert e.value.code == 2
    # a finished run folder is imported whole, an unfinished one refused
    out = tmp_path / "out"
    out.mkdir()
    meta = {"time": 20.0, "scene": {"scene": {"t_end": 20.0}}}
    (out / "metadata.json").write_text(json.dumps(meta))
    (out / "kernel.parquet").write_bytes(b"x")
    scene = SCENES["paper128_St5.8_ghost"]
    dest = import_run(scene, out, tmp_path / "data", {"commit": "abc", "threads": 1})
    assert is_complete(dest) and (dest / "run.json").exists() and (dest / "scene.toml").exists()
    meta["time"] = 3.0
    (out / "metadata.json").write_text(json.dumps(meta))
    with pytest.raises(ValueError, match="not complete"):
        import_run(scene, out, tmp_path / "data", {})


def test_wall_time_of_a_resumed_run_sums_its_calls(tmp_path):
    import json

    from validation.refresh import record_call, wall_time_record

    log = tmp_path / "calls.jsonl"
    first = record_call(log, 1)
    log.write_text(log.read_text() + '{"start": "cut by a ki\n')  # a kill mid-write
    calls = record_call(log, 2)
    assert len(first) == 1 and [c["threads"] for c in calls] == [1, 2]
    assert calls[0]["commit"] == first[0]["commit"] and "UTC" in calls[1]["start"]

    meta = tmp_path / "metadata.json"
    meta.write_text(json.dumps({"counters": {"wall_steps": 3600.0}}))
    assert wall_time_record(900.0, meta, resumed=False) == {"wall_time_s": 900.0}
    rec = wall_time_record(900.04, meta, resumed=True)
    assert rec["wall_time_s"] == 3600.0 and rec["wall_time_this_call_s"] == 900.0
    # an older dnsdem's checkpoint counted nothing before this call: say so
    meta.write_text(json.dumps({"counters": {}}))
    rec = wall_time_record(900.0, meta, resumed=True)
    assert rec["wall_time_s"] == 900.0 and "not in this figure" in rec["wall_time_note"]


def test_scenes_of_one_fluid_field_need_one_spinup(tmp_path, monkeypatch):
    from dnsdem.dem.simulation import spinup_of
    from dnsdem.spinup import cache_path
    from validation.matrix import SCENES
    from validation.refresh import missing_spinups

    monkeypatch.setenv("DNSDEM_CACHE", str(tmp_path))
    names = ["paper128_St5.8_Ad13", "paper128_St12_Ad64", "paper128_St5.8_ghost"]
    need = missing_spinups([SCENES[n] for n in names])
    assert sorted(need) == sorted(names) and len(set(need.values())) == 1
    path = next(iter(need.values()))
    assert path == cache_path(*spinup_of(SCENES[names[0]].config())) and path.parent == tmp_path
    # another spin-up length is another field; a cached field or compute_spinup = false: none
    other = SCENES[names[0]].__class__(
        "x", "paper-St5.8-Ad13", {"fluid": {"spinup_steps": 4000}}, "test"
    )
    assert len(set(missing_spinups([SCENES[names[0]], other]).values())) == 2
    off = other.__class__("y", "paper-St5.8-Ad13", {"fluid": {"compute_spinup": False}}, "test")
    assert missing_spinups([off]) == {}
    path.write_bytes(b"")
    assert missing_spinups([SCENES[n] for n in names]) == {}


def test_rigid_comparison_is_zero_for_a_run_against_itself_and_fails_across_adhesion():
    from validation.cases.rigid_vs_jkr import Settings, compare

    runs = {r.adhesion: r for r in paper_runs(contacts=("jkr",))}
    row, checks = compare(runs[64.0], runs[64.0], Settings())
    assert (
        row["max_dev_kappa_m0"] == 0.0
        and row["gamma_over_gamma0_rigid"] == row["gamma_over_gamma0_jkr"]
    )
    assert not [c.name for c in checks if c.required and not c.passed]
    assert 0.0 < row["counting_noise_kappa"] < 0.05
    # Ad = 13 sticks 84 % of its collisions: far outside the counting noise of Ad = 64
    _, checks = compare(runs[13.0], runs[64.0], Settings())
    assert [c.name for c in checks if c.required and not c.passed]


def test_tracer_limit_measures_the_saffman_turner_ratio_and_fails_on_inertial_ghosts():
    from validation.cases.tracer_limit import measure, saffman_turner_radial_speed

    # (2/(15π))^{1/2} R/τ_η at R = 2, ε = ν = 1
    assert math.isclose(saffman_turner_radial_speed(1.0, 1.0, 1.0), 2 * (2 / (15 * math.pi)) ** 0.5)
    (ghost,) = [r for r in paper_runs() if r.contact == "ghost" and r.stokes == 5.8]
    row, checks = measure(ghost)
    # inertial ghosts at St_k = 5.8 collide ~10× more often than tracers: the check fails
    assert row["gamma_over_gamma0"] > 5 and not checks[0].passed and checks[1].passed
    assert 0 < row["counting_error"] < 0.02
    assert all(r.motion == "inertial" for r in paper_runs())


def as_seed(run, seed, like=None):
    """``run`` (or its scene copied from ``like``) labelled as particle seed ``seed``."""
    import dataclasses

    scene = json.loads(json.dumps((like or run).scene))
    scene["scene"]["seed"] = seed
    return dataclasses.replace(run, scene=scene)


def test_seed_spread_is_zero_for_copies_and_fails_for_different_scenes():
    from validation.cases.seed_spread import MIN_SEEDS, Settings, assess, ensembles

    runs = {r.adhesion: r for r in paper_runs(contacts=("jkr",))}

    copies = [as_seed(runs[13.0], s) for s in range(1, MIN_SEEDS + 1)]
    assert list(ensembles(copies)) == [(runs[13.0].stokes, 13.0, "jkr")]
    checks, table, sp = assess(copies, Settings(fast=True))
    assert len(table) == MIN_SEEDS and np.all(sp["relative"].abs().fillna(0) < 1e-12)
    assert all(c.passed for c in checks)
    # Ad = 64 posing as a second seed of Ad = 13: κ and Γ/Γ0 spread far beyond the noise
    mixed = [runs[13.0], as_seed(runs[64.0], 2, like=runs[13.0])]
    checks, _, _ = assess(mixed, Settings(fast=True))
    assert [c.status for c in checks] == ["open", "FAIL", "open"]


def test_reference_spread_is_the_ensembles_relative_spread():
    from validation.ensemble import reference_spread, seed_table

    runs = {r.adhesion: r for r in paper_runs(contacts=("jkr",))}

    assert reference_spread([runs[13.0]]) == {}  # one seed: no ensemble
    copies = [as_seed(runs[13.0], s) for s in (1, 2, 3)]
    same = reference_spread(copies)
    assert same["basis"].startswith("3 seeds of St_k = 5.8, Ad = 13")
    assert max(abs(same[k]) for k in ("kappa_fit", "kappa_m0", "agglomerated", "gamma")) < 1e-12
    # two different scenes posing as seeds: the spread is that of the two rows
    mixed = [runs[13.0], as_seed(runs[64.0], 2, like=runs[13.0])]
    sp = reference_spread(mixed)
    t = seed_table(mixed, fast=True)
    col = t["kappa_m0_t20"]
    assert sp["kappa_m0"] >= col.std(ddof=1) / col.mean() - 1e-12
    g = t["gamma_over_gamma0"]
    assert sp["gamma"] == pytest.approx(g.std(ddof=1) / g.mean(), rel=1e-12)
    # ensembles of as many seeds: the Ad = 13 one, whichever comes first
    weak = [as_seed(runs[1.3], s) for s in (1, 2, 3)]
    for order in (weak + copies, copies + weak):
        assert reference_spread(order)["basis"].startswith("3 seeds of St_k = 5.8, Ad = 13")
    assert reference_spread(weak + copies[:2])["basis"].startswith(
        "3 seeds of St_k = 5.8, Ad = 1.3"
    )


def test_ablation_scenes_change_one_switch_each():
    import dataclasses

    from validation.matrix import ABLATIONS, SCENES

    base = dataclasses.asdict(SCENES["paper128_St5.8_Ad13"].config())
    for switch, (_, extra) in ABLATIONS.items():
        cfg = dataclasses.asdict(SCENES[f"paper128_St5.8_Ad13_ablation_{switch}"].config())
        changed = {
            (sec, key)
            for sec, values in cfg.items()
            if isinstance(values, dict)
            for key, v in values.items()
            if v != base[sec][key] and key != "name"
        }
        wanted = {(sec, key) for sec, values in extra.items() for key in values}
        assert changed and changed <= wanted, (switch, changed)


def test_the_matrix_keeps_one_stepper_and_every_committed_run_records_its_own():
    import tomllib

    from validation.matrix import MATRIX_FLIGHT, MATRIX_SETTLED, SCENES
    from validation.reference import DATA_DIR

    for name, scene in SCENES.items():
        cfg = scene.config()
        num = cfg.numerics
        exact = name.endswith(("_exact_flight", "_rigid_settled"))
        assert num.isolated_flight == ("exact" if exact else MATRIX_FLIGHT), name
        rigid = "rigid" if name.endswith("_rigid_settled") else MATRIX_SETTLED
        assert num.settled_agglomerates == rigid, name
        assert cfg.settled_stepping == rigid, name
    for path in sorted(DATA_DIR.glob("dem_*/scene.toml")):
        with open(path, "rb") as fh:
            numerics = tomllib.load(fh)["numerics"]
        assert numerics["isolated_flight"] in ("substeps", "exact"), path
        assert numerics["settled_agglomerates"] in ("soft", "rigid"), path


def test_shortcut_checks_on_further_bases_change_only_the_switch():
    import dataclasses

    from validation.matrix import ABLATIONS, SCENES, SHORTCUT_CHECKS

    for switch, bases in SHORTCUT_CHECKS.items():
        for st, ad in bases:
            base = dataclasses.asdict(SCENES[f"paper128_St{st:g}_Ad{ad:g}"].config())
            cfg = dataclasses.asdict(
                SCENES[f"paper128_St{st:g}_Ad{ad:g}_ablation_{switch}"].config()
            )
            changed = {
                (sec, key, v)
                for sec, values in cfg.items()
                if isinstance(values, dict)
                for key, v in values.items()
                if v != base[sec][key] and key != "name"
            }
            wanted = {
                (s, k, v) for s, values in ABLATIONS[switch][1].items() for k, v in values.items()
            }
            assert changed == wanted, (switch, ad, changed)


def test_ablation_sigma_on_another_base_is_the_relative_spread():
    import pandas as pd

    from validation.cases import ablation

    noise = pd.Series({q: 0.1 for q in ablation.QUANTITIES})
    ensemble_row = pd.Series({q: 2.0 for q in ablation.QUANTITIES})
    base_row = pd.Series({q: 0.5 for q in ablation.QUANTITIES})
    sigma = ablation._scaled_noise(noise, ensemble_row, base_row)
    assert sigma.to_numpy() == pytest.approx(0.025)  # 5 % of the other base's value
    assert (
        ablation._label({"switch": "exact_flight", "adhesion": 64.0}) == "exact flight at Ad = 64"
    )
    assert ablation._label({"switch": "exact_flight", "adhesion": 13.0}) == "exact flight"
    assert ablation._against({"switch": "exact_flight"}) == "the base run"
    assert ablation._against({"switch": "hit_and_stick_exact_flight"}) == "the hit and stick run"
    assert ablation._refresh_name("exact_flight", (5.8, 1.3)) == (
        "paper128_St5.8_Ad1.3_ablation_exact_flight"
    )


def test_ablation_sigma_on_another_base_is_its_own_ensemble_once_committed(monkeypatch):
    import pandas as pd

    from validation.cases import ablation

    noise = pd.Series({q: 0.1 for q in ablation.QUANTITIES})
    ensemble_row = pd.Series({q: 2.0 for q in ablation.QUANTITIES})
    base_row = pd.Series({q: 0.5 for q in ablation.QUANTITIES})
    weak = (5.8, 1.3)
    monkeypatch.setattr(ablation, "ensembles", lambda: {})
    sigma, source = ablation._noise_for(weak, noise, ensemble_row, base_row, {}, True)
    assert sigma.to_numpy() == pytest.approx(0.025) and source.endswith("scaled")
    # the Ad = 13 seeds posing as an ensemble at Ad = 1.3: their own spread, unscaled
    monkeypatch.undo()
    group = ablation.ensembles()[(*ablation.ABLATION_BASE, "jkr")]
    _, own13 = ablation._base_and_noise(True)
    monkeypatch.setattr(ablation, "ensembles", lambda: {(*weak, "jkr"): group})
    sigma, source = ablation._noise_for(weak, noise, ensemble_row, base_row, {}, True)
    assert source == "seeds at Ad = 1.3"
    assert sigma["gamma_over_gamma0"] == pytest.approx(own13["gamma_over_gamma0"])
    same, source = ablation._noise_for(
        ablation.ABLATION_BASE, noise, ensemble_row, base_row, {}, True
    )
    assert same is noise and source == "seeds at Ad = 13"


def test_shortcuts_against_the_old_step_in_the_seed_spread_of_their_scene():
    from validation.cases import ablation

    base = ablation.ABLATION_BASE
    # another seed posing as the exact flight: within its ensemble's spread; a different
    # scene posing as the rigid crossing: far out
    variants = {
        ("exact_flight", base): load_run("dem_paper128_St5.8_Ad13_seed2"),
        ("rigid_settled", base): load_run("dem_paper128_St5.8_Ad64"),
    }
    rows, checks = ablation.against_old_step(variants, fast=True)
    by_name = {c.name.split(" against")[0]: c for c in checks}
    assert by_name["exact flight"].passed and not by_name["rigid settled"].passed
    assert [r["seeds"] for r in rows] == [3, 3]
    row = rows[0]
    assert row["kappa_fit_t20_sigmas"] == pytest.approx(
        (row["kappa_fit_t20"] - row["kappa_fit_t20_old"]) / row["kappa_fit_t20_sigma"]
    )
    # scenes without the run or the seeds stay open
    assert all("committed" in c.name for n, c in by_name.items() if "Ad = " in n)
    _, checks = ablation.against_old_step(variants, fast=True, min_seeds=4)
    assert all("committed" in c.name for c in checks)
    # seeds that agree exactly (every collision sticks): no change is 0σ, any change is out
    assert ablation._in_sigmas(0.0, 0.0) == 0.0
    assert ablation._in_sigmas(-1e-3, 0.0) == -math.inf
    assert ablation._in_sigmas(0.2, 0.1) == pytest.approx(2.0)


def test_shortcut_seeds_against_the_old_step_seeds_in_the_standard_error():
    from validation.cases import ablation

    weak = (5.8, 1.3)
    (switch,) = [k for k, v in ablation.SHORTCUT_SEEDS.items() if weak in v]
    old = [load_run(f"dem_paper128_St5.8_Ad1.3{s}") for s in ("", "_seed2", "_seed3")]
    other = [load_run(f"dem_paper128_St5.8_Ad13{s}") for s in ("", "_seed2", "_seed3")]
    # the old step's own seeds posing as the shortcut's: no difference at all
    rows, checks = ablation.seeds_against_old_step(True, shortcut_runs={(switch, weak): old})
    (row,) = rows
    assert checks[0].passed and row["seeds"] == row["seeds_old"] == 3
    assert row["gamma_over_gamma0_ses"] == 0.0 and row["gamma_over_gamma0_se"] > 0
    # another scene's seeds: far out; the standard error is Welch's
    rows, checks = ablation.seeds_against_old_step(True, shortcut_runs={(switch, weak): other})
    (row,) = rows
    assert not checks[0].passed
    new = ablation.seed_table(other, fast=True)["sticking"]
    ref = ablation.seed_table(old, fast=True)["sticking"]
    se = math.sqrt(new.var(ddof=1) / 3 + ref.var(ddof=1) / 3)
    assert row["sticking_ses"] == pytest.approx((new.mean() - ref.mean()) / se)
    # too few seeds: an open check, no row
    rows, checks = ablation.seeds_against_old_step(True, shortcut_runs={(switch, weak): other[:2]})
    assert rows == [] and "3 seeds each committed" in checks[0].name


def test_ablation_measures_changes_in_seed_sigmas_and_sees_a_different_scene():
    import dataclasses

    from validation.cases import ablation
    from validation.cases.seed_spread import seed_table

    base, noise = ablation._base_and_noise(fast=True)
    assert base.seed == 1 and noise["gamma_over_gamma0"] > 0
    base_row = seed_table([base], fast=True).iloc[0]
    name = "dem_paper128_St5.8_Ad13_ablation_no_lift"
    # another seed of the base scene posing as an ablation: within the seed spread
    twin = dataclasses.replace(load_run("dem_paper128_St5.8_Ad13_seed2"), name=name)
    row = ablation.compare(twin, base_row, base.wall_time, noise, fast=True)
    assert row["switch"] == "no_lift" and twin.ablation == "no_lift"
    assert abs(row["gamma_over_gamma0_sigmas"]) < 3 and abs(row["kappa_m0_t20_sigmas"]) < 3
    # Ad = 64 posing as one: κ far outside it
    strong = dataclasses.replace(load_run("dem_paper128_St5.8_Ad64"), name=name)
    row = ablation.compare(strong, base_row, base.wall_time, noise, fast=True)
    assert abs(row["kappa_m0_t20_sigmas"]) > 3
    assert all(not r.ablation for r in paper_runs())


def test_fluid_history_is_read_where_a_run_recorded_it(tmp_path):
    import shutil

    import pandas as pd

    from validation.reference import DATA_DIR

    name = "dem_paper128_St5.8_Ad64"
    assert load_run(name).fluid_history() is None  # made before dnsdem recorded it
    shutil.copytree(DATA_DIR / name, tmp_path / name)
    table = pd.DataFrame(
        {"time": [0.0, 1.0], "epsilon": [0.0105, 0.0099], "u_rms": [0.28, 0.27]}
    ).assign(epsilon_over_start=lambda f: f["epsilon"] / 0.0105)
    table.to_parquet(tmp_path / name / "fluid_history.parquet", index=False)
    got = load_run(name, tmp_path).fluid_history()
    pd.testing.assert_frame_equal(got, table)


def _markers_inside_axes(fig):
    # the number of marker points drawn, asserting that each lies inside its axes
    drawn = 0
    for ax in fig.axes:
        (x0, x1), (y0, y1) = ax.get_xlim(), ax.get_ylim()
        for line in ax.get_lines():
            if line.get_linestyle() not in ("None", ""):
                continue  # the reference lines
            for x, y in zip(*(np.asarray(a, float) for a in line.get_data()), strict=True):
                assert x0 <= x <= x1 and y0 <= y <= y1, (x, y, ax.get_xlim(), ax.get_ylim())
                drawn += 1
    return drawn


def test_error_runtime_figures_hold_every_point():
    import pandas as pd

    from validation.cases.error_vs_runtime import error_runtime_figure, summary_figure

    rows = [
        {"run": run, "kernel": kernel, "theta_source": src, "N": n,
         "smolagg_s": s, "err_kappa_fit": e, "dnsdem_s": wall}
        for run, wall in [("a", 3000.0), ("b", 7000.0)]
        for kernel, src in [("calibrated", "headon-gamma+breakage"), ("a-priori", "eq21-apriori")]
        for n, s, e in [(50, 0.004, 0.002), (200, 0.03, 0.12), (50, 0.2, 5.3), (200, 0.9, 0.0)]
    ]  # fmt: skip
    frame = pd.DataFrame(rows)
    assert _markers_inside_axes(error_runtime_figure(frame, {"kappa_fit": 0.062})) == 16
    # per run and model its N = 50 points, and the two DNS-DEM runs
    assert _markers_inside_axes(summary_figure(frame, {"kappa_fit": 0.062})) == 8 + 2


def test_wall_time_of_a_run_leaves_out_the_time_its_process_was_stopped(tmp_path):
    import json

    from validation.reference import ReferenceRun

    run = ReferenceRun("run", tmp_path, {}, {"wall_time_last_call": 100.0})
    assert run.wall_time == 100.0
    (tmp_path / "run.json").write_text(json.dumps({"wall_time_s": 6547.9}))
    assert run.wall_time == 6547.9
    (tmp_path / "run.json").write_text(json.dumps({"wall_time_s": 6547.9, "paused_s": 2684.0}))
    assert run.wall_time == pytest.approx(3863.9)
