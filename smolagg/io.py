"""File I/O for smolagg: arrays with JSON metadata (npz or HDF5) and tidy tables (CSV or
parquet), chosen by file extension. Writes go to a temporary file that is then renamed, so a
killed run never leaves a half-written file under the final name."""

from __future__ import annotations

import json
import os
from collections.abc import Mapping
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


def save_arrays(path: str | Path, arrays: Mapping[str, np.ndarray], metadata: Mapping) -> Path:
    """Save named arrays and a JSON-serialisable metadata mapping to ``.npz`` or ``.h5``."""
    p = Path(path)
    suffix = p.suffix.lower()
    if suffix not in ARRAY_SUFFIXES:
        raise ValueError(f"path must end in one of {', '.join(ARRAY_SUFFIXES)}; got {p.name!r}")
    p.parent.mkdir(parents=True, exist_ok=True)
    meta = json.dumps(dict(metadata), default=_json_default)
    tmp = _tmp_path(p)
    if suffix == ".npz":
        with open(tmp, "wb") as fh:
            np.savez_compressed(fh, __metadata__=np.array(meta), **dict(arrays))
    else:
        import h5py

        with h5py.File(tmp, "w") as fh:
            for name, arr in arrays.items():
                fh.create_dataset(name, data=np.asarray(arr), compression="gzip")
            fh.attrs["metadata"] = meta
    os.replace(tmp, p)
    return p


def load_arrays(path: str | Path) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
    """Load what :func:`save_arrays` wrote: (arrays, metadata)."""
    p = Path(path)
    suffix = p.suffix.lower()
    if suffix not in ARRAY_SUFFIXES:
        raise ValueError(f"path must end in one of {', '.join(ARRAY_SUFFIXES)}; got {p.name!r}")
    if not p.exists():
        raise ValueError(f"no such file: {p}")
    if suffix == ".npz":
        with np.load(p, allow_pickle=False) as data:
            meta = json.loads(str(data["__metadata__"]))
            arrays = {k: data[k] for k in data.files if k != "__metadata__"}
    else:
        import h5py

        with h5py.File(p, "r") as fh:
            meta = json.loads(fh.attrs["metadata"])
            arrays = {k: fh[k][()] for k in fh}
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
