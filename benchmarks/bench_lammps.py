"""dnsdem's JKR contact cost against LAMMPS ``pair_style granular`` on the same contacts.

Both codes integrate the configuration of ``bench_dem._contacts``: 2000 doublets of two
r_p = 0.01 spheres at the JKR equilibrium separation 2r_p − 1.2114 δ_C, random orientations,
velocities N(0, 0.01) per component, no spin, in the (2π)³ periodic box, with the material of
``preset("paper-St5.8-Ad64")`` (``build_models``), all in the paper's nondimensional units
(LAMMPS ``units lj`` with the same numbers), at dt_C = 6.25e-6. The figure is seconds per
bonded pair per collision step:

* dnsdem: ``bench_dem._contacts`` itself (one fluid step of collision sub-steps = 800 steps,
  with numba's pool of 2 threads as in ``bench_dem``, and again with 1 thread). It includes
  what dnsdem does for the pair's two particles in every dt_C step: the interpolation of u, ω
  from a 128³ field, drag, lift and the lubrication check, and the update;
* LAMMPS (PyPI wheel ``lammps``, 1 MPI rank, 1 thread): wall clock around ``run N`` after a
  warm-up, divided by (pairs × N). It includes ``fix nve/sphere``, the neighbour check, the
  ghost exchange of the periodic box and the pair force; LAMMPS has no fluid here.

Mapping of dnsdem's sub-models (``dnsdem/dem/contact.py``, ``docs/dem-models.md``) onto
``pair_coeff * * jkr E η0 σ γ damping viscoelastic tangential linear_history k_t 1 μ_f
rolling sds k_roll γ_roll μ_roll twisting marshall``:

* normal, exact: LAMMPS ``jkr`` with E and σ of one sphere mixes E_ij = E/(2(1 − σ²)) like
  dnsdem, and with cohesion γ its force is dnsdem's P = 4E_ij a³/(3R) − 4(πγE_ij a³)^{1/2};
  F_C = 3πγR. LAMMPS finds a from δ by the closed quartic root, dnsdem by warm-started
  Newton. Mismatch: LAMMPS breaks the contact at the maximum-tension point δ = −0.48 δ_C,
  dnsdem (seed) at δ = −δ_C; the doublets here stay near δ = +1.21 δ_C in both.
* normal damping: dnsdem η_N = α(m_ij·(4/3)E_ij a)^{1/2}. LAMMPS's ``tsuji`` has this form
  but refuses cohesive normal models, so ``viscoelastic`` (η_N = η0·m_ij·a) is used with
  η0 chosen to give dnsdem's η_N at a = a0: η_N ∝ a instead of a^{1/2} (equal at
  equilibrium, where the doublets sit).
* sliding: dnsdem k_T = 8G_ij a with the displacement ξ stored, η_T = η_N, limit
  μ_f|P + 2F_C|, spring reset to the force left after damping. LAMMPS ``linear_history``
  with k_t = 8G_ij a0 (constant; exact at a = a0), x_γ,t = 1, μ_s = μ_f, the same limit
  (``Fncrit`` of ``jkr``), the same reset and the same Luding rotation of ξ. (``mindlin``
  with k_t = NULL would give 8G_ij a exactly, but then ``twisting marshall`` takes the
  per-length 8G_ij as its k_t and the twisting stiffness would be 8G_ij a²/2 instead of
  8G_ij a³/2, about 600 times too stiff for dt_C.)
* twisting: ``twisting marshall`` has stiffness k_t a²/2 and damping η_T a²/2 like dnsdem;
  its limit is (2/3)a μ_f F_ncrit against dnsdem's (3π/16)a μ_f F_ncrit (0.667 vs 0.589).
* rolling: dnsdem Q = k_R ξ_R + η_R v_L with k_R = 4F_C â^{3/2}, η_R = αR(m_ij k_R/R)^{1/2}
  and |Q| ≤ k_R θ_crit R; torque n × Q. LAMMPS ``sds`` uses the same v_L = R(Ω_i − Ω_j)×n and
  torque R n × F_r with F_r = −k_roll ξ − γ_roll v_L, so k_roll = k_R/R and γ_roll = η_R/R,
  here at â = 1 (constant; dnsdem's vary with â^{3/2}, â^{3/4}). Its limit
  μ_roll|P + 2F_C| equals dnsdem's 4F_C θ_crit at â = 1 for μ_roll = 2θ_crit; away from
  â = 1 the two limits differ.
* check (scratch run, not part of ``main``): over 2000 steps without fluid, the 40 first
  doublets in LAMMPS and in dnsdem's two-body integrator ``simulate_pair`` end with overlaps
  equal to 5e-6 δ_C (the spread of the overlaps is 1e-3 δ_C) and with relative velocities and
  spins equal to 0.3 %.
* not in LAMMPS here: lubrication (dnsdem's acts only out of contact: not on bonded pairs)
  and the fluid forces. The reduced-stiffness factor λ is applied to E and γ; λ = 1 here.

``main()`` prints one line and returns if the ``lammps`` module cannot be loaded. The PyPI
``mpich`` wheel puts ``libmpi.so.12`` in ``<venv>/lib``, off the loader path of
``liblammps.so``; it is loaded here first (``RTLD_GLOBAL``). The wheel's LAMMPS has no
``granular/omp``, so the 2-thread LAMMPS line is printed only where that style exists.
"""

from __future__ import annotations

import ctypes
import math
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import numba
import numpy as np

from benchmarks.bench_dem import BOX, _contacts, _fluid_step, bonded_doublets
from dnsdem.config import preset
from dnsdem.dem.contact import ContactModel
from dnsdem.dem.simulation import build_models
from smolagg import jkr

DT_COLLISION = 6.25e-6
N_PAIRS = 2000
WARMUP_STEPS = 200
TIMED_STEPS = 2000
REPEATS = 3
INSTALL_HINT = "<venv>/bin/pip install lammps mpich (PyPI, about 300 MB, with GRANULAR)"


def _f(x: float) -> str:
    """A number for a LAMMPS input line (shortest exact decimal)."""
    return repr(float(x))


@dataclass(frozen=True)
class LammpsCoefficients:
    """Numbers of the ``pair_coeff`` line (paper units; module docstring for the mapping)."""

    youngs_modulus: float
    poisson_ratio: float
    surface_energy: float
    damping_eta0: float
    tangential_stiffness: float
    friction: float
    rolling_stiffness: float
    rolling_damping: float
    rolling_friction: float

    def pair_coeff(self) -> str:
        return (
            f"pair_coeff * * jkr {_f(self.youngs_modulus)} {_f(self.damping_eta0)} "
            f"{_f(self.poisson_ratio)} {_f(self.surface_energy)} damping viscoelastic "
            f"tangential linear_history {_f(self.tangential_stiffness)} 1.0 {_f(self.friction)} "
            f"rolling sds {_f(self.rolling_stiffness)} {_f(self.rolling_damping)} "
            f"{_f(self.rolling_friction)} twisting marshall"
        )


def lammps_coefficients(contact: ContactModel) -> LammpsCoefficients:
    """dnsdem's contact model at the equilibrium contact radius a0, in LAMMPS's terms."""
    lam = contact.stiffness_scale
    r, m_ij = contact.reduced_radius, contact.reduced_mass
    e_ij, gamma = contact.effective_modulus, contact.surface_energy
    a0 = jkr.equilibrium_contact_radius(gamma, r, e_ij)
    alpha = contact.damping.alpha
    eta_n = alpha * math.sqrt(m_ij * 4.0 / 3.0 * e_ij * a0)
    k_roll = 4.0 * contact.pull_off_force  # k_R at â = 1 [torque per length]
    eta_r = (
        alpha * r * math.sqrt(m_ij * k_roll / r) if contact.rolling.damping == "critical" else 0.0
    )
    return LammpsCoefficients(
        youngs_modulus=lam * contact.normal.youngs_modulus,
        poisson_ratio=contact.normal.poisson_ratio,
        surface_energy=gamma,
        damping_eta0=eta_n / (m_ij * a0),
        tangential_stiffness=contact.sliding.stiffness_factor
        * lam
        * contact.normal.effective_shear_modulus
        * a0,
        friction=contact.sliding.friction,
        rolling_stiffness=k_roll / r,
        rolling_damping=eta_r / r,
        rolling_friction=2.0 * contact.rolling.rolling_angle,
    )


def doublets(contact: ContactModel, n_pairs: int) -> tuple[np.ndarray, np.ndarray]:
    """Positions and velocities (2n, 3) of ``bench_dem._contacts``'s doublets, interleaved:
    rows 2k and 2k + 1 are doublet k."""
    x, v = bonded_doublets(contact, n_pairs)
    order = np.arange(2 * n_pairs).reshape(2, n_pairs).T.ravel()  # k, k + n → 2k, 2k + 1
    return x[order], v[order]


def _load_lammps():
    """The ``lammps.lammps`` class, or None with the reason."""
    libmpi = Path(sys.prefix) / "lib" / "libmpi.so.12"
    try:
        if libmpi.exists():
            ctypes.CDLL(str(libmpi), mode=ctypes.RTLD_GLOBAL)
        from lammps import lammps

        probe = lammps(cmdargs=["-log", "none", "-screen", "none", "-nocite"])
        ok = probe.has_style("pair", "granular")
        probe.close()
    except Exception as exc:  # any failure to load or start LAMMPS only skips this benchmark
        return None, f"{type(exc).__name__}: {exc}"
    if not ok:
        return None, "this LAMMPS build has no GRANULAR package (pair_style granular)"
    return lammps, ""


def _write_data(path: Path, x: np.ndarray, v: np.ndarray, contact: ContactModel) -> None:
    n = len(x)
    ids = np.arange(1, n + 1)
    lines = [
        "dnsdem doublets (bench_lammps)",
        "",
        f"{n} atoms",
        "1 atom types",
        "",
        *(f"0.0 {_f(BOX)} {a}lo {a}hi" for a in "xyz"),
        "",
        "Atoms # sphere",
        "",
    ]
    d, rho = 2.0 * contact.radius, contact.density
    lines += [
        f"{i} 1 {_f(d)} {_f(rho)} {_f(p[0])} {_f(p[1])} {_f(p[2])}"
        for i, p in zip(ids, x, strict=True)
    ]
    lines += ["", "Velocities", ""]
    lines += [f"{i} {_f(w[0])} {_f(w[1])} {_f(w[2])} 0 0 0" for i, w in zip(ids, v, strict=True)]
    path.write_text("\n".join(lines) + "\n")


@dataclass(frozen=True)
class LammpsTiming:
    """Seconds per pair per step (best of the repeats), bonded pairs at the end (overlap >
    −δ_C, and > −0.48 δ_C, LAMMPS's own break point), and the LAMMPS version."""

    per_pair_step: float
    bonded: int
    bonded_lammps_rule: int
    version: int


def time_lammps(lammps, contact: ContactModel, n_pairs: int, threads: int = 1) -> LammpsTiming:
    """Run the doublets in LAMMPS (1 MPI rank; ``threads`` > 1 needs ``granular/omp``)."""
    x, v = doublets(contact, n_pairs)
    coeffs = lammps_coefficients(contact)
    with tempfile.TemporaryDirectory() as tmp:
        data = Path(tmp) / "doublets.data"
        _write_data(data, x, v, contact)
        lmp = lammps(cmdargs=["-log", "none", "-screen", "none", "-nocite"])
        try:
            if threads > 1:
                lmp.command(f"package omp {threads}")
                lmp.command("suffix omp")
            bin_size = 0.1  # the default (half the ~0.022 cutoff) would make 570³ bins
            skin = 0.1 * contact.radius
            for cmd in (
                "units lj",
                "atom_style sphere",
                "atom_modify map array sort 0 0.0",
                "boundary p p p",
                "comm_modify vel yes",
                f"read_data {data}",
                "pair_style granular",
                coeffs.pair_coeff(),
                f"neighbor {_f(skin)} bin",
                f"neigh_modify delay 0 every 1 check yes binsize {bin_size}",
                "fix integ all nve/sphere",
                f"timestep {_f(DT_COLLISION)}",
                "thermo_style custom step cpu",
                "thermo 0",
                f"run {WARMUP_STEPS}",
            ):
                lmp.command(cmd)
            best = math.inf
            for _ in range(REPEATS):
                t0 = time.perf_counter()
                lmp.command(f"run {TIMED_STEPS} pre no post no")
                best = min(best, time.perf_counter() - t0)
            pos = np.ctypeslib.as_array(lmp.gather_atoms("x", 1, 3)).reshape(-1, 3)
            version = lmp.version()
        finally:
            lmp.close()
    dx = pos[1::2] - pos[0::2]
    dx -= BOX * np.round(dx / BOX)
    overlap = 2.0 * contact.radius - np.linalg.norm(dx, axis=1)
    d_c = contact.critical_overlap
    return LammpsTiming(
        per_pair_step=best / (n_pairs * TIMED_STEPS),
        bonded=int(np.sum(overlap > -d_c)),
        bonded_lammps_rule=int(np.sum(overlap > jkr.OVERLAP_RATIO_MAX_TENSION * d_c)),
        version=version,
    )


def _dnsdem(contact, fluid, field, threads):
    previous = numba.get_num_threads()
    numba.set_num_threads(min(threads, numba.config.NUMBA_NUM_THREADS))
    try:
        return _contacts(contact, fluid, field, N_PAIRS)
    finally:
        numba.set_num_threads(previous)


def main() -> None:
    lammps, reason = _load_lammps()
    if lammps is None:
        print(f"LAMMPS not available ({reason}); skipped. Install: {INSTALL_HINT}")
        return
    scene = preset("paper-St5.8-Ad64")
    contact, fluid = build_models(scene)
    _, solver = _fluid_step(128, 2)
    field = solver.begin_step().copy()
    pool = numba.config.NUMBA_NUM_THREADS
    d_pool, bonds_pool = _dnsdem(contact, fluid, field, pool)
    d_one, bonds_one = _dnsdem(contact, fluid, field, 1)
    lmp1 = time_lammps(lammps, contact, N_PAIRS, threads=1)
    probe = lammps(cmdargs=["-log", "none", "-screen", "none", "-nocite"])
    has_omp = probe.has_style("pair", "granular/omp")
    probe.close()
    lmp2 = time_lammps(lammps, contact, N_PAIRS, threads=2) if has_omp else None
    c = lammps_coefficients(contact)
    print(
        f"JKR contacts: {N_PAIRS} bonded doublets, dt_C = {DT_COLLISION:g}, paper scene "
        f"St_k = 5.8, Ad = 64 (E = {c.youngs_modulus:g}, sigma = {c.poisson_ratio:g}, "
        f"gamma = {c.surface_energy:.4g}, alpha = {contact.damping.alpha:g}, "
        f"mu_f = {c.friction:g}, rho_p = {contact.density:g}, m = {contact.mass:.4g})"
    )
    print(f"  LAMMPS {lmp1.version}: {c.pair_coeff()}")
    print(f"  {'code':40s} {'ns/pair/step':>13s} {'LAMMPS/dnsdem':>14s} {'bonded at end':>14s}")
    base = lmp1.per_pair_step
    rows = [
        (f"dnsdem, {pool} numba threads (as bench_dem)", d_pool, bonds_pool),
        ("dnsdem, 1 numba thread", d_one, bonds_one),
    ]
    for label, t, bonds in rows:
        print(f"  {label:40s} {t * 1e9:13.1f} {base / t:14.2f} {bonds:14d}")
    print(
        f"  {'LAMMPS granular, 1 rank, 1 thread':40s} {base * 1e9:13.1f} {'-':>14s} "
        f"{lmp1.bonded:14d}"
    )
    if lmp2 is not None:
        print(
            f"  {'LAMMPS granular/omp, 2 threads':40s} {lmp2.per_pair_step * 1e9:13.1f} "
            f"{lmp2.per_pair_step / d_pool:14.2f} {lmp2.bonded:14d}"
        )
    else:
        print("  LAMMPS with 2 threads: n/a (no pair_style granular/omp in this build)")
    print(
        f"  LAMMPS bonded = overlap > -delta_C after {WARMUP_STEPS + REPEATS * TIMED_STEPS} "
        f"steps ({lmp1.bonded_lammps_rule} also within LAMMPS's own break point -0.48 delta_C);"
        " dnsdem bonded = its contact flags after 800 steps.\n"
        "  dnsdem's cost includes interpolation, fluid forces and the lubrication check of the "
        "pair's particles; LAMMPS has no fluid. Ratios LAMMPS/dnsdem < 1: LAMMPS is faster."
    )


if __name__ == "__main__":
    main()
