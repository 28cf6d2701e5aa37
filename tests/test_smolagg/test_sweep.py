"""Design sweeps: sweep files, parameters, design matrices, the Sobol estimators against
analytic functions, serial sweeps with resume, the report and the command line."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pandas as pd
import pytest

from smolagg.design import DesignInputs
from smolagg.params import Turbulence
from smolagg.sweep import Parameter, SweepSpec, apply_parameters, read_results, run_sweep
from smolagg.sweep.analysis import output_quantiles, saltelli_indices, sobol_indices
from smolagg.sweep.cli import main
from smolagg.sweep.engine import choose_batch_size, sweep_frame_equal
from smolagg.sweep.report import write_report
from smolagg.sweep.spec import saltelli_unit_sample
from smolagg.sweep.store import SweepStore

SMALL_RUN = {"preset": "paper", "Ad": 13.0, "run": {"sizes": 10}}
OUTPUTS = {"quantities": ["kappa", "theta"], "times": [1.0e-3, 2.0e-3], "solver_error": False}


def small_spec(**changes) -> SweepSpec:
    data = {
        "name": "small",
        "base": SMALL_RUN,
        "sample": {"method": "grid"},
        "parameters": {
            "particles.surface_energy": {"values": [0.02, 0.4]},
            "scene.number_density": {"range": [1e11, 2e11], "num": 3},
        },
        "outputs": OUTPUTS,
    }
    data.update(changes)
    return SweepSpec.from_mapping(data)


# -- parameters -------------------------------------------------------------------------------
def test_apply_parameters_sets_each_table():
    base = DesignInputs.paper()
    out = apply_parameters(
        base,
        {
            "particles.surface_energy": 0.1,
            "turbulence.dissipation_rate": 2.0e4,
            "scene.number_density": 3e11,
            "kernel.accel_factor": 3.0,
            "kernel.chi": 1.5,
            "run.sizes": 19.6,
            "run.theta": 0.5,
        },
    )
    assert out.scene.particles.surface_energy == 0.1
    assert out.scene.turbulence.dissipation_rate == 2.0e4
    assert out.scene.turbulence.u_rms == base.scene.turbulence.u_rms  # u′ kept
    assert out.scene.number_density == 3e11
    assert out.kernel_options == {"accel_factor": 3.0}
    assert out.chi == 1.5 and out.sizes == 20 and out.theta == 0.5
    assert base.scene.particles.surface_energy != 0.1  # frozen inputs are not changed


def test_apply_parameters_re_lambda_and_viscosity():
    base = DesignInputs.paper()
    out = apply_parameters(base, {"turbulence.re_lambda": 60.0})
    t = base.scene.turbulence
    expected = Turbulence.from_re_lambda(
        60.0, t.dissipation_rate, t.kinematic_viscosity, t.integral_time
    )
    assert out.scene.turbulence == expected
    assert out.scene.turbulence.re_lambda == pytest.approx(60.0, rel=1e-12)
    thick = apply_parameters(base, {"fluid.dynamic_viscosity": 2e-5})
    assert thick.scene.turbulence.kinematic_viscosity == pytest.approx(2e-5 / 1.0, rel=1e-12)


@pytest.mark.parametrize(
    "name", ["particles.colour", "radius", "run.snapshot_times", "run.n_times", "bogus.x"]
)
def test_unknown_or_fixed_parameter_names(name):
    with pytest.raises(ValueError, match="parameter"):
        apply_parameters(DesignInputs.paper(), {name: 1.0})


def test_distributions_map_the_unit_interval():
    u = np.array([0.1, 0.5, 0.9])
    p = Parameter("particles.damping", range=(0.1, 0.3))
    assert p.from_unit(u) == pytest.approx([0.12, 0.2, 0.28], rel=1e-12)
    lu = Parameter("particles.youngs_modulus", distribution="loguniform", range=(1e7, 1e9))
    assert lu.from_unit(np.array([0.5]))[0] == pytest.approx(1e8, rel=1e-12)
    ln = Parameter("scene.number_density", distribution="lognormal", median=1e11, sigma=0.5)
    assert ln.from_unit(np.array([0.5]))[0] == pytest.approx(1e11, rel=1e-12)
    # the 84 % point of a lognormal is one sigma above the median in ln x
    assert np.log(ln.from_unit(np.array([0.8413447460685429]))[0] / 1e11) == pytest.approx(0.5)
    tn = Parameter("particles.damping", distribution="normal", mean=0.2, std=0.1, range=(0, 1))
    assert np.all(tn.from_unit(np.array([1e-12, 1 - 1e-12])) >= 0)
    tri = Parameter("particles.damping", distribution="triangular", range=(0, 1), mode=1.0)
    assert tri.from_unit(np.array([0.25]))[0] == pytest.approx(0.5)  # CDF x² on [0, 1]


@pytest.mark.parametrize(
    ("entry", "match"),
    [
        ({"range": [1.0, 0.5]}, "low < high"),
        ({"distribution": "cauchy", "range": [0, 1]}, "distribution must be one of"),
        ({"distribution": "loguniform", "range": [0, 1]}, "low > 0"),
        ({"distribution": "normal", "mean": 0.2}, "normal needs mean and std"),
        ({"distribution": "lognormal", "median": -1, "sigma": 1}, "median > 0"),
        ({"range": [0, 1], "bins": 3}, "unknown key"),
        ({"range": [0, 1, 2]}, r"range must be \[low, high\]"),
    ],
)
def test_bad_parameter_entries(entry, match):
    with pytest.raises(ValueError, match=match):
        Parameter.from_mapping("particles.damping", entry).frozen()


# -- sweep files and design matrices --------------------------------------------------------
def test_grid_design_matrix():
    spec = small_spec()
    design = spec.design_matrix()
    assert spec.n_points == 6 and len(design) == 6
    assert list(design.columns) == ["point_id", "particles.surface_energy", "scene.number_density"]
    assert design["point_id"].tolist() == list(range(6))
    assert sorted(set(design["scene.number_density"])) == pytest.approx([1e11, 1.5e11, 2e11])
    assert len(design.drop(columns="point_id").drop_duplicates()) == 6


@pytest.mark.parametrize("method", ["sobol", "lhs"])
def test_sampled_design_matrix_follows_the_distributions(method):
    spec = small_spec(
        sample={"method": method, "n": 256, "seed": 3},
        parameters={
            "particles.damping": {"range": [0.1, 0.3]},
            "particles.youngs_modulus": {"distribution": "loguniform", "range": [1e7, 1e9]},
        },
    )
    d = spec.design_matrix()
    assert len(d) == 256
    a = d["particles.damping"].to_numpy()
    assert a.min() >= 0.1 and a.max() <= 0.3
    # a quasi-random or stratified sample fills each decile almost exactly
    counts = np.histogram(a, bins=np.linspace(0.1, 0.3, 11))[0]
    assert counts.min() >= 20 and counts.max() <= 32
    logs = np.log10(d["particles.youngs_modulus"].to_numpy())
    assert np.median(logs) == pytest.approx(8.0, abs=0.05)
    again = spec.design_matrix()
    pd.testing.assert_frame_equal(d, again)  # seeded


def test_saltelli_arrangement():
    d, n = 3, 8
    u = saltelli_unit_sample(d, n, seed=2)
    blocks = u.reshape(n, d + 2, d)
    a, b = blocks[:, 0], blocks[:, -1]
    for k in range(d):
        ab = blocks[:, 1 + k]
        assert np.array_equal(ab[:, k], b[:, k])
        others = [j for j in range(d) if j != k]
        assert np.array_equal(ab[:, others], a[:, others])
    assert not np.array_equal(a, b)
    with pytest.raises(ValueError, match="power of 2"):
        saltelli_unit_sample(d, 12)


def ishigami(x: np.ndarray, a: float = 7.0, b: float = 0.1) -> np.ndarray:
    return np.sin(x[:, 0]) + a * np.sin(x[:, 1]) ** 2 + b * x[:, 2] ** 4 * np.sin(x[:, 0])


def ishigami_indices(a: float = 7.0, b: float = 0.1):
    """Exact Sobol indices of the Ishigami function on [−π, π]³."""
    pi = math.pi
    v1 = 0.5 * (1 + b * pi**4 / 5) ** 2
    v2 = a**2 / 8
    v13 = 8 * b**2 * pi**8 / 225
    v = v1 + v2 + v13
    return np.array([v1, v2, 0.0]) / v, np.array([v1 + v13, v2, v13]) / v


def test_sobol_indices_of_the_ishigami_function():
    names = ["x1", "x2", "x3"]
    u = saltelli_unit_sample(3, 2048, seed=5)
    y = ishigami(-math.pi + 2 * math.pi * u)
    si = saltelli_indices(y, names, resamples=200, seed=1)
    s1, st = ishigami_indices()
    assert si["S1"].to_numpy() == pytest.approx(s1, abs=0.03)
    assert si["ST"].to_numpy() == pytest.approx(st, abs=0.03)
    # the confidence half-widths are positive and cover the exact values (with slack 1.5)
    for est, conf, exact in ((si.S1, si.S1_conf, s1), (si.ST, si.ST_conf, st)):
        assert np.all(conf > 0)
        assert np.all(np.abs(est - exact) <= 1.5 * conf + 0.01)


def test_sobol_indices_of_an_additive_model():
    c = np.array([1.0, 2.0, 0.0, 0.5])
    u = saltelli_unit_sample(4, 1024, seed=0)
    si = saltelli_indices(u @ c, ["a", "b", "c", "d"], seed=0)
    exact = c**2 / np.sum(c**2)  # uniform inputs: V_i = c_i²/12
    assert si["S1"].to_numpy() == pytest.approx(exact, abs=0.02)
    assert si["ST"].to_numpy() == pytest.approx(exact, abs=0.02)
    const = saltelli_indices(np.ones(6 * 8), ["a", "b", "c", "d"])
    assert const["S1"].isna().all() and set(const["note"]) == {"constant over the sample"}
    assert set(si["note"]) == {""}
    gelled = u @ c
    gelled[[3, 17]] = np.nan  # e.g. κ once a scene has gelled
    undefined = saltelli_indices(gelled, ["a", "b", "c", "d"])
    assert undefined["ST"].isna().all()
    assert set(undefined["note"]) == {f"not defined at 2 of {gelled.size} points"}


@pytest.mark.parametrize(
    ("changes", "match"),
    [
        ({"colour": 1}, "unknown table"),
        ({"sample": {"method": "random"}}, "sample.method"),
        ({"sample": {"method": "sobol"}}, "sample.n"),
        ({"sample": {"method": "saltelli", "n": 100}}, "power of 2"),
        ({"sample": {"method": "lhs", "n": 8.5}}, "sample.n"),
        ({"sample": {"method": "lhs", "n": 8, "seed": -1}}, "sample.seed"),
        ({"outputs": {"solver_error": "yes"}}, "solver_error"),
        ({"sample": {"method": "grid", "size": 3}}, r"unknown key\(s\) in \[sample\]"),
        ({"parameters": {}}, "at least one"),
        ({"parameters": {"particles.damping": {"range": [0, 1]}}}, "a grid needs"),
        ({"outputs": {"times": [3e-3]}}, "t_end"),
        ({"outputs": {"times": [2e-3, 1e-3]}}, "increasing"),
        ({"outputs": {"quantities": ["kappa", "velocity"]}}, "outputs.quantities"),
        ({"base": {"preset": "paper", "colour": {}}}, r"unknown key\(s\) in \[base\]"),
        ({"base": {"Ad": 13}}, "go with preset"),
        ({"base": {"preset": "mine"}}, "preset must be"),
        ({"base": {"preset": "paper", "run": {"snapshot_times": [1e-3]}}}, "set by the sweep"),
        (
            {"parameters": {"scene.number_density": {"values": [-1.0, 1e11]}}},
            "number_density",
        ),
    ],
)
def test_bad_sweep_files(changes, match):
    with pytest.raises(ValueError, match=match):
        small_spec(**changes)


def test_sweep_file_with_scene_file(tmp_path):
    (tmp_path / "scene.toml").write_text(
        "[particles]\nradius = 1.0e-5\ndensity = 80.0\nsurface_energy = 0.08\n[run]\nsizes = 12\n"
    )
    (tmp_path / "s.toml").write_text(
        '[base]\nscene_file = "scene.toml"\n[base.particles]\ndamping = 0.25\n'
        '[sample]\nmethod = "lhs"\nn = 4\n'
        '[parameters]\n"particles.surface_energy" = { range = [0.05, 0.1] }\n'
        "[outputs]\ntimes = [1.0e-3]\n"
    )
    spec = SweepSpec.from_toml(tmp_path / "s.toml")
    assert spec.name == "s" and spec.n_points == 4
    assert spec.base.sizes == 12 and spec.base.scene.particles.damping == 0.25
    assert spec.design_base().snapshot_times == (1.0e-3,)
    assert spec.outputs.columns == [
        "theta",
        "kappa@0.001s",
        "fraction_in_agglomerates@0.001s",
        "mean_size@0.001s",
    ]


def test_example_sweep_files_parse():
    from pathlib import Path

    examples = Path(__file__).resolve().parents[2] / "examples"
    paper = SweepSpec.from_toml(examples / "sweep_paper.toml")
    engineer = SweepSpec.from_toml(examples / "sweep_engineer.toml")
    assert paper.n_points == engineer.n_points == 128 * (5 + 2)
    # the engineer's sweep varies the engineer's own scene file
    scene = DesignInputs.from_toml(examples / "engineer_scene.toml")
    assert engineer.base.scene == scene.scene and engineer.base.t_end == scene.t_end == 10.0
    assert engineer.design_base().snapshot_times == (0.1, 1.0, 10.0)
    assert (engineer.base.rtol, engineer.base.atol, engineer.base.solver) == (
        1e-6,
        1e-10,
        "sectional",
    )


def test_engineer_sweep_tolerance_keeps_the_outputs():
    """The engineer sweep's looser tolerance and direct sectional solve (its comments):
    outputs within 1e-4 of the design call's defaults (rtol 1e-8, solver "auto"), solver
    errors below 1e-4."""
    import dataclasses
    from pathlib import Path

    from smolagg.sweep.evaluate import evaluate_batch

    spec = SweepSpec.from_toml(Path(__file__).resolve().parents[2] / "examples/sweep_engineer.toml")
    design = spec.design_matrix().iloc[[0, 3]]
    names, outputs = spec.names, spec.outputs
    ids, values = design["point_id"].to_numpy(), design[names].to_numpy()
    loose = evaluate_batch(spec.design_base(), outputs, names, ids, values)
    tight_base = dataclasses.replace(spec.design_base(), rtol=1e-8, atol=1e-12, solver="auto")
    tight = evaluate_batch(tight_base, outputs, names, ids, values)
    assert set(loose["status"]) == {"ok"}
    a, b = loose[list(outputs.columns)].to_numpy(), tight[list(outputs.columns)].to_numpy()
    np.testing.assert_allclose(a, b, rtol=1e-4)
    assert loose["solver_error"].max() < 1e-4
    # every point gels well before t_end = 10 s: the loss passes 1 % within the first second
    assert ((loose["loss_time"] > 0.0) & (loose["loss_time"] < 1.0)).all()


def test_batch_size_rule():
    assert choose_batch_size(0.04, 10_000, 2) == 7  # 0.25 s of work
    assert choose_batch_size(0.04, 10, 2) == 3  # balanced, but still >= 0.1 s
    assert choose_batch_size(1.0, 100, 2) == 1


# -- serial sweeps, resume, report ----------------------------------------------------------
def test_serial_sweep_resume_and_report(tmp_path):
    spec = small_spec(
        parameters={
            "particles.surface_energy": {"values": [0.02, 0.4]},
            "run.theta": {"values": [0.5, 1.5]},  # Θ = 1.5 is out of range: failed points
        }
    )
    run = run_sweep(spec, tmp_path, workers=0, batch_size=3, progress=False)
    assert run.computed_ids == (0, 1, 2, 3) and run.n_tasks == 2 and run.n_failed == 2
    frame = read_results(tmp_path)
    assert frame["point_id"].tolist() == [0, 1, 2, 3]
    ok = frame[frame["status"] == "ok"]
    assert ok["run.theta"].tolist() == [0.5, 0.5] and ok["theta"].tolist() == [0.5, 0.5]
    failed = frame[frame["status"] == "failed"]
    assert failed["message"].str.contains("theta must be in").all()
    assert failed["kappa@0.002s"].isna().all()
    assert np.all(ok["kappa@0.002s"] > ok["kappa@0.001s"])  # agglomerates grow
    # the rows agree with a direct design call
    from smolagg.design import design_call

    direct = design_call(
        apply_parameters(spec.design_base(), {"particles.surface_energy": 0.4, "run.theta": 0.5})
    )
    k = direct.timeseries.set_index("t_s")["kappa"]
    assert frame.loc[2, "particles.surface_energy"] == 0.4  # the last parameter varies fastest
    assert frame.loc[2, "kappa@0.002s"] == k.loc[2e-3]

    # a finished sweep reruns nothing; a lost part file is recomputed, nothing else
    again = run_sweep(spec, tmp_path, workers=0, progress=False)
    assert again.computed_ids == () and again.skipped_ids == {0, 1, 2, 3}
    store = SweepStore(tmp_path)
    store.part_files()[-1].unlink()
    resumed = run_sweep(spec, tmp_path, workers=0, batch_size=3, progress=False)
    assert resumed.computed_ids == (3,) and resumed.skipped_ids == {0, 1, 2}
    assert sweep_frame_equal(read_results(tmp_path), frame)

    # another sweep in the same directory is refused, unless restarted
    other = small_spec()
    with pytest.raises(ValueError, match="different sweep"):
        run_sweep(other, tmp_path, workers=0, progress=False)
    restarted = run_sweep(other, tmp_path, workers=0, progress=False, restart=True)
    assert len(restarted.computed_ids) == 6 and not restarted.skipped_ids

    paths = write_report(other, read_results(tmp_path), tmp_path / "report")
    assert {"quantiles", "plot_distributions", "summary"} <= set(paths)
    assert paths["plot_distributions"].stat().st_size > 1000
    text = paths["summary"].read_text()
    assert "## Output quantiles" in text and "`kappa@0.002s`" in text


# -- the lean evaluation path and the model-error columns ---------------------------------
LEAN_CASES = {
    "paper, error estimate": DesignInputs.paper(n_times=6, sizes=20),
    "given theta": DesignInputs.paper(n_times=4, sizes=12, theta=0.3, estimate_error=False),
    "theta = 0": DesignInputs.paper(n_times=3, sizes=8, theta=0.0),
    "grown range": DesignInputs.paper(sizes=3, n_times=5, estimate_error=False),
}


@pytest.mark.parametrize("case", sorted(LEAN_CASES))
def test_design_point_gives_the_numbers_of_the_full_design_call(case):
    from smolagg.design import design_call, design_point

    inputs = LEAN_CASES[case]
    lean = design_point(inputs)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the grown case warns about its N = 3 first solve
        full = design_call(inputs)
    ts = full.timeseries
    assert list(lean.columns) == list(ts.columns)
    for name, values in lean.columns.items():
        got = np.broadcast_to(np.asarray(values), (len(ts),))
        want = ts[name].to_numpy()
        if want.dtype.kind == "f":
            assert np.array_equal(got, want, equal_nan=True), name  # bit for bit
        else:
            assert (got == want).all(), name
    for attr in ("theta", "regime", "adhesion_normal", "mean_normal_velocity", "warnings"):
        assert getattr(lean, attr) == getattr(full, attr), attr
    assert lean.caveats == full.caveats and lean.solver_notes == full.solver_notes
    assert lean.model_error == full.model_error
    assert lean.pbe.solver == full.pbe.solver
    assert lean.pbe.error_estimate == full.pbe.error_estimate or (
        math.isnan(lean.pbe.error_estimate) and math.isnan(full.pbe.error_estimate)
    )
    if case == "grown range":
        assert "sectional" in lean.pbe.solver and lean.solver_notes


def test_sweep_rows_are_the_full_design_calls_outputs():
    from smolagg.design import design_call
    from smolagg.sweep.evaluate import evaluate_batch

    spec = small_spec(outputs={**OUTPUTS, "quantities": ["kappa", "mean_size", "theta"]})
    design = spec.design_matrix()
    frame = evaluate_batch(
        spec.design_base(),
        spec.outputs,
        spec.names,
        design["point_id"].to_numpy(),
        design[spec.names].to_numpy(),
    )
    for k, values in enumerate(design[spec.names].to_dict("records")):
        full = design_call(apply_parameters(spec.design_base(), values))
        ts = full.timeseries.set_index("t_s")  # the full call's own table
        for t in spec.outputs.times:
            for q in ("kappa", "mean_size"):
                assert frame.loc[k, f"{q}@{t:g}s"] == ts.loc[t, q]  # exactly
        assert frame.loc[k, "theta"] == full.theta and frame.loc[k, "regime"] == full.regime


def test_sweep_rows_carry_the_validated_model_error(tmp_path, monkeypatch):
    import matplotlib

    from smolagg.sweep.evaluate import MODEL_ERROR_COLUMNS, evaluate_batch
    from smolagg.validity import model_error

    spec = small_spec(
        parameters={"turbulence.dissipation_rate": {"values": [1.05e4, 1.0e5]}},
    )
    base = spec.design_base()
    design = spec.design_matrix()
    ids, values = design["point_id"].to_numpy(), design[spec.names].to_numpy()
    frame = evaluate_batch(base, spec.outputs, spec.names, ids, values)
    assert set(MODEL_ERROR_COLUMNS) <= set(frame.columns)
    assert frame["status"].tolist() == ["ok", "ok"]
    # the paper's ε: inside the validated region, with the errors of the nearest run
    validated = frame.loc[0]
    assert validated["model_validity"] == "validated"
    inputs = apply_parameters(base, {"turbulence.dissipation_rate": 1.05e4})
    from smolagg.design import design_point

    ad_n = design_point(inputs).adhesion_normal
    assert inputs.resolved_model == "calibrated"  # the default inside the calibrated range
    expected = model_error(
        inputs.scene, inputs.t_end, ad_n, kernel="calibrated", theta_source="headon-gamma"
    )
    assert expected.inside
    assert validated["model_error_kappa"] == expected.kappa_error
    assert validated["model_error_kappa_m0"] == expected.kappa_m0_error
    assert validated["model_error_agglomerated"] == expected.agglomerated_error
    assert validated["model_error_basis"] == expected.basis
    # ε ×10 moves Re_λ (93 → 30) out of the validated range: no error, and why
    far = frame.loc[1]
    assert far["model_validity"] == "extrapolated" and "Re_lambda" in far["model_error_basis"]
    assert np.isnan(far[list(MODEL_ERROR_COLUMNS[:3])].to_numpy(dtype=float)).all()
    # a given Θ has no validated model error
    given = evaluate_batch(
        apply_parameters(base, {"run.theta": 0.5}), spec.outputs, spec.names, ids[:1], values[:1]
    )
    assert given.loc[0, "model_validity"] == "none"
    assert np.isnan(given.loc[0, "model_error_kappa"])
    # the report says where the points stand, and leaves the user's matplotlib backend alone

    def no_backend_change(*args, **kwargs):
        raise AssertionError("the report changed the matplotlib backend")

    monkeypatch.setattr(matplotlib, "use", no_backend_change)
    text = write_report(spec, frame, tmp_path)["summary"].read_text()
    assert "1 of 2 points lie in the region validated" in text
    assert f"up to {expected.kappa_error:.0%}" in text and "Re_lambda (1 points)" in text


def test_output_quantiles():
    x = np.arange(101, dtype=float)
    frame = pd.DataFrame({"y": x, "status": ["ok"] * 100 + ["failed"]})
    q = output_quantiles(frame, ["y"]).iloc[0]
    assert q["count"] == 100 and q["q50"] == pytest.approx(49.5) and q["max"] == 99
    assert q["q05"] == pytest.approx(np.quantile(x[:100], 0.05))


def test_sobol_indices_need_a_complete_saltelli_sweep():
    spec = small_spec()
    with pytest.raises(ValueError, match="saltelli"):
        sobol_indices(spec, pd.DataFrame())
    salt = small_spec(
        sample={"method": "saltelli", "n": 2},
        parameters={"particles.damping": {"range": [0.1, 0.3]}},
    )
    partial = pd.DataFrame({"point_id": [0, 1], "theta": [1.0, 1.0]})
    with pytest.raises(ValueError, match="all 6 points"):
        sobol_indices(salt, partial)


# -- command line ---------------------------------------------------------------------------
SWEEP_FILE = """
[base]
preset = "paper"
Ad = 13.0
[base.run]
sizes = 10
[sample]
method = "saltelli"
n = 2
seed = 4
[parameters]
"particles.surface_energy" = { distribution = "loguniform", range = [0.01, 0.4] }
"scene.number_density" = { range = [1.0e11, 2.0e11] }
[outputs]
quantities = ["kappa", "fraction_in_agglomerates", "theta"]
times = [2.0e-3]
solver_error = true
"""


def test_cli_runs_and_reports(tmp_path, capsys):
    f = tmp_path / "s.toml"
    f.write_text(SWEEP_FILE)
    out = tmp_path / "out"
    rc = main([str(f), "--out", str(out), "--workers", "0", "--no-progress"])
    assert rc == 0
    printed = capsys.readouterr().out
    assert "8 points computed" in printed and "summary.md" in printed
    for name in ("summary.md", "quantiles.csv", "sobol.csv", "sensitivity.png", "sweep.toml"):
        assert (out / name).exists(), name
    sobol = pd.read_csv(out / "sobol.csv")
    assert len(sobol) == 2 * 3 and set(sobol["parameter"]) == {
        "particles.surface_energy",
        "scene.number_density",
    }
    frame = read_results(out)
    assert np.all(frame["solver_error"] < 1e-4)
    assert main([str(f), "--out", str(out), "--report-only"]) == 0


@pytest.mark.parametrize(
    "args",
    [
        ["missing.toml"],
        ["{f}", "--workers", "-1"],
        ["{f}", "--scheduler", "localhost:8786"],
        ["{f}", "--scheduler", "tcp://127.0.0.1:9", "--workers", "2"],
        ["{f}", "--batch-size", "0"],
        ["{bad}"],
        ["{f}", "--report-only", "--out", "{empty}"],
    ],
)
def test_cli_bad_input_is_one_line_exit_2(tmp_path, capsys, args):
    f = tmp_path / "s.toml"
    f.write_text(SWEEP_FILE)
    bad = tmp_path / "bad.toml"
    bad.write_text(SWEEP_FILE.replace("n = 2", "n = 3"))
    names = {"f": f, "bad": bad, "empty": tmp_path / "empty"}
    argv = [a.format(**names) for a in args]
    with pytest.raises(SystemExit) as exc:
        raise SystemExit(main(argv))
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "error" in err and "Traceback" not in err
