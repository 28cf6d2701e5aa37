"""Shipped kernel calibrations: ZWW options fitted to smolagg's embedded DNS-DEM.

``load_kernel_calibration()`` reads ``smolagg/data/kernel_calibration.json`` (written by the
validation, with its provenance: the runs, the fitted pairs Γ(i, j), the commit). Its
``options`` are :class:`smolagg.kernels.ZWWOptions` fields::

    cal = load_kernel_calibration()
    kernel = ZWWKernel.for_scene(scene, **cal.options_for(scene))
    v_cn = cal.mean_normal_velocity(scene)   # ⟨v_cn⟩ for Ad_n, Eq. (20)
    k = cal.impact_gamma_shape(scene)         # shape of the impact-speed gamma law
    a, c = cal.impact_gengamma_shapes(scene)  # shapes of its generalised gamma law (Θ)

``options_for`` refuses a scene outside the calibration's St_k and Re_λ range (ValueError),
since the fitted factors describe the turbulence and inertia they were measured at. When the
file has a ``stokes_table`` (the factors fitted at each calibrated St_k), a value between two
calibrated St_k is interpolated linearly in ln St_k, and beyond the outermost ones (inside the
range) it is that of the nearest; without one, the top-level values hold over the range.
"""

from __future__ import annotations

import functools
import itertools
import json
import math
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
    impact_gamma: float | None = None
    stokes_table: dict[str, tuple[float, ...]] | None = None

    #: Columns a ``stokes_table`` may hold beside ``stokes``.
    TABLE_KEYS = (
        "kernel_scale",
        "collision_radius_factor",
        "collision_velocity_factor",
        "impact_gamma_shape",
        "impact_gengamma_a",
        "impact_gengamma_c",
    )

    def value(self, key: str, scene: Scene) -> float:
        """The calibrated ``key`` (one of :attr:`TABLE_KEYS`) at the scene's St_k: from the
        ``stokes_table`` (module docstring) or the single fitted value; ValueError outside the
        calibrated range."""
        self._check_range(scene)
        tab = self.stokes_table or {}
        if key in tab:
            x = [math.log(v) for v in tab["stokes"]]
            y = list(tab[key])
            st = math.log(scene.stokes)
            if st <= x[0]:
                return float(y[0])
            for a, b, ya, yb in zip(x[:-1], x[1:], y[:-1], y[1:], strict=True):
                if st <= b:
                    return float(ya + (yb - ya) * (st - a) / (b - a))
            return float(y[-1])
        if key == "collision_velocity_factor":
            return self.collision_velocity_factor
        if key == "impact_gamma_shape":
            if self.impact_gamma is None:
                from smolagg.sticking_headon import IMPACT_GAMMA_SHAPE

                return IMPACT_GAMMA_SHAPE
            return self.impact_gamma
        if key in self.options:
            return float(self.options[key])
        raise ValueError(f"kernel calibration {self.name!r} has no value {key!r}")

    def covers(self, scene: Scene) -> bool:
        st, re = scene.stokes, scene.turbulence.re_lambda
        return (
            self.stokes_range[0] <= st <= self.stokes_range[1]
            and self.re_lambda_range[0] <= re <= self.re_lambda_range[1]
        )

    def _check_range(self, scene: Scene) -> None:
        if not self.covers(scene):
            raise ValueError(
                f"kernel calibration {self.name!r} covers St_k in [{self.stokes_range[0]:g}, "
                f"{self.stokes_range[1]:g}] and Re_lambda in [{self.re_lambda_range[0]:g}, "
                f"{self.re_lambda_range[1]:g}]; the scene has St_k = {scene.stokes:.3g}, "
                f"Re_lambda = {scene.turbulence.re_lambda:.3g}"
            )

    def options_for(self, scene: Scene) -> dict[str, float]:
        """The ZWW options for ``scene`` (at its St_k); ValueError outside the calibrated St_k,
        Re_λ range."""
        return {k: self.value(k, scene) for k in self.options}

    def ingredient_options_for(self, scene: Scene) -> dict[str, Any]:
        """ZWW options with the ghost runs' measured g11 and ⟨|w_r|⟩ at contact (tabulated
        against St; constant beyond the measured St, so agglomerates keep the monomer values);
        ValueError outside the calibrated range or when no ghost run was calibrated."""
        self._check_range(scene)
        if not self.ingredient_options:
            raise ValueError(f"kernel calibration {self.name!r} has no ghost-run ingredients")
        opts = dict(self.ingredient_options)
        for key in ("g11_table", "velocity_table"):
            if key in opts:
                opts[key] = tuple(tuple(float(x) for x in row) for row in opts[key])
        return opts

    def mean_normal_velocity(self, scene: Scene) -> float:
        """⟨v_cn⟩ [m/s] for Ad_n (Eq. 20): the a-priori Rayleigh estimate times the measured
        ratio ``collision_velocity_factor`` at the scene's St_k; ValueError outside the
        calibrated range."""
        from smolagg.sticking import mean_normal_collision_velocity

        factor = self.value("collision_velocity_factor", scene)
        return factor * mean_normal_collision_velocity(scene)

    def impact_gamma_shape(self, scene: Scene) -> float:
        """Shape k of the gamma law of normal impact speeds measured at the scene's St_k (the
        ``"gamma"`` distribution of :mod:`smolagg.sticking_headon`); ValueError outside the
        calibrated range."""
        return self.value("impact_gamma_shape", scene)

    def impact_gengamma_shapes(self, scene: Scene) -> tuple[float, float] | None:
        """Shapes (a, c) of the generalised gamma law of normal impact speeds measured at the
        scene's St_k (the ``"gengamma"`` law of :mod:`smolagg.sticking_headon`), None when the
        calibration has no such columns; ValueError outside the calibrated range."""
        tab = self.stokes_table or {}
        if "impact_gengamma_a" not in tab or "impact_gengamma_c" not in tab:
            self._check_range(scene)
            return None
        return self.value("impact_gengamma_a", scene), self.value("impact_gengamma_c", scene)


def load_kernel_calibration(path: str | Path = CALIBRATION_FILE) -> KernelCalibration:
    """Read a calibration file (default: the shipped one). The file is parsed again only when
    it changes (a design sweep asks for it at every point)."""
    p = Path(path)
    try:
        stamp = p.stat().st_mtime_ns
    except OSError as exc:
        raise ValueError(f"{p}: not a readable kernel calibration ({exc})") from exc
    # keyed by the path as given: resolve() would cost a system call per path part at every
    # point of a sweep
    return _parse_calibration(str(p), stamp)


@functools.lru_cache(maxsize=8)
def _parse_calibration(path: str, mtime_ns: int) -> KernelCalibration:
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
            impact_gamma=(
                float(data["impact_gamma_shape"]) if "impact_gamma_shape" in data else None
            ),
            stokes_table=_stokes_table(data.get("stokes_table")),
        )
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise ValueError(f"{p}: not a readable kernel calibration ({exc})") from exc


def _stokes_table(raw: Any) -> dict[str, tuple[float, ...]] | None:
    if raw is None:
        return None
    st = tuple(float(x) for x in raw["stokes"])
    if not st or any(b <= a for a, b in itertools.pairwise(st)) or st[0] <= 0:
        raise ValueError("stokes_table.stokes must be positive and increasing")
    out = {"stokes": st}
    for k in KernelCalibration.TABLE_KEYS:
        if k in raw:
            col = tuple(float(x) for x in raw[k])
            if len(col) != len(st):
                raise ValueError(f"stokes_table.{k} must have one value per St_k")
            out[k] = col
    return out
