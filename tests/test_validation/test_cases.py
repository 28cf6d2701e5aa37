"""Every validation case runs on the committed data and keeps its required checks."""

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
            assert scene.stokes == pytest.approx(run.stokes, rel=0.01)
    with pytest.raises(FileNotFoundError, match="not a DNS-DEM run folder"):
        load_run("no_such_run")


def test_markdown_helpers():
    import pandas as pd

    text = "# T\n\nsome `code`\n\n" + markdown_table(pd.DataFrame({"a": [1.0], "b": ["x"]}))
    page = markdown_to_html(text)
    assert "<h1>T</h1>" in page and "<code>code</code>" in page
    assert "<td>1</td><td>x</td>" in page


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
