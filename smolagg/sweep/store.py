"""The on-disk sweep: a manifest, the design matrix and the results as a parquet dataset.

Layout of a sweep directory::

    sweep.json            manifest: name, fingerprint of the spec, number of points, columns
    sweep.toml            copy of the sweep file (when run from a file)
    design.parquet        the design matrix (point_id and parameter values)
    points/part-*.parquet one file per finished task: one row per design point

Each part file is written to a hidden temporary name and renamed, so a killed sweep leaves
only whole files; the points in them are the finished ones a rerun skips.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pandas as pd
import pyarrow.dataset as pads

from smolagg.io import read_table, write_table, write_text
from smolagg.sweep.spec import SweepSpec


class SweepStore:
    """A sweep directory (see the module docstring)."""

    def __init__(self, root: str | Path) -> None:
        self.root = Path(root)

    @property
    def points_dir(self) -> Path:
        return self.root / "points"

    @property
    def manifest_path(self) -> Path:
        return self.root / "sweep.json"

    def manifest(self) -> dict:
        """The manifest, or ``{}`` for a new directory."""
        if not self.manifest_path.exists():
            return {}
        return json.loads(self.manifest_path.read_text(encoding="utf-8"))

    def prepare(self, spec: SweepSpec, restart: bool = False, source: Path | None = None) -> None:
        """Create (or, with ``restart``, empty) the directory; refuse one holding another
        sweep's results."""
        old = self.manifest()
        fingerprint = spec.fingerprint()
        if old and old.get("fingerprint") != fingerprint and not restart:
            raise ValueError(
                f"{self.root} holds the results of a different sweep "
                f"({old.get('name')!r}); use another output directory or --restart"
            )
        if restart and self.points_dir.exists():
            shutil.rmtree(self.points_dir)
        self.points_dir.mkdir(parents=True, exist_ok=True)
        if not old or restart or old.get("fingerprint") != fingerprint:
            write_table(spec.design_matrix(), self.root / "design.parquet")
            if source is not None:
                write_text(source.read_text(encoding="utf-8"), self.root / "sweep.toml")
            manifest = {
                "name": spec.name,
                "fingerprint": fingerprint,
                "n_points": spec.n_points,
                "method": spec.method,
                "n": spec.n,
                "seed": spec.seed,
                "parameters": spec.names,
                "outputs": spec.outputs.columns,
            }
            write_text(json.dumps(manifest, indent=2) + "\n", self.manifest_path)

    def design(self) -> pd.DataFrame:
        """The design matrix written by :meth:`prepare`."""
        return read_table(self.root / "design.parquet")

    def part_files(self) -> list[Path]:
        """The finished part files (temporary files are hidden and skipped)."""
        if not self.points_dir.exists():
            return []
        return sorted(p for p in self.points_dir.glob("part-*.parquet"))

    def done_ids(self) -> set[int]:
        """Point ids already in the dataset."""
        files = self.part_files()
        if not files:
            return set()
        table = pads.dataset([str(p) for p in files], format="parquet").to_table(
            columns=["point_id"]
        )
        return set(table.column("point_id").to_pylist())

    def write_part(self, frame: pd.DataFrame) -> Path:
        """Add one task's rows to the dataset (atomically)."""
        ids = frame["point_id"]
        name = f"part-{int(ids.iloc[0]):08d}-{int(ids.iloc[-1]):08d}-{len(frame)}.parquet"
        return write_table(frame, self.points_dir / name)

    def results(self) -> pd.DataFrame:
        """All rows so far, sorted by point_id."""
        files = self.part_files()
        if not files:
            raise ValueError(f"no results in {self.root}")
        frame = pd.concat([pd.read_parquet(p) for p in files], ignore_index=True)
        return frame.sort_values("point_id", kind="stable").reset_index(drop=True)


def read_results(root: str | Path) -> pd.DataFrame:
    """The results of the sweep in ``root`` as a DataFrame (one row per point, by point_id)."""
    return SweepStore(root).results()
