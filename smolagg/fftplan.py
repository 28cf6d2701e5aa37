"""FFTW plans and their wisdom: one mechanism for every FFT user of the project.

FFTW chooses its algorithms by planning: ``FFTW_ESTIMATE`` guesses from heuristics at no
cost, ``FFTW_MEASURE`` times candidate algorithms (seconds for transforms of 10⁶ points) and
is typically 2–3x faster per transform at large sizes. What a measurement learned
("wisdom") is kept on disk, so that later processes plan in milliseconds and pick the same
algorithms (which also makes repeated runs bit-identical).

- :func:`default_wisdom_path`: ``$SMOLAGG_CACHE/fftw-wisdom.pkl``, else
  ``./.cache/smolagg/fftw-wisdom.pkl``;
- :func:`load_wisdom` (once per file and process) and :func:`save_wisdom` (atomic replace
  under a lock, only when planning added wisdom), or both around a block with
  :func:`planning`;
- :class:`RealConvolutionPlan`: the batched real transforms of linear convolutions of length
  N (zero-padded to 2N) on aligned arrays allocated once, used by the low-rank population
  balance (:mod:`smolagg.pbe.lowrank`); numpy's FFT when pyfftw is missing.
"""

from __future__ import annotations

import contextlib
import logging
import os
import pickle
import threading
from collections.abc import Iterator
from pathlib import Path

import numpy as np

from smolagg._checks import choice

__all__ = [
    "PLANNER_EFFORTS",
    "RealConvolutionPlan",
    "default_wisdom_path",
    "load_wisdom",
    "planning",
    "save_wisdom",
]

log = logging.getLogger(__name__)

PLANNER_EFFORTS = ("auto", "FFTW_ESTIMATE", "FFTW_MEASURE", "FFTW_PATIENT", "FFTW_EXHAUSTIVE")
#: With ``planner_effort="auto"``, transforms of at least this length are measured when the
#: wisdom has no plan for them (shorter ones take FFTW_ESTIMATE: measuring costs more than
#: it saves in a short run, and on a loaded machine measuring 2²¹ points took minutes).
MEASURE_FROM: int = 2**18
WISDOM_FILE = "fftw-wisdom.pkl"

_LOCK = threading.Lock()
_LOADED: set[Path] = set()


def default_wisdom_path() -> Path:
    """``$SMOLAGG_CACHE/fftw-wisdom.pkl`` or ``./.cache/smolagg/fftw-wisdom.pkl``."""
    env = os.environ.get("SMOLAGG_CACHE")
    folder = Path(env) if env else Path.cwd() / ".cache" / "smolagg"
    return folder / WISDOM_FILE


def _wisdom_count(pyfftw) -> int:
    return sum(len(w) for w in pyfftw.export_wisdom())


def load_wisdom(path: str | os.PathLike | None = None, *, force: bool = False) -> bool:
    """Import the FFTW wisdom stored at ``path`` (default :func:`default_wisdom_path`) into
    this process, once per file unless ``force``. Returns whether wisdom was read."""
    import pyfftw

    p = Path(path) if path is not None else default_wisdom_path()
    with _LOCK:
        if p in _LOADED and not force:
            return False
        _LOADED.add(p)
        try:
            with open(p, "rb") as fh:
                pyfftw.import_wisdom(pickle.load(fh))
            return True
        except (OSError, pickle.UnpicklingError, EOFError, TypeError, ValueError):
            log.debug("no usable FFTW wisdom at %s", p)
            return False


def save_wisdom(path: str | os.PathLike | None = None) -> None:
    """Store this process's FFTW wisdom at ``path`` (atomic replace). A read-only cache only
    logs a warning: it must not stop a solver."""
    import pyfftw

    p = Path(path) if path is not None else default_wisdom_path()
    with _LOCK:
        try:
            p.parent.mkdir(parents=True, exist_ok=True)
            tmp = p.with_suffix(f".tmp{os.getpid()}")
            with open(tmp, "wb") as fh:
                pickle.dump(pyfftw.export_wisdom(), fh)
            os.replace(tmp, p)
        except OSError as exc:
            log.warning("could not store FFTW wisdom at %s: %s", p, exc)


@contextlib.contextmanager
def planning(path: str | os.PathLike | None = None) -> Iterator[None]:
    """Load the wisdom at ``path`` before the block and store it after if the block's
    planning added any."""
    import pyfftw

    load_wisdom(path)
    before = _wisdom_count(pyfftw)
    yield
    if _wisdom_count(pyfftw) != before:
        save_wisdom(path)


class RealConvolutionPlan:
    """Real FFTs for linear convolutions of length-N sequences: R rows zero-padded to 2N.

    Parameters
    ----------
    n : sequence length N (>= 1)
    rank : rows transformed together by :meth:`forward` (>= 1)
    threads : FFTW threads (>= 1)
    planner_effort : one of :data:`PLANNER_EFFORTS`. ``"auto"`` (default): a measured plan
        from the wisdom when it has one, else FFTW_MEASURE from :data:`MEASURE_FROM` points
        on (stored in the wisdom for the next run) and FFTW_ESTIMATE below
    wisdom_path : the wisdom file (default :func:`default_wisdom_path`)
    """

    def __init__(
        self,
        n: int,
        rank: int = 1,
        threads: int = 1,
        planner_effort: str = "auto",
        wisdom_path: str | os.PathLike | None = None,
    ) -> None:
        if int(n) < 1 or int(rank) < 1 or int(threads) < 1:
            raise ValueError(f"n, rank and threads must be >= 1, got {n}, {rank}, {threads}")
        choice("planner_effort", planner_effort, PLANNER_EFFORTS)
        self.n = int(n)
        self.length = 2 * self.n
        self.rank = int(rank)
        self.planner_effort = planner_effort
        try:
            import pyfftw
        except ImportError:  # pragma: no cover - pyfftw is a dependency
            self.buf = np.zeros((self.rank, self.length))
            self.spec = np.zeros(self.length // 2 + 1, dtype=complex)
            self._fwd = lambda: np.fft.rfft(self.buf, axis=1)
            self._inv = lambda: np.fft.irfft(self.spec, n=self.length)
            self._inv_raw = self._inv
            self.inverse_scale = 1.0
            self.backend = "numpy"
            return
        al = pyfftw.simd_alignment
        self.buf = pyfftw.empty_aligned((self.rank, self.length), dtype="float64", n=al)
        self.fbuf = pyfftw.empty_aligned((self.rank, self.n + 1), dtype="complex128", n=al)
        self.spec = pyfftw.empty_aligned(self.n + 1, dtype="complex128", n=al)
        self.out = pyfftw.empty_aligned(self.length, dtype="float64", n=al)
        with planning(wisdom_path):  # planning overwrites the arrays: fill them afterwards
            fwd, inv = self._plans(pyfftw, planner_effort, int(threads))
        self.buf[:] = 0.0
        self._fwd_plan, self._inv_plan = fwd, inv
        self._fwd = self._run_forward
        self._inv = self._run_inverse
        self._inv_raw = self._run_inverse_raw
        self.inverse_scale = 1.0 / self.length
        self.backend = "pyfftw"

    def _plans(self, pyfftw, effort: str, threads: int):
        if effort == "auto":
            try:  # a measured plan that the wisdom already holds costs nothing
                plans = self._plans(pyfftw, "FFTW_MEASURE+FFTW_WISDOM_ONLY", threads)
                self.planner_effort = "FFTW_MEASURE (wisdom)"
                return plans
            except RuntimeError:
                effort = "FFTW_MEASURE" if self.length >= MEASURE_FROM else "FFTW_ESTIMATE"
                self.planner_effort = effort
        flags = tuple(effort.split("+"))
        fwd = pyfftw.FFTW(self.buf, self.fbuf, axes=(1,), flags=flags, threads=threads)
        inv = pyfftw.FFTW(
            self.spec,
            self.out,
            direction="FFTW_BACKWARD",
            flags=(*flags, "FFTW_DESTROY_INPUT"),
            threads=threads,
        )
        return fwd, inv

    def _run_forward(self) -> np.ndarray:
        self._fwd_plan.execute()
        return self.fbuf

    def _run_inverse(self) -> np.ndarray:
        self._inv_plan.execute()
        self.out *= 1.0 / self.length  # FFTW's inverse is unnormalised
        return self.out

    def _run_inverse_raw(self) -> np.ndarray:
        self._inv_plan.execute()
        return self.out

    # -- in place: no copies (the hot loop of the low-rank solver) -----------------------------
    @property
    def rows(self) -> np.ndarray:
        """The (R, N) input rows of :meth:`transform_rows`, to be written in place."""
        return self.buf[:, : self.n]

    def transform_rows(self) -> np.ndarray:
        """Spectra (R, N + 1) of :attr:`rows` zero-padded to 2N; valid until the next call."""
        return self._fwd()

    @property
    def spectrum(self) -> np.ndarray:
        """The (N + 1,) input of :meth:`transform_spectrum`, to be written in place."""
        return self.spec

    def transform_spectrum(self) -> np.ndarray:
        """The inverse transform of :attr:`spectrum` times 1/:attr:`inverse_scale`
        (unnormalised where the backend is: multiply by :attr:`inverse_scale`), length 2N;
        valid until the next call. The spectrum may be overwritten."""
        return self._inv_raw()

    def forward(self, w: np.ndarray) -> np.ndarray:
        """Spectra (R, N + 1) of the rows of w (R, N) zero-padded to 2N (a new array)."""
        self.buf[:, : self.n] = w
        return np.array(self._fwd(), copy=True)

    def inverse(self, spec: np.ndarray) -> np.ndarray:
        """First N entries of the inverse transform of one spectrum (N + 1,) (a new array)."""
        self.spec[:] = spec
        return np.array(self._inv()[: self.n], copy=True)

    def describe(self) -> str:
        """e.g. ``pyfftw FFTW_MEASURE rank 2 length 2097152``."""
        return f"{self.backend} {self.planner_effort} rank {self.rank} length {self.length}"
