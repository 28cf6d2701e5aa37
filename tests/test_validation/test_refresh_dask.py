"""``python -m validation refresh`` on the real Dask engine, localhost only: two tiny DNS-DEM
scenes as tasks on a local cluster of two worker processes give the tables of the serial run
byte for byte, two scenes of one fluid field on a fresh spin-up cache share one spin-up task,
and a scene whose dnsdem run fails is reported while the other is committed.

Marked ``slow`` (a cluster of two processes and four dnsdem runs: 1–3 min on 2 cores); run
with ``pytest -m slow tests/test_validation/test_refresh_dask.py``.
"""

from __future__ import annotations

import pytest

from validation.matrix import ReferenceScene
from validation.refresh import CALLS_LOG, missing_spinups, run_scenes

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
    # a fresh cache: the cluster's workers spin the field up once (its own task), then run both
    monkeypatch.setenv("DNSDEM_CACHE", str(tmp_path / "cache2"))
    twin = _scene("tiny_twin")
    need = missing_spinups([good, twin, bad])
    assert sorted(need) == ["tiny", "tiny_twin"] and len(set(need.values())) == 1
    out = dict(run_scenes([good, twin, bad], tmp_path / "w2", tmp_path / "d2", workers=2))
    assert isinstance(out["uncached"], RuntimeError) and "dnsdem exited" in str(out["uncached"])
    assert out["tiny"] == (tmp_path / "d2" / "dem_tiny").resolve()
    assert [p.name for p in (tmp_path / "cache2").glob("spinup-*.h5")] == [need["tiny"].name]
    # the field was written before either scene started (its calls log is written at the start)
    spun = need["tiny"].stat().st_mtime_ns
    for name in ("tiny", "tiny_twin"):
        assert spun <= (tmp_path / "w2" / name / CALLS_LOG).stat().st_mtime_ns, name
    for table in ("collisions.parquet", "kernel.parquet", "size_distribution.parquet"):
        a = (serial["tiny"] / table).read_bytes()
        assert a == (out["tiny"] / table).read_bytes(), table
        assert a == (out["tiny_twin"] / table).read_bytes(), table
    assert (out["tiny"] / "run.json").exists() and not (tmp_path / "d2" / "dem_uncached").exists()
