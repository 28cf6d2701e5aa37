"""HDF5 checkpoints of the fluid state, written atomically (write-then-rename).

A checkpoint holds everything a bit-identical continuation needs: û^n, N̂^{n−1}, the step n,
the AB2 start flag, the budget (q, q_f, Σk²E) of û^n as the solver computed it, the
configuration, the code version, and any extra arrays/attributes (e.g. time-average samples).
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from pathlib import Path

import h5py
import numpy as np

from dnsdem import __version__
from dnsdem.navier_stokes import FluidConfig

FORMAT = "dnsdem-fluid-checkpoint/1"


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
    with h5py.File(tmp, "w") as h:
        h.attrs["format"] = FORMAT
        h.attrs["version"] = __version__
        h.attrs["config"] = json.dumps(solver.config.as_dict())
        h.attrs["step"] = int(solver.step_count)
        h.attrs["first"] = bool(solver.first)
        h.attrs["energies"] = np.asarray(solver.energies, dtype=float)
        h.attrs["extra"] = json.dumps(attrs or {})
        h.create_dataset("uh", data=solver.uh)
        h.create_dataset("nprev", data=solver.nprev)
        g = h.create_group("arrays")
        for k, v in (arrays or {}).items():
            g.create_dataset(k, data=np.asarray(v))
        h.flush()
    os.replace(tmp, path)
    return path


def load_checkpoint(path: str | os.PathLike) -> Checkpoint:
    """Read a checkpoint written by :func:`save_checkpoint`."""
    path = Path(path)
    with h5py.File(path, "r") as h:
        if h.attrs.get("format") != FORMAT:
            raise ValueError(f"{path} is not a {FORMAT} file")
        return Checkpoint(
            config=FluidConfig.from_dict(json.loads(h.attrs["config"])),
            uh=h["uh"][...],
            nprev=h["nprev"][...],
            step=int(h.attrs["step"]),
            first=bool(h.attrs["first"]),
            energies=tuple(float(e) for e in h.attrs["energies"]),
            arrays={k: v[...] for k, v in h["arrays"].items()},
            attrs=json.loads(h.attrs["extra"]),
            version=str(h.attrs["version"]),
        )


def restore_solver(solver, ckpt: Checkpoint) -> None:
    """Put a checkpoint's state into ``solver`` (same configuration required)."""
    if ckpt.config != solver.config:
        raise ValueError("checkpoint configuration differs from the solver's")
    solver.restore(ckpt.uh, ckpt.nprev, ckpt.step, ckpt.first, ckpt.energies)
