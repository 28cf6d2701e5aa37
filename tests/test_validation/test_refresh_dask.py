"""``python -m validation refresh`` on the real Dask engine, localhost only: two tiny DNS-DEM
scenes as tasks on a local cluster of two worker processes give the tables of the serial run
byte for byte, and a scene whose dnsdem run fails is reported while the other is committed.

Marked ``slow`` (a cluster of two processes and three dnsdem runs: 1–3 min on 2 cores); run
with ``pytest -m slow tests/test_validation/test_refresh_dask.py``.
"""

from __future__ import annotations

import pytest

from validation.matrix import ReferenceScene
from validation.refresh import run_scenes

TINY = {
    "scene": {"n_particles": 200, "t_end": 0.03, "output_every": 0.01},
    "fluid": {"N": 16, "spinup_steps": 10, "average_steps": 0},
}


def _scene(name: str, **extra) -> ReferenceScene:
    over = {k: dict(v) for k, v in TINY.items()}
    for k, v in extra.items():
        over.setdefault(k, {}).update(v)
    return ReferenceScene(name, "lean32-St5.8-Ad1.3", over, "test")


@pytest.mark.slow
def test_scenes_as_dask_tasks_match_the_serial_run_and_a_failure_is_reported(tmp_path, monkeypatch):
    monkeypatch.setenv("DNSDEM_CACHE", str(tmp_path / "cache"))
    good = _scene("tiny")
    # a spin-up that is neither cached nor to be computed: dnsdem refuses the scene
    bad = _scene("uncached", fluid={"spinup_steps": 11, "compute_spinup": False})
    serial = dict(run_scenes([good], tmp_path / "w1", tmp_path / "d1", progress=False))
    assert serial["tiny"].name == "dem_tiny"
    out = dict(run_scenes([good, bad], tmp_path / "w2", tmp_path / "d2", workers=2))
    assert isinstance(out["uncached"], RuntimeError) and "dnsdem exited" in str(out["uncached"])
    assert out["tiny"] == (tmp_path / "d2" / "dem_tiny").resolve()
    for table in ("collisions.parquet", "kernel.parquet", "size_distribution.parquet"):
        a = (serial["tiny"] / table).read_bytes()
        assert a == (out["tiny"] / table).read_bytes(), table
    assert (out["tiny"] / "run.json").exists() and not (tmp_path / "d2" / "dem_uncached").exists()
