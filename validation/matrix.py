"""The reference matrix: every DNS-DEM scene the validation asks for, by folder name.

Each entry is a dnsdem preset (the paper's 128³ scene at St_k, Ad) with per-table overrides.
The numerical choices follow the committed runs (``dnsdem/data/dem_README.md``): u, ω and ∇u
interpolated once per fluid step, and for Ad ≥ 13 the reduced stiffness λ = 1/32 with
dt_C = 6.25e-5 (it keeps the collision parameter B and the head-on outcome, and lengthens a
contact 4×). Ghost scenes count overlaps without contact forces or lubrication. The rigid
scene replaces the JKR contact mechanics by hit-and-stick rigid agglomerates (no lubrication,
no sub-steps) on the strong-adhesion scene, where every JKR collision sticks and no bond breaks.
The tracer scene moves 80 000 ghosts of the paper's radius with the fluid (St_k → 0, one-way)
to t = 10: their Γ/Γ0 is the Saffman–Turner limit 1; twice the paper's particle count
quadruples the collisions (~360 per unit time), for a 2 % counting error over t = 2–10.
The ablation scenes (``…_ablation_<switch>``) each change one switch of St_k = 5.8, Ad = 13
(:data:`ABLATIONS`); the validation compares each with its base run only (case ``ablation``),
or with the ablation run whose shortcut it refines (:data:`ABLATION_REFERENCE`).
The exact flight and the rigid crossing of settled agglomerates are checked at Ad = 1.3 and 64
as well (:data:`SHORTCUT_CHECKS`), and the rigid crossing at Ad = 1.3 with seeds 2 and 3 too
(:data:`SHORTCUT_SEEDS`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from dnsdem.config import SceneConfig, preset

REDUCED_STIFFNESS = {"stiffness_scale": 1.0 / 32.0}
REDUCED_DT = {"dt_collision": 6.25e-5}
#: How the matrix's isolated particles cross a fluid step (``[numerics] isolated_flight``).
MATRIX_FLIGHT = "substeps"
#: How the matrix's settled agglomerates cross a fluid step (``[numerics]
#: settled_agglomerates``).
MATRIX_SETTLED = "soft"


@dataclass(frozen=True)
class ReferenceScene:
    """A folder ``dnsdem/data/dem_<name>`` made by the preset with overrides."""

    name: str
    preset: str
    overrides: dict[str, dict[str, Any]] = field(default_factory=dict)
    purpose: str = ""

    def config(self, threads: int = 1) -> SceneConfig:
        sections: dict[str, dict[str, Any]] = {k: dict(v) for k, v in self.overrides.items()}
        sections.setdefault("scene", {})["name"] = self.name
        sections.setdefault("fluid", {})["threads"] = threads
        numerics = sections.setdefault("numerics", {})
        numerics.setdefault("interpolate_every", 20)
        # the stepper the committed matrix ran with: one stepper for all reference data (the
        # exact flight and the rigid crossing of settled agglomerates, dnsdem's defaults, are
        # ablations here)
        numerics.setdefault("isolated_flight", MATRIX_FLIGHT)
        numerics.setdefault("settled_agglomerates", MATRIX_SETTLED)
        return preset(self.preset, **sections)

    @property
    def folder(self) -> str:
        return f"dem_{self.name}"


def _adhesive(st: float, ad: float, purpose: str, **extra: dict[str, Any]) -> ReferenceScene:
    over: dict[str, dict[str, Any]] = {k: dict(v) for k, v in extra.items()}
    if ad >= 13:
        over.setdefault("physics", {}).update(REDUCED_STIFFNESS)
        over.setdefault("numerics", {}).update(REDUCED_DT)
    name = f"paper128_St{st:g}_Ad{ad:g}"
    if "scene" in over and "seed" in over["scene"]:
        name += f"_seed{over['scene']['seed']}"
    return ReferenceScene(name, f"paper-St{st:g}-Ad{ad:g}", over, purpose)


def _ghost(st: float) -> ReferenceScene:
    return ReferenceScene(
        f"paper128_St{st:g}_ghost",
        f"paper-St{st:g}-Ad1.3",
        {"physics": {"contact": "ghost", "lubrication": False}},
        "kernel ingredients: g(2r_p), ⟨|w_r|⟩, Γ/Γ0 without contact forces",
    )


def _rigid(st: float, ad: float) -> ReferenceScene:
    return ReferenceScene(
        f"paper128_St{st:g}_Ad{ad:g}_rigid",
        f"paper-St{st:g}-Ad{ad:g}",
        {"physics": {"contact": "hit-and-stick", "lubrication": False}},
        "hit-and-stick rigid agglomerates against the JKR scene",
    )


TRACER_COUNT = 80_000


def _tracer() -> ReferenceScene:
    return ReferenceScene(
        "paper128_tracer",
        "paper-St0.72-Ad1.3",
        {"physics": {"motion": "tracer"}, "scene": {"n_particles": TRACER_COUNT, "t_end": 10.0}},
        "Saffman–Turner limit: tracers (St_k → 0) counted as ghosts, Γ/Γ0 = 1",
    )


#: The ablation of one adhesion-controlled scene (St_k = 5.8, Ad = 13): each entry switches one
#: numerical shortcut back off or one physics term off, the rest as in the base scene.
ABLATION_BASE = (5.8, 13.0)
ABLATIONS: dict[str, tuple[str, dict[str, dict[str, Any]]]] = {
    "full_stiffness": (
        "shortcut off: the full JKR stiffness and the paper's dt_C",
        {"physics": {"stiffness_scale": 1.0}, "numerics": {"dt_collision": 6.25e-6}},
    ),
    "interpolate_every_step": (
        "shortcut off: u, ω and ∇u interpolated every particle step",
        {"numerics": {"interpolate_every": 1}},
    ),
    "exact_flight": (
        "shortcut on: particles with no neighbour in reach cross a fluid step in one step, "
        "exact for linear drag",
        {"numerics": {"isolated_flight": "exact"}},
    ),
    "hit_and_stick": (
        "shortcut on: rigid agglomerates, no contact mechanics",
        {"physics": {"contact": "hit-and-stick", "lubrication": False}},
    ),
    "hit_and_stick_exact_flight": (
        "shortcuts on: rigid agglomerates, and isolated particles and free bodies crossing a "
        "fluid step in one step exact for linear drag",
        {
            "physics": {"contact": "hit-and-stick", "lubrication": False},
            "numerics": {"isolated_flight": "exact"},
        },
    ),
    "rigid_settled": (
        "shortcut on: agglomerates that nothing can reach within a fluid step and whose members "
        "move as one rigid body cross it in one exact rigid step (every 10th fluid step soft), "
        "with the exact flight of isolated particles",
        {"numerics": {"isolated_flight": "exact", "settled_agglomerates": "rigid"}},
    ),
    "one_way": (
        "physics off: no particle force on the fluid",
        {"physics": {"coupling": "one-way"}},
    ),
    "no_lift": ("physics off: no Saffman and Magnus lift", {"physics": {"lift": False}}),
    "no_lubrication": ("physics off: no lubrication force", {"physics": {"lubrication": False}}),
}
ABLATION_TAG = "_ablation_"
#: Ablations measured against another ablation run of the same scene, the shortcut they refine,
#: instead of the base run: rigid agglomerates with exact flights against rigid agglomerates
#: stepped at dt_p (the rigid mode itself is measured against JKR by ``hit_and_stick``), and
#: settled agglomerates moved rigidly against the exact-flight run they add to.
ABLATION_REFERENCE: dict[str, str] = {
    "hit_and_stick_exact_flight": "hit_and_stick",
    "rigid_settled": "exact_flight",
}
#: Shortcuts checked on more scenes than the ablation base: switch → the (St_k, Ad) of the
#: further bases (the weak and the strong adhesion of Fig. 5a), so that a default flips only
#: once the shortcut holds at weak, intermediate and strong adhesion.
SHORTCUT_CHECKS: dict[str, tuple[tuple[float, float], ...]] = {
    "exact_flight": ((5.8, 1.3), (5.8, 64.0)),
    "rigid_settled": ((5.8, 1.3), (5.8, 64.0)),
}


#: Shortcuts run with further seeds (2 and 3) on a base: switch → the (St_k, Ad) where one run
#: cannot decide against the old step's seeds, so the shortcut's own seed ensemble is compared
#: with the old step's (case ``ablation``).
SHORTCUT_SEEDS: dict[str, tuple[tuple[float, float], ...]] = {
    "rigid_settled": ((5.8, 1.3),),
}


def _ablation(
    variant: str, base_scene: tuple[float, float] = ABLATION_BASE, seed: int = 1
) -> ReferenceScene:
    st, ad = base_scene
    purpose, extra = ABLATIONS[variant]
    base = _adhesive(st, ad, "", **({"scene": {"seed": seed}} if seed != 1 else {}))
    over = {k: dict(v) for k, v in base.overrides.items()}
    for section, values in extra.items():
        over.setdefault(section, {}).update(values)
    return ReferenceScene(
        f"{base.name}{ABLATION_TAG}{variant}", base.preset, over, f"ablation: {purpose}"
    )


#: The Ad of St_k = 5.8 with a seed ensemble (seeds 1–3): the ablation base, and the weak and
#: strong adhesion at which the shortcuts are checked (:data:`SHORTCUT_CHECKS`).
SEED_ADS = (13.0, 1.3, 64.0)


def _build() -> dict[str, ReferenceScene]:
    scenes = [_adhesive(5.8, ad, "Fig. 5(a)") for ad in (0.013, 1.3, 13, 64, 128, 256)]
    scenes += [_adhesive(st, ad, "Figs. 5(b), 6") for st in (2.9, 12, 23) for ad in (1.3, 13, 64)]
    scenes.append(_adhesive(0.72, 64, "Fig. 3, strong adhesion at low inertia"))
    scenes += [_ghost(st) for st in (0.72, 2.9, 5.8, 12, 23)]
    scenes.append(_tracer())
    scenes += [
        _adhesive(5.8, ad, "seed ensemble", scene={"seed": s}) for ad in SEED_ADS for s in (2, 3)
    ]
    scenes.append(_rigid(5.8, 64))
    scenes += [_ablation(v) for v in ABLATIONS]
    scenes += [_ablation(v, b) for v, bases in SHORTCUT_CHECKS.items() for b in bases]
    scenes += [
        _ablation(v, b, seed=s)
        for v, bases in SHORTCUT_SEEDS.items()
        for b in bases
        for s in (2, 3)
    ]
    return {s.name: s for s in scenes}


SCENES: dict[str, ReferenceScene] = _build()


def scene_names() -> list[str]:
    return list(SCENES)
