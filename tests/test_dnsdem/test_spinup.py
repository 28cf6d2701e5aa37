"""Spin-up cache and checkpoints: resume is bit-identical, keys separate configurations."""

import h5py
import numpy as np
import pytest

from dnsdem.forcing import LundgrenForcing
from dnsdem.io import DamagedFileError, load_checkpoint, save_checkpoint
from dnsdem.navier_stokes import FluidConfig
from dnsdem.spinup import (
    SpinupSettings,
    cache_key,
    cache_path,
    reference_record,
    spinup,
    stationary_field,
)
from dnsdem.timestepping import FluidSolver

CFG = FluidConfig(N=16, nu=0.01, forcing=LundgrenForcing(q0=0.1176), seed=3)
SET = SpinupSettings(steps=8, average_steps=8, sample_every=2)


def test_resume_is_bit_identical(tmp_path):
    a = spinup(CFG, SET, cache_dir=tmp_path / "a", progress=False)
    assert a.complete and a.path.exists()
    part = spinup(CFG, SET, cache_dir=tmp_path / "b", progress=False, stop_after_steps=11)
    assert not part.complete and part.checkpoint.step == 11
    assert len(part.samples) == 1  # samples at steps 10 (and later 12, 14, 16)
    b = spinup(CFG, SET, cache_dir=tmp_path / "b", progress=False, resume=True)
    assert b.complete and b.checkpoint.step == SET.total_steps
    assert np.array_equal(a.checkpoint.uh, b.checkpoint.uh)
    assert np.array_equal(a.checkpoint.nprev, b.checkpoint.nprev)
    assert np.array_equal(a.samples, b.samples)
    assert a.samples.shape[0] == 4
    assert not b.path.with_name(b.path.stem + ".partial.h5").exists()
    # the cached field is found again and gives a solver that continues where it stopped
    c = stationary_field(CFG, SET, cache_dir=tmp_path / "a")
    s = c.solver(planner_effort="FFTW_ESTIMATE")
    assert s.step_count == SET.total_steps and not s.first
    s.step()
    assert s.last.q == pytest.approx(0.1176, rel=1e-3)
    rec = reference_record(c)
    assert rec["n_samples"] == 4 and set(rec["relative_deviation"]) >= {"eps", "u_rms"}


def test_missing_cache_raises(tmp_path):
    with pytest.raises(FileNotFoundError, match="spinup"):
        stationary_field(CFG, SET, cache_dir=tmp_path)


def test_cache_key_separates_cases(tmp_path):
    other = FluidConfig(N=16, nu=0.01, forcing=LundgrenForcing(q0=0.1), seed=3)
    assert cache_key(CFG, SET) != cache_key(other, SET)
    assert cache_key(CFG, SET) != cache_key(CFG, SpinupSettings(8, 9, 2))
    assert cache_key(CFG, SET) == cache_key(FluidConfig.from_dict(CFG.as_dict()), SET)
    assert cache_path(CFG, SET, tmp_path).parent == tmp_path


def test_checkpoint_round_trip_is_atomic(tmp_path):
    s = FluidSolver(CFG, planner_effort="FFTW_ESTIMATE", wisdom_dir=tmp_path)
    s.initialize_random()
    s.advance(3)
    p = save_checkpoint(tmp_path / "x.h5", s, arrays={"a": np.arange(3)}, attrs={"k": 1})
    assert sorted(f.name for f in tmp_path.glob("*x.h5*")) == ["x.h5"]
    ck = load_checkpoint(p)
    assert ck.config == CFG and ck.step == 3 and not ck.first
    assert np.array_equal(ck.uh, s.uh) and ck.energies == s.energies
    assert ck.arrays["a"].tolist() == [0, 1, 2] and ck.attrs == {"k": 1}


def test_settings_validation():
    with pytest.raises(ValueError, match="no step"):
        SpinupSettings(steps=0, average_steps=0)
    with pytest.raises(ValueError, match="sample_every"):
        SpinupSettings(sample_every=0)
    with pytest.raises(ValueError, match="steps"):
        SpinupSettings(steps=-1)


def _damage(path, how):
    data = path.read_bytes()
    if how == "truncated":
        path.write_bytes(data[: len(data) // 2])
    elif how == "empty":
        path.write_bytes(b"")
    elif how == "random":
        path.write_bytes(np.random.default_rng(0).bytes(len(data)))
    elif how == "missing dataset":
        with h5py.File(path, "a") as h:
            del h["nprev"]
    elif how == "changed bytes":
        with h5py.File(path, "a") as h:
            h["arrays/a"][1] = 7
    elif how == "changed attribute":
        with h5py.File(path, "a") as h:
            h.attrs["step"] = 4


@pytest.mark.parametrize(
    "how",
    ["truncated", "empty", "random", "missing dataset", "changed bytes", "changed attribute"],
)
def test_damaged_checkpoint_is_refused_naming_the_file(tmp_path, how):
    s = FluidSolver(CFG, planner_effort="FFTW_ESTIMATE", wisdom_dir=tmp_path)
    s.initialize_random()
    s.advance(3)
    p = save_checkpoint(tmp_path / "x.h5", s, arrays={"a": np.arange(3)})
    _damage(p, how)
    with pytest.raises(DamagedFileError) as err:
        load_checkpoint(p)
    msg = str(err.value)
    assert str(p) in msg and "\n" not in msg
    with pytest.raises(FileNotFoundError):
        load_checkpoint(tmp_path / "none.h5")


def test_failed_checkpoint_write_leaves_no_temporary_file(tmp_path):
    s = FluidSolver(CFG, planner_effort="FFTW_ESTIMATE", wisdom_dir=tmp_path)
    s.initialize_random()
    with pytest.raises(TypeError):  # an array h5py cannot store
        save_checkpoint(tmp_path / "x.h5", s, arrays={"bad": np.array([object()])})
    assert list(tmp_path.glob("*x.h5*")) == []


def test_unwritable_cache_folder_is_refused_before_any_step(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    with pytest.raises(ValueError, match=r"spin-up cache folder .* not writable"):
        spinup(CFG, SET, cache_dir=blocker / "cache", progress=False)
