"""numba settings of both packages, and on-disk caching that cannot go stale across modules.

:data:`JIT` holds the compile options every module-level kernel of ``smolagg`` and ``dnsdem`` uses
(``fastmath`` off, so validation numbers are reproducible; ``cache`` on; ``nogil``; division
without Python's zero check, which changes no finite result). :data:`LOOP` marks the functions
the kernels call once per particle, pair or body.

numba's ``cache=True`` checks only the source file of the function it compiled. A kernel that
inlines formulas from another module (``dnsdem`` kernels compile ``smolagg.jkr``; the
``smolagg._kernels_numba`` loops compile ``smolagg.kernels``) would otherwise keep running the
old formula after that module is edited. This locator gives every cached function of the
``smolagg`` and ``dnsdem`` packages one source stamp, a hash of all their modules, so an edit of
any of them recompiles every kernel. (With ``NUMBA_CACHE_DIR`` set, numba's own locator, with its
per-file stamp, applies; kernels built by closure factories then capture :func:`cache_key`, the
same stamp as an integer, which numba hashes into the cache index of a closure, so they too are
recompiled after an edit of any module they inline.)
"""

from __future__ import annotations

import contextlib
import functools
import hashlib
import threading
import time
from collections.abc import Iterator
from pathlib import Path

from llvmlite import ir
from numba.core import caching, cgutils, event, types
from numba.extending import intrinsic, overload

#: Compile options of every cached kernel (``numba.njit(**JIT)``; add ``parallel=True`` where used).
JIT: dict[str, bool | str] = {
    "cache": True,
    "nogil": True,
    "fastmath": False,
    "error_model": "numpy",
}

#: Options of the functions the kernels call in their loops
#: (``numba.extending.register_jitable(**LOOP)``): compiled without numba's reference counting.
#: A compiled function increfs and decrefs every array it is passed, atomically, and numba's
#: pruning of those pairs fails across branches and loops; on this project's 2-core VM an atomic
#: update costs ~25 ns, so a per-particle call with ten arrays cost 5× the particle's arithmetic
#: (``docs/benchmarks.md``). Only for functions that allocate no array and return none: numba
#: refuses an allocation there at compile time; returning an array view would be unsafe.
LOOP: dict[str, bool | str] = {"_nrt": False, "error_model": "numpy"}


@intrinsic
def _prefetch_4d(typingctx, array, i0, i1, i2, i3):
    # llvm.prefetch(address of array[i0, i1, i2, i3], read, keep in all cache levels, data)
    sig = types.void(array, i0, i1, i2, i3)

    def codegen(context, builder, signature, args):
        array_type = signature.args[0]
        ary = context.make_array(array_type)(context, builder, args[0])
        idx = [
            context.cast(builder, v, t, types.intp)
            for v, t in zip(args[1:], signature.args[1:], strict=True)
        ]
        ptr = cgutils.get_item_pointer(
            context, builder, array_type, ary, idx, wraparound=False, boundscheck=False
        )
        i8p = ir.IntType(8).as_pointer()
        i32 = ir.IntType(32)
        fnty = ir.FunctionType(ir.VoidType(), [i8p, i32, i32, i32])
        fn = cgutils.get_or_insert_function(builder.module, fnty, "llvm.prefetch.p0i8")
        flags = [ir.Constant(i32, 0), ir.Constant(i32, 3), ir.Constant(i32, 1)]
        builder.call(fn, [builder.bitcast(ptr, i8p), *flags])
        return context.get_dummy_value()

    return sig, codegen


def prefetch(array, i0: int, i1: int, i2: int, i3: int) -> None:
    """Ask the CPU to start loading the cache line of ``array[i0, i1, i2, i3]`` (a 4-D array)
    for a later read, in compiled code; a no-op in Python (and with ``NUMBA_DISABLE_JIT``).
    Indices must lie in the array: they are not checked. The random-access loops over a field
    (interpolation) issue the next particle's stencil rows while they compute this one's, so the
    memory latencies overlap (``docs/benchmarks.md``)."""


@overload(prefetch, inline="always")
def _prefetch_impl(array, i0, i1, i2, i3):
    def impl(array, i0, i1, i2, i3):
        _prefetch_4d(array, i0, i1, i2, i3)

    return impl


PACKAGE_DIRS = tuple(
    (Path(__file__).resolve().parent.parent / name) for name in ("smolagg", "dnsdem")
)


@functools.cache
def package_source_stamp(dirs: tuple[Path, ...] = PACKAGE_DIRS) -> str:
    """SHA-256 of every ``.py`` file under ``dirs`` (relative path and content)."""
    h = hashlib.sha256()
    for d in dirs:
        for path in sorted(d.rglob("*.py")):
            h.update(str(path.relative_to(d.parent)).encode())
            h.update(path.read_bytes())
    return h.hexdigest()


def cache_key() -> int:
    """:func:`package_source_stamp` as a 56-bit integer, for the closures of kernel factories."""
    return int(package_source_stamp()[:14], 16)


def _in_packages(py_file: str) -> bool:
    p = Path(py_file).resolve()
    return any(d == p.parent or d in p.parents for d in PACKAGE_DIRS)


class PackageSourceLocator(caching.InTreeCacheLocator):
    """In-tree (``__pycache__``) cache whose source stamp covers both packages."""

    def get_source_stamp(self):
        return package_source_stamp()

    @classmethod
    def from_function(cls, py_func, py_file):
        if not _in_packages(py_file):
            return None
        return super().from_function(py_func, py_file)


def install() -> None:
    """Put :class:`PackageSourceLocator` first in numba's locator list (idempotent)."""
    classes = caching.CacheImpl._locator_classes
    if PackageSourceLocator not in classes:
        classes.insert(0, PackageSourceLocator)


class _CompileClock(event.Listener):
    """Wall time spent in numba's outermost compilations (nested ones are inside them)."""

    def __init__(self) -> None:
        self.seconds = 0.0
        self._depth = 0
        self._start = 0.0
        self._lock = threading.Lock()

    def on_start(self, ev) -> None:
        with self._lock:
            if self._depth == 0:
                self._start = time.perf_counter()
            self._depth += 1

    def on_end(self, ev) -> None:
        with self._lock:
            self._depth -= 1
            if self._depth == 0:
                self.seconds += time.perf_counter() - self._start


@contextlib.contextmanager
def compile_clock() -> Iterator[_CompileClock]:
    """Time the numba compilations inside the block: ``clock.seconds`` [s] is the wall time
    spent compiling kernels not yet in memory or in the on-disk cache (a first call after an
    install or an edit); loading a cached kernel is not a compilation and counts zero."""
    clock = _CompileClock()
    with event.install_listener("numba:compile", clock):
        yield clock
