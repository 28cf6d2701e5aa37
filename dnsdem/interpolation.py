"""Regularised δ kernels: interpolation of grid fields to particles and spreading of particle
forces back to the grid (``docs/dem-models.md``, coupling; seed Sec. II.A.1, the f_P term
of Eq. 1b).

The kernel is a tensor product δ_h(x) = h^{-3} φ(x/h) φ(y/h) φ(z/h) with h = Δx, on the nodes
x_j = j h of a triply periodic box of N nodes per side (node indices wrap).

* ``"roma3"`` (default): Roma, Peskin & Berger (1999), 3-point,
  φ(r) = (1 + √(1 − 3r²))/3 for |r| ≤ 1/2, (5 − 3|r| − √(1 − 3(1 − |r|)²))/6 for
  1/2 ≤ |r| ≤ 3/2, else 0.
* ``"peskin4"``: Peskin (2002), 4-point,
  φ(r) = (3 − 2|r| + √(1 + 4|r| − 4r²))/8 for |r| ≤ 1, (5 − 2|r| − √(−7 + 12|r| − 4r²))/8 for
  1 ≤ |r| ≤ 2, else 0.

Interpolation and spreading form an adjoint pair under the grid inner product
⟨f, g⟩ = h³ Σ_i f(x_i)·g(x_i):

* interpolation  u(X) = Σ_i u(x_i) φ_i(X), with φ_i(X) = h³ δ_h(x_i − X) (weights summing to 1);
* spreading      s(x_i) = Σ_n F_n δ_h(x_i − X_n) [force per unit volume],

so that ⟨spread(F), u⟩ = Σ_n F_n·u(X_n) exactly, and h³ Σ_i s(x_i) = Σ_n F_n. The seed's particle
body force is f_P = −spread(F^F)/ρ_f (the sign and ρ_f are the caller's).
"""

from __future__ import annotations

import math

import numba
import numpy as np

from smolagg._checks import choice, positive
from smolagg._jit import JIT, LOOP, prefetch

__all__ = [
    "KERNELS",
    "cell_order",
    "cell_order_reference",
    "dphi_peskin4",
    "dphi_roma3",
    "interpolate",
    "interpolate_chunk",
    "interpolate_gradient",
    "interpolate_ordered",
    "interpolate_reference",
    "interpolate_serial",
    "kernel_weights",
    "phi_peskin4",
    "phi_roma3",
    "spread",
    "spread_reference",
]

#: Kernel name → (integer code used by the compiled loops, support in nodes per axis).
KERNELS: dict[str, tuple[int, int]] = {"roma3": (0, 3), "peskin4": (1, 4)}
#: How many particles ahead (in the loop's order) :func:`interpolate_chunk` prefetches the
#: stencil: the field rows of one particle are ~50 cache misses, which would otherwise wait one
#: after the other (a 128³ field does not fit the cache; ``docs/benchmarks.md``).
PREFETCH_AHEAD = 2


@numba.extending.register_jitable(**LOOP)
def phi_roma3(r: float) -> float:
    """Roma–Peskin–Berger 3-point kernel φ(r) [-] of the offset r = (x − X)/h [-]."""
    a = abs(r)
    if a <= 0.5:
        return (1.0 + math.sqrt(1.0 - 3.0 * a * a)) / 3.0
    if a <= 1.5:
        b = 1.0 - a
        return (5.0 - 3.0 * a - math.sqrt(max(1.0 - 3.0 * b * b, 0.0))) / 6.0
    return 0.0


@numba.extending.register_jitable(**LOOP)
def phi_peskin4(r: float) -> float:
    """Peskin (2002) 4-point kernel φ(r) [-] of the offset r = (x − X)/h [-]."""
    a = abs(r)
    if a <= 1.0:
        return (3.0 - 2.0 * a + math.sqrt(1.0 + 4.0 * a - 4.0 * a * a)) / 8.0
    if a <= 2.0:
        return (5.0 - 2.0 * a - math.sqrt(max(-7.0 + 12.0 * a - 4.0 * a * a, 0.0))) / 8.0
    return 0.0


@numba.extending.register_jitable(**LOOP)
def dphi_roma3(r: float) -> float:
    """dφ/dr of the Roma–Peskin–Berger 3-point kernel [-]."""
    a = abs(r)
    sg = 1.0 if r >= 0.0 else -1.0
    if a < 0.5:
        return -sg * a / math.sqrt(1.0 - 3.0 * a * a)
    if a < 1.5:
        b = 1.0 - a  # |b| <= 1/2, so 1 − 3b² >= 1/4
        return sg * (-3.0 - 3.0 * b / math.sqrt(1.0 - 3.0 * b * b)) / 6.0
    return 0.0


@numba.extending.register_jitable(**LOOP)
def dphi_peskin4(r: float) -> float:
    """dφ/dr of the Peskin (2002) 4-point kernel [-]."""
    a = abs(r)
    sg = 1.0 if r >= 0.0 else -1.0
    if a < 1.0:
        return sg * (-2.0 + (2.0 - 4.0 * a) / math.sqrt(1.0 + 4.0 * a - 4.0 * a * a)) / 8.0
    if a < 2.0:
        q = -7.0 + 12.0 * a - 4.0 * a * a  # >= 1 on [1, 2]
        return sg * (-2.0 - (6.0 - 4.0 * a) / math.sqrt(q)) / 8.0
    return 0.0


@numba.extending.register_jitable(**LOOP)
def _first_node(s: float, code: int) -> int:
    # Unwrapped index of the first node of the stencil at s = X/h [-] (3 or 4 nodes).
    if code == 0:
        return int(math.floor(s + 0.5)) - 1  # noqa: RUF046 (numba typing)
    return int(math.floor(s)) - 1  # noqa: RUF046 (numba typing)


@numba.extending.register_jitable(**LOOP)
def _prefetch_stencil(field, x: float, y: float, z: float, h: float, code: int, support: int):
    # Start loading the field rows of the stencil at (x, y, z) [length]: per component and
    # (x, y) node the first and last z node's cache lines (a row of ≤ 4 doubles spans ≤ 2).
    nc = field.shape[0]
    n = field.shape[1]
    bx = _first_node(x / h, code)
    by = _first_node(y / h, code)
    bz = _first_node(z / h, code)
    z0 = bz % n
    z1 = (bz + support - 1) % n
    for a in range(support):
        i = (bx + a) % n
        for b in range(support):
            j = (by + b) % n
            for c in range(nc):
                prefetch(field, c, i, j, z0)
                prefetch(field, c, i, j, z1)


@numba.extending.register_jitable(**LOOP)
def _dweights_1d(x: float, h: float, n: int, code: int, idx, w, dw) -> None:
    # As _weights_1d, also the derivatives dφ/dX = φ'(X/h − j)/h [1/length].
    s = x / h
    base = _first_node(s, code)
    if code == 0:
        for k in range(3):
            j = base + k
            w[k] = phi_roma3(s - j)
            dw[k] = dphi_roma3(s - j) / h
            idx[k] = j % n
    else:
        for k in range(4):
            j = base + k
            w[k] = phi_peskin4(s - j)
            dw[k] = dphi_peskin4(s - j) / h
            idx[k] = j % n


@numba.extending.register_jitable
def interpolate_chunk(field, pos, order, start, stop, h, code, support, out, grad, with_grad):
    """Values of every field component at the particles ``order[start:stop]`` into out[p, :]
    and, if ``with_grad``, ∂u_c/∂X_a of the first three components (the derivative of the
    kernel weights) into grad[p, 3c + a], in one pass over the stencil (shared weights and
    memory reads). The unit of work of the parallel loops: one call per thread's chunk."""
    nc = field.shape[0]
    n = field.shape[1]
    ix, iy, iz, wx, wy, wz = _stencil_scratch()
    dx = np.empty(4)
    dy = np.empty(4)
    dz = np.empty(4)
    for k in range(start, stop):
        if k + PREFETCH_AHEAD < stop:  # the stencil of a later particle, while this one computes
            q = order[k + PREFETCH_AHEAD]
            _prefetch_stencil(field, pos[q, 0], pos[q, 1], pos[q, 2], h, code, support)
        p = order[k]
        _dweights_1d(pos[p, 0], h, n, code, ix, wx, dx)
        _dweights_1d(pos[p, 1], h, n, code, iy, wy, dy)
        _dweights_1d(pos[p, 2], h, n, code, iz, wz, dz)
        for c in range(nc):
            acc = 0.0
            gx = 0.0
            gy = 0.0
            gz = 0.0
            grad_c = with_grad and c < 3
            for a in range(support):
                for b in range(support):
                    wab = wx[a] * wy[b]
                    for d in range(support):
                        f = field[c, ix[a], iy[b], iz[d]]
                        acc += wab * wz[d] * f
                        if grad_c:
                            gx += dx[a] * wy[b] * wz[d] * f
                            gy += wx[a] * dy[b] * wz[d] * f
                            gz += wab * dz[d] * f
            out[p, c] = acc
            if grad_c:
                grad[p, 3 * c] = gx
                grad[p, 3 * c + 1] = gy
                grad[p, 3 * c + 2] = gz


@numba.njit(**JIT)
def _gradient(field, pos, order, h, code, support, grad):  # pragma: no cover - compiled
    out = np.empty((pos.shape[0], field.shape[0]))
    interpolate_chunk(field, pos, order, 0, order.shape[0], h, code, support, out, grad, True)


def interpolate_gradient(
    field: np.ndarray, positions: np.ndarray, *, box: float = 2.0 * math.pi, kernel: str = "roma3"
) -> np.ndarray:
    """Gradient ∂u_c/∂X_a (n, 3, 3) of the interpolant of the first three field components."""
    code, support, h, p = _check(field.shape, positions, box, kernel)
    if field.shape[0] < 3:
        raise ValueError("field must have at least 3 components")
    f = np.ascontiguousarray(field, dtype=np.float64)
    grad = np.empty((p.shape[0], 9))
    _gradient(f, p, np.arange(p.shape[0]), h, code, support, grad)
    return grad.reshape(-1, 3, 3)


@numba.extending.register_jitable
def _stencil_scratch():
    # node indices and 1-D weights along x, y, z of one particle's stencil (≤ 4 nodes each)
    return (
        np.empty(4, np.int64),
        np.empty(4, np.int64),
        np.empty(4, np.int64),
        np.empty(4),
        np.empty(4),
        np.empty(4),
    )


@numba.extending.register_jitable(**LOOP)
def _weights_1d(x: float, h: float, n: int, code: int, idx, w) -> None:
    # Node indices (wrapped) and 1-D weights along one axis for the coordinate x [length].
    s = x / h
    base = _first_node(s, code)
    if code == 0:
        for k in range(3):
            j = base + k
            w[k] = phi_roma3(s - j)
            idx[k] = j % n
    else:
        for k in range(4):
            j = base + k
            w[k] = phi_peskin4(s - j)
            idx[k] = j % n


@numba.extending.register_jitable(**LOOP)
def _interpolate_one(field, pos, p, h, code, support, out, ix, iy, iz, wx, wy, wz) -> None:
    # u(X_p) into out[p, :], with scratch index/weight arrays of length 4.
    nc = field.shape[0]
    n = field.shape[1]
    _weights_1d(pos[p, 0], h, n, code, ix, wx)
    _weights_1d(pos[p, 1], h, n, code, iy, wy)
    _weights_1d(pos[p, 2], h, n, code, iz, wz)
    for c in range(nc):
        acc = 0.0
        for a in range(support):
            for b in range(support):
                wab = wx[a] * wy[b]
                for d in range(support):
                    acc += wab * wz[d] * field[c, ix[a], iy[b], iz[d]]
        out[p, c] = acc


@numba.extending.register_jitable
def interpolate_serial(field, pos, h, code, support, out) -> None:
    """Serial interpolation loop for use inside other compiled kernels (arguments as the
    compiled core of :func:`interpolate`: kernel ``code`` and ``support`` from ``KERNELS``)."""
    ix, iy, iz, wx, wy, wz = _stencil_scratch()
    for p in range(pos.shape[0]):
        _interpolate_one(field, pos, p, h, code, support, out, ix, iy, iz, wx, wy, wz)


@numba.extending.register_jitable
def interpolate_ordered(field, pos, order, h, code, support, out) -> None:
    """As :func:`interpolate_serial`, visiting the particles in ``order`` (e.g. sorted by grid
    cell, so that consecutive particles read nearby memory)."""
    ix, iy, iz, wx, wy, wz = _stencil_scratch()
    for k in range(order.shape[0]):
        _interpolate_one(field, pos, order[k], h, code, support, out, ix, iy, iz, wx, wy, wz)


@numba.njit(parallel=True, **JIT)
def _interpolate(field, pos, h, code, support, out):  # pragma: no cover - compiled
    for p in numba.prange(pos.shape[0]):
        ix, iy, iz, wx, wy, wz = _stencil_scratch()
        _interpolate_one(field, pos, p, h, code, support, out, ix, iy, iz, wx, wy, wz)


@numba.extending.register_jitable(**LOOP)
def _reaches_slabs(cell: int, s0: int, s1: int, n: int) -> bool:
    # A particle in x-cell ``cell`` touches the slabs cell − 1 … cell + 2 (both kernels): does
    # that reach the block s0 … s1 − 1 of a periodic row of n slabs?
    return (cell - s0 + 2) % n <= s1 - s0 + 2


@numba.njit(parallel=True, **JIT)
def _spread(forces, pos, order, h, code, support, out, n_chunks, clear):  # pragma: no cover
    # The x-slabs of ``out`` are cut into ``n_chunks`` blocks, one thread each; a block takes
    # every particle whose support reaches it, in ``order``, and adds only into its own slabs
    # (which it first zeroes if ``clear``: the threads share the memset of the field).
    # So every node gets its sums in the same order for any n_chunks: the result is bit for
    # bit that of one serial loop.
    n = out.shape[1]
    inv_h3 = 1.0 / (h * h * h)
    cell_x = np.empty(order.shape[0], np.int64)
    for k in range(order.shape[0]):
        cell_x[k] = int(math.floor(pos[order[k], 0] / h)) % n  # noqa: RUF046 (numba typing)
    for ch in numba.prange(n_chunks):
        s0 = ch * n // n_chunks
        s1 = (ch + 1) * n // n_chunks
        ix, iy, iz, wx, wy, wz = _stencil_scratch()
        if clear:
            out[:, s0:s1] = 0.0
        for k in range(order.shape[0]):
            ahead = k + PREFETCH_AHEAD
            if ahead < order.shape[0] and _reaches_slabs(cell_x[ahead], s0, s1, n):
                q = order[ahead]
                _prefetch_stencil(out, pos[q, 0], pos[q, 1], pos[q, 2], h, code, support)
            if not _reaches_slabs(cell_x[k], s0, s1, n):
                continue
            p = order[k]
            _weights_1d(pos[p, 0], h, n, code, ix, wx)
            _weights_1d(pos[p, 1], h, n, code, iy, wy)
            _weights_1d(pos[p, 2], h, n, code, iz, wz)
            f0, f1, f2 = forces[p, 0], forces[p, 1], forces[p, 2]
            for a in range(support):
                i = ix[a]
                if i < s0 or i >= s1:
                    continue
                for b in range(support):
                    wab = wx[a] * wy[b] * inv_h3
                    j = iy[b]
                    # the three components together: one pass over the support
                    for d in range(support):
                        w = wab * wz[d]
                        m = iz[d]
                        out[0, i, j, m] += w * f0
                        out[1, i, j, m] += w * f1
                        out[2, i, j, m] += w * f2


def _check(field_shape: tuple[int, ...], pos: np.ndarray, box: float, kernel: str):
    code, support = KERNELS[choice("kernel", kernel, KERNELS)]
    box = positive("box", box)
    if len(field_shape) != 4 or not (field_shape[1] == field_shape[2] == field_shape[3]):
        raise ValueError(f"field must have shape (ncomp, N, N, N), got {field_shape}")
    n = field_shape[1]
    if n < support:
        raise ValueError(f"grid must have at least {support} nodes per side for {kernel!r}")
    p = np.ascontiguousarray(pos, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] != 3:
        raise ValueError(f"positions must have shape (n, 3), got {p.shape}")
    if not np.all(np.isfinite(p)):
        raise ValueError("positions must be finite")
    return code, support, box / n, p


def interpolate(
    field: np.ndarray,
    positions: np.ndarray,
    *,
    box: float = 2.0 * math.pi,
    kernel: str = "roma3",
    out: np.ndarray | None = None,
) -> np.ndarray:
    """Field values at particle positions, u(X_n) = Σ_i u(x_i) h³ δ_h(x_i − X_n).

    Parameters
    ----------
    field : (ncomp, N, N, N) float64 on the nodes x_j = j·box/N [any unit]
    positions : (n, 3) particle positions [length]; any real value (wrapped periodically)
    box : side of the periodic box [length]; kernel : ``"roma3"`` or ``"peskin4"``
    out : optional (n, ncomp) float64 output

    Returns
    -------
    (n, ncomp) interpolated values [unit of the field].
    """
    code, support, h, p = _check(field.shape, positions, box, kernel)
    f = np.ascontiguousarray(field, dtype=np.float64)
    if out is None:
        out = np.empty((p.shape[0], f.shape[0]))
    elif out.shape != (p.shape[0], f.shape[0]) or out.dtype != np.float64:
        raise ValueError(f"out must be float64 of shape {(p.shape[0], f.shape[0])}")
    _interpolate(f, p, h, code, support, out)
    return out


def spread(
    forces: np.ndarray,
    positions: np.ndarray,
    n_nodes: int,
    *,
    box: float = 2.0 * math.pi,
    kernel: str = "roma3",
    out: np.ndarray | None = None,
    clear_out: bool = False,
) -> np.ndarray:
    """Spread particle forces to the nodes, s(x_i) = Σ_n F_n δ_h(x_i − X_n).

    Parameters
    ----------
    forces : (n, 3) per-particle vectors [force]
    positions : (n, 3) [length]; n_nodes : N, nodes per side
    box, kernel : as in :func:`interpolate`
    out : optional (3, N, N, N) float64 array that is **added to** (zeroed when omitted)
    clear_out : zero ``out`` first (each thread its own slabs: a reused field without a
        separate serial memset)

    Returns
    -------
    (3, N, N, N) force per unit volume [force/length³]; h³ Σ_i s(x_i) = Σ_n F_n. The x-slabs
    are shared out among the numba threads; the sums at each node run in the same order
    whatever their number, so the result does not depend on it.
    """
    fr = np.ascontiguousarray(forces, dtype=np.float64)
    if fr.ndim != 2 or fr.shape[1] != 3:
        raise ValueError(f"forces must have shape (n, 3), got {fr.shape}")
    shape = (fr.shape[1], int(n_nodes), int(n_nodes), int(n_nodes))
    code, support, h, p = _check(shape, positions, box, kernel)
    if fr.shape[0] != p.shape[0]:
        raise ValueError("forces and positions must have the same number of rows")
    if out is None:
        out = np.empty(shape)
        clear_out = True
    elif out.shape != shape or out.dtype != np.float64 or not out.flags.c_contiguous:
        raise ValueError(f"out must be a C-contiguous float64 array of shape {shape}")
    n_chunks = max(1, min(numba.get_num_threads(), shape[1] // 8))
    _spread(fr, p, cell_order(p, h, shape[1]), h, code, support, out, n_chunks, bool(clear_out))
    return out


@numba.njit(**JIT)
def _cell_order(pos, h, n):  # pragma: no cover - compiled
    # Stable LSD counting sort on the cell indices z, then y, then x: the order of a stable sort
    # by the x-major cell key, in O(n_particles + N) instead of a comparison sort.
    m = pos.shape[0]
    cell = np.empty((m, 3), np.int64)
    for p in range(m):
        for a in range(3):
            cell[p, a] = int(math.floor(pos[p, a] / h)) % n  # noqa: RUF046 (numba typing)
    order = np.arange(m)
    other = np.empty(m, np.int64)
    count = np.empty(n + 1, np.int64)
    for a in (2, 1, 0):
        count[:] = 0
        for k in range(m):
            count[cell[order[k], a] + 1] += 1
        for c in range(n):
            count[c + 1] += count[c]
        for k in range(m):
            p = order[k]
            c = cell[p, a]
            other[count[c]] = p
            count[c] += 1
        order, other = other, order
    return order


def cell_order(positions: np.ndarray, h: float, n_nodes: int) -> np.ndarray:
    """Particle indices sorted by grid cell (x-major, like the field layout), so that loops
    over particles in this order touch nearby memory of an (ncomp, N, N, N) field. Ties keep
    index order (a stable sort: :func:`cell_order_reference` is the plain twin)."""
    pos = np.ascontiguousarray(positions, dtype=np.float64)
    return _cell_order(pos, float(h), int(n_nodes))


def cell_order_reference(positions: np.ndarray, h: float, n_nodes: int) -> np.ndarray:
    """Plain-numpy twin of :func:`cell_order` (a stable argsort of the x-major cell key)."""
    cell = np.floor(positions / h).astype(np.int64) % n_nodes
    return np.argsort((cell[:, 0] * n_nodes + cell[:, 1]) * n_nodes + cell[:, 2], kind="stable")


def kernel_weights(offsets: np.ndarray, kernel: str = "roma3") -> np.ndarray:
    """φ(r) of the named kernel at the offsets r [-] (vectorised, plain numpy)."""
    choice("kernel", kernel, KERNELS)
    r = np.abs(np.asarray(offsets, dtype=float))
    if kernel == "roma3":
        inner = (1.0 + np.sqrt(np.clip(1.0 - 3.0 * r**2, 0.0, None))) / 3.0
        b = 1.0 - r
        outer = (5.0 - 3.0 * r - np.sqrt(np.clip(1.0 - 3.0 * b**2, 0.0, None))) / 6.0
        return np.where(r <= 0.5, inner, np.where(r <= 1.5, outer, 0.0))
    inner = (3.0 - 2.0 * r + np.sqrt(np.clip(1.0 + 4.0 * r - 4.0 * r**2, 0.0, None))) / 8.0
    outer = (5.0 - 2.0 * r - np.sqrt(np.clip(-7.0 + 12.0 * r - 4.0 * r**2, 0.0, None))) / 8.0
    return np.where(r <= 1.0, inner, np.where(r <= 2.0, outer, 0.0))


def _dense_weights(positions: np.ndarray, n: int, box: float, kernel: str) -> np.ndarray:
    # (n_particles, N, N, N) weights h³δ_h(x_i − X_n) from minimum-image offsets on every node.
    h = box / n
    nodes = np.arange(n) * h
    w1 = []
    for axis in range(3):
        d = nodes[None, :] - positions[:, axis, None]
        d -= box * np.round(d / box)
        w1.append(kernel_weights(d / h, kernel))
    return w1[0][:, :, None, None] * w1[1][:, None, :, None] * w1[2][:, None, None, :]


def interpolate_reference(
    field: np.ndarray, positions: np.ndarray, *, box: float = 2.0 * math.pi, kernel: str = "roma3"
) -> np.ndarray:
    """Plain-numpy twin of :func:`interpolate` (dense weights on every node; tests only)."""
    p = np.asarray(positions, dtype=float)
    w = _dense_weights(p, field.shape[1], box, kernel)
    return np.einsum("pijk,cijk->pc", w, field)


def spread_reference(
    forces: np.ndarray,
    positions: np.ndarray,
    n_nodes: int,
    *,
    box: float = 2.0 * math.pi,
    kernel: str = "roma3",
) -> np.ndarray:
    """Plain-numpy twin of :func:`spread` (tests only)."""
    p = np.asarray(positions, dtype=float)
    w = _dense_weights(p, int(n_nodes), box, kernel)
    h = box / n_nodes
    return np.einsum("pijk,pc->cijk", w, np.asarray(forces, dtype=float)) / h**3
