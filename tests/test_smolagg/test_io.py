"""File I/O: arrays + metadata, tidy tables, atomic writes."""

import numpy as np
import pandas as pd
import pytest

from smolagg.io import load_arrays, read_table, save_arrays, write_table, write_text


@pytest.mark.parametrize("suffix", [".npz", ".h5"])
def test_arrays_round_trip(tmp_path, suffix):
    a = {"x": np.arange(5.0), "m": np.eye(3)}
    p = save_arrays(tmp_path / f"f{suffix}", a, {"k": 1, "t": (1, 2), "v": np.float64(2.5)})
    back, meta = load_arrays(p)
    assert np.array_equal(back["m"], a["m"]) and meta == {"k": 1, "t": [1, 2], "v": 2.5}
    assert not list(tmp_path.glob(".*tmp*"))


def test_tables_round_trip(tmp_path):
    f = pd.DataFrame({"a": [1, 2], "b": [0.5, 1.5]})
    for name in ("t.csv", "t.parquet"):
        pd.testing.assert_frame_equal(read_table(write_table(f, tmp_path / name)), f)
    with pytest.raises(ValueError, match=r"csv or \.parquet"):
        write_table(f, tmp_path / "t.xlsx")
    assert write_text("hi", tmp_path / "d" / "x.md").read_text() == "hi"
    with pytest.raises(ValueError, match="no such file"):
        load_arrays(tmp_path / "missing.npz")


def test_atomic_folder_swaps_whole_and_locks(tmp_path):
    from smolagg.io import atomic_folder

    out = tmp_path / "run"
    with atomic_folder(out) as d:
        write_text("a", d / "a.txt")
    with atomic_folder(out) as d:
        with pytest.raises(ValueError, match="another run"):
            with atomic_folder(out):
                pass
        write_text("b", d / "b.txt")
    assert sorted(p.name for p in out.iterdir()) == ["b.txt"]
    with pytest.raises(RuntimeError):
        with atomic_folder(out) as d:
            write_text("c", d / "c.txt")
            raise RuntimeError("killed")
    assert sorted(p.name for p in out.iterdir()) == ["b.txt"]  # a failed run changes nothing
    assert not list(tmp_path.glob(".*"))


def test_hdf5_attributes_are_self_describing(tmp_path):
    import h5py

    p = save_arrays(
        tmp_path / "f.h5",
        {"g": np.ones((2, 2))},
        {"k": 1},
        attributes={"radius_m": 5e-6},
        dataset_attributes={"g": {"unit": "m^3/s"}},
    )
    with h5py.File(p, "r") as f:
        assert f["g"].attrs["unit"] == "m^3/s" and f.attrs["radius_m"] == 5e-6
    assert load_arrays(p)[1] == {"k": 1}
