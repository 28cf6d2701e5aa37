"""Where smolagg is validated against its DNS-DEM, and the model error measured there.

``smolagg/data/validation_summary.json`` is written by the validation (``python -m validation
ship``) from the committed DNS-DEM runs: the region they span (St_k, Ad_n, Re_λ, φ and the
dimensionless time n0Γ0·t) and, per run and per prediction configuration (kernel, source of
Θ), the largest κ error over the comparison window and the error of the agglomerated
fraction at the end. :func:`model_error` places a scene in that region: inside, it returns the
errors measured at the nearest validated run (in log Ad_n, then St_k); outside, it says
"extrapolated" and which range is left.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path

from smolagg.params import Scene

SUMMARY_FILE = Path(__file__).resolve().parent / "data" / "validation_summary.json"
#: Relative margin around the validated St_k, Re_λ and φ ranges.
MARGIN = 0.10
#: Largest factor between a scene's St_k and the nearest validated run's: the runs sit a
#: factor 2 apart from St_k = 2.9 to 23, and 4 apart below (0.72, 2.9), where lubrication
#: changes the kernel 20-fold; a scene in that hole is an extrapolation.
MAX_STOKES_GAP = 1.5
#: Ad_n above which Θ = 1 (Eq. 21): all such scenes are one validated regime.
SATURATED_AD_N = 50.0


@dataclass(frozen=True)
class ModelErrorEstimate:
    """The validated model error for a scene, or why there is none.

    Attributes
    ----------
    inside : whether the scene lies in the validated region
    reasons : for an extrapolation, each range the scene leaves (empty inside)
    kernel, theta_source : the prediction configuration the errors belong to
    kappa_error : largest relative κ error (Eq. 14 fit) measured at the nearest run [-]
    kappa_m0_error : the same for κ from M0 [-]
    agglomerated_error : relative error of the agglomerated fraction at the run's end [-]
    basis : the run the errors come from
    reference_spread : the DNS-DEM's own error bar, the relative seed-to-seed spread of the
        same measures (keys ``kappa_fit``, ``kappa_m0``, ``agglomerated``, ``gamma`` [-] and
        ``basis``, the ensemble); empty when the summary has none. A model error below it is
        not resolved by the reference.
    """

    inside: bool
    reasons: tuple[str, ...]
    kernel: str
    theta_source: str
    kappa_error: float
    kappa_m0_error: float
    agglomerated_error: float
    basis: str
    reference_spread: dict = field(default_factory=dict)

    def describe(self) -> str:
        if not self.inside:
            return "extrapolated: " + "; ".join(self.reasons)
        text = (
            f"validated: κ within {self.kappa_error:.0%} (Eq. 14 fit) and {self.kappa_m0_error:.0%}"
            f" (from M0), agglomerated fraction within {abs(self.agglomerated_error):.0%} "
            f"({self.kernel} kernel, Θ {self.theta_source}; {self.basis})"
        )
        sp = self.reference_spread
        if sp:
            text += (
                f"; the DNS-DEM's seed-to-seed spread: ±{sp['kappa_fit']:.1%} / "
                f"±{sp['kappa_m0']:.1%} / ±{sp['agglomerated']:.1%} ({sp['basis']})"
            )
        return text


@lru_cache(maxsize=4)
def _load(path: str) -> dict:
    try:
        return json.loads(Path(path).read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise ValueError(f"{path}: not a readable validation summary ({exc})") from exc


def validation_summary(path: str | Path = SUMMARY_FILE) -> dict:
    """The shipped summary (region, runs, errors)."""
    return _load(str(path))


def model_error(
    scene: Scene,
    t_end: float,
    adhesion_normal: float,
    *,
    kernel: str = "a-priori",
    theta_source: str = "eq21-apriori",
    path: str | Path = SUMMARY_FILE,
) -> ModelErrorEstimate:
    """The validated model error of a prediction for ``scene`` up to ``t_end`` [s] with the
    scene's Ad_n [-] (Eq. 20) — on the a-priori ⟨v_cn⟩ for ``theta_source="eq21-apriori"``,
    on a measured (or the calibrated) one for ``"eq21-measured"`` and ``"headon-gamma"`` — for
    the given kernel (``"a-priori"`` or ``"calibrated"``)."""
    s = validation_summary(path)
    reg = s["region"]
    st, re_l, phi = scene.stokes, scene.turbulence.re_lambda, scene.volume_fraction
    tau = scene.number_density * scene.saffman_turner_kernel * float(t_end)
    reasons = []

    def outside(name: str, value: float, lo: float, hi: float, margin: float = MARGIN) -> None:
        if not (lo * (1 - margin) <= value <= hi * (1 + margin)):
            reasons.append(f"{name} = {value:.3g} outside the validated [{lo:.3g}, {hi:.3g}]")

    outside("St_k", st, *reg["stokes"])
    outside("Re_lambda", re_l, *reg["re_lambda"])
    if phi > reg["volume_fraction"][1] * (1 + MARGIN):
        reasons.append(f"φ = {phi:.2g} above the validated {reg['volume_fraction'][1]:.2g}")
    if tau > reg["n0_gamma0_t"][1] * (1 + MARGIN):
        reasons.append(f"n0Γ0·t = {tau:.3g} beyond the validated {reg['n0_gamma0_t'][1]:.3g}")
    # Ad_n in the convention of the Θ source: on the a-priori or on a measured ⟨v_cn⟩ (the
    # calibrated ⟨v_cn⟩ of the head-on Θ is the measured one's model)
    measured = theta_source.startswith(("eq21-measured", "headon-gamma"))
    key = "adhesion_normal_measured" if measured else "adhesion_normal_apriori"
    ad_n = float(adhesion_normal)
    sat = min(ad_n, SATURATED_AD_N)
    lo, hi = reg[key]
    if not (lo * (1 - MARGIN) <= sat <= min(hi, SATURATED_AD_N) * (1 + MARGIN)):
        reasons.append(f"Ad_n = {ad_n:.3g} outside the validated [{lo:.3g}, {hi:.3g}]")
    rows = [e for e in s["errors"] if e["kernel"] == kernel and e["theta_source"] == theta_source]
    if not rows:
        known = sorted({(e["kernel"], e["theta_source"]) for e in s["errors"]})
        raise ValueError(f"no validation for kernel {kernel!r}, Θ {theta_source!r}; known: {known}")
    validated_st = sorted({float(e["stokes"]) for e in rows})
    gap = min(abs(math.log(st / x)) for x in validated_st)
    if not reasons and gap > math.log(MAX_STOKES_GAP):
        listed = ", ".join(f"{x:.3g}" for x in validated_st)
        reasons.append(
            f"St_k = {st:.3g} more than {MAX_STOKES_GAP:g}× from every validated St_k ({listed})"
        )
    nan = math.nan
    if reasons:
        return ModelErrorEstimate(False, tuple(reasons), kernel, theta_source, nan, nan, nan, "")

    ad = max(scene.adhesion, 1e-300)

    def distance(e: dict) -> tuple[float, float, float]:
        # in log Ad_n (all saturated Ad_n alike), then in log Ad (which separates runs that one
        # ⟨v_cn⟩ convention calls saturated), then in log St_k
        run_ad = min(e[key], SATURATED_AD_N)
        return (
            abs(math.log(run_ad / sat)),
            abs(math.log(ad / e["adhesion"])),
            abs(math.log(e["stokes"] / st)),
        )

    best = min(rows, key=distance)
    return ModelErrorEstimate(
        True,
        (),
        kernel,
        theta_source,
        float(best["err_kappa_fit"]),
        float(best["err_kappa_m0"]),
        float(best["err_agglomerated_end"]),
        f"nearest run {best['run']} (St_k = {best['stokes']:.3g}, Ad_n = {best[key]:.3g})",
        dict(s.get("reference_spread", {})),
    )
