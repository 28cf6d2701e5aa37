"""Kernel calibration from the DNS-DEM's measured Γ(i, j): the ``dnsdem-128`` option of smolagg.

At each calibrated St_k the ZWW kernel with gyration-radius spheres (Eqs. 13, 15) is fitted to
the collision kernel by agglomerate sizes measured in the most adhesive committed run (it
sticks 96–100 % of its collisions, so rebound re-collisions are rare), with two parameters: a
uniform factor c on Γ (the monomer level, g11⟨|w_r|⟩) and the collision-radius factor k of
agglomerates (R_c = k R_g for A ≥ 2). Least squares in ln Γ weighted by the collision counts
(the Poisson variance of ln C is 1/C). Beside them, from every adhesive run at that St_k: the
ratio of the measured ⟨v_cn⟩ to the a-priori (π/2)⟨|w_r|⟩, and the maximum-likelihood shape of
a gamma law for the normal impact speeds, and the shapes (a, c) of a generalised gamma law
for the same speeds (the head-on Θ's law). The per-St_k values ship as the ``stokes_table`` of
``smolagg/data/kernel_calibration.json`` (the top-level values are those of the paper's
St_k = 5.8) with their provenance; ``python -m validation calibrate`` rewrites it, and the
tests refit it from the committed data.
"""

from __future__ import annotations

import json
from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares

from smolagg.calibration import CALIBRATION_FILE
from smolagg.kernels import ZWWKernel
from validation.collision_rates import measured_kernel
from validation.reference import ReferenceRun, code_commit, load_run, paper_runs, smolagg_scene


def calibration_runs() -> dict[float, str]:
    """Per St_k (the paper's label): the run of the Γ(i, j) fit, the committed JKR run (first
    seed) with the highest per-collision sticking fraction, so that rebound re-collisions are
    rare; of runs that tie (every collision sticks, e.g. St_k = 5.8 at Ad = 64, 128, 256) the
    lowest Ad, the least restructured agglomerates."""
    best: dict[float, ReferenceRun] = {}
    for r in paper_runs(contacts=("jkr",)):
        old = best.get(r.stokes)
        key = (r.summary["sticking_fraction"], -r.adhesion)
        if old is None or key > (old.summary["sticking_fraction"], -old.adhesion):
            best[r.stokes] = r
    return {st: best[st].name for st in sorted(best)}


def velocity_runs() -> dict[float, tuple[str, ...]]:
    """Per St_k: the runs whose measured impact speeds calibrate ⟨v_cn⟩ and the gamma shape
    (every committed JKR run of that St_k, first seed)."""
    out: dict[float, list[str]] = {}
    for r in paper_runs(contacts=("jkr",)):
        out.setdefault(r.stokes, []).append(r.name)
    return {st: tuple(sorted(out[st])) for st in sorted(out)}


def ghost_runs() -> tuple[str, ...]:
    """The committed ghost runs (first seed), whose g(2r_p) and ⟨|w_r|⟩ make the
    ghost-ingredients kernel."""
    return tuple(r.name for r in paper_runs(contacts=("ghost",)))


#: The St_k whose values are also the file's top-level ones (the paper's scene).
PRIMARY_STOKES = 5.8
NAME = "dnsdem-128"


@dataclass(frozen=True)
class CalibrationFit:
    kernel_scale: float
    collision_radius_factor: float
    kernel_scale_std: float
    collision_radius_factor_std: float
    rms_log_residual: float
    pairs: list[dict]


def model_ratio(run: ReferenceRun, i, j, scale: float, factor: float) -> np.ndarray:
    """Γ(i, j)/Γ0 of the ZWW kernel with (c, k) for the run's scene."""
    scene = smolagg_scene(run)
    k = ZWWKernel.for_scene(scene, kernel_scale=scale, collision_radius_factor=factor)
    n = int(max(np.max(i), np.max(j)))
    m = k.matrix(n) / scene.saffman_turner_kernel
    return m[np.asarray(i) - 1, np.asarray(j) - 1]


def fit_calibration(
    runs: list[ReferenceRun], max_size: int = 4, min_collisions: int = 30, t_from: float = 1.0
) -> CalibrationFit:
    data = []
    for r in runs:
        f = measured_kernel(r, max_size, t_from)
        f = f[f["collisions"] >= min_collisions]
        data.append((r, f))

    def residuals(x):
        out = []
        for r, f in data:
            model = model_ratio(r, f["i"], f["j"], x[0], x[1])
            out.append(np.sqrt(f["collisions"]) * (np.log(model) - np.log(f["dns"])))
        return np.concatenate(out)

    sol = least_squares(residuals, [1.0, 1.0], bounds=([0.01, 0.5], [10.0, 3.0]))
    res = sol.fun
    dof = max(res.size - 2, 1)
    cov = np.linalg.inv(sol.jac.T @ sol.jac) * float(res @ res) / dof
    weights = np.concatenate([f["collisions"].to_numpy() for _, f in data])
    rms = float(np.sqrt(np.sum(res**2) / np.sum(weights)))
    pairs = [
        {
            "run": r.name,
            "i": int(a),
            "j": int(b),
            "collisions": int(c),
            "gamma_over_gamma0": float(g),
        }
        for r, f in data
        for a, b, c, g in zip(f["i"], f["j"], f["collisions"], f["dns"], strict=True)
    ]
    return CalibrationFit(
        float(sol.x[0]),
        float(sol.x[1]),
        float(np.sqrt(cov[0, 0])),
        float(np.sqrt(cov[1, 1])),
        rms,
        pairs,
    )


def collision_velocity_factor(runs: list[ReferenceRun]) -> float:
    """Collision-count weighted mean of measured ⟨v_cn⟩ / a-priori (π/2)⟨|w_r|⟩ [-]."""
    from smolagg.sticking import mean_normal_collision_velocity
    from validation.predict import measured_mean_normal_velocity

    w = np.array([float(r.summary["collisions"]) for r in runs])
    ratio = np.array(
        [
            measured_mean_normal_velocity(r) / mean_normal_collision_velocity(smolagg_scene(r))
            for r in runs
        ]
    )
    return float(w @ ratio / w.sum())


def _impact_speeds(runs: list[ReferenceRun]) -> np.ndarray:
    # the positive v_cn [U0] of the runs' collisions at t >= T_TRANSIENT (a creeping touch at
    # v_cn <= 0 has no place in a law on (0, inf))
    from validation.metrics import T_TRANSIENT

    v = np.concatenate([r.primary_collisions(T_TRANSIENT)["v_cn"].to_numpy() for r in runs])
    return v[v > 0.0]


def impact_gamma_shape(runs: list[ReferenceRun]) -> float:
    """Maximum-likelihood shape k of a gamma law (location 0) for the normal impact speeds
    v_cn of the runs' collisions between agglomerates at t ≥ T_TRANSIENT [-]."""
    from scipy import stats

    v = _impact_speeds(runs)
    shape, _, _ = stats.gamma.fit(v / v.mean(), floc=0.0)
    return float(shape)


def impact_gengamma_shapes(runs: list[ReferenceRun]) -> tuple[float, float]:
    """Maximum-likelihood shapes (a, c) of a generalised gamma law (location 0) for the same
    impact speeds as :func:`impact_gamma_shape` [-]."""
    from scipy import stats

    v = _impact_speeds(runs)
    a, c, _, _ = stats.gengamma.fit(v / v.mean(), floc=0.0)
    return float(a), float(c)


def ingredient_table(runs: list[ReferenceRun]) -> dict[str, list[float]]:
    """g(2r_p) and ⟨|w_r|⟩/⟨|w_r|⟩₀ at contact of ghost runs (t ≥ T_TRANSIENT), by St_k, with
    ⟨|w_r|⟩₀ = (2/π)^{1/2} 2r_p (ε/15ν)^{1/2} the zero-inertia value (docs/kernels.md W1, W2)."""
    from validation.metrics import T_TRANSIENT

    rows = []
    for r in runs:
        ps = r.pair_statistics()
        ps = ps[ps["time"] >= T_TRANSIENT]
        w = float(np.sum(ps["mean_abs_wr"] * ps["n_pairs"]) / np.sum(ps["n_pairs"]))
        w0 = np.sqrt(2.0 / np.pi) * 2.0 * r.radius * np.sqrt(r.epsilon0 / (15.0 * r.viscosity))
        rows.append((smolagg_scene(r).stokes, float(np.mean(ps["g_contact"])), w / w0))
    rows.sort()
    return {
        "stokes": [round(a, 6) for a, _, _ in rows],
        "g11": [round(b, 6) for _, b, _ in rows],
        "velocity_ratio": [round(c, 6) for _, _, c in rows],
    }


@dataclass(frozen=True)
class StokesCalibration:
    """Everything calibrated at one St_k."""

    stokes: float
    fit: CalibrationFit
    kernel_runs: list[ReferenceRun]
    velocity_runs: list[ReferenceRun]
    velocity_factor: float
    gamma_shape: float
    gengamma_shapes: tuple[float, float]


def calibrate_stokes(label: float) -> StokesCalibration:
    """Fit the kernel, the ⟨v_cn⟩ factor and the gamma shape at the paper St_k ``label``."""
    kernel_runs = [load_run(calibration_runs()[label])]
    speed_runs = [load_run(n) for n in velocity_runs()[label]]
    return StokesCalibration(
        smolagg_scene(kernel_runs[0]).stokes,
        fit_calibration(kernel_runs),
        kernel_runs,
        speed_runs,
        collision_velocity_factor(speed_runs),
        impact_gamma_shape(speed_runs),
        impact_gengamma_shapes(speed_runs),
    )


def calibration_record(per_stokes: list[StokesCalibration]) -> dict:
    per_stokes = sorted(per_stokes, key=lambda c: c.stokes)
    primary = min(per_stokes, key=lambda c: abs(c.stokes - PRIMARY_STOKES))
    scene = smolagg_scene(primary.kernel_runs[0])
    stokes = [c.stokes for c in per_stokes]
    runs = {r.name: r for c in per_stokes for r in c.kernel_runs + c.velocity_runs}
    return {
        "name": NAME,
        "description": (
            "ZWW kernel with gyration-radius spheres calibrated to the collision kernel by "
            "agglomerate sizes of smolagg's embedded DNS-DEM (128³, 40 000 particles, the most "
            "adhesive run per St_k), the ratio of the measured mean impact speed to the "
            "a-priori (π/2)⟨|w_r|⟩ and the gamma and generalised gamma shapes of the impact "
            "speeds, per St_k "
            "(stokes_table; interpolated in ln St_k); valid near the calibration's St_k and Re_λ"
        ),
        "options": {
            "kernel_scale": round(primary.fit.kernel_scale, 6),
            "collision_radius_factor": round(primary.fit.collision_radius_factor, 6),
        },
        "collision_velocity_factor": round(primary.velocity_factor, 6),
        "impact_gamma_shape": round(primary.gamma_shape, 6),
        "stokes_table": {
            "stokes": [round(x, 6) for x in stokes],
            "kernel_scale": [round(c.fit.kernel_scale, 6) for c in per_stokes],
            "collision_radius_factor": [
                round(c.fit.collision_radius_factor, 6) for c in per_stokes
            ],
            "collision_velocity_factor": [round(c.velocity_factor, 6) for c in per_stokes],
            "impact_gamma_shape": [round(c.gamma_shape, 6) for c in per_stokes],
            "impact_gengamma_a": [round(c.gengamma_shapes[0], 6) for c in per_stokes],
            "impact_gengamma_c": [round(c.gengamma_shapes[1], 6) for c in per_stokes],
            "kernel_scale_std": [round(c.fit.kernel_scale_std, 6) for c in per_stokes],
            "collision_radius_factor_std": [
                round(c.fit.collision_radius_factor_std, 6) for c in per_stokes
            ],
            "rms_log_residual": [round(c.fit.rms_log_residual, 6) for c in per_stokes],
            "kernel_runs": [[r.name for r in c.kernel_runs] for c in per_stokes],
            "velocity_runs": [[r.name for r in c.velocity_runs] for c in per_stokes],
        },
        "uncertainty": {
            "kernel_scale": round(primary.fit.kernel_scale_std, 6),
            "collision_radius_factor": round(primary.fit.collision_radius_factor_std, 6),
            "rms_log_residual": round(primary.fit.rms_log_residual, 6),
        },
        "valid": {
            "stokes": [round(0.9 * min(stokes), 4), round(1.1 * max(stokes), 4)],
            "re_lambda": [
                round(0.9 * scene.turbulence.re_lambda, 3),
                round(1.1 * scene.turbulence.re_lambda, 3),
            ],
        },
        "provenance": {
            "runs": [
                {
                    "name": r.name,
                    "code_version": r.metadata.get("code_version"),
                    "seed": r.metadata.get("seed"),
                }
                for r in runs.values()
            ],
            "fitted_at_commit": code_commit(),
            "command": "python -m validation calibrate",
            "pairs": [p for c in per_stokes for p in c.fit.pairs],
        },
    }


def main(argv: list[str] | None = None) -> int:
    rec = calibration_record([calibrate_stokes(st) for st in calibration_runs()])
    ghosts = [load_run(n) for n in ghost_runs()]
    if ghosts:
        tab = ingredient_table(ghosts)
        rec["ingredients"] = tab | {"runs": [g.name for g in ghosts]}
        rec["ingredient_options"] = {
            "g11_model": "tabulated",
            "g11_table": [tab["stokes"], tab["g11"]],
            "velocity_table": [tab["stokes"], tab["velocity_ratio"]],
        }
    CALIBRATION_FILE.parent.mkdir(parents=True, exist_ok=True)
    CALIBRATION_FILE.write_text(
        json.dumps(rec, indent=1, ensure_ascii=False) + "\n", encoding="utf-8"
    )
    print(json.dumps(rec["stokes_table"]["stokes"]), json.dumps(rec["options"]))
    print(f"written {CALIBRATION_FILE}")
    return 0
