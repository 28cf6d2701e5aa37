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
