"""HDF5 checkpoints of the fluid state, written atomically (write-then-rename).

A checkpoint holds everything a bit-identical continuation needs: û^n, N̂^{n−1}, the step n,
the AB2 start flag, the budget (q, q_f, Σk²E) of û^n as the solver computed it, the
configuration, the code version, and any extra arrays/attributes (e.g. time-average samples).
It also carries a SHA-256 checksum of all of these, so that a file damaged after it was written
(truncated, overwritten, a dataset missing or changed) is refused with a
:class:`DamagedFileError` naming the file, instead of silently continuing a different run. A
failed write (e.g. a full disk) leaves no temporary file behind.
"""

from __future__ import annotations

import hashlib
import json
import logging
import os
import shutil
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

import h5py
import numpy as np

from dnsdem import __version__
from dnsdem.navier_stokes import FluidConfig

__all__ = [
    "FORMAT",
    "Checkpoint",
    "DamagedFileError",
    "check_folder",
    "checkpoint_bytes",
    "load_checkpoint",
    "restore_solver",
    "save_checkpoint",
]

FORMAT = "dnsdem-fluid-checkpoint/1"

log = logging.getLogger(__name__)

_ATTRS = ("format", "version", "config", "step", "first", "energies", "extra")


class DamagedFileError(ValueError):
    """A checkpoint or spin-up file cannot be read or fails its checksum."""


def checkpoint_bytes(n_grid: int, n_particles: int = 0, frozen_field: bool = False) -> int:
    """Size of a checkpoint [bytes], generously: û and N̂ (complex, 3·N·N·(N/2+1) each), the
    particle state, pair table and logs, and a frozen (6, N, N, N) field if kept."""
    size = 2 * 3 * n_grid * n_grid * (n_grid // 2 + 1) * 16 + n_particles * 2000
    return size + (6 * n_grid**3 * 8 if frozen_field else 0)


def check_folder(folder: str | os.PathLike, what: str, need_bytes: int) -> None:
    """Create ``folder`` and check that a file can be written there and that it has room for
    twice ``need_bytes`` (a checkpoint and its temporary twin); ValueError (one line naming
    the folder) otherwise. Leaves nothing behind."""
    folder = Path(folder)
    try:
        folder.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=folder) as fh:
            fh.write(b"0" * 4096)
            fh.flush()
            os.fsync(fh.fileno())
        free = shutil.disk_usage(folder).free
    except OSError as exc:
        raise ValueError(f"{what} {folder} is not writable: {exc.strerror or exc}") from None
    if free < 2 * need_bytes:
        raise ValueError(
            f"{what} {folder} has {free / 1e6:.0f} MB free; a run there needs about "
            f"{2 * need_bytes / 1e6:.0f} MB"
        )


def _checksum(attrs: dict, datasets: dict[str, np.ndarray]) -> str:
    # SHA-256 over the attributes (as JSON) and every dataset (name, dtype, shape, bytes)
    h = hashlib.sha256()
    h.update(json.dumps({k: _plain(attrs[k]) for k in _ATTRS}, sort_keys=True).encode())
    for name in sorted(datasets):
        a = np.ascontiguousarray(datasets[name])
        h.update(f"{name}|{a.dtype.str}|{a.shape}".encode())
        h.update(a.tobytes())
    return h.hexdigest()


def _plain(v):
    if isinstance(v, np.ndarray):
        return v.tolist()
    if isinstance(v, np.generic):
        return v.item()
    if isinstance(v, bytes):
        return v.decode()
    return v


@dataclass
class Checkpoint:
    """Contents of one checkpoint file."""

    config: FluidConfig
    uh: np.ndarray
    nprev: np.ndarray
    step: int
    first: bool
    energies: tuple[float, float, float]
    arrays: dict = field(default_factory=dict)
    attrs: dict = field(default_factory=dict)
    version: str = __version__


def save_checkpoint(path: str | os.PathLike, solver, arrays=None, attrs=None) -> Path:
    """Write ``solver``'s state to ``path`` atomically; returns the path.

    Parameters
    ----------
    path : path-like
        Target file (``.h5``); a temporary sibling is written first and renamed over it.
    solver : dnsdem.timestepping.FluidSolver
        The solver (serial layout: the whole spectral block is local).
    arrays : dict of str → ndarray, optional
        Extra datasets.
    attrs : dict of str → JSON-able, optional
        Extra metadata (stored as one JSON attribute).
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp{os.getpid()}")
    meta = {
        "format": FORMAT,
        "version": __version__,
        "config": json.dumps(solver.config.as_dict()),
        "step": int(solver.step_count),
        "first": bool(solver.first),
        "energies": np.asarray(solver.energies, dtype=float),
        "extra": json.dumps(attrs or {}),
    }
    data = {"uh": solver.uh, "nprev": solver.nprev}
    data.update({f"arrays/{k}": np.asarray(v) for k, v in (arrays or {}).items()})
    try:
        with h5py.File(tmp, "w") as h:
            for k, v in meta.items():
                h.attrs[k] = v
            h.attrs["checksum"] = _checksum(meta, data)
            h.create_group("arrays")
            for k, v in data.items():
                h.create_dataset(k, data=v)
            h.flush()
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return path


def load_checkpoint(path: str | os.PathLike) -> Checkpoint:
    """Read a checkpoint written by :func:`save_checkpoint`.

    Raises :class:`DamagedFileError` (one line naming the file) if the file cannot be read as a
    checkpoint or its checksum does not match. Files written before checksums were stored are
    read without the check (a warning is logged).
    """
    path = Path(path)
    try:
        with h5py.File(path, "r") as h:
            if h.attrs.get("format") != FORMAT:
                raise DamagedFileError(f"{path} is not a {FORMAT} file")
            meta = {k: h.attrs[k] for k in _ATTRS}
            data = {"uh": h["uh"][...], "nprev": h["nprev"][...]}
            data.update({f"arrays/{k}": v[...] for k, v in h["arrays"].items()})
            stored = h.attrs.get("checksum")
        if stored is None:
            log.warning("%s carries no checksum (written by an older dnsdem); not verified", path)
        elif _plain(stored) != _checksum(meta, data):
            raise DamagedFileError(f"damaged checkpoint {path}: checksum mismatch")
        return Checkpoint(
            config=FluidConfig.from_dict(json.loads(meta["config"])),
            uh=data["uh"],
            nprev=data["nprev"],
            step=int(meta["step"]),
            first=bool(meta["first"]),
            energies=tuple(float(e) for e in meta["energies"]),
            arrays={
                k.removeprefix("arrays/"): v for k, v in data.items() if k != "uh" and k != "nprev"
            },
            attrs=json.loads(meta["extra"]),
            version=str(_plain(meta["version"])),
        )
    except DamagedFileError:
        raise
    except FileNotFoundError:
        raise
    except (OSError, KeyError, ValueError, TypeError) as exc:
        reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise DamagedFileError(f"damaged checkpoint {path}: {reason}") from None


def restore_solver(solver, ckpt: Checkpoint) -> None:
    """Put a checkpoint's state into ``solver`` (same configuration required)."""
    if ckpt.config != solver.config:
        raise ValueError("checkpoint configuration differs from the solver's")
    solver.restore(ckpt.uh, ckpt.nprev, ckpt.step, ckpt.first, ckpt.energies)
