"""Benchmark of the head-on JKR collision integrator (smolagg.collision) and its products.

Prints
1. throughput of 10⁴ compiled head-on impacts (dimensionless B log-uniform in [1e-3, 1e3] with
   α uniform in [0, 2]; and dimensional impacts of the paper material), against the plain
   scipy reference (``head_on_reference``, DOP853 with events) on a small subset, as a ratio;
2. the critical collision parameter B_c(α) for α = 0, 0.1, 0.3, 1 (both break rules), with the
   critical sticking velocity v_c of the paper scene's particles;
3. the a-priori head-on Θ(Ad_n) against seed Eq. (21) at the paper scene's material
   (Scene.paper(): E = 100 MPa, σ = 0.3, ρ_p = 80 kg/m³, r_p = 10 µm, α = 0.2), for
   ⟨v_cn⟩ = 0.2 m/s, 2 m/s and the a-priori ZWW estimate of ``smolagg.sticking`` at
   St_k = 5.8 (≈ 0.87 m/s). The paper does not report ⟨v_cn⟩; 2 m/s is 0.2 in its units
   (U0 = 10 m/s), of the order of u′ = 2.8 m/s; 0.2 m/s is ten times slower.

Run: ``.venv/bin/python -m benchmarks.bench_collision``.
"""

from __future__ import annotations

import math
import time

import numpy as np
import pandas as pd

from smolagg import collision
from smolagg.params import Scene
from smolagg.sticking_headon import compare_with_eq21_for_scene

N_IMPACTS = 10_000
N_REFERENCE = 20
MEAN_NORMAL_VELOCITIES = (0.2, 2.0)  # [m/s]


def _throughput() -> None:
    t0 = time.perf_counter()
    collision.head_on(0.3, 0.2)  # compile or load the numba cache
    t_compile = time.perf_counter() - t0

    rng = np.random.default_rng(2024)
    b = 10.0 ** rng.uniform(-3.0, 3.0, N_IMPACTS)
    alpha = rng.uniform(0.0, 2.0, N_IMPACTS)
    res = collision.head_on(b, alpha)

    p = Scene.paper().particles
    v = rng.rayleigh(2.0 * math.sqrt(2.0 / math.pi), N_IMPACTS)  # mean 2 m/s
    gamma = 10.0 ** rng.uniform(-3.0, 0.0, N_IMPACTS)
    t1 = time.perf_counter()
    dim = collision.head_on_impacts(
        v, p.radius, p.density, p.youngs_modulus, p.poisson_ratio, gamma, p.damping
    )
    t_dim = time.perf_counter() - t1

    t2 = time.perf_counter()
    for k in range(N_REFERENCE):
        collision.head_on_reference(float(b[k]), float(alpha[k]))
    t_ref = (time.perf_counter() - t2) / N_REFERENCE

    per_impact = res.wall_time / N_IMPACTS
    print("== head-on collisions: throughput ==")
    print(f"first call (compile or cache load)      : {t_compile:8.3f} s")
    rows = [
        ("compiled, B in [1e-3,1e3], alpha in [0,2]", res.wall_time, per_impact, res.ok),
        ("compiled, paper material, v ~ Rayleigh(2 m/s)", t_dim, t_dim / N_IMPACTS, dim.ok),
    ]
    for name, total, each, ok in rows:
        print(
            f"{name:46s}: {N_IMPACTS} impacts in {total:6.3f} s "
            f"({each * 1e6:7.1f} us/impact, all ok: {ok})"
        )
    print(
        f"{'scipy reference (DOP853), first ' + str(N_REFERENCE):46s}: "
        f"{t_ref * 1e6:9.1f} us/impact  -> compiled is {t_ref / per_impact:6.0f}x faster"
    )
    print(
        f"steps per impact: mean {res.n_steps.mean():.0f}, max {res.n_steps.max()}; "
        f"max energy-balance error {res.energy_error.max():.1e}"
    )


def _critical_table() -> None:
    p = Scene.paper().particles
    alphas = np.array([0.0, 0.1, 0.3, 1.0])
    rows = []
    for rule in collision.BREAK_RULES:
        t0 = time.perf_counter()
        bc = collision.critical_collision_parameter(alphas, break_rule=rule)
        dt = time.perf_counter() - t0
        vc = collision.critical_velocity_from_properties(
            p.radius,
            p.density,
            p.youngs_modulus,
            p.poisson_ratio,
            p.surface_energy,
            alphas,
            break_rule=rule,
        )
        for a, b_c, v_c in zip(alphas, bc, vc, strict=True):
            rows.append({"break_rule": rule, "alpha": a, "B_c": b_c, "v_c [m/s]": v_c})
        print(f"B_c for {rule!r}: {dt:.3f} s for {alphas.size} values (bisection to 1e-8)")
    df = pd.DataFrame(rows)
    print("== critical collision parameter B_c(alpha); v_c for Scene.paper() particles ==")
    print(
        f"(gamma = {p.surface_energy:.4g} J/m^2, E = {p.youngs_modulus:.3g} Pa, rho_p = "
        f"{p.density:g} kg/m^3, r_p = {p.radius:g} m)"
    )
    print(df.to_string(index=False, float_format=lambda x: f"{x:.6g}"))


def _theta_tables() -> None:
    from smolagg.sticking import mean_normal_collision_velocity

    scene = Scene.paper()
    v_zww = mean_normal_collision_velocity(scene)
    cases = [(v, "") for v in MEAN_NORMAL_VELOCITIES] + [(v_zww, " (a-priori ZWW, St_k = 5.8)")]
    for v, label in cases:
        df = compare_with_eq21_for_scene(scene, v)
        print(
            f"== a-priori head-on Theta vs seed Eq. (21), <v_cn> = {v:.4g} m/s{label}: "
            f"S = E_ij/(rho_p <v_cn>^2) = {df.attrs['stiffness_ratio']:.4g}, "
            f"alpha = {df.attrs['alpha']:g}, Rayleigh, break at -delta_C, "
            f"B_c = {df.attrs['B_c']:.4f} =="
        )
        print(df.to_string(index=False, float_format=lambda x: f"{x:.4g}"))


def main() -> None:
    """Print the throughput, the B_c table and the Θ comparison tables."""
    _throughput()
    print()
    _critical_table()
    print()
    _theta_tables()


if __name__ == "__main__":
    main()
