"""File I/O for smolagg: arrays with JSON metadata (npz or HDF5) and tidy tables (CSV or
parquet), chosen by file extension. Writes go to a temporary file that is then renamed, so a
killed run never leaves a half-written file under the final name."""

from __future__ import annotations

import contextlib
import json
import os
import shutil
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

ARRAY_SUFFIXES = (".npz", ".h5", ".hdf5")
TABLE_SUFFIXES = (".csv", ".parquet")


def _json_default(obj: Any):
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, tuple):
        return list(obj)
    return str(obj)


def _tmp_path(path: Path) -> Path:
    return path.with_name(f".{path.name}.tmp-{os.getpid()}")


def save_arrays(
    path: str | Path,
    arrays: Mapping[str, np.ndarray],
    metadata: Mapping,
    *,
    attributes: Mapping[str, Any] | None = None,
    dataset_attributes: Mapping[str, Mapping[str, Any]] | None = None,
) -> Path:
    """Save named arrays and a JSON-serialisable metadata mapping to ``.npz`` or ``.h5``.

    HDF5 files are self-describing: every array is a dataset (with ``dataset_attributes``,
    e.g. its unit), ``attributes`` (scalars and strings) are root attributes and the full
    metadata is the root attribute ``metadata`` (JSON). In ``.npz`` files both go into the
    JSON metadata (``__attributes__``, ``__dataset_attributes__``).
    """
    p = Path(path)
    suffix = p.suffix.lower()
    if suffix not in ARRAY_SUFFIXES:
        raise ValueError(f"path must end in one of {', '.join(ARRAY_SUFFIXES)}; got {p.name!r}")
    p.parent.mkdir(parents=True, exist_ok=True)
    attrs = dict(attributes or {})
    dattrs = {k: dict(v) for k, v in (dataset_attributes or {}).items()}
    tmp = _tmp_path(p)
    try:
        if suffix == ".npz":
            meta = json.dumps(
                {**dict(metadata), "__attributes__": attrs, "__dataset_attributes__": dattrs},
                default=_json_default,
            )
            with open(tmp, "wb") as fh:
                np.savez_compressed(fh, __metadata__=np.array(meta), **dict(arrays))
        else:
            import h5py

            with h5py.File(tmp, "w") as fh:
                for name, arr in arrays.items():
                    ds = fh.create_dataset(name, data=np.asarray(arr), compression="gzip")
                    for k, v in dattrs.get(name, {}).items():
                        ds.attrs[k] = v
                for k, v in attrs.items():
                    fh.attrs[k] = v
                fh.attrs["metadata"] = json.dumps(dict(metadata), default=_json_default)
        os.replace(tmp, p)
    finally:
        tmp.unlink(missing_ok=True)
    return p


def load_arrays(path: str | Path) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
    """Load what :func:`save_arrays` wrote: (arrays, metadata). A file that is not one
    (empty, truncated, random bytes, no metadata) raises ``ValueError``."""
    p = Path(path)
    suffix = p.suffix.lower()
    if suffix not in ARRAY_SUFFIXES:
        raise ValueError(f"path must end in one of {', '.join(ARRAY_SUFFIXES)}; got {p.name!r}")
    if not p.is_file():
        raise ValueError(f"no such file: {p}")
    try:
        if suffix == ".npz":
            with open(p, "rb") as fh, np.load(fh, allow_pickle=False) as data:
                if "__metadata__" not in data.files:
                    raise ValueError("no metadata")
                meta = json.loads(str(data["__metadata__"]))
                arrays = {k: data[k] for k in data.files if k != "__metadata__"}
        else:
            import h5py

            with h5py.File(p, "r") as fh:
                if "metadata" not in fh.attrs:
                    raise ValueError("no metadata")
                meta = json.loads(fh.attrs["metadata"])
                arrays = {k: fh[k][()] for k in fh}
    except Exception as exc:  # zip, HDF5, JSON and EOF errors of a damaged file
        raise ValueError(
            f"{p} is not a readable smolagg array file ({type(exc).__name__}: "
            f"{' '.join(str(exc).split())[:120]})"
        ) from None
    if not isinstance(meta, dict):
        raise ValueError(f"{p}: its metadata is not a mapping")
    meta.pop("__attributes__", None)
    meta.pop("__dataset_attributes__", None)
    return arrays, meta


def write_table(frame: pd.DataFrame, path: str | Path) -> Path:
    """Write a DataFrame as CSV or parquet by extension (atomically)."""
    p = Path(path)
    suffix = p.suffix.lower()
    if suffix not in TABLE_SUFFIXES:
        raise ValueError(f"output must end in .csv or .parquet; got {p.name!r}")
    p.parent.mkdir(parents=True, exist_ok=True)
    tmp = _tmp_path(p)
    if suffix == ".csv":
        frame.to_csv(tmp, index=False)
    else:
        frame.to_parquet(tmp, index=False)
    os.replace(tmp, p)
    return p


def read_table(path: str | Path) -> pd.DataFrame:
    """Read a CSV or parquet table."""
    p = Path(path)
    if p.suffix.lower() == ".csv":
        return pd.read_csv(p)
    if p.suffix.lower() == ".parquet":
        return pd.read_parquet(p)
    raise ValueError(f"table must end in .csv or .parquet; got {p.name!r}")


def write_text(text: str, path: str | Path) -> Path:
    """Write a text file atomically."""
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    tmp = _tmp_path(p)
    tmp.write_text(text, encoding="utf-8")
    os.replace(tmp, p)
    return p


@contextlib.contextmanager
def atomic_folder(path: str | Path) -> Iterator[Path]:
    """Write a folder's files into a hidden sibling and swap it in whole on success.

    A lock file next to the folder (``.<name>.lock``, created exclusively) refuses a second
    writer with a ``ValueError`` while the first runs; the old folder, if any, is replaced only
    after every file of the new one was written. So a folder never holds files of two runs.
    """
    final = Path(path)
    if final.exists() and not final.is_dir():
        raise ValueError(f"output folder {final} exists and is not a folder")
    final.parent.mkdir(parents=True, exist_ok=True)
    lock = final.with_name(f".{final.name}.lock")
    try:
        fd = os.open(lock, os.O_CREAT | os.O_EXCL | os.O_WRONLY)
    except FileExistsError:
        raise ValueError(
            f"output folder {final} is being written by another run (lock {lock}; remove it "
            "if no run is active)"
        ) from None
    os.write(fd, str(os.getpid()).encode())
    os.close(fd)
    tmp = final.with_name(f".{final.name}.tmp-{os.getpid()}")
    old = final.with_name(f".{final.name}.old-{os.getpid()}")
    try:
        shutil.rmtree(tmp, ignore_errors=True)
        tmp.mkdir()
        yield tmp
        if final.exists():
            os.replace(final, old)
        os.replace(tmp, final)
        shutil.rmtree(old, ignore_errors=True)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
        lock.unlink(missing_ok=True)
