"""The engineering design call: contents, identities, files, scene files and the CLI."""

import dataclasses

import numpy as np
import pandas as pd
import pytest

from smolagg.cli import main
from smolagg.design import (
    DesignInputs,
    design_call,
    effective_kernel_ratio,
    kappa_from_number,
    plot_distributions,
    plot_kappa,
    summary_markdown,
)
from smolagg.distribution import exponential_distribution
from smolagg.kernels import ZWWKernel
from smolagg.params import Scene, plausibility
from smolagg.pbe import GelationWarning
from smolagg.units import PAPER_UNITS

T0 = PAPER_UNITS.time


@pytest.fixture(scope="module")
def paper_result():
    return design_call(DesignInputs.paper(n_times=41))


def test_paper_default_call(paper_result):
    r = paper_result
    ts = r.timeseries
    # inside the calibration's range the calibrated model: the head-on Θ of Ad = 64 is ~1
    assert r.inputs.resolved_model == "calibrated" and r.regime == "head-on"
    assert r.theta == pytest.approx(1.0, abs=1e-3)
    assert ts.t_T0.iloc[-1] == pytest.approx(20.0)
    for col in (
        "kappa",
        "kappa_error",
        "kappa_moment",
        "beta",
        "mean_size",
        "fraction_in_agglomerates",
        "gamma_over_gamma0",
        "theta",
        "regime",
        "mass_defect",
        "truncation_loss",
        "truncation_flux_per_m3_s",
    ):
        assert col in ts
    assert np.all(np.diff(ts.kappa_moment) > 0)
    assert np.all(np.diff(ts.fraction_in_agglomerates) > 0)
    assert np.all(np.diff(ts.gamma_over_gamma0) < 0)  # fewer, larger agglomerates collide less
    k = r.inputs.kernel()
    assert k.options.kernel_scale > 1.0  # the calibration's factor
    assert ts.gamma_over_gamma0.iloc[0] == pytest.approx(
        float(k(1, 1)) / r.inputs.scene.saffman_turner_kernel, rel=1e-12
    )
    assert np.max(np.abs(ts.mass_defect)) < 1e-10
    assert r.pbe.error_estimate < 1e-6
    d = r.distributions
    assert sorted(d.t_T0.unique()) == pytest.approx([5.0, 10.0, 15.0, 20.0])
    one = d[d.t_T0 == d.t_T0.max()]
    assert one.P.sum() == pytest.approx(1.0 - ts.truncation_loss.iloc[-1], abs=1e-9)


def test_effective_kernel_of_a_constant_kernel_is_k_m0_squared():
    rng = np.random.default_rng(0)
    n = rng.random((3, 6))
    kmat = np.full((6, 6), 2.0)
    got = effective_kernel_ratio(kmat, n, n0=4.0, g0=0.5)
    np.testing.assert_allclose(got, 2.0 * n.sum(axis=1) ** 2 / (16.0 * 0.5))


def test_kappa_from_number_is_exact_for_eq14():
    sizes = np.arange(1, 4000)
    for kappa in (0.3, 1.0, 4.0):
        m0 = exponential_distribution(sizes, kappa).sum()
        assert float(kappa_from_number(m0)) == pytest.approx(kappa, rel=1e-10)
    assert float(kappa_from_number(1.0)) == 0.0


def test_given_theta_rescales_time():
    base = DesignInputs.paper(
        n_times=11, t_end=10 * T0, snapshot_times=(10 * T0,), estimate_error=False
    )
    full = design_call(dataclasses.replace(base, theta=1.0))
    half = design_call(
        dataclasses.replace(base, theta=0.5, t_end=20 * T0, n_times=11, snapshot_times=(20 * T0,))
    )
    assert half.regime == "given"
    np.testing.assert_allclose(
        half.timeseries.kappa_moment, full.timeseries.kappa_moment, rtol=1e-6
    )


def test_write_outputs(paper_result, tmp_path):
    paths = paper_result.write(tmp_path, table_format="parquet")
    for key in ("timeseries", "distributions", "plot_distributions", "plot_kappa", "summary"):
        assert paths[key].exists() and paths[key].stat().st_size > 0
    assert paths["plot_kappa"].read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    ts = pd.read_parquet(paths["timeseries"])
    assert len(ts) == len(paper_result.timeseries)
    text = paths["summary"].read_text()
    assert "Error estimate" in text and "whole call" in text and "Θ = 1," in text
    assert "head-on" in paper_result.headline()


def test_gelation_is_reported():
    inp = DesignInputs.paper(
        sizes=10, t_end=400 * T0, n_times=21, snapshot_times=(400 * T0,), estimate_error=False
    )
    with pytest.warns(GelationWarning):
        r = design_call(inp)
    assert r.pbe.gelation_suspected
    assert "truncation loss passed 1 %" in summary_markdown(r)


def test_scene_file(tmp_path):
    f = tmp_path / "s.toml"
    f.write_text(
        """
[fluid]
density = 1.2
dynamic_viscosity = 1.8e-5
[particles]
radius = 5e-6
density = 1000.0
surface_energy = 0.05
[turbulence]
dissipation_rate = 2.0
re_lambda = 120.0
[scene]
number_density = 1e12
[kernel]
fractal_dimension = 1.8
g11_model = "reade-collins"
[run]
sizes = 20
t_end = 0.02
n_times = 11
snapshot_times = [0.01, 0.02]
"""
    )
    inp = DesignInputs.from_toml(f)
    assert inp.scene.turbulence.re_lambda == pytest.approx(120.0)
    assert inp.scene.turbulence.kinematic_viscosity == pytest.approx(1.8e-5 / 1.2)
    assert inp.fractal_dimension == 1.8 and inp.kernel_options == {"g11_model": "reade-collins"}
    r = design_call(inp)
    assert len(r.timeseries) == 11
    f.write_text("[particles]\nradius = 1e-5\ncolour = 'red'\n")
    with pytest.raises(ValueError, match="colour"):
        DesignInputs.from_toml(f)
    f.write_text("[run]\nsizes = 20\nfoo = 1\n")
    with pytest.raises(ValueError, match="foo"):
        DesignInputs.from_toml(f)


@pytest.mark.parametrize(
    ("changes", "match"),
    [
        ({"sizes": 1}, "sizes"),
        ({"t_end": 0.0}, "t_end"),
        ({"snapshot_times": (2e-4, 1e-4)}, "increasing"),
        ({"snapshot_times": (1.0,)}, "snapshot_times"),
        ({"theta": 1.5}, "theta"),
        ({"kernel_options": {"g11_model": "x"}}, "g11_model"),
    ],
)
def test_bad_inputs(changes, match):
    with pytest.raises(ValueError, match=match):
        dataclasses.replace(DesignInputs(), **changes)


def test_cli_run(tmp_path, capsys):
    assert (
        main(["run", "--out", str(tmp_path), "--t-end", "4T0", "--sizes", "20", "--no-plots"]) == 0
    )
    assert (tmp_path / "summary.md").exists() and not (tmp_path / "kappa.png").exists()
    assert "Theta" in capsys.readouterr().out
    assert main(["run", "--out", str(tmp_path), "--scene", str(tmp_path / "none.toml")]) == 2
    assert "not found" in capsys.readouterr().err


# --- SI end to end, the solver choice, sense checks and defaults ---------------------------
ENGINEER = """
[fluid]
density = 1.2
dynamic_viscosity = 1.8e-5
[particles]
radius = 5e-6
density = 2500.0
surface_energy = 0.05
[turbulence]
dissipation_rate = 1.0
re_lambda = 100.0
[scene]
number_density = 1.6e11
[run]
sizes = 12
n_times = 11
estimate_error = false
"""


def test_scene_file_times_in_seconds_with_units_and_snapshots_over_t_end(tmp_path):
    f = tmp_path / "s.toml"
    f.write_text(ENGINEER + 't_end = "30 ms"\n')
    inp = DesignInputs.from_toml(f)
    assert inp.t_end == pytest.approx(0.03, rel=1e-15)
    assert inp.output_snapshots == (0.0075, 0.015, 0.0225, 0.03)
    r = design_call(inp)
    ts = r.timeseries
    assert "t_T0" not in ts  # T0 only for the paper's scene
    for t in ts.t_s:
        assert repr(float(t)) == repr(float(f"{t:.12g}"))  # no 3.0000000000000004e-05
    assert np.isnan(ts.beta.iloc[0]) and np.all(np.isfinite(ts.beta.iloc[1:]))
    assert sorted(r.distributions.t_s.unique()) == list(inp.output_snapshots)
    assert "at t = 30 ms" in r.headline()
    text = summary_markdown(r)
    assert "| t [s] |" in text and "t [T0]" not in text
    assert "particles.youngs_modulus = 1e+08 Pa" in text  # defaults are listed
    assert "number_density" not in " ".join(inp.defaults_used)


def test_cli_t_end_units(tmp_path):
    class Args:
        scene = None
        St = Ad = sizes = theta = v_cn = method = solver = None
        t_end = "10ms"

    assert DesignInputs.from_cli(Args).t_end == pytest.approx(0.01)
    Args.t_end = "20T0"
    assert DesignInputs.from_cli(Args).t_end == pytest.approx(20 * T0)
    Args.t_end = "0.5"
    inp = DesignInputs.from_cli(Args)
    assert inp.t_end == 0.5 and inp.output_snapshots[-1] == 0.5  # plain numbers are seconds


def test_scene_file_method_is_not_overridden_by_the_cli_default(tmp_path):
    f = tmp_path / "s.toml"
    f.write_text(ENGINEER + 'method = "bdf"\n')

    class Args:
        scene = f
        St = Ad = sizes = theta = v_cn = method = solver = t_end = None

    assert DesignInputs.from_cli(Args).method == "bdf"


def test_summary_says_where_kappa_is_not_fitted():
    from smolagg.design import _kappa_cell

    assert _kappa_cell(float("nan"), float("nan")) == "not fitted"
    assert _kappa_cell(1.23456, float("nan")) == "1.235"
    assert _kappa_cell(1.23456, 0.01) == "1.235 ± 0.010"


def test_auto_grows_the_size_range_and_carries_the_gelation_caveat():
    inp = DesignInputs.paper(
        sizes=10, t_end=400 * T0, n_times=21, snapshot_times=(400 * T0,), estimate_error=False
    )
    with pytest.warns(GelationWarning):
        r = design_call(inp)
    assert r.pbe.solver.startswith("sectional") and r.pbe.largest_size >= 1e6
    assert any("re-solved with sizes up to" in n for n in r.solver_notes)
    assert r.caveats[0].startswith("gelation") and "CAVEAT: gelation" in r.headline()
    assert np.max(np.abs(r.timeseries.mass_defect)) < 1e-8  # the bookkeeping stays exact
    forced = dataclasses.replace(inp, solver="discrete")
    with pytest.warns(GelationWarning):
        d = design_call(forced)
    assert d.pbe.solver == "discrete" and not d.solver_notes
    # the grown range resolves more of the sweeping agglomerates: more primaries captured
    f_grown = r.timeseries.fraction_in_agglomerates.iloc[-1]
    assert f_grown >= d.timeseries.fraction_in_agglomerates.iloc[-1]


def test_auto_growth_removes_a_truncation_loss_that_is_not_gelation(capsys):
    inp = DesignInputs.paper(sizes=3, n_times=21, estimate_error=False)
    with pytest.warns(GelationWarning):
        forced = design_call(dataclasses.replace(inp, solver="discrete"))
    assert forced.pbe.truncation_loss[-1] > inp.loss_tolerance  # N = 3 is far too small
    assert forced.caveats[0].startswith("truncation")
    r = design_call(inp)
    assert r.pbe.truncation_loss[-1] < inp.loss_tolerance and not r.caveats
    assert r.solver_notes and "sectional" in r.pbe.solver
    # with progress, the grown (sectional) solve shows its own bar and changes nothing
    shown = design_call(inp, progress=True)
    assert "of t_end" in capsys.readouterr().err and shown.pbe.solver == r.pbe.solver
    np.testing.assert_array_equal(shown.pbe.n, r.pbe.n)
    full = design_call(DesignInputs.paper(n_times=21, estimate_error=False))
    np.testing.assert_allclose(  # the grown solve agrees with the discrete N = 50 answer
        r.timeseries.fraction_in_agglomerates,
        full.timeseries.fraction_in_agglomerates,
        atol=2e-3,
    )


def test_sense_checks_warn_in_the_result_and_refuse_unit_slips():
    base = Scene.paper()
    light = base.with_(particles=dataclasses.replace(base.particles, density=2.0))
    r = design_call(DesignInputs(scene=light, n_times=5, sizes=10, estimate_error=False))
    assert any("density = 2 kg/m^3" in w for w in r.warnings)
    assert "Warning: density = 2 kg/m^3" in summary_markdown(r)
    with pytest.raises(ValueError, match="radius"):
        DesignInputs(scene=Scene.paper().with_(radius=5.0))
    assert plausibility(Scene.paper()) == []


def test_plots_return_figures_and_leave_the_backend_alone(paper_result, tmp_path):
    import matplotlib
    from matplotlib.figure import Figure

    before = matplotlib.get_backend()
    for fig in (plot_distributions(paper_result), plot_kappa(paper_result)):
        assert isinstance(fig, Figure) and fig.axes
    paper_result.write(tmp_path / "o")
    assert matplotlib.get_backend() == before


def test_output_folder_is_replaced_whole_with_column_units(paper_result, tmp_path):
    import json

    out = tmp_path / "o"
    paper_result.write(out, plots=False)
    assert (out / "timeseries.csv").exists()
    paper_result.write(out, table_format="parquet", plots=False)
    assert not (out / "timeseries.csv").exists()  # no file of the earlier run is left
    meta = json.loads((out / "columns.json").read_text())
    assert set(meta["timeseries"]) == set(paper_result.timeseries.columns)
    assert meta["timeseries"]["t_s"]["unit"] == "s"
    assert meta["timeseries"]["truncation_flux_per_m3_s"]["unit"] == "1/(m^3 s)"
    assert not list(tmp_path.glob(".*"))  # no temporary folder or lock left behind


def test_progress_bar(capsys):
    design_call(DesignInputs.paper(sizes=5, n_times=5, estimate_error=False), progress=True)
    assert "design call" in capsys.readouterr().err


@pytest.mark.slow
def test_auto_moves_past_the_dense_limit_to_the_low_rank_solver_and_says_so():
    from smolagg.design import DENSE_SIZE_LIMIT, design_point

    inp = DesignInputs.paper(
        sizes=DENSE_SIZE_LIMIT + 1, n_times=5, t_end=2 * T0, estimate_error=False
    )
    r = design_point(inp)
    assert r.pbe.solver.startswith("fast") and "low-rank large-N solver" in r.solver_notes[0]
    small = design_point(dataclasses.replace(inp, sizes=50))
    assert small.pbe.solver == "discrete" and not small.solver_notes
    for column in ("fraction_in_agglomerates", "kappa"):  # nothing reaches size 50 by 2 T0
        np.testing.assert_allclose(r.columns[column], small.columns[column], rtol=1e-6)


def test_breakage_in_the_design_call(tmp_path, capsys):
    """β breaks agglomerates: fewer primaries agglomerated than without, the same Θ; the
    report says so; the CLI passes it on; breakage refuses solvers that do not carry it."""
    base = DesignInputs.paper(Ad=1.3, sizes=30, n_times=21, estimate_error=False)
    plain = design_call(dataclasses.replace(base, breakage_efficiency=0.0))
    assert plain.breakage_efficiency == 0.0
    broken = design_call(dataclasses.replace(base, breakage_efficiency=0.5))
    assert broken.theta == plain.theta
    f_plain = plain.timeseries.fraction_in_agglomerates.iloc[-1]
    f_broken = broken.timeseries.fraction_in_agglomerates.iloc[-1]
    assert 0.0 < f_broken < 0.9 * f_plain
    spont = design_call(dataclasses.replace(base, bond_failure_rate=1.0 / T0))
    assert spont.timeseries.fraction_in_agglomerates.iloc[-1] < f_plain
    text = summary_markdown(broken)
    assert "β = 0.5" in text and broken.model_error is None
    for bad, match in (
        ({"breakage_efficiency": 1.5}, "breakage_efficiency"),
        ({"bond_failure_rate": -1.0}, "bond_failure_rate"),
        ({"breakage_efficiency": 0.2, "solver": "sectional"}, "discrete"),
        ({"breakage_efficiency": 0.2, "truncation": "retain"}, "drop"),
    ):
        with pytest.raises(ValueError, match=match):
            dataclasses.replace(base, **bad)
    args = ["run", "--out", str(tmp_path), "--Ad", "1.3", "--t-end", "4T0", "--sizes", "20"]
    assert main([*args, "--no-plots", "--breakage-efficiency", "0.3"]) == 0
    assert "β = 0.3" in (tmp_path / "summary.md").read_text(encoding="utf-8")
    with pytest.raises(SystemExit) as exit_:
        main([*args, "--breakage-efficiency", "2"])
    assert exit_.value.code == 2 and "breakage-efficiency" in capsys.readouterr().err


def test_model_choice_paper_calibrated_and_auto():
    """auto: the calibrated model inside the calibration's St_k range, the paper's outside;
    paper: the published kernel and Eq. (21); calibrated refuses a scene outside its range."""
    from smolagg.calibration import load_kernel_calibration

    cal = load_kernel_calibration()
    base = DesignInputs.paper(Ad=13.0, n_times=11, estimate_error=False)
    paper = design_call(dataclasses.replace(base, model="paper"))
    auto = design_call(base)
    assert paper.regime == "saturated" and paper.theta == 1.0  # Eq. 21 at Ad_n = 136
    assert auto.regime == "head-on" and 0.7 < auto.theta < 0.9  # the DEM's 0.81
    assert auto.mean_normal_velocity == pytest.approx(cal.mean_normal_velocity(base.scene))
    k_paper = ZWWKernel.for_scene(base.scene)
    g0 = base.scene.saffman_turner_kernel
    assert paper.timeseries.gamma_over_gamma0.iloc[0] == pytest.approx(float(k_paper(1, 1)) / g0)
    assert auto.timeseries.gamma_over_gamma0.iloc[0] == pytest.approx(
        cal.options_for(base.scene)["kernel_scale"] * float(k_paper(1, 1)) / g0, rel=1e-9
    )
    assert "calibrated kernel, Θ headon-gamma" in auto.model_error.describe()
    assert "a-priori kernel, Θ eq21-apriori" in paper.model_error.describe()
    assert "Model `calibrated`" in summary_markdown(auto)
    # a given kernel option wins over the calibrated one
    mine = dataclasses.replace(base, kernel_options={"kernel_scale": 1.0})
    assert mine.model_kernel_options["kernel_scale"] == 1.0
    # outside the calibration's St_k range: auto is the paper's model, calibrated refuses
    far = DesignInputs.paper(St_k=23.0, Ad=13.0, n_times=11, estimate_error=False)
    if not cal.stokes_range[0] <= far.scene.stokes <= cal.stokes_range[1]:
        assert far.resolved_model == "paper"
        with pytest.raises(ValueError, match="calibration's range"):
            dataclasses.replace(far, model="calibrated")
    with pytest.raises(ValueError, match="model"):
        dataclasses.replace(base, model="best")


def test_the_calibrated_model_breaks_weak_bonds_by_the_head_on_law():
    """The default (calibrated model) takes the head-on β where it matters: at Ad = 1.3 the
    law's 0.59, at Ad = 64 nothing; asking for the law by name gives the same β; the validated
    error is that of the configuration with breakage; a large-N call leaves it out and says so."""
    from smolagg.breakage import breakage_efficiency_for_scene
    from smolagg.calibration import load_kernel_calibration
    from smolagg.design import NEGLIGIBLE_BREAKAGE

    cal = load_kernel_calibration()
    weak = DesignInputs.paper(Ad=1.3, n_times=11, estimate_error=False)
    r = design_call(weak)
    want = breakage_efficiency_for_scene(
        weak.scene, cal.mean_normal_velocity(weak.scene), cal.impact_gamma_shape(weak.scene)
    )
    assert r.breakage_efficiency == pytest.approx(want) and 0.5 < want < 0.7
    assert r.model_error.theta_source == "headon-gamma+breakage"
    named = design_call(dataclasses.replace(weak, breakage_efficiency="head-on"))
    assert named.breakage_efficiency == pytest.approx(want)
    assert named.model_error is None  # set by hand
    strong = design_call(DesignInputs.paper(Ad=64.0, n_times=11, estimate_error=False))
    assert strong.breakage_efficiency == 0.0 and strong.model_error.theta_source == "headon-gamma"
    paper = design_call(dataclasses.replace(weak, model="paper"))
    assert paper.breakage_efficiency == 0.0
    big = design_call(dataclasses.replace(weak, sizes=3000, t_end=2 * T0))
    assert big.breakage_efficiency == 0.0
    assert any("left out" in n for n in big.solver_notes)
    assert NEGLIGIBLE_BREAKAGE < 0.01
