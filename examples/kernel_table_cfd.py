"""A kernel table for the engineer's scene, read back as a CFD code would (HDF5 only).

Run: python examples/kernel_table_cfd.py [table.h5]
"""

import math
import sys
from pathlib import Path

import h5py
import numpy as np

from smolagg.design import DesignInputs
from smolagg.kernels import ZWWKernel
from smolagg.lookup import KernelTable, scene_at

# --- parameters ---------------------------------------------------------------------------
HERE = Path(__file__).resolve().parent
path = Path(sys.argv[1]) if len(sys.argv) > 1 else Path("output/engineer_kernels.h5")
scene = DesignInputs.from_toml(HERE / "engineer_scene.toml").scene
stokes = np.geomspace(0.1, 0.4, 13)  # around this scene's St_k = 0.2
re_lambda = np.geomspace(80.0, 125.0, 5)
sizes = 8

# --- build and save (what `smolagg table --scene` does) -----------------------------------
table = KernelTable.build(scene, sizes, stokes, re_lambda)
table.save(path)
stated = table.interpolation_error["max_relative"]

# --- read back with h5py only, as a C/Fortran code reads datasets and attributes ----------
with h5py.File(path, "r") as f:
    gamma = f["gamma_a"][()]  # (n_St, n_Re, N, N) [m^3/s]
    unit = f["gamma_a"].attrs["unit"]
    st_grid, re_grid = f["stokes"][()], f["re_lambda"][()]
    r_p = f.attrs["particle_radius_m"]


def lookup(i: int, j: int, st: float, re: float) -> float:
    """Bilinear interpolation in (ln St, ln Re) of ln Γ_a, the table's own rule."""
    a = int(np.searchsorted(st_grid, st) - 1)
    b = int(np.searchsorted(re_grid, re) - 1)
    ws = math.log(st / st_grid[a]) / math.log(st_grid[a + 1] / st_grid[a])
    wr = math.log(re / re_grid[b]) / math.log(re_grid[b + 1] / re_grid[b])
    g = np.log(gamma[a : a + 2, b : b + 2, i - 1, j - 1])
    v = (1 - ws) * ((1 - wr) * g[0, 0] + wr * g[0, 1]) + ws * ((1 - wr) * g[1, 0] + wr * g[1, 1])
    return math.exp(v)


# --- compare with direct evaluation at this scene's St_k, Re_λ -----------------------------
st, re = scene.stokes, scene.turbulence.re_lambda
direct = ZWWKernel.for_scene(scene_at(scene, st, re)).matrix(sizes)
worst = max(
    abs(lookup(i, j, st, re) / direct[i - 1, j - 1] - 1)
    for i in range(1, sizes + 1)
    for j in range(1, sizes + 1)
)
print(f"table {path}: Gamma_a in {unit}, r_p = {r_p:g} m, {st_grid.size} x {re_grid.size} grid")
print(f"Gamma_a(1,1) at St_k = {st:.3g}, Re_lambda = {re:.3g}: {lookup(1, 1, st, re):.4g} {unit}")
print(f"max relative difference to direct evaluation {worst:.2e} (stated error {stated:.2e})")
assert worst <= stated, "the look-up must be within the table's stated interpolation error"
