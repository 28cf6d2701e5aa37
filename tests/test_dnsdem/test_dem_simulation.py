"""A coupled DNS-DEM run at 16³: outputs, a bit-identical resume (state, tables and metadata),
frozen mode, the CLI, and the runs refused up front (damaged files, unwritable folders)."""

import json

import h5py
import numpy as np
import pandas as pd
import pytest

from dnsdem import config
from dnsdem.dem import __main__ as cli
from dnsdem.dem.simulation import CHECKPOINT, Simulation, build_models


def _scene(**physics):
    # 3000 particles of r_p = 0.1 in (2π)³ at 16³: a few collisions within t = 0.2
    return config.parse_scene({
        "scene": {"name": "tiny", "n_particles": 3000, "radius": 0.1, "t_end": 0.2,
                  "output_every": 0.1},
        "fluid": {"N": 16, "spinup_steps": 20, "average_steps": 0, "threads": 1},
        "physics": physics,
    })  # fmt: skip


@pytest.fixture(scope="module")
def cache(tmp_path_factory):
    return tmp_path_factory.mktemp("spinup")


#: metadata fields that measure wall-clock time (they differ between two identical runs)
WALL_FIELDS = ("wall_time_last_call",)


def _same_outputs(a, b):
    # every table byte for byte, and the metadata but for its wall-clock fields
    tables = sorted(p.name for p in a.glob("*.parquet"))
    assert tables == sorted(p.name for p in b.glob("*.parquet")) and "kernel.parquet" in tables
    for name in tables:
        assert (a / name).read_bytes() == (b / name).read_bytes(), name
    ma, mb = (json.loads((d / "metadata.json").read_text()) for d in (a, b))
    for m in (ma, mb):
        for k in WALL_FIELDS:
            m.pop(k)
        m["counters"] = {k: v for k, v in m["counters"].items() if not k.startswith("wall")}
    assert ma == mb


def _arrays(path):
    with h5py.File(path / CHECKPOINT) as h:
        out = {k: h[k][...] for k in ("uh", "nprev")}
        out.update({k: v[...] for k, v in h["arrays"].items()})
    return out


def test_two_way_run_outputs_and_bit_identical_resume(tmp_path, cache):
    sc = _scene()
    full = Simulation(sc, tmp_path / "a", cache_dir=cache, progress=False).run()
    assert full.complete and abs(full.time - 0.2) < 1e-12
    assert full.collisions >= 1  # contacts exercised the roll-back path
    part = Simulation(sc, tmp_path / "b", cache_dir=cache, progress=False).run(stop_after_steps=17)
    assert not part.complete
    wall_part = json.loads((tmp_path / "b" / "metadata.json").read_text())["counters"]["wall_steps"]
    rest = Simulation(sc, tmp_path / "b", cache_dir=cache, progress=False).run()
    assert rest.complete
    a, b = _arrays(tmp_path / "a"), _arrays(tmp_path / "b")
    assert set(a) == set(b)
    for k in a:
        assert np.array_equal(a[k], b[k]), k
    _same_outputs(tmp_path / "a", tmp_path / "b")
    # the time loop's wall time is summed over the two calls of the resumed run (the
    # counters persist through the checkpoint, as the compared work counters show)
    wall_b = json.loads((tmp_path / "b" / "metadata.json").read_text())["counters"]["wall_steps"]
    assert 0 < wall_part < wall_b
    # rerunning a completed folder rewrites the same tables and metadata
    again = Simulation(sc, tmp_path / "b", cache_dir=cache, progress=False).run()
    assert again.complete and again.summary == full.summary
    _same_outputs(tmp_path / "a", tmp_path / "b")
    col = pd.read_parquet(tmp_path / "a" / "collisions.parquet")
    assert len(col) == full.collisions and {"v_cn", "size_i", "stuck"} <= set(col.columns)
    dist = pd.read_parquet(tmp_path / "a" / "size_distribution.parquet")
    for _, g in dist.groupby("time"):
        assert abs(g["P"].sum() - 1.0) < 1e-12
    # the fluid at every output time (t = 0, 0.1, 0.2), ε against ε(0) of the metadata's Γ0
    fh = pd.read_parquet(tmp_path / "a" / "fluid_history.parquet")
    np.testing.assert_allclose(fh["time"], [0.0, 0.1, 0.2], atol=1e-12)
    assert fh["epsilon_over_start"].iloc[0] == 1.0 and np.all(fh["epsilon"] > 0)
    assert np.all(fh["u_rms"] > 0) and fh["epsilon"].nunique() == 3  # the field evolved
    meta = json.loads((tmp_path / "a" / "metadata.json").read_text())
    assert meta["scene"]["scene"]["name"] == "tiny" and meta["gamma0"] > 0
    with pytest.raises(ValueError, match="different scene"):
        Simulation(_scene(lift=False), tmp_path / "a", cache_dir=cache, progress=False).run()


def test_resume_may_change_threads_and_checkpoint_interval_only(tmp_path, cache):
    sc = _scene()
    Simulation(sc, tmp_path / "a", cache_dir=cache, progress=False).run()
    Simulation(sc, tmp_path / "b", cache_dir=cache, progress=False).run(stop_after_steps=17)
    d = sc.as_dict()
    d["fluid"]["threads"], d["scene"]["checkpoint_seconds"] = 2, 1234.0
    other = config.parse_scene(d)
    assert Simulation(other, tmp_path / "b", cache_dir=cache, progress=False).run().complete
    a, b = _arrays(tmp_path / "a"), _arrays(tmp_path / "b")
    for k in a:
        np.testing.assert_allclose(a[k], b[k], rtol=1e-9, atol=1e-12, err_msg=k)
    d["scene"]["seed"] = 5
    with pytest.raises(ValueError, match="different scene"):
        Simulation(config.parse_scene(d), tmp_path / "b", cache_dir=cache, progress=False).run()


def test_hit_and_stick_run_builds_rigid_agglomerates_and_resumes_bit_identically(tmp_path, cache):
    sc = _scene(contact="hit-and-stick")  # lubrication set off for this kind
    assert not sc.physics.lubrication
    full = Simulation(sc, tmp_path / "a", cache_dir=cache, progress=False).run()
    assert full.collisions >= 1 and full.largest >= 2
    Simulation(sc, tmp_path / "b", cache_dir=cache, progress=False).run(stop_after_steps=23)
    Simulation(sc, tmp_path / "b", cache_dir=cache, progress=False).run()
    a, b = _arrays(tmp_path / "a"), _arrays(tmp_path / "b")
    for k in a:
        assert np.array_equal(a[k], b[k]), k
    _same_outputs(tmp_path / "a", tmp_path / "b")
    col = pd.read_parquet(tmp_path / "a" / "collisions.parquet")
    assert len(col) == full.collisions and col["stuck"].all()
    meta = json.loads((tmp_path / "a" / "metadata.json").read_text())
    c = meta["counters"]
    assert c["agglomerate_steps"] > 0 and c["collision_particle_substeps"] == 0
    # most particles have no listed pair and take each fluid step back to back
    assert 0.5 * c["particle_steps"] < c["isolated_particle_steps"] < c["particle_steps"]
    assert c["breaks"] == 0


def test_frozen_ghost_run_measures_pair_statistics(tmp_path, cache):
    sc = config.parse_scene({**_scene().as_dict(), "physics": {"contact": "ghost"},
                             "fluid": {"N": 16, "spinup_steps": 20, "average_steps": 0,
                                       "threads": 1, "mode": "frozen"}})  # fmt: skip
    r = Simulation(sc, tmp_path / "g", cache_dir=cache, progress=False).run()
    ps = pd.read_parquet(tmp_path / "g" / "pair_statistics.parquet")
    assert len(ps) == 3 and np.all(ps["g_contact"] >= 0)
    assert r.largest == 1  # ghosts never bond
    contact, fluid = build_models(sc)
    assert contact.kind == "ghost" and fluid.saffman


def test_cli(tmp_path, cache, capsys):
    p = tmp_path / "s.toml"
    p.write_text(_scene().to_toml().replace("t_end = 0.2", "t_end = 0.01"))
    code = cli.main(["run", str(p), "--output", str(tmp_path / "o"), "--cache", str(cache),
                     "--no-progress"])  # fmt: skip
    assert code == 0
    assert json.loads(capsys.readouterr().out)["complete"] is True
    p.write_text("[scene]\nwhat = 1\n")
    assert cli.main(["run", str(p)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "unknown key" in err[0]
    assert cli.main(["preset", "paper-St5.8-Ad64", "--out", str(tmp_path / "p.toml")]) == 0
    assert config.load_scene(tmp_path / "p.toml") == config.preset("paper-St5.8-Ad64")
    assert cli.main(["presets"]) == 0 and "lean32-St23-Ad256" in capsys.readouterr().out


def _one_error_line(capsys, *words):
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("dnsdem.dem: error:"), err
    for w in words:
        assert w in err[0], (w, err[0])
    return err[0]


def test_damaged_files_and_bad_folders_are_refused_with_one_line(tmp_path, cache, capsys):
    p = tmp_path / "s.toml"
    p.write_text(_scene().to_toml().replace("t_end = 0.2", "t_end = 0.01"))
    base = ["run", str(p), "--cache", str(cache), "--no-progress"]
    out = tmp_path / "o"
    assert cli.main([*base, "--output", str(out)]) == 0
    capsys.readouterr()
    # a damaged checkpoint in the output folder: refused, the folder is left as it was
    ck = out / CHECKPOINT
    good = ck.read_bytes()
    ck.write_bytes(good[: len(good) // 3])
    assert cli.main([*base, "--output", str(out)]) == 2
    _one_error_line(capsys, str(ck), "damaged")
    ck.write_bytes(good)
    with h5py.File(ck, "a") as h:
        h["arrays/v"][0, 0] += 1e-9  # silent corruption of one value
    assert cli.main([*base, "--output", str(out)]) == 2
    _one_error_line(capsys, str(ck), "checksum")
    # a damaged spin-up file in the cache
    bad_cache = tmp_path / "bad_cache"
    bad_cache.mkdir()
    for f in cache.glob("spinup-*.h5"):
        (bad_cache / f.name).write_bytes(f.read_bytes()[:100])
    assert cli.main([*base[:2], "--cache", str(bad_cache), "--no-progress",
                     "--output", str(tmp_path / "o2")]) == 2  # fmt: skip
    _one_error_line(capsys, str(bad_cache), "spinup-")
    # an output folder that cannot be created, before any work
    blocker = tmp_path / "file"
    blocker.write_text("x")
    assert cli.main([*base, "--output", str(blocker / "out")]) == 2
    _one_error_line(capsys, "output folder", "not writable")
    assert cli.main([*base, "--output", str(out), "--stop-after-steps", "0"]) == 2
    _one_error_line(capsys, "stop_after_steps")
    assert sorted(x.name for x in out.iterdir() if x.name.startswith(".")) == []
