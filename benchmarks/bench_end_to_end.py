"""The DEM speed goals' two scenes end to end, beside the FFT floor (``make bench``).

For each scene — St_k = 5.8 at Ad = 64 (JKR at λ = 1/32, dt_C = 6.25e-5) and at Ad = 1.3 (JKR
at full stiffness, the paper's dt_C = 6.25e-6) — the committed scene file of ``dnsdem/data/``
is run as ``python -m dnsdem.dem run`` in a subprocess at 2 threads with dnsdem's default
stepper (:data:`STEPPER_KEYS`: the exact flight of isolated particles, and settled
agglomerates crossing fluid steps as rigid bodies; both checked against the seed spread at
Ad = 1.3, 13 and 64, at Ad = 1.3 the rigid crossing with three seeds of its own against the
old step's three, ``docs/validation.md``), from process start to the last table (the spin-up
field comes from the cache; a fresh machine computes it first, ~20 min). The 128³ fluid step
and its 9-FFT floor at 2 threads are measured just before and just after each scene: this VM's
speed moves by 2× within an hour, and the bracket says which speed a wall time was measured at.
Goal: ≤ 10 min each.

Run alone: ``.venv/bin/python -m benchmarks.bench_end_to_end [Ad64] [Ad1.3]`` (40–60 min for
both on a quiet machine).
"""

from __future__ import annotations

import json
import subprocess
import sys
import tempfile
import time
import tomllib
from pathlib import Path

from dnsdem.config import SceneConfig, parse_scene
from validation.reference import DATA_DIR

#: The goal's scenes: label → committed run folder.
SCENES = {
    "Ad64": "dem_paper128_St5.8_Ad64",
    "Ad1.3": "dem_paper128_St5.8_Ad1.3",
}
THREADS = 2
GOAL_MIN = 10.0
#: The [numerics] keys of the stepper, which the bench takes from dnsdem's defaults (the
#: committed runs recorded the stepper they used: ``isolated_flight = "substeps"`` and
#: ``settled_agglomerates = "soft"``).
STEPPER_KEYS = ("isolated_flight", "settled_agglomerates")


def scene_for_bench(label: str, threads: int = THREADS) -> SceneConfig:
    """The committed scene of :data:`SCENES` ``label`` at ``threads`` threads with dnsdem's
    default stepper (:data:`STEPPER_KEYS`)."""
    data = tomllib.loads((DATA_DIR / SCENES[label] / "scene.toml").read_text())
    data["fluid"]["threads"] = threads
    for key in STEPPER_KEYS:
        data["numerics"].pop(key, None)
    data["scene"]["name"] = f"bench-{data['scene']['name']}"
    return parse_scene(data)


def _floor() -> tuple[float, float]:
    from benchmarks.bench_dnsdem_fluid import _measure

    t_step, t_floor, _ = _measure(128, THREADS, 7)
    return t_step, t_floor


def run_scene(label: str) -> dict:
    """Run one goal scene end to end; returns its wall time [s], the time loop's split, its
    collision count and Γ/Γ0, and the fluid step / FFT floor [s] before and after."""
    step0, floor0 = _floor()
    with tempfile.TemporaryDirectory(prefix="bench-e2e-") as tmp:
        path = Path(tmp) / "scene.toml"
        path.write_text(scene_for_bench(label).to_toml())
        out = Path(tmp) / "out"
        run = ["run", str(path), "--output", str(out), "--no-progress"]
        cmd = [sys.executable, "-m", "dnsdem.dem", *run]
        t0 = time.perf_counter()
        subprocess.run(cmd, check=True, capture_output=True)
        wall = time.perf_counter() - t0
        meta = json.loads((out / "metadata.json").read_text())
    step1, floor1 = _floor()
    c = meta["counters"]
    n_fluid = meta["scene"]["scene"]["t_end"] / meta["scene"]["numerics"]["dt_fluid"]
    return {
        "scene": label,
        "wall_s": wall,
        "kernel_s": c["wall_kernel"],
        "neighbors_s": c["wall_neighbors"],
        "loop_s": c["wall_steps"],
        "collisions": meta["summary"]["collisions"],
        "gamma_over_gamma0": meta["summary"]["gamma_over_gamma0"],
        "fluid_steps": n_fluid,
        "step_before_s": step0,
        "floor_before_s": floor0,
        "step_after_s": step1,
        "floor_after_s": floor1,
    }


def main(argv: list[str] | None = None) -> None:
    labels = [a for a in (argv or []) if a in SCENES] or list(SCENES)
    print(
        f"End to end at {THREADS} threads, dnsdem's default stepper (committed scene files; "
        "goal "
        f"{GOAL_MIN:g} min each), with the 128³ fluid step and 9-FFT floor before / after"
    )
    print(
        f"  {'scene':6s} {'wall':>6s} {'kernel':>7s} {'nlist':>6s} {'rest':>6s}  "
        f"{'step ms':>13s} {'floor ms':>13s}  {'n_F floors':>11s}  collisions  Γ/Γ0"
    )
    for label in labels:
        r = run_scene(label)
        rest = r["loop_s"] - r["kernel_s"] - r["neighbors_s"]
        floors = r["fluid_steps"] * 0.5 * (r["floor_before_s"] + r["floor_after_s"])
        print(
            f"  {label:6s} {r['wall_s'] / 60:5.1f}m {r['kernel_s']:6.0f}s "
            f"{r['neighbors_s']:5.0f}s {rest:5.0f}s  "
            f"{1e3 * r['step_before_s']:6.1f}/{1e3 * r['step_after_s']:<6.1f} "
            f"{1e3 * r['floor_before_s']:6.1f}/{1e3 * r['floor_after_s']:<6.1f}  "
            f"{floors / 60:9.1f}m  {r['collisions']:10.0f}  {r['gamma_over_gamma0']:.4f}  "
            f"(goal {GOAL_MIN:g} min: {'met' if r['wall_s'] <= 60 * GOAL_MIN else 'not met'})",
            flush=True,
        )


if __name__ == "__main__":
    main(sys.argv[1:])
