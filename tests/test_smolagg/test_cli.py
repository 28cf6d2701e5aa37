"""Command line: kernel tables, sticking, tables; bad input exits 2 with one line."""

import subprocess
import sys

import pandas as pd
import pytest

from smolagg.cli import main


def test_kernel_writes_tidy_table(tmp_path, capsys):
    out = tmp_path / "table.csv"
    assert (
        main(["kernel", "--St", "5.8", "--Re-lambda", "93", "--sizes", "12", "--out", str(out)])
        == 0
    )
    frame = pd.read_csv(out)
    assert len(frame) == 12 * 13 // 2
    assert {"i", "j", "Gamma_a_m3_per_s", "Gamma_over_Gamma0", "St_i", "g12"} <= set(frame)
    assert frame.loc[0, "St_i"] == pytest.approx(5.8)
    assert "wrote 78 pairs" in capsys.readouterr().out
    pq = tmp_path / "table.parquet"
    assert main(["kernel", "--sizes", "3", "--theta", "0.5", "--out", str(pq)]) == 0
    f2 = pd.read_parquet(pq)
    g0 = f2.Gamma_a_m3_per_s / f2.Gamma_over_Gamma0 / 0.5
    assert g0.to_numpy() == pytest.approx(g0.iloc[0], rel=1e-12)


def test_sticking_prints_theta_and_regime(capsys):
    assert main(["sticking", "--Ad-n", "12"]) == 0
    out = capsys.readouterr().out
    assert "Theta = 0.204" in out and "regime: linear" in out
    assert main(["sticking", "--Ad-n", "0.5"]) == 0
    assert "extrapolated" in capsys.readouterr().out


def test_table_command(tmp_path, capsys):
    out = tmp_path / "k.npz"
    assert (
        main(
            [
                "table",
                "--sizes",
                "4",
                "--St-range",
                "2",
                "6",
                "--Re-range",
                "80",
                "100",
                "--out",
                str(out),
            ]
        )
        == 0
    )
    assert out.exists() and "interpolation error" in capsys.readouterr().out


@pytest.mark.parametrize(
    "argv",
    [
        ["sticking", "--Ad-n", "-3"],
        ["sticking"],
        ["kernel", "--out", "x.txt", "--sizes", "2"],
        ["kernel", "--St", "abc", "--out", "x.csv"],
        ["kernel", "--Re-lambda", "10", "--out", "x.csv"],
        ["frobnicate"],
    ],
)
def test_bad_input_exits_2_with_one_line(argv, tmp_path):
    proc = subprocess.run(
        [sys.executable, "-m", "smolagg", *argv],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        check=False,
    )
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    assert "Traceback" not in proc.stderr


def test_help_lists_commands():
    proc = subprocess.run(
        [sys.executable, "-m", "smolagg", "--help"], capture_output=True, text=True, check=False
    )
    assert proc.returncode == 0
    for cmd in ("run", "kernel", "table", "sticking"):
        assert cmd in proc.stdout
