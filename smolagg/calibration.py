"""Shipped kernel calibrations: ZWW options fitted to smolagg's embedded DNS-DEM.

``load_kernel_calibration()`` reads ``smolagg/data/kernel_calibration.json`` (written by the
validation, with its provenance: the runs, the fitted pairs Γ(i, j), the commit). Its
``options`` are :class:`smolagg.kernels.ZWWOptions` fields::

    cal = load_kernel_calibration()
    kernel = ZWWKernel.for_scene(scene, **cal.options_for(scene))
    v_cn = cal.mean_normal_velocity(scene)   # ⟨v_cn⟩ for Ad_n, Eq. (20)

``options_for`` refuses a scene outside the calibration's St_k and Re_λ range (ValueError),
since the fitted factors describe the turbulence and inertia they were measured at.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from smolagg.params import Scene

CALIBRATION_FILE = Path(__file__).resolve().parent / "data" / "kernel_calibration.json"


@dataclass(frozen=True)
class KernelCalibration:
    """A named set of ZWW options with its validity range and provenance."""

    name: str
    options: dict[str, float]
    uncertainty: dict[str, float]
    stokes_range: tuple[float, float]
    re_lambda_range: tuple[float, float]
    provenance: dict[str, Any]
    collision_velocity_factor: float = 1.0
    ingredient_options: dict[str, Any] | None = None

    def covers(self, scene: Scene) -> bool:
        st, re = scene.stokes, scene.turbulence.re_lambda
        return (
            self.stokes_range[0] <= st <= self.stokes_range[1]
            and self.re_lambda_range[0] <= re <= self.re_lambda_range[1]
        )

    def options_for(self, scene: Scene) -> dict[str, float]:
        """The ZWW options for ``scene``; ValueError outside the calibrated St_k, Re_λ range."""
        if not self.covers(scene):
            raise ValueError(
                f"kernel calibration {self.name!r} covers St_k in [{self.stokes_range[0]:g}, "
                f"{self.stokes_range[1]:g}] and Re_lambda in [{self.re_lambda_range[0]:g}, "
                f"{self.re_lambda_range[1]:g}]; the scene has St_k = {scene.stokes:.3g}, "
                f"Re_lambda = {scene.turbulence.re_lambda:.3g}"
            )
        return dict(self.options)

    def ingredient_options_for(self, scene: Scene) -> dict[str, Any]:
        """ZWW options with the ghost runs' measured g11 and ⟨|w_r|⟩ at contact (tabulated
        against St; constant beyond the measured St, so agglomerates keep the monomer values);
        ValueError outside the calibrated range or when no ghost run was calibrated."""
        self.options_for(scene)
        if not self.ingredient_options:
            raise ValueError(f"kernel calibration {self.name!r} has no ghost-run ingredients")
        opts = dict(self.ingredient_options)
        for key in ("g11_table", "velocity_table"):
            if key in opts:
                opts[key] = tuple(tuple(float(x) for x in row) for row in opts[key])
        return opts

    def mean_normal_velocity(self, scene: Scene) -> float:
        """⟨v_cn⟩ [m/s] for Ad_n (Eq. 20): the a-priori Rayleigh estimate times the measured
        ratio ``collision_velocity_factor``; ValueError outside the calibrated range."""
        from smolagg.sticking import mean_normal_collision_velocity

        self.options_for(scene)
        return self.collision_velocity_factor * mean_normal_collision_velocity(scene)


def load_kernel_calibration(path: str | Path = CALIBRATION_FILE) -> KernelCalibration:
    """Read a calibration file (default: the shipped one)."""
    p = Path(path)
    try:
        data = json.loads(p.read_text(encoding="utf-8"))
        return KernelCalibration(
            name=str(data["name"]),
            options={k: float(v) for k, v in data["options"].items()},
            uncertainty={k: float(v) for k, v in data.get("uncertainty", {}).items()},
            stokes_range=tuple(float(x) for x in data["valid"]["stokes"]),
            re_lambda_range=tuple(float(x) for x in data["valid"]["re_lambda"]),
            provenance=dict(data.get("provenance", {})),
            collision_velocity_factor=float(data.get("collision_velocity_factor", 1.0)),
            ingredient_options=data.get("ingredient_options"),
        )
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise ValueError(f"{p}: not a readable kernel calibration ({exc})") from exc
