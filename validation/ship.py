"""``python -m validation ship``: write the validated region and model errors that smolagg's
design call reads (``smolagg/data/validation_summary.json``, see :mod:`smolagg.validity`).

The region is spanned by the committed adhesive 128³ runs; the errors are those of
:func:`validation.predict.prediction_errors` for the configurations a user can choose: each
kernel with Θ of Eq. (21) on the a-priori ⟨v_cn⟩ or on a measured ⟨v_cn⟩, and with the
head-on Θ of the gamma law at the calibrated ⟨v_cn⟩, without and with the head-on breakage
law (the calibrated model, the default inside the calibration's range). Beside them, the
reference's own error bar: the seed-to-seed spread of the largest committed seed ensemble
(:func:`validation.ensemble.reference_spread`).
"""

from __future__ import annotations

import json

from smolagg.sticking import adhesion_normal
from smolagg.validity import SUMMARY_FILE
from validation.ensemble import reference_spread
from validation.predict import KERNELS, measured_mean_normal_velocity, prediction_errors
from validation.reference import paper_runs, smolagg_scene

USER_THETA_SOURCES = ("eq21-apriori", "eq21-measured", "headon-gamma", "headon-gamma+breakage")


def summary() -> dict:
    runs = [r for r in paper_runs() if r.contact != "ghost"]
    scenes = {r.name: smolagg_scene(r) for r in runs}
    ad_n = {
        r.name: float(scenes[r.name].adhesion_normal(measured_mean_normal_velocity(r)))
        for r in runs
    }
    ad_n_prior = {r.name: float(adhesion_normal(scenes[r.name])) for r in runs}
    tau = {
        r.name: s.number_density * s.saffman_turner_kernel * r.t_end * 1e-4
        for r, s in zip(runs, scenes.values(), strict=True)
    }

    def span(values) -> list[float]:
        v = list(values)
        return [round(min(v), 6), round(max(v), 6)]

    errors = []
    for r in runs:
        for kname in KERNELS:
            for src in USER_THETA_SOURCES:
                e = prediction_errors(r, kname, src)
                errors.append(
                    {
                        "run": r.name,
                        "stokes": round(scenes[r.name].stokes, 6),
                        "adhesion": round(r.adhesion, 6),
                        "adhesion_normal_measured": round(ad_n[r.name], 6),
                        "adhesion_normal_apriori": round(ad_n_prior[r.name], 6),
                        "kernel": kname,
                        "theta_source": src,
                        **{k: round(v, 6) for k, v in e.items() if k != "smolagg_s"},
                    }
                )
    return {
        "description": "validated region and smolagg's model error against the DNS-DEM runs",
        "command": "python -m validation ship",
        "region": {
            "stokes": span(s.stokes for s in scenes.values()),
            "re_lambda": span(s.turbulence.re_lambda for s in scenes.values()),
            "volume_fraction": span(s.volume_fraction for s in scenes.values()),
            "adhesion_normal_measured": span(ad_n.values()),
            "adhesion_normal_apriori": span(ad_n_prior.values()),
            "n0_gamma0_t": [0.0, round(max(tau.values()), 6)],
        },
        "errors": errors,
        "reference_spread": {
            k: round(v, 6) if isinstance(v, float) else v for k, v in reference_spread().items()
        },
    }


def main(argv: list[str] | None = None) -> int:
    data = summary()
    SUMMARY_FILE.parent.mkdir(parents=True, exist_ok=True)
    SUMMARY_FILE.write_text(json.dumps(data, indent=1, ensure_ascii=False) + "\n", "utf-8")
    print(json.dumps(data["region"]))
    print(f"written {SUMMARY_FILE}")
    return 0
