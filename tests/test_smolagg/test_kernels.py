"""Collision kernels against their limits and the ZWW spec's example tables (zww-kernel.md §9).

Table values carry 3–4 significant digits; the tolerance is 1e-3 relative or half a unit of
the table's last digit, whichever is larger.
"""

import math
from pathlib import Path

import numpy as np
import pytest

from smolagg.fractal import AgglomerateModel
from smolagg.kernels import (
    AbrahamsonKernel,
    AdditiveKernel,
    ConstantKernel,
    ProductKernel,
    SaffmanTurnerKernel,
    ZWWKernel,
    ZWWOptions,
    accelerative_variance,
    rdf_bidisperse,
    rdf_onishi,
    rdf_reade_collins,
    rho12,
    saffman_turner,
    shear_variance,
)
from smolagg.params import Scene, Turbulence

TURB = Turbulence.paper()
R_P = 1e-5
MU = 1e-5
STOKES = [0.72, 2.9, 5.8, 12.0, 23.0]
G0 = saffman_turner(2 * R_P, TURB.dissipation_rate, TURB.kinematic_viscosity)
W0 = math.sqrt(2 / math.pi) * math.sqrt(
    shear_variance(2 * R_P, TURB.dissipation_rate, TURB.kinematic_viscosity)
)


def close(value, table):
    digits = len(f"{table}".split(".")[-1]) if "." in f"{table}" else 0
    tol = max(1e-3 * abs(table), 0.5 * 10.0 ** (-digits) + 1e-12)
    return abs(value - table) <= tol


def mono_kernel(st, **options):
    """Monomers of radius r_p whose response time is exactly St·τ_k."""
    rho = st * TURB.kolmogorov_time * 9 * MU / (2 * R_P**2)
    return ZWWKernel(TURB, AgglomerateModel(R_P, rho, MU), ZWWOptions(**options))


def onishi93_table():
    st = np.array(STOKES)
    return (tuple(st), tuple(rdf_onishi(st, 93.0)))


def test_rho12_values():
    got = rho12([1, 2, 3, 5, 10, 50])
    for g, t in zip(got, [0.960099, 0.3753, 0.2258, 0.1991, 0.1670, 0.0732], strict=True):
        assert close(g, t)


def test_onishi_fit_crossovers_and_values():
    assert close(float(rdf_onishi(1.0, 93.0)), 24.8)
    assert close(float(rdf_onishi(5.8, 93.0)), 2.26)
    assert close(float(rdf_onishi(5.8, 500.0)), 6.5)
    # small-St limit g11 - 1 = A1 St^2 with A1 = 110
    assert float(rdf_onishi(1e-3, 93.0)) - 1 == pytest.approx(110e-6, rel=2e-3)


@pytest.mark.parametrize(
    ("st", "ratio1", "ratio_third", "ratio3", "g_onishi", "g_rc"),
    [
        (0.72, 1.032, 1.011, 1.092, 26.28, 4.328),
        (2.9, 2.211, 1.515, 3.559, 5.254, 2.180),
        (5.8, 4.150, 2.531, 7.047, 2.260, 1.431),
        (12.0, 6.594, 3.894, 11.33, 1.559, 1.147),
        (23.0, 8.067, 4.728, 13.90, 1.359, 1.056),
    ],
)
def test_spec_relative_velocity_and_rdf_table(st, ratio1, ratio_third, ratio3, g_onishi, g_rc):
    for fa, expect in ((1.0, ratio1), (1 / 3, ratio_third), (3.0, ratio3)):
        w = float(mono_kernel(st, accel_factor=fa).parts(1, 1)["mean_radial_velocity"])
        assert close(w / W0, expect), (fa, w / W0, expect)
    assert close(float(rdf_onishi(st, 93.0)), g_onishi)
    assert close(float(rdf_reade_collins(st, 2 * R_P / TURB.kolmogorov_length)), g_rc)


@pytest.mark.parametrize(
    ("st", "default", "libcloud", "rc1", "rc3", "onishi3"),
    [
        (0.72, 27.11, 26.56, 4.46, 4.73, 28.69),
        (2.9, 11.62, 7.96, 4.82, 7.76, 18.70),
        (5.8, 9.38, 5.72, 5.94, 10.08, 15.93),
        (12.0, 10.28, 6.07, 7.56, 13.00, 17.67),
        (23.0, 10.96, 6.42, 8.52, 14.67, 18.88),
    ],
)
def test_spec_kernel_table(st, default, libcloud, rc1, rc3, onishi3):
    tab = {"g11_model": "tabulated", "g11_table": onishi93_table()}
    cases = [
        ({**tab}, default),
        ({**tab, "accel_factor": 1 / 3}, libcloud),
        ({"g11_model": "reade-collins"}, rc1),
        ({"g11_model": "reade-collins", "accel_factor": 3.0}, rc3),
        ({**tab, "accel_factor": 3.0}, onishi3),
    ]
    for options, expect in cases:
        got = float(mono_kernel(st, **options)(1, 1) / G0)
        assert close(got, expect), (options, got, expect)


def test_raw_g12_lowers_the_monodisperse_kernel():
    tab = {"g11_model": "tabulated", "g11_table": onishi93_table()}
    raw = float(mono_kernel(5.8, g12_mode="raw", **tab)(1, 1) / G0)
    assert close(raw, 9.17)


@pytest.mark.parametrize(
    ("st1", "st2", "rho", "ratio_psi", "ratio_nopsi", "g12", "kernel"),
    [
        (2.9, 5.8, 0.3753, 4.897, 4.784, 1.869, 9.15),
        (5.8, 12.0, 0.3548, 6.439, 6.512, 1.298, 8.36),
        (0.72, 5.8, 0.1745, 8.310, 7.585, 1.985, 16.49),
        (5.8, 23.0, 0.2143, 8.593, 8.903, 1.144, 9.83),
    ],
)
def test_spec_bidisperse_table(st1, st2, rho, ratio_psi, ratio_nopsi, g12, kernel):
    tk = TURB.kolmogorov_time
    t1, t2 = st1 * tk, st2 * tk
    s = shear_variance(2 * R_P, TURB.dissipation_rate, TURB.kinematic_viscosity)
    args = (t1, t2, TURB.u_rms, TURB.eddy_turnover_time, TURB.kolmogorov_velocity)
    r_psi = math.sqrt(s + accelerative_variance(*args)) / math.sqrt(s)
    r_nopsi = math.sqrt(s + accelerative_variance(*args, gamma_times_psi=False)) / math.sqrt(s)
    psi = max(st1 / st2, st2 / st1)
    g = float(rdf_bidisperse(rdf_onishi(st1, 93.0), rdf_onishi(st2, 93.0), psi, "raw"))
    assert close(float(rho12(psi)), rho)
    assert close(r_psi, ratio_psi) and close(r_nopsi, ratio_nopsi)
    assert close(g, g12)
    assert close(r_psi * g, kernel)


def test_zero_inertia_limit_is_saffman_turner():
    k = mono_kernel(1e-3)
    assert float(k(1, 1) / G0) == pytest.approx(1.0, abs=1e-3)
    # the identity (pi eps / 120 nu)^(1/2) (D1 + D2)^3 = Gamma0 (particula's form)
    d = 2 * R_P
    g_particula = math.sqrt(math.pi * TURB.dissipation_rate / (120 * TURB.kinematic_viscosity))
    assert g_particula * (d + d) ** 3 == pytest.approx(G0, rel=1e-14)


def test_large_inertia_limit_returns_slowly_to_the_shear_floor():
    tab = {
        "g11_model": "tabulated",
        "g11_table": (
            (50.0, 100.0, 1000.0),
            tuple(rdf_onishi(np.array([50.0, 100.0, 1000.0]), 93.0)),
        ),
    }
    got = [float(mono_kernel(st, **tab)(1, 1) / G0) for st in (50.0, 100.0, 1000.0)]
    assert close(got[0], 10.1) and close(got[1], 8.4) and close(got[2], 3.3)


def test_matrix_symmetric_positive_and_compiled_matches_numpy():
    k = ZWWKernel.for_scene(Scene.paper())
    m = k.matrix(40)
    ref = k.matrix(40, compiled=False)
    assert np.array_equal(m, m.T) and np.all(m > 0)
    np.testing.assert_allclose(m, ref, rtol=1e-13)
    np.testing.assert_allclose(m[4, 9], k(5, 10), rtol=1e-13)


@pytest.mark.numba
def test_compiled_matrix_raw_mode_small():
    k = ZWWKernel.for_scene(Scene.paper(St_k=12), g12_mode="raw", gamma_times_psi=False)
    np.testing.assert_allclose(k.matrix(6), k.matrix(6, compiled=False), rtol=1e-13)


def test_gyration_collision_spheres_and_own_stokes_numbers():
    sc = Scene.paper()
    k = ZWWKernel.for_scene(sc)
    p = k.parts(3, 7)
    rg = k.structure.radius(np.array([3, 7]))
    assert float(p["collision_radius"]) == pytest.approx(rg.sum())
    st = k.stokes(np.array([3, 7]))
    assert float(p["St_i"]) == pytest.approx(st[0]) and float(p["St_j"]) == pytest.approx(st[1])
    assert st[1] > st[0] > sc.stokes  # mass-gyration: tau_A grows as A^(1 - 1/D_f)


def test_velocity_table_calibration():
    k = mono_kernel(5.8)
    st = (1.0, 5.8, 30.0)
    model = tuple(float(mono_kernel(s).parts(1, 1)["mean_radial_velocity"] / W0) for s in st)
    same = k.with_options(velocity_table=(st, model))
    assert float(same(1, 1)) == pytest.approx(float(k(1, 1)), rel=1e-12)
    double = k.with_options(velocity_table=(st, tuple(2 * v for v in model)))
    assert float(double(1, 1)) == pytest.approx(2 * float(k(1, 1)), rel=1e-12)


def test_analytic_kernels_and_sticking():
    i, j = np.array([1, 2, 5]), np.array([3, 2, 1])
    np.testing.assert_allclose(ConstantKernel(2.0)(i, j), 2.0)
    np.testing.assert_allclose(AdditiveKernel(0.5)(i, j), 0.5 * (i + j))
    np.testing.assert_allclose(ProductKernel(0.5)(i, j), 0.5 * i * j)
    m = ProductKernel(1.0).matrix(4)
    assert m[2, 3] == 12.0 and np.array_equal(m, m.T)
    k = ConstantKernel(2.0).with_sticking(0.25)
    np.testing.assert_allclose(k.matrix(3), 0.5)
    assert k.describe()["theta"] == 0.25
    with pytest.raises(ValueError, match="theta"):
        ConstantKernel(1.0).with_sticking(1.5)
    with pytest.raises(ValueError, match="i must contain"):
        ConstantKernel(1.0)(0, 1)


def test_saffman_turner_and_abrahamson_kernels():
    sc = Scene.paper()
    st = SaffmanTurnerKernel.for_scene(sc)
    assert float(st(1, 1)) == pytest.approx(sc.saffman_turner_kernel, rel=1e-14)
    rg = st.structure.radius(np.array([4, 9]))
    assert float(st(4, 9)) == pytest.approx(
        float(saffman_turner(rg.sum(), TURB.dissipation_rate, TURB.kinematic_viscosity))
    )
    ab = AbrahamsonKernel.for_scene(sc)
    tau = sc.particle_response_time
    v2 = TURB.u_rms**2 / (1 + tau / TURB.eddy_turnover_time)
    expect = math.sqrt(8 * math.pi) * (2 * R_P) ** 2 * math.sqrt(2 * v2)
    assert float(ab(1, 1)) == pytest.approx(expect, rel=1e-12)


def test_bad_options_and_low_reynolds_number():
    with pytest.raises(ValueError, match="g11_model"):
        ZWWOptions(g11_model="bessel")
    with pytest.raises(ValueError, match="g11_table"):
        ZWWOptions(g11_model="tabulated")
    with pytest.raises(ValueError, match="increasing"):
        ZWWOptions(g11_model="tabulated", g11_table=((2.0, 1.0), (1.0, 1.0)))
    low = Turbulence.from_re_lambda(15.0, TURB.dissipation_rate, TURB.kinematic_viscosity)
    k = ZWWKernel(low, AgglomerateModel(R_P, 80.0, MU))
    with pytest.raises(ValueError, match="Re_lambda > ~21"):
        k(1, 1)


def test_calibration_options_scale_and_widen_the_collision_spheres():
    sc = Scene.paper()
    base = ZWWKernel.for_scene(sc)
    m0 = base.matrix(12)
    # a uniform scale multiplies every pair, compiled and reference paths alike
    scaled = ZWWKernel.for_scene(sc, kernel_scale=1.25)
    np.testing.assert_allclose(scaled.matrix(12), 1.25 * m0, rtol=1e-14)
    np.testing.assert_allclose(scaled.matrix(12, compiled=False), 1.25 * m0, rtol=1e-12)
    # k widens agglomerates only: Γ(1, 1) and the response times are unchanged
    wide = ZWWKernel.for_scene(sc, collision_radius_factor=1.3)
    mw = wide.matrix(12)
    assert mw[0, 0] == m0[0, 0]
    assert np.all(mw[1:, :] > m0[1:, :])
    np.testing.assert_allclose(wide.matrix(12, compiled=False), mw, rtol=1e-12)
    p = wide.parts(np.array([1, 2, 5]), np.array([1, 3, 5]))
    rg = base.structure.radius(np.array([1, 2, 3, 5]))
    np.testing.assert_allclose(
        p["collision_radius"], [2 * rg[0], 1.3 * (rg[1] + rg[2]), 2.6 * rg[3]], rtol=1e-14
    )
    np.testing.assert_allclose(p["tau_i"], base.parts(np.array([1, 2, 5]), 1)["tau_i"])
    for name, bad in (("collision_radius_factor", 0.2), ("kernel_scale", 50.0)):
        with pytest.raises(ValueError, match=name):
            ZWWOptions(**{name: bad})


def test_shipped_kernel_calibration(tmp_path):
    from smolagg.calibration import load_kernel_calibration

    cal = load_kernel_calibration()
    assert cal.name == "dnsdem-128"
    assert set(cal.options) == {"kernel_scale", "collision_radius_factor"}
    assert 1.0 < cal.options["collision_radius_factor"] < 1.6
    sc = Scene.paper(St_k=5.8)
    k = ZWWKernel.for_scene(sc, **cal.options_for(sc))
    c = cal.options_for(sc)["kernel_scale"]
    assert k(1, 1) == pytest.approx(c * ZWWKernel.for_scene(sc)(1, 1))
    # the paper scene's St_k = 5.76 lies between the calibrated 2.9 and 5.79: ln-St_k interpolation
    assert c == pytest.approx(cal.value("kernel_scale", sc))
    with pytest.raises(ValueError, match="covers St_k"):
        cal.options_for(Scene.paper(St_k=0.3))
    # ⟨v_cn⟩: the a-priori Rayleigh mean times the measured ratio (2.03 m/s measured)
    from smolagg.sticking import mean_normal_collision_velocity, scene_sticking

    v = cal.mean_normal_velocity(sc)
    factor = cal.value("collision_velocity_factor", sc)
    assert v == pytest.approx(factor * mean_normal_collision_velocity(sc))
    assert 1.9 < v < 2.2
    weak = Scene.paper(St_k=5.8, Ad=1.3)
    theta = scene_sticking(weak, mean_normal_velocity=cal.mean_normal_velocity(weak)).theta
    assert 0.03 < theta < 0.05
    with pytest.raises(ValueError, match="covers St_k"):
        cal.mean_normal_velocity(Scene.paper(St_k=0.3))
    # the ghost runs' ingredients: the monomer kernel takes the measured g11 and ⟨|w_r|⟩
    ing = ZWWKernel.for_scene(sc, **cal.ingredient_options_for(sc))
    p1 = ing.parts(1, 1)
    st_tab, g = cal.ingredient_options["g11_table"]
    # linear in ln St_k between the ghost runs, the paper scene's 5.76 just below the 5.79 run
    expected = np.interp(math.log(sc.stokes), np.log(st_tab), g)
    assert float(p1["g11"]) == pytest.approx(expected, rel=1e-12)
    assert min(g) < float(p1["g11"]) < max(g)
    w0 = (
        math.sqrt(2 / math.pi)
        * 2
        * R_P
        * math.sqrt(TURB.dissipation_rate / (15 * TURB.kinematic_viscosity))
    )
    st_w, w_tab = cal.ingredient_options["velocity_table"]
    ratio = np.interp(math.log(sc.stokes), np.log(st_w), w_tab)
    assert float(p1["mean_radial_velocity"]) == pytest.approx(ratio * w0, rel=0.02)
    for text in ("", "{", '{"name": "x"}', "[1, 2]"):
        bad = tmp_path / "cal.json"
        bad.write_text(text, encoding="utf-8")
        with pytest.raises(ValueError, match="not a readable kernel calibration"):
            load_kernel_calibration(bad)


def test_kernel_calibration_interpolates_its_stokes_table_in_log_stokes(tmp_path):
    import json

    from smolagg.calibration import CALIBRATION_FILE, load_kernel_calibration
    from smolagg.sticking import mean_normal_collision_velocity

    cal = load_kernel_calibration()
    tab = cal.stokes_table
    assert tab is not None and len(tab["stokes"]) >= 2
    lo, hi = tab["stokes"][0], tab["stokes"][1]
    # at a calibrated St_k: its own values; between two: linear in ln St_k
    per_density = Scene.paper(St_k=5.8).stokes / 80.0  # St_k ∝ ρ_p; 80 kg/m³ at St_k 5.8

    def at(stokes, **kw):
        return Scene.paper(particle_density=stokes / per_density, **kw)

    at_lo = at(lo)
    assert at_lo.stokes == pytest.approx(lo, rel=1e-9)
    assert cal.options_for(at_lo)["kernel_scale"] == pytest.approx(tab["kernel_scale"][0])
    mid = at(math.sqrt(lo * hi), Ad=13)
    w = math.log(mid.stokes / lo) / math.log(hi / lo)
    for key in cal.TABLE_KEYS:
        expect = (1 - w) * tab[key][0] + w * tab[key][1]
        assert cal.value(key, mid) == pytest.approx(expect, rel=1e-9), key
    assert cal.impact_gamma_shape(mid) == pytest.approx(
        (1 - w) * tab["impact_gamma_shape"][0] + w * tab["impact_gamma_shape"][1]
    )
    factor = cal.value("collision_velocity_factor", mid)
    assert cal.mean_normal_velocity(mid) == pytest.approx(
        factor * mean_normal_collision_velocity(mid)
    )
    # inside the range beyond the outermost St_k: the nearest value
    edge = at(0.95 * lo)
    assert cal.value("collision_velocity_factor", edge) == tab["collision_velocity_factor"][0]
    # a table out of order or of the wrong length is refused
    raw = json.loads(Path(CALIBRATION_FILE).read_text(encoding="utf-8"))
    for broken in ({"stokes": [12.0, 5.0]}, {"stokes": [5.0, 12.0], "kernel_scale": [1.0]}):
        raw["stokes_table"] = broken
        bad = tmp_path / "bad.json"
        bad.write_text(json.dumps(raw), encoding="utf-8")
        with pytest.raises(ValueError, match="stokes_table"):
            load_kernel_calibration(bad)
