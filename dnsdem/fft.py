"""FFT plans and the spectral field layout of the (2π)³ periodic box.

Everything the solver knows about how a field is stored lives behind :class:`SpectralPlan`:
the local real-space block, the local spectral block (real FFT over the last axis), the local
wavenumbers along each axis, and the global reductions. A distributed backend (mpi4py-fft
slabs or pencils) implements the same methods; nothing outside this module assumes that the
local block is the whole array.

Layout (serial backends): a vector field ``u`` has shape ``(ncomp, N, N, N)`` (components,
x, y, z) and its spectrum ``û`` has shape ``(ncomp, N, N, N//2 + 1)``. Integer wavenumbers are
``k_x = k_y = fftfreq(N)·N`` and ``k_z = 0 … N/2``.

Normalisation (``docs/dem-models.md``), defined here only: ``û = FFT(u)/N³`` so that Parseval
reads ⟨u·u⟩/2 = Σ_k |û_k|²/2 over the full k set; the inverse transform is the unnormalised
sum ``u = Σ_k û_k e^{ik·x}``. :attr:`SpectralPlan.forward_scale` is the factor 1/N³ that the
raw forward transform omits (fused kernels apply it themselves).
"""

from __future__ import annotations

import logging
import os
from abc import ABC, abstractmethod
from pathlib import Path

import numpy as np

from smolagg._checks import choice
from smolagg.fftplan import WISDOM_FILE, default_wisdom_path, load_wisdom, save_wisdom

log = logging.getLogger(__name__)

#: Backends that :func:`make_plan` knows, best first.
BACKENDS = ("pyfftw", "scipy", "numpy")


def default_cache_dir() -> Path:
    """Cache folder of dnsdem: ``$DNSDEM_CACHE`` or ``./.cache/dnsdem``."""
    env = os.environ.get("DNSDEM_CACHE")
    return Path(env) if env else Path.cwd() / ".cache" / "dnsdem"


def _check_size(N: int) -> int:
    if isinstance(N, bool) or not isinstance(N, (int, np.integer)) or N < 4:
        raise ValueError(f"N must be an integer >= 4, got {N!r}")
    return int(N)


def _check_threads(threads: int) -> int:
    if isinstance(threads, bool) or not isinstance(threads, (int, np.integer)) or threads < 1:
        raise ValueError(f"threads must be an integer >= 1, got {threads!r}")
    return int(threads)


class SpectralPlan(ABC):
    """Real 3-D FFTs of 3- and 6-component fields on an N³ periodic grid.

    Parameters
    ----------
    N : int
        Grid nodes per direction (≥ 4).
    threads : int
        Threads used by the transforms.
    """

    backend: str = "abstract"

    def __init__(self, N: int, threads: int = 1) -> None:
        self.N = _check_size(N)
        self.threads = _check_threads(threads)

    # --- layout -------------------------------------------------------------------------
    @property
    def real_shape(self) -> tuple[int, int, int]:
        """Local real-space block shape (x, y, z)."""
        return (self.N, self.N, self.N)

    @property
    def spectral_shape(self) -> tuple[int, int, int]:
        """Local spectral block shape (k_x, k_y, k_z)."""
        return (self.N, self.N, self.N // 2 + 1)

    @property
    def forward_scale(self) -> float:
        """Factor 1/N³ that turns the raw forward DFT into û (the normalisation)."""
        return 1.0 / float(self.N) ** 3

    def local_wavenumbers(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Integer wavenumbers of the local spectral block along x, y, z (float64, 1-D)."""
        N = self.N
        k = np.fft.fftfreq(N, 1.0 / N)
        return k.copy(), k.copy(), np.arange(N // 2 + 1, dtype=float)

    def local_coordinates(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Node coordinates x_j = 2πj/N of the local real block along x, y, z (1-D)."""
        x = 2.0 * np.pi * np.arange(self.N) / self.N
        return x, x.copy(), x.copy()

    def rfft_weights(self) -> np.ndarray:
        """Parseval weight of each local k_z plane: 2 for 0 < k_z < N/2, else 1."""
        w = np.full(self.N // 2 + 1, 2.0)
        w[0] = 1.0
        if self.N % 2 == 0:
            w[-1] = 1.0
        return w

    def allreduce_sum(self, value):
        """Global sum of a local partial (identity on one process)."""
        return value

    def allreduce_max(self, value):
        """Global maximum of a local partial (identity on one process)."""
        return value

    # --- arrays -------------------------------------------------------------------------
    def empty_real(self, ncomp: int = 3) -> np.ndarray:
        """Uninitialised real field of ``ncomp`` components (aligned when the backend can)."""
        return np.empty((ncomp, *self.real_shape), dtype=np.float64)

    def empty_spectral(self, ncomp: int = 3) -> np.ndarray:
        """Uninitialised spectral field of ``ncomp`` components."""
        return np.empty((ncomp, *self.spectral_shape), dtype=np.complex128)

    def zeros_spectral(self, ncomp: int = 3) -> np.ndarray:
        """Zero spectral field of ``ncomp`` components."""
        a = self.empty_spectral(ncomp)
        a[...] = 0.0
        return a

    # --- transforms -----------------------------------------------------------------------
    @abstractmethod
    def forward_raw(self, u: np.ndarray, out: np.ndarray) -> np.ndarray:
        """Unnormalised r2c DFT of a 3-component field ``u`` into ``out`` (``u`` is kept)."""

    @abstractmethod
    def backward_destroy(self, uh: np.ndarray, out: np.ndarray) -> np.ndarray:
        """c2r inverse of a 3- or 6-component spectrum into ``out``; ``uh`` may be overwritten."""

    def backward_band(self, uh: np.ndarray, out: np.ndarray, band: int) -> np.ndarray:
        """As :meth:`backward_destroy`, for a spectrum that is zero outside the box
        |k_x|, |k_y|, k_z ≤ ``band`` (a dealiased field, :attr:`dnsdem.grid.SpectralGrid.band`).

        Backends may skip the 1-D transforms of lines that are all zero (pruning); the result
        equals the full transform's up to round-off. ``uh`` may be overwritten (the pyfftw
        backend writes only the slab k_z ≤ band). This base version is the full transform."""
        return self.backward_destroy(uh, out)

    def forward_band(self, u: np.ndarray, out: np.ndarray, band: int) -> np.ndarray:
        """As :meth:`forward_raw`, but ``out`` is only valid in the box |k_x| ≤ N/2,
        |k_y|, k_z ≤ ``band`` (backends may leave the rest unfinished). Base: full transform."""
        return self.forward_raw(u, out)

    def forward(self, u: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        """û = FFT(u)/N³ of a 3-component field (normalised; ``u`` is kept)."""
        if out is None:
            out = self.empty_spectral(u.shape[0])
        self.forward_raw(u, out)
        out *= self.forward_scale
        return out

    def backward(self, uh: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        """u = Σ_k û_k e^{ik·x} of a 3- or 6-component spectrum; ``uh`` is kept."""
        if out is None:
            out = self.empty_real(uh.shape[0])
        scratch = self._scratch(uh.shape[0])
        scratch[...] = uh
        self.backward_destroy(scratch, out)
        return out

    def forward_scalar(self, f: np.ndarray) -> np.ndarray:
        """Normalised transform of one real scalar field (convenience, allocates)."""
        u = self.empty_real(3)
        u[0] = f
        u[1] = 0.0
        u[2] = 0.0
        return self.forward(u)[0].copy()

    def backward_scalar(self, fh: np.ndarray) -> np.ndarray:
        """Inverse transform of one scalar spectrum (convenience, allocates)."""
        uh = self.zeros_spectral(3)
        uh[0] = fh
        return self.backward(uh)[0].copy()

    def buffer_real(self, ncomp: int) -> np.ndarray:
        """The plan's own real work array of ``ncomp`` (3 or 6) components, allocated once.

        Transforms between :meth:`buffer_real` and :meth:`buffer_spectral` copy nothing."""
        name = f"_breal{ncomp}"
        a = getattr(self, name, None)
        if a is None:
            a = self.empty_real(ncomp)
            setattr(self, name, a)
        return a

    def buffer_spectral(self, ncomp: int) -> np.ndarray:
        """The plan's own spectral work array of ``ncomp`` (3 or 6) components."""
        name = f"_bspec{ncomp}"
        a = getattr(self, name, None)
        if a is None:
            a = self.empty_spectral(ncomp)
            setattr(self, name, a)
        return a

    def _scratch(self, ncomp: int) -> np.ndarray:
        return self.buffer_spectral(ncomp)

    def describe(self) -> str:
        """Short human-readable description, e.g. ``pyfftw N=128 threads=2``."""
        return f"{self.backend} N={self.N} threads={self.threads}"


class NumpyPlan(SpectralPlan):
    """``numpy.fft`` backend (no threads, allocates per call): the naive baseline."""

    backend = "numpy"

    def forward_raw(self, u, out):
        out[...] = np.fft.rfftn(u, axes=(1, 2, 3))
        return out

    def backward_destroy(self, uh, out):
        out[...] = np.fft.irfftn(uh, s=self.real_shape, axes=(1, 2, 3)) * float(self.N) ** 3
        return out


class ScipyPlan(SpectralPlan):
    """``scipy.fft`` backend (``workers`` = threads, transforms written into ``out``)."""

    backend = "scipy"

    def __init__(self, N: int, threads: int = 1) -> None:
        super().__init__(N, threads)
        import scipy.fft

        self._sfft = scipy.fft

    def forward_raw(self, u, out):
        out[...] = self._sfft.rfftn(u, axes=(1, 2, 3), workers=self.threads)
        return out

    def backward_destroy(self, uh, out):
        out[...] = self._sfft.irfftn(
            uh,
            s=self.real_shape,
            axes=(1, 2, 3),
            norm="forward",
            workers=self.threads,
            overwrite_x=True,
        )
        return out


class PyFFTWPlan(SpectralPlan):
    """pyfftw backend: batched r2c (3 fields) and c2r (3 or 6 fields) plans on aligned arrays.

    Plans are made once with ``planner_effort`` (default FFTW_MEASURE); FFTW wisdom is kept on
    disk in ``wisdom_dir`` (default: the wisdom file shared with smolagg's FFTs,
    :func:`smolagg.fftplan.default_wisdom_path`) so later processes plan in milliseconds and
    pick the same algorithms (needed for bit-identical resumes).
    The transforms run on the plan's own arrays; :meth:`forward_raw` and
    :meth:`backward_destroy` copy only when the caller passes arrays that are not the plan's.
    """

    backend = "pyfftw"

    def __init__(
        self,
        N: int,
        threads: int = 1,
        planner_effort: str = "FFTW_MEASURE",
        wisdom_dir: str | os.PathLike | None = None,
    ) -> None:
        super().__init__(N, threads)
        import pyfftw

        self._pyfftw = pyfftw
        choice(
            "planner_effort",
            planner_effort,
            ("FFTW_ESTIMATE", "FFTW_MEASURE", "FFTW_PATIENT", "FFTW_EXHAUSTIVE"),
        )
        self.planner_effort = planner_effort
        self.wisdom_path = (
            Path(wisdom_dir) / WISDOM_FILE if wisdom_dir is not None else default_wisdom_path()
        )
        self._load_wisdom()
        n_before = len(pyfftw.export_wisdom()[0])
        al = pyfftw.simd_alignment
        self.real3 = pyfftw.empty_aligned((3, *self.real_shape), dtype="float64", n=al)
        self.spec3 = pyfftw.empty_aligned((3, *self.spectral_shape), dtype="complex128", n=al)
        self.real6 = pyfftw.empty_aligned((6, *self.real_shape), dtype="float64", n=al)
        self.spec6 = pyfftw.empty_aligned((6, *self.spectral_shape), dtype="complex128", n=al)
        # One plan per component: FFTW's batched ("howmany") 3-D plans measured ~1.7x slower
        # than three single transforms on this kind of machine.
        flags_f = (planner_effort,)
        flags_b = (planner_effort, "FFTW_DESTROY_INPUT")

        def fwd(src, dst):
            return pyfftw.FFTW(src, dst, axes=(0, 1, 2), flags=flags_f, threads=threads)

        def bwd(src, dst):
            return pyfftw.FFTW(
                src,
                dst,
                axes=(0, 1, 2),
                direction="FFTW_BACKWARD",
                flags=flags_b,
                threads=threads,
            )

        self._f3 = [fwd(self.real3[c], self.spec3[c]) for c in range(3)]
        self._b3 = [bwd(self.spec3[c], self.real3[c]) for c in range(3)]
        self._b6 = [bwd(self.spec6[c], self.real6[c]) for c in range(6)]
        self._pruned: dict[int, tuple[list, list]] = {}
        if len(pyfftw.export_wisdom()[0]) != n_before:
            self._save_wisdom()

    def empty_real(self, ncomp: int = 3) -> np.ndarray:
        return self._pyfftw.empty_aligned((ncomp, *self.real_shape), dtype="float64")

    def empty_spectral(self, ncomp: int = 3) -> np.ndarray:
        return self._pyfftw.empty_aligned((ncomp, *self.spectral_shape), dtype="complex128")

    def _load_wisdom(self) -> None:
        load_wisdom(self.wisdom_path)

    def _save_wisdom(self) -> None:
        save_wisdom(self.wisdom_path)

    @staticmethod
    def _run_stages(stages, src, plan_in, plan_out, out):
        # the plans are bound to the plan's own buffers: copy in, run, copy out
        if src is not plan_in:
            plan_in[...] = src
        for p in stages:
            p.execute()
        if out is not plan_out:
            out[...] = plan_out
        return out

    def forward_raw(self, u, out):
        return self._run_stages(self._f3, u, self.real3, self.spec3, out)

    def backward_destroy(self, uh, out):
        ncomp = uh.shape[0]
        if ncomp == 3:
            plan, src, dst = self._b3, self.spec3, self.real3
        elif ncomp == 6:
            plan, src, dst = self._b6, self.spec6, self.real6
        else:
            raise ValueError(f"uh must have 3 or 6 components, got {ncomp}")
        return self._run_stages(plan, uh, src, dst, out)

    def _band_plans(self, band: int) -> tuple[list, list] | None:
        """The pruned (backward 6-component, forward 3-component) plans of a band, made once.

        Backward: c2c along x, in place, on the lines with |k_y|, k_z ≤ band only (the others
        are zero); c2c along y, in place, on k_z ≤ band; c2r along z, out of place, which
        keeps its input (pyfftw asks FFTW to preserve the input of 1-D c2r), so the k_z > band
        part of the buffer stays zero. Forward: r2c along z, then y and x in place on the lines
        that the band needs. For the 2/3 rule this skips 5/9 of the x lines and 1/3 of the y
        lines."""
        N = self.N
        band = int(band)
        if band < 0 or 2 * band >= N:
            return None
        plans = self._pruned.get(band)
        if plans is not None:
            return plans
        pyfftw = self._pyfftw
        n_wisdom = len(pyfftw.export_wisdom()[0])
        kept = [self.spec6.copy(), self.real6.copy(), self.spec3.copy(), self.real3.copy()]
        nz = band + 1
        flags = (self.planner_effort,)
        ky_ranges = [slice(0, nz)] + ([slice(N - band, N)] if band > 0 else [])

        def plan(src, dst, axis, direction):
            return pyfftw.FFTW(
                src, dst, axes=(axis,), direction=direction, flags=flags, threads=self.threads
            )

        s6, s3 = self.spec6, self.spec3
        back = [plan(s6[:, :, r, :nz], s6[:, :, r, :nz], 1, "FFTW_BACKWARD") for r in ky_ranges]
        back.append(plan(s6[:, :, :, :nz], s6[:, :, :, :nz], 2, "FFTW_BACKWARD"))
        back.append(plan(s6, self.real6, 3, "FFTW_BACKWARD"))
        fwd = [plan(self.real3, s3, 3, "FFTW_FORWARD")]
        fwd.append(plan(s3[:, :, :, :nz], s3[:, :, :, :nz], 2, "FFTW_FORWARD"))
        fwd += [plan(s3[:, :, r, :nz], s3[:, :, r, :nz], 1, "FFTW_FORWARD") for r in ky_ranges]
        for buf, saved in zip((self.spec6, self.real6, self.spec3, self.real3), kept, strict=True):
            buf[...] = saved  # planning with FFTW_MEASURE overwrites the arrays
        self._pruned[band] = (back, fwd)
        if len(pyfftw.export_wisdom()[0]) != n_wisdom:
            self._save_wisdom()
        return back, fwd

    def backward_band(self, uh, out, band):
        plans = self._band_plans(band) if uh.shape[0] == 6 else None
        if plans is None:
            return self.backward_destroy(uh, out)
        return self._run_stages(plans[0], uh, self.spec6, self.real6, out)

    def forward_band(self, u, out, band):
        plans = self._band_plans(band)
        if plans is None:
            return self.forward_raw(u, out)
        return self._run_stages(plans[1], u, self.real3, self.spec3, out)

    def buffer_real(self, ncomp: int) -> np.ndarray:
        if ncomp not in (3, 6):
            raise ValueError(f"ncomp must be 3 or 6, got {ncomp}")
        return self.real3 if ncomp == 3 else self.real6

    def buffer_spectral(self, ncomp: int) -> np.ndarray:
        if ncomp not in (3, 6):
            raise ValueError(f"ncomp must be 3 or 6, got {ncomp}")
        return self.spec3 if ncomp == 3 else self.spec6


def make_plan(
    N: int,
    threads: int = 1,
    backend: str = "pyfftw",
    planner_effort: str = "FFTW_MEASURE",
    wisdom_dir: str | os.PathLike | None = None,
) -> SpectralPlan:
    """Build the FFT plan of an N³ box.

    Parameters
    ----------
    N : int
        Grid nodes per direction.
    threads : int
        Transform threads (pyfftw threads, scipy workers).
    backend : {"pyfftw", "scipy", "numpy"}
        ``"pyfftw"`` falls back to ``"scipy"`` (with a log warning) when pyfftw is missing.
    planner_effort, wisdom_dir
        pyfftw only: FFTW planner flag and the folder of the on-disk wisdom.
    """
    choice("backend", backend, BACKENDS)
    if backend == "pyfftw":
        try:
            return PyFFTWPlan(N, threads, planner_effort=planner_effort, wisdom_dir=wisdom_dir)
        except ImportError:
            log.warning("pyfftw is not installed; falling back to scipy.fft")
            backend = "scipy"
    if backend == "scipy":
        return ScipyPlan(N, threads)
    return NumpyPlan(N, threads)
