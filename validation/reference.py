"""The committed DNS-DEM reference runs (``dnsdem/data/dem_*``) as validation inputs.

A run folder holds the scene (``scene.toml``), ``metadata.json`` (code version, seed, ε and Γ0
at t = 0, counters, wall time) and the tables dnsdem writes: ``collisions.parquet`` (one row
per contact formation), ``kernel.parquet`` (Γ/Γ0 in unit time bins), ``size_distribution.parquet``
(n(A)/n0 every unit time) and ``agglomerates.parquet`` (R_g of every agglomerate).
:func:`smolagg_scene` turns a run's scene into the SI :class:`smolagg.params.Scene` that
smolagg predicts with, on the *same* Γ0 (the run's ε at t = 0) and time origin.
"""

from __future__ import annotations

import json
import math
import subprocess
import tomllib
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path

import numpy as np
import pandas as pd

from smolagg.params import Fluid, Particles, Scene, Turbulence
from smolagg.units import PAPER_UNITS
from validation.matrix import ABLATION_TAG

DATA_DIR = Path(__file__).resolve().parent.parent / "dnsdem" / "data"
#: Seed Table I, paper units: u′, T_e (ε and ν come from the run).
TABLE_I_U_RMS = 0.28
TABLE_I_EDDY_TIME = 7.4
BOX_LENGTH = 2.0 * math.pi  # [L0]


@dataclass(frozen=True)
class ReferenceRun:
    """One committed DNS-DEM run; tables load on first use. Times are in T0 (paper units)."""

    name: str
    path: Path
    scene: dict = field(repr=False)
    metadata: dict = field(repr=False)

    # -- scene -------------------------------------------------------------------------------
    @property
    def stokes(self) -> float:
        return float(self.scene["scene"]["St_k"])

    @property
    def adhesion(self) -> float:
        return float(self.scene["scene"]["Ad"])

    @property
    def seed(self) -> int:
        return int(self.scene["scene"].get("seed", 1))

    @property
    def contact(self) -> str:
        return str(self.scene["physics"]["contact"])

    @property
    def ablation(self) -> str:
        """The switch an ablation run changes against its base scene ("" for the others)."""
        _, tag, variant = self.name.partition(ABLATION_TAG)
        return variant if tag else ""

    @property
    def motion(self) -> str:
        """``"inertial"`` particles or fluid ``"tracer"`` s (St_k → 0; St_k, Ad unused)."""
        return str(self.scene["physics"].get("motion", "inertial"))

    @property
    def grid(self) -> int:
        return int(self.scene["fluid"]["N"])

    @property
    def n_particles(self) -> int:
        return int(self.scene["scene"]["n_particles"])

    @property
    def radius(self) -> float:
        """r_p [L0]."""
        return float(self.scene["scene"]["radius"])

    @property
    def density(self) -> float:
        """ρ_p [ρ_f], as the run used it."""
        return _model_field(self.metadata, "density")

    @property
    def surface_energy(self) -> float:
        """γ [M0/T0²] (unscaled: the reduced-stiffness runs scale it inside the contact only)."""
        return self.adhesion * self.density * TABLE_I_U_RMS**2 * self.radius

    @property
    def epsilon0(self) -> float:
        """ε of the field at t = 0 [L0²/T0³]."""
        return float(self.metadata["epsilon_at_start"])

    @property
    def gamma0(self) -> float:
        """Γ0 of the run [L0³/T0]."""
        return float(self.metadata["gamma0"])

    @property
    def viscosity(self) -> float:
        return float(self.metadata["fluid_config"]["nu"])

    @property
    def wall_time(self) -> float:
        """Wall time of the run [s]: all its calls as ``run.json`` records them (a resumed run
        ran in several), less the time its process was stopped (``paused_s``, e.g. SIGSTOP to
        let other runs finish), else the metadata's last call."""
        rec = self.path / "run.json"
        if rec.exists():
            try:
                record = json.loads(rec.read_text(encoding="utf-8"))
                return float(record["wall_time_s"]) - float(record.get("paused_s", 0.0))
            except (ValueError, KeyError, TypeError):
                pass
        return float(self.metadata.get("wall_time_last_call", math.nan))

    @property
    def t_end(self) -> float:
        return float(self.metadata["time"])

    @property
    def summary(self) -> dict:
        return dict(self.metadata["summary"])

    @property
    def label(self) -> str:
        if self.motion == "tracer":
            return f"{self.grid}³ tracers"
        kind = "ghost" if self.contact == "ghost" else f"Ad = {self.adhesion:g}"
        if self.contact == "hit-and-stick":
            kind += ", rigid"
        if self.ablation:
            kind += f", {self.ablation.replace('_', ' ')}"
        return f"{self.grid}³ St_k = {self.stokes:g}, {kind}"

    # -- tables ------------------------------------------------------------------------------
    @cached_property
    def collisions(self) -> pd.DataFrame:
        return pd.read_parquet(self.path / "collisions.parquet")

    @cached_property
    def kernel(self) -> pd.DataFrame:
        return pd.read_parquet(self.path / "kernel.parquet")

    @cached_property
    def size_distribution(self) -> pd.DataFrame:
        return pd.read_parquet(self.path / "size_distribution.parquet")

    @cached_property
    def agglomerates(self) -> pd.DataFrame:
        for name in ("agglomerates.parquet", "agglomerates_A2plus.parquet"):
            if (self.path / name).exists():
                return pd.read_parquet(self.path / name)
        raise FileNotFoundError(f"{self.path}: no agglomerates table")

    def pair_statistics(self) -> pd.DataFrame | None:
        """g(2r_p) and ⟨|w_r|⟩ snapshots of ghost/elastic runs (None for others)."""
        p = self.path / "pair_statistics.parquet"
        return pd.read_parquet(p) if p.exists() else None

    def fluid_history(self) -> pd.DataFrame | None:
        """ε [L0²/T0³], u′ [U0] and ε/ε(0) of the fluid at the output times [T0] (None for runs
        made before dnsdem recorded them)."""
        p = self.path / "fluid_history.parquet"
        return pd.read_parquet(p) if p.exists() else None

    # -- derived -----------------------------------------------------------------------------
    def distribution_matrix(self, n_sizes: int | None = None) -> tuple[np.ndarray, np.ndarray]:
        """(times [T0], n(A)/n0 as (nt, N)) for sizes 1..N (default: the largest seen)."""
        d = self.size_distribution
        times = np.sort(d["time"].unique())
        n = int(d["size"].max()) if n_sizes is None else int(n_sizes)
        out = np.zeros((times.size, n))
        ti = np.searchsorted(times, d["time"].to_numpy())
        keep = d["size"].to_numpy() <= n
        out[ti[keep], d["size"].to_numpy()[keep] - 1] = d["n_over_n0"].to_numpy()[keep]
        return times, out

    def primary_collisions(self, t_min: float = 0.0) -> pd.DataFrame:
        """Collisions between two agglomerates (not re-contacts inside one) at t ≥ t_min."""
        c = self.collisions
        return c[(~c["intra"]) & (c["time"] >= t_min)]


def code_commit(short: bool = True) -> str:
    """The git commit of this checkout ("unknown" outside one), for provenance records."""
    args = ["git", "rev-parse", *(["--short"] if short else []), "HEAD"]
    try:
        out = subprocess.run(
            args, capture_output=True, text=True, check=False, cwd=Path(__file__).parent, timeout=10
        )
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    return out.stdout.strip() or "unknown"


def _model_field(metadata: dict, name: str) -> float:
    """A field of the contact model's repr in the metadata (e.g. ``density=80.0``)."""
    text = metadata["models"]["contact"]
    key = f"{name}="
    start = text.index(key) + len(key)
    end = start
    while end < len(text) and text[end] not in ",)":
        end += 1
    return float(text[start:end])


def load_run(name: str, data_dir: Path = DATA_DIR) -> ReferenceRun:
    """Load the run folder ``data_dir/name`` (e.g. ``dem_paper128_St5.8_Ad64``)."""
    path = Path(data_dir) / name
    if not (path / "metadata.json").exists():
        raise FileNotFoundError(f"{path}: not a DNS-DEM run folder (no metadata.json)")
    with open(path / "scene.toml", "rb") as fh:
        scene = tomllib.load(fh)
    metadata = json.loads((path / "metadata.json").read_text(encoding="utf-8"))
    return ReferenceRun(name, path, scene, metadata)


def available_runs(data_dir: Path = DATA_DIR, prefix: str = "dem_") -> list[str]:
    """Names of the committed run folders, sorted."""
    return sorted(
        p.name for p in Path(data_dir).glob(f"{prefix}*") if (p / "metadata.json").exists()
    )


#: Contact kinds of the paper's model (JKR) and of its kernel-ingredient runs (ghost); the
#: hit-and-stick runs are a numerical shortcut, compared on their own (case ``rigid_vs_jkr``).
MODEL_CONTACTS = ("jkr", "ghost")


def paper_runs(
    data_dir: Path = DATA_DIR,
    contacts: tuple[str, ...] = MODEL_CONTACTS,
    motions: tuple[str, ...] = ("inertial",),
    seeds: tuple[int, ...] | None = (1,),
    ablations: bool = False,
) -> list[ReferenceRun]:
    """The paper-size (128³) runs whose contact kind is in ``contacts``, particle motion in
    ``motions`` and particle seed in ``seeds`` (None: every seed); the ablation runs only with
    ``ablations`` (then only they). The tracer run (``motions=("tracer",)``), the seed ensemble
    (``seeds=None``) and the ablation are compared on their own (cases ``tracer_limit``,
    ``seed_spread``, ``ablation``); every other case sees one run per scene."""
    runs = [load_run(n, data_dir) for n in available_runs(data_dir, "dem_paper128_")]
    return [
        r
        for r in runs
        if r.contact in contacts
        and r.motion in motions
        and (seeds is None or r.seed in seeds)
        and bool(r.ablation) == ablations
    ]


def smolagg_scene(run: ReferenceRun) -> Scene:
    """The run's scene in SI for smolagg: the run's ε at t = 0 (hence its Γ0), ν, r_p, ρ_p,
    γ and n0 = N/(2π L0)³; u′ and T_e from seed Table I (the run's nominal values)."""
    u = PAPER_UNITS
    turb = Turbulence(
        dissipation_rate=u.to_si(run.epsilon0, "dissipation_rate"),
        kinematic_viscosity=u.to_si(run.viscosity, "kinematic_viscosity"),
        u_rms=u.to_si(TABLE_I_U_RMS, "velocity"),
        integral_time=u.to_si(TABLE_I_EDDY_TIME, "time"),
    )
    fluid = Fluid(
        density=u.fluid_density, dynamic_viscosity=turb.kinematic_viscosity * u.fluid_density
    )
    rho = run.density * u.fluid_density
    particles = Particles(
        radius=u.to_si(run.radius, "length"),
        density=rho,
        surface_energy=max(u.to_si(run.surface_energy, "surface_energy"), 1e-300),
    )
    n0 = run.n_particles / (BOX_LENGTH * u.length) ** 3
    return Scene(fluid=fluid, particles=particles, turbulence=turb, number_density=n0)
