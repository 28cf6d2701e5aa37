"""Zero escapes on bad input: a table of bad command lines and bad API calls.

Every CLI case must exit with code 2 and one line on stderr (no traceback); every API case
must raise a ``ValueError`` whose message names the parameter. No case is marked ``xfail``.
"""

from __future__ import annotations

import math
import zipfile

import numpy as np
import pytest

from smolagg.cli import main
from smolagg.design import DesignInputs, design_call
from smolagg.lookup import KernelTable
from smolagg.params import Fluid, Particles, Scene, Turbulence
from smolagg.units import parse_time

GOOD_SCENE = """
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
"""

#: (id, scene-file text or None, argv with {scene} for the file, words the error must hold)
CLI_CASES = [
    ("table-st-overflow", None, ["table", "--St-range", "1e-300", "1e300"], "St-range"),
    ("table-st-reversed", None, ["table", "--St-range", "5", "2"], "St-range"),
    ("table-re-too-low", None, ["table", "--Re-range", "10", "100"], "Re-range"),
    ("table-sizes-0", None, ["table", "--sizes", "0"], "sizes"),
    ("table-theta-0", None, ["table", "--theta", "0"], "theta"),
    ("table-theta-2", None, ["table", "--theta", "2"], "theta"),
    (
        "table-bad-suffix",
        None,
        [
            "table",
            "--out",
            "t.txt",
            "--sizes",
            "2",
            "--St-range",
            "1",
            "2",
            "--Re-range",
            "50",
            "60",
        ],
        "must end in",
    ),
    ("table-chi-huge", None, ["table", "--chi", "1e300"], "chi"),
    ("table-sizes-huge", None, ["table", "--sizes", "100000"], "GB"),
    ("table-scene-missing", None, ["table", "--scene", "none.toml"], "not found"),
    ("run-sizes-1e5-discrete", None, ["run", "--sizes", "100000", "--solver", "discrete"], "GB"),
    ("run-sizes-1", None, ["run", "--sizes", "1"], "sizes"),
    ("run-sizes-huge", None, ["run", "--sizes", "10000000"], "sizes"),
    ("run-t-end-1e300", None, ["run", "--t-end", "1e300"], "t_end"),
    ("run-t-end-negative", None, ["run", "--t-end", "-1"], "t-end"),
    ("run-t-end-zero", None, ["run", "--t-end", "0s"], "t-end"),
    ("run-t-end-nan", None, ["run", "--t-end", "nan"], "t-end"),
    ("run-t-end-inf", None, ["run", "--t-end", "inf ms"], "t-end"),
    ("run-t-end-bad-unit", None, ["run", "--t-end", "10parsec"], "t-end"),
    ("run-method-euler", None, ["run", "--method", "euler"], "method"),
    ("run-solver-magic", None, ["run", "--solver", "magic"], "solver"),
    ("run-theta-1.5", None, ["run", "--theta", "1.5"], "theta"),
    ("run-St-negative", None, ["run", "--St", "-5"], "St"),
    ("run-scene-missing", None, ["run", "--scene", "none.toml"], "not found"),
    ("run-scene-and-St", GOOD_SCENE, ["run", "--scene", "{scene}", "--St", "5"], "--St"),
    ("scene-kernel-foo", GOOD_SCENE + "[kernel]\nfoo = 3\n", ["run", "--scene", "{scene}"], "foo"),
    ("scene-fluid-3", "fluid = 3\n", ["run", "--scene", "{scene}"], "fluid"),
    ("scene-unknown-table", "[colour]\nred = 1\n", ["run", "--scene", "{scene}"], "colour"),
    (
        "scene-unknown-key",
        GOOD_SCENE.replace("density = 2500.0", "density = 2500.0\ncolour = 1"),
        ["run", "--scene", "{scene}"],
        "colour",
    ),
    (
        "scene-method-euler",
        GOOD_SCENE + "[run]\nmethod = 'euler'\n",
        ["run", "--scene", "{scene}"],
        "method",
    ),
    (
        "scene-estimate-yes",
        GOOD_SCENE + "[run]\nestimate_error = 'yes'\n",
        ["run", "--scene", "{scene}"],
        "estimate_error",
    ),
    (
        "scene-estimate-no",
        GOOD_SCENE + "[run]\nestimate_error = 'no'\n",
        ["run", "--scene", "{scene}"],
        "estimate_error",
    ),
    (
        "scene-radius-metres",
        GOOD_SCENE.replace("radius = 5e-6", "radius = 5.0"),
        ["run", "--scene", "{scene}"],
        "radius",
    ),
    (
        "scene-density-bool",
        GOOD_SCENE.replace("density = 2500.0", "density = true"),
        ["run", "--scene", "{scene}"],
        "density",
    ),
    (
        "scene-phi-dense",
        GOOD_SCENE.replace("1.6e11", "1e18"),
        ["run", "--scene", "{scene}"],
        "volume fraction",
    ),
    (
        "scene-sizes-2.5",
        GOOD_SCENE + "[run]\nsizes = 2.5\n",
        ["run", "--scene", "{scene}"],
        "sizes",
    ),
    (
        "scene-t-end-unit",
        GOOD_SCENE + "[run]\nt_end = '10 parsec'\n",
        ["run", "--scene", "{scene}"],
        "t_end",
    ),
    (
        "scene-snapshots-reversed",
        GOOD_SCENE + "[run]\nt_end = 1.0\nsnapshot_times = [0.5, 0.2]\n",
        ["run", "--scene", "{scene}"],
        "increasing",
    ),
    (
        "scene-snapshots-string",
        GOOD_SCENE + "[run]\nsnapshot_times = 'soon'\n",
        ["run", "--scene", "{scene}"],
        "snapshot_times",
    ),
    (
        "scene-re-without-eps",
        GOOD_SCENE.replace("dissipation_rate = 1.0\n", ""),
        ["run", "--scene", "{scene}"],
        "dissipation_rate",
    ),
    ("scene-not-toml", "this is [not toml\n", ["run", "--scene", "{scene}"], "TOML"),
    (
        "scene-no-turbulence-air",
        GOOD_SCENE.split("[turbulence]")[0],
        ["run", "--scene", "{scene}"],
        "turbulence",
    ),
    ("scene-rtol-10", GOOD_SCENE + "[run]\nrtol = 10.0\n", ["run", "--scene", "{scene}"], "rtol"),
    (
        "scene-kernel-df",
        GOOD_SCENE + "[kernel]\nfractal_dimension = 0.01\n",
        ["run", "--scene", "{scene}"],
        "fractal_dimension",
    ),
    ("kernel-sizes-1e7", None, ["kernel", "--sizes", "10000000", "--out", "k.csv"], "sizes"),
    ("kernel-chi-1e300", None, ["kernel", "--chi", "1e300", "--out", "k.csv"], "chi"),
    ("kernel-Df-0.01", None, ["kernel", "--Df", "0.01", "--out", "k.csv"], "fractal_dimension"),
    ("kernel-Df-3.5", None, ["kernel", "--Df", "3.5", "--out", "k.csv"], "fractal_dimension"),
    ("kernel-theta-2", None, ["kernel", "--theta", "2", "--out", "k.csv"], "theta"),
    ("kernel-St-abc", None, ["kernel", "--St", "abc", "--out", "k.csv"], "St"),
    ("kernel-bad-suffix", None, ["kernel", "--sizes", "2", "--out", "k.txt"], "csv"),
    (
        "kernel-scene-and-St",
        GOOD_SCENE,
        ["kernel", "--scene", "{scene}", "--St", "1", "--out", "k.csv"],
        "--St",
    ),
    ("sticking-negative", None, ["sticking", "--Ad-n", "-3"], "Ad-n"),
    ("sticking-none", None, ["sticking"], "Ad"),
    ("sticking-both", None, ["sticking", "--Ad-n", "1", "--Ad", "2"], "Ad"),
    ("unknown-command", None, ["frobnicate"], "frobnicate"),
    ("infer-missing", None, ["infer", "none.csv"], "not found"),
    ("infer-no-columns", "a,b\n1,2\n", ["infer", "{scene}"], "columns"),
    ("infer-bad-unit", None, ["infer", "x.csv", "--time-unit", "fortnights"], "time-unit"),
]


def _run(argv, tmp_path, scene_text, capsys):
    argv = list(argv)
    if scene_text is not None:
        name = "t.csv" if argv[0] == "infer" else "scene.toml"
        f = tmp_path / name
        f.write_text(scene_text)
        argv = [a.replace("{scene}", str(f)) for a in argv]
    argv = [
        a if not a.endswith((".csv", ".txt", ".h5")) or "/" in a else str(tmp_path / a)
        for a in argv
    ]
    if argv[0] in ("run",) and "--out" not in argv:
        argv += ["--out", str(tmp_path / "out")]
    if argv[0] == "table" and "--out" not in argv:
        argv += ["--out", str(tmp_path / "t.npz")]
    try:
        code = main(argv)
    except SystemExit as exc:  # argparse usage errors
        code = exc.code
    return code, capsys.readouterr()


@pytest.mark.parametrize(
    ("scene_text", "argv", "words"),
    [pytest.param(s, a, w, id=i) for i, s, a, w in CLI_CASES],
)
def test_cli_bad_input_exits_2_with_one_line(scene_text, argv, words, tmp_path, capsys):
    code, out = _run(argv, tmp_path, scene_text, capsys)
    assert code == 2, out
    lines = out.err.strip().splitlines()
    assert len(lines) == 1, out.err
    assert "Traceback" not in out.err
    assert words.lower() in lines[0].lower(), lines[0]


def test_cli_output_folder_that_is_a_file_or_locked(tmp_path, capsys):
    f = tmp_path / "afile"
    f.write_text("x")
    args = ["run", "--t-end", "1T0", "--sizes", "5", "--no-plots"]
    assert main([*args, "--out", str(f)]) == 2
    assert "not a folder" in capsys.readouterr().err
    (tmp_path / ".busy.lock").write_text("123")
    assert main([*args, "--out", str(tmp_path / "busy")]) == 2
    assert "another run" in capsys.readouterr().err
    assert not (tmp_path / "busy").exists()


# --------------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def table():
    return KernelTable.build(sizes=3, stokes=[2.0, 4.0, 8.0], re_lambda=[80.0, 100.0])


def _write_table(path, table):
    return table.save(path)


def _damaged(kind: str, tmp_path, table) -> str:
    p = tmp_path / ("t.h5" if kind.startswith("h5") else "t.npz")
    if kind == "truncated":
        good = table.save(tmp_path / "good.npz").read_bytes()
        p.write_bytes(good[: len(good) // 2])
    elif kind == "empty":
        p.write_bytes(b"")
    elif kind in ("random", "h5-random"):
        p.write_bytes(np.random.default_rng(1).bytes(4096))
    elif kind == "incomplete":
        np.savez(p, __metadata__=np.array('{"kind": "smolagg.KernelTable"}'), stokes=[1.0, 2.0])
    elif kind == "no-metadata":
        np.savez(p, stokes=[1.0, 2.0])
    elif kind in ("nan", "reversed", "h5-nan"):
        t = KernelTable(
            table.stokes.copy(), table.re_lambda, table.log_ratio.copy(), dict(table.metadata)
        )
        t.save(p)
        from smolagg.io import load_arrays, save_arrays

        arrays, meta = load_arrays(p)
        if kind == "reversed":
            arrays["stokes"] = arrays["stokes"][::-1].copy()
        else:
            arrays["log_ratio"][0, 0, 0, 0] = np.nan
        save_arrays(p, arrays, meta)
    elif kind == "not-a-zip":
        p.write_text("hello")
    return str(p)


def _scene(**particles) -> Scene:
    import dataclasses

    base = Scene.paper()
    return base.with_(particles=dataclasses.replace(base.particles, **particles))


#: (id, call, words the ValueError must hold)
API_CASES = [
    ("inputs-kernel-foo", lambda: DesignInputs(kernel_options={"foo": 1}), "foo"),
    ("inputs-kernel-not-mapping", lambda: DesignInputs(kernel_options=3), "kernel_options"),
    ("inputs-sizes-2.5", lambda: DesignInputs(sizes=2.5), "sizes"),
    ("inputs-sizes-bool", lambda: DesignInputs(sizes=True), "sizes"),
    ("inputs-sizes-discrete-huge", lambda: DesignInputs(sizes=100_000, solver="discrete"), "GB"),
    ("inputs-sizes-2e6", lambda: DesignInputs(sizes=2_000_000), "sizes"),
    ("inputs-fast-small", lambda: DesignInputs(sizes=50, solver="fast"), "fast"),
    ("inputs-n-times-2.5", lambda: DesignInputs(n_times=2.5), "n_times"),
    ("inputs-estimate-yes", lambda: DesignInputs(estimate_error="yes"), "estimate_error"),
    ("inputs-estimate-no", lambda: DesignInputs(estimate_error="no"), "estimate_error"),
    ("inputs-method-euler", lambda: DesignInputs(method="euler"), "method"),
    ("inputs-solver", lambda: DesignInputs(solver="magic"), "solver"),
    ("inputs-rtol-10", lambda: DesignInputs(rtol=10), "rtol"),
    ("inputs-atol-nan", lambda: DesignInputs(atol=math.nan), "atol"),
    ("inputs-t-end-1e300", lambda: DesignInputs(t_end=1e300), "t_end"),
    ("inputs-t-end-nan", lambda: DesignInputs(t_end=math.nan), "t_end"),
    ("inputs-t-end-str", lambda: DesignInputs(t_end="10 s"), "t_end"),
    ("inputs-chi-1e300", lambda: DesignInputs(chi=1e300), "chi"),
    ("inputs-df-0.01", lambda: DesignInputs(fractal_dimension=0.01), "fractal_dimension"),
    ("inputs-response", lambda: DesignInputs(response_time_model="x"), "response_time_model"),
    ("inputs-loss-tol-0", lambda: DesignInputs(loss_tolerance=0), "loss_tolerance"),
    ("inputs-snapshot-nan", lambda: DesignInputs(snapshot_times=(math.nan,)), "snapshot_times"),
    ("inputs-snapshot-late", lambda: DesignInputs(snapshot_times=(1.0,)), "snapshot_times"),
    ("inputs-snapshot-empty", lambda: DesignInputs(snapshot_times=()), "snapshot_times"),
    ("inputs-scene-3", lambda: DesignInputs(scene=3), "scene"),
    ("inputs-theta-nan", lambda: DesignInputs(theta=math.nan), "theta"),
    ("inputs-radius-metres", lambda: DesignInputs(scene=_scene(radius=5.0)), "radius"),
    ("inputs-density-huge", lambda: DesignInputs(scene=_scene(density=1e7)), "density"),
    ("mapping-fluid-3", lambda: DesignInputs.from_mapping({"fluid": 3}), "fluid"),
    ("mapping-kernel-foo", lambda: DesignInputs.from_mapping({"kernel": {"foo": 3}}), "foo"),
    ("mapping-not-dict", lambda: DesignInputs.from_mapping(3), "mapping"),
    (
        "mapping-run-bool-sizes",
        lambda: DesignInputs.from_mapping({"run": {"sizes": True}}),
        "sizes",
    ),
    ("design-call-3", lambda: design_call(3), "DesignInputs"),
    ("particles-density-true", lambda: Particles(density=True), "density"),
    ("particles-radius-str", lambda: Particles(radius="abc"), "radius"),
    ("particles-radius-inf", lambda: Particles(radius=math.inf), "radius"),
    ("particles-poisson", lambda: Particles(poisson_ratio=0.5), "poisson_ratio"),
    ("fluid-density-negative", lambda: Fluid(density=-1.0), "density"),
    ("fluid-viscosity-huge-int", lambda: Fluid(dynamic_viscosity=10**400), "dynamic_viscosity"),
    ("turbulence-nan", lambda: Turbulence(math.nan, 1e-5, 1.0), "dissipation_rate"),
    (
        "scene-nu-mismatch",
        lambda: Scene(Fluid(density=2.0), Particles(), Turbulence.paper()),
        "kinematic_viscosity",
    ),
    ("build-foo", lambda: KernelTable.build(foo=1), "foo"),
    ("build-sizes-2.5", lambda: KernelTable.build(sizes=2.5), "sizes"),
    ("build-theta-0", lambda: KernelTable.build(sizes=2, theta=0.0), "theta"),
    ("build-st-extreme", lambda: KernelTable.build(sizes=2, stokes=[1e-300, 1e300]), "stokes"),
    ("build-check-error-no", lambda: KernelTable.build(sizes=2, check_error="no"), "check_error"),
    ("build-df", lambda: KernelTable.build(sizes=2, fractal_dimension=0.01), "fractal_dimension"),
    ("build-base-3", lambda: KernelTable.build(base=3), "base"),
    ("build-too-big", lambda: KernelTable.build(sizes=5000), "GB"),
    ("time-unit", lambda: parse_time("10 parsec"), "time"),
    ("time-bool", lambda: parse_time(True), "time"),
    ("time-negative", lambda: parse_time("-1 s"), "time"),
]

TABLE_CASES = [
    (
        "kernel-eps-nan",
        lambda t: t.kernel(1, 1, 3.0, 90.0, dissipation_rate=math.nan),
        "dissipation_rate",
    ),
    (
        "kernel-nu-negative",
        lambda t: t.kernel(1, 1, 3.0, 90.0, kinematic_viscosity=-1.0),
        "kinematic_viscosity",
    ),
    ("kernel-other-radius", lambda t: t.kernel(1, 1, 3.0, 90.0, particle_radius=5e-6), "radius"),
    ("kernel-other-rp-eta", lambda t: t.kernel(1, 1, 3.0, 90.0, dissipation_rate=1.0), "r_p/eta"),
    ("ratio-st-nan", lambda t: t.ratio(1, 1, math.nan, 90.0), "St_k"),
    ("ratio-outside", lambda t: t.ratio(1, 1, 50.0, 90.0), "table range"),
    ("ratio-size-0", lambda t: t.ratio(0, 1, 3.0, 90.0), "sizes"),
    ("ratio-size-float", lambda t: t.ratio(1.5, 1, 3.0, 90.0), "sizes"),
]

LOAD_CASES = [
    "truncated",
    "empty",
    "random",
    "h5-random",
    "incomplete",
    "no-metadata",
    "nan",
    "h5-nan",
    "reversed",
    "not-a-zip",
]


@pytest.mark.parametrize(("call", "words"), [pytest.param(c, w, id=i) for i, c, w in API_CASES])
def test_api_bad_input_raises_value_error_naming_it(call, words):
    with pytest.raises(ValueError, match=None) as err:
        call()
    assert words.lower() in str(err.value).lower(), str(err.value)


@pytest.mark.parametrize(("call", "words"), [pytest.param(c, w, id=i) for i, c, w in TABLE_CASES])
def test_table_bad_lookup_raises_value_error(table, call, words):
    with pytest.raises(ValueError) as err:
        call(table)
    assert words.lower() in str(err.value).lower(), str(err.value)


@pytest.mark.parametrize("kind", LOAD_CASES)
def test_damaged_table_files_raise_value_error(kind, table, tmp_path):
    path = _damaged(kind, tmp_path, table)
    with pytest.raises(ValueError):
        KernelTable.load(path)


def test_a_good_table_still_loads(table, tmp_path):
    back = KernelTable.load(table.save(tmp_path / "t.h5"))
    assert np.array_equal(back.log_ratio, table.log_ratio)
    assert not zipfile.is_zipfile(tmp_path / "t.h5")


# --------------------------------------------------------------------------------------------
# The population-balance solvers and the head-on contact model
K = np.ones((5, 5))


def _solvers():
    from smolagg.fastpbe import solve_fast
    from smolagg.sectional import hybrid_grid, solve_sectional
    from smolagg.solvers import solve_pbe

    return solve_pbe, solve_fast, solve_sectional, hybrid_grid


def _pbe(kernel=K, n0=1.0, **kw):
    return _solvers()[0](kernel, n0, [0.0, 1.0], **kw)


def _fast(**kw):
    _, solve_fast, _, _ = _solvers()
    kernel = kw.pop("kernel", lambda i, j: 1.0 + 0 * i * j)
    return solve_fast(kernel, kw.pop("n", 2000), kw.pop("n0", 1.0), [0.0, 1.0], **kw)


def _sectional(**kw):
    _, _, solve_sectional, hybrid_grid = _solvers()
    kernel = kw.pop("kernel", lambda u, v: 1.0 + 0 * u * v)
    if "n_init" not in kw:
        kw["n0"] = 1.0
    return solve_sectional(kernel, hybrid_grid(100.0), [0.0, 1.0], **kw)


SOLVER_CASES = [
    ("solve-pbe-rtol-10", lambda: _pbe(rtol=10), "rtol"),
    ("solve-pbe-rtol-0", lambda: _pbe(rtol=0.0), "rtol"),
    ("solve-pbe-rtol-nan", lambda: _pbe(rtol=math.nan), "rtol"),
    ("solve-pbe-max-order-2.7", lambda: _pbe(max_order=2.7), "max_order"),
    ("solve-pbe-max-order-true", lambda: _pbe(max_order=True), "max_order"),
    ("solve-pbe-max-steps-2.5", lambda: _pbe(max_steps=2.5), "max_steps"),
    ("solve-pbe-max-steps-0", lambda: _pbe(max_steps=0), "max_steps"),
    ("solve-pbe-kernel-1e300", lambda: _pbe(K * 1e300), "kernel"),
    ("solve-pbe-n0-1e300", lambda: _pbe(n0=1e300), "n0"),
    ("solve-pbe-t-1e300", lambda: _solvers()[0](K, 1.0, [0.0, 1e300]), "t_eval"),
    ("solve-fast-size-2.5", lambda: _fast(n=2000.5), "size_count"),
    ("solve-fast-kernel-1e300", lambda: _fast(kernel=lambda i, j: 1e300 + 0 * i * j), "kernel"),
    ("solve-fast-rtol-10", lambda: _fast(rtol=10), "rtol"),
    (
        "solve-sectional-kernel-1e300",
        lambda: _sectional(kernel=lambda u, v: 1e300 + 0 * u),
        "kernel",
    ),
    ("solve-sectional-max-steps-2.5", lambda: _sectional(max_steps=2.5), "max_steps"),
    (
        "solve-sectional-nan-start",
        lambda: _sectional(n_init=np.full(_solvers()[3](100.0).size, np.nan)),
        "n_init",
    ),
    ("solve-fast-nan-start", lambda: _fast(n_init=np.full(2000, np.nan)), "n_init"),
]


@pytest.mark.parametrize(("call", "words"), [pytest.param(c, w, id=i) for i, c, w in SOLVER_CASES])
def test_solver_bad_input(call, words):
    with pytest.raises(ValueError) as err:
        call()
    assert words.lower() in str(err.value).lower(), str(err.value)


#: Tiny horizons t_end Γ_s n_s are no error: the solvers integrate them in τ = t/t_end and
#: return the start plus the first collisions, n(2) = n(1)² Γ t/2 (the docs promise any units).
TINY_HORIZONS = [
    ("solve-pbe-kernel-1e-300", lambda: _pbe(K * 1e-300), 1e-300),
    ("solve-pbe-n0-1e-300", lambda: _pbe(n0=1e-300), 1e-300),
    ("solve-fast-kernel-1e-300", lambda: _fast(kernel=lambda i, j: 1e-300 + 0 * i * j), 1e-300),
    (
        "solve-sectional-kernel-1e-300",
        lambda: _sectional(kernel=lambda u, v: 1e-300 + 0 * u),
        1e-300,
    ),
]


@pytest.mark.parametrize(
    ("call", "horizon"), [pytest.param(c, h, id=i) for i, c, h in TINY_HORIZONS]
)
def test_tiny_horizons_return_the_start(call, horizon):
    res = call()
    assert res.success and np.all(np.isfinite(res.n))
    u = res.n[-1] / res.n_scale
    assert u[0] == pytest.approx(1.0, rel=1e-12)
    assert u[1] == pytest.approx(horizon / 2, rel=1e-6)  # ½ Γ n0² t, scaled
    assert res.time_scale == pytest.approx(1.0 / horizon, rel=1e-12)


def test_critical_collision_parameter_past_its_range_warns():
    from smolagg.collision import critical_collision_parameter

    with pytest.warns(UserWarning, match="damping"):
        value = critical_collision_parameter(2.6)
    assert 0 < value < 1e-59  # the floor, an upper bound of B_c: every collision sticks


def count_cases() -> int:
    """Number of bad-input cases in this table (for the report)."""
    return (
        len(CLI_CASES)
        + 2
        + len(API_CASES)
        + len(TABLE_CASES)
        + len(LOAD_CASES)
        + len(SOLVER_CASES)
        + len(TINY_HORIZONS)
        + 1
    )
