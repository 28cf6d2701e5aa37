"""The validated region and the model error that a design call reports."""

import json
import math

import pytest

from smolagg.params import Scene
from smolagg.sticking import adhesion_normal
from smolagg.validity import model_error, validation_summary

T20 = 20 * 1e-4  # t = 20 T0 [s]


def test_paper_scene_is_inside_and_gets_the_nearest_runs_error():
    summary = validation_summary()
    for ad, run in ((1.3, "dem_paper128_St5.8_Ad1.3"), (64.0, "dem_paper128_St5.8_Ad64")):
        scene = Scene.paper(St_k=5.8, Ad=ad)
        est = model_error(scene, T20, float(adhesion_normal(scene)))
        assert est.inside, est.reasons
        (row,) = [
            e
            for e in summary["errors"]
            if e["kernel"] == "a-priori" and e["theta_source"] == "eq21-apriori" and e["run"] == run
        ]
        assert est.kappa_error == row["err_kappa_fit"] and run in est.basis
        assert est.describe().startswith("validated")
    # saturated Ad_n are alike: the run of the nearest Ad among them
    strong = model_error(Scene.paper(St_k=5.8, Ad=256), T20, 3000.0, kernel="calibrated")
    assert strong.inside and strong.basis.startswith("nearest run dem_paper128_St5.8_Ad256 ")
    middle = model_error(Scene.paper(St_k=5.8, Ad=100), T20, 3000.0, kernel="calibrated")
    assert middle.basis.startswith("nearest run dem_paper128_St5.8_Ad128 ")


def test_outside_the_region_is_extrapolated_with_reasons():
    scene = Scene.paper(St_k=0.3, Ad=64)
    est = model_error(scene, 10 * T20, 100.0)
    assert not est.inside
    text = est.describe()
    assert text.startswith("extrapolated") and "St_k" in text and "n0Γ0·t" in text
    assert math.isnan(est.kappa_error)
    weak = model_error(Scene.paper(St_k=5.8, Ad=0.001), T20, 0.01)
    assert not weak.inside and "Ad_n" in weak.describe()
    # inside the St_k range but in the hole between its validated runs (0.72 and 2.9)
    hole = model_error(Scene.paper(St_k=1.45, Ad=64), T20, 100.0, kernel="calibrated")
    assert not hole.inside and "from every validated St_k" in hole.describe()
    between = model_error(Scene.paper(St_k=8.2, Ad=64), T20, 100.0, kernel="calibrated")
    assert between.inside


def test_unknown_configuration_and_bad_file(tmp_path):
    scene = Scene.paper()
    with pytest.raises(ValueError, match="no validation for kernel"):
        model_error(scene, T20, 100.0, kernel="bogus")
    bad = tmp_path / "s.json"
    bad.write_text("{", encoding="utf-8")
    with pytest.raises(ValueError, match="not a readable validation summary"):
        model_error(scene, T20, 100.0, path=bad)
    good = tmp_path / "g.json"
    good.write_text(json.dumps(validation_summary()), encoding="utf-8")
    assert model_error(scene, T20, 100.0, path=good).inside


def test_design_call_reports_the_validated_model_error():
    from smolagg.calibration import load_kernel_calibration
    from smolagg.design import DesignInputs, design_call, summary_markdown

    r = design_call(DesignInputs.paper(St_k=5.8, Ad=64, model="paper"))
    assert r.model_error is not None and r.model_error.inside
    assert r.model_error.kernel == "a-priori" and r.model_error.theta_source == "eq21-apriori"
    assert "model error: validated" in r.headline()
    assert "## Model error" in summary_markdown(r)
    cal = load_kernel_calibration()
    sc = Scene.paper(St_k=5.8, Ad=64)
    rc = design_call(
        DesignInputs(
            scene=sc,
            model="paper",
            kernel_options=cal.options_for(sc),
            mean_normal_velocity=cal.mean_normal_velocity(sc),
        )
    )
    assert rc.model_error.kernel == "calibrated"
    assert rc.model_error.theta_source == "eq21-measured"
    assert rc.model_error.kappa_error < r.model_error.kappa_error
    # the default (auto → calibrated model) is the lowest validated error of the three
    auto = design_call(DesignInputs.paper(St_k=5.8, Ad=64))
    assert auto.model_error.kernel == "calibrated"
    assert auto.model_error.theta_source == "headon-gamma"
    assert auto.model_error.kappa_error < r.model_error.kappa_error
    far = design_call(DesignInputs.paper(St_k=0.3, Ad=64))
    assert not far.model_error.inside and "extrapolated" in far.headline()
    given = design_call(DesignInputs.paper(St_k=5.8, Ad=64, theta=0.5))
    assert given.model_error is None


def test_the_reference_error_bar_travels_with_the_estimate(tmp_path):
    data = validation_summary()
    scene = Scene.paper(St_k=5.8, Ad=64)
    spread = {
        "kappa_fit": 0.0615,
        "kappa_m0": 0.0081,
        "agglomerated": 0.0049,
        "gamma": 0.0046,
        "basis": "3 seeds",
    }
    with_spread = tmp_path / "with.json"
    with_spread.write_text(json.dumps({**data, "reference_spread": spread}), encoding="utf-8")
    est = model_error(scene, T20, 100.0, path=with_spread)
    assert est.reference_spread == spread
    assert "seed-to-seed spread: ±6.2% / ±0.8% / ±0.5% (3 seeds)" in est.describe()
    bare = tmp_path / "bare.json"
    bare.write_text(
        json.dumps({k: v for k, v in data.items() if k != "reference_spread"}), encoding="utf-8"
    )
    plain = model_error(scene, T20, 100.0, path=bare)
    assert plain.reference_spread == {} and "seed-to-seed" not in plain.describe()
    assert plain.kappa_error == est.kappa_error
