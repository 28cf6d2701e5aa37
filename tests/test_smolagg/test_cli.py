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


def test_a_closed_pipe_ends_the_command_quietly(monkeypatch, capsys):
    # `smolagg sticking … | head -0`: the reader has gone before the first line
    import os

    r, w = os.pipe()
    os.close(r)
    with os.fdopen(w, "w", buffering=1) as closed:
        monkeypatch.setattr("sys.stdout", closed)
        assert main(["sticking", "--Ad-n", "12"]) == 1
    assert capsys.readouterr().err == ""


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
    for bad in (["--workers", "-1"], ["--scheduler", "localhost"]):
        with pytest.raises(SystemExit) as e:
            main(["table", "--sizes", "4", "--out", str(out), *bad])
        assert e.value.code == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and ("workers" in err or "tcp://HOST:PORT" in err)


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
    for cmd in ("run", "kernel", "table", "sticking", "infer", "sweep"):
        assert cmd in proc.stdout


def test_sweep_is_a_subcommand_of_the_one_parser():
    from smolagg.cli import build_parser

    parser = build_parser()
    args = parser.parse_args(["sweep", "f.toml", "--workers", "0", "--batch-size", "3"])
    assert args.command == "sweep" and args.workers == 0 and args.batch_size == 3
    # -v after the command (as `python -m smolagg.sweep FILE -v`) or before it
    assert parser.parse_args(["sweep", "f.toml", "-v"]).verbose
    assert parser.parse_args(["-v", "sweep", "f.toml"]).verbose
    assert not parser.parse_args(["sweep", "f.toml"]).verbose


ENGINEER = """
[fluid]
density = 1.2
dynamic_viscosity = 1.8e-5
[particles]
radius = 5e-6
density = 2500.0
surface_energy = 0.05
[turbulence]
dissipation_rate = 1.0
re_lambda = 100.0
[scene]
number_density = 1.6e11
"""


def test_version_and_help_with_choices_and_defaults(capsys):
    from smolagg import __version__

    with pytest.raises(SystemExit) as e:
        main(["--version"])
    assert e.value.code == 0 and __version__ in capsys.readouterr().out
    with pytest.raises(SystemExit):
        main(["run", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert "{auto,discrete,sectional,fast}" in text and "(default: csv)" in text
    assert "10s, 5ms, 20T0" in text


def test_kernel_for_a_scene_file_in_m3_per_s(tmp_path, capsys):
    from smolagg.design import DesignInputs
    from smolagg.kernels import ZWWKernel

    scene = tmp_path / "s.toml"
    scene.write_text(ENGINEER)
    out = tmp_path / "k.csv"
    assert main(["kernel", "--scene", str(scene), "--sizes", "4", "--out", str(out)]) == 0
    frame = pd.read_csv(out)
    direct = ZWWKernel.for_scene(DesignInputs.from_toml(scene).scene).matrix(4)
    assert frame.Gamma_a_m3_per_s.iloc[0] == pytest.approx(direct[0, 0], rel=1e-12)
    assert frame.Gamma_a_m3_per_s.iloc[0] == pytest.approx(2.09e-12, rel=0.01)
    assert "r_p/eta = 0.0207" in capsys.readouterr().out


def test_table_for_a_scene_file_matches_direct_evaluation_within_its_stated_error(tmp_path):
    import h5py
    import numpy as np

    from smolagg.design import DesignInputs
    from smolagg.kernels import ZWWKernel
    from smolagg.lookup import KernelTable, scene_at

    scene_file = tmp_path / "s.toml"
    scene_file.write_text(ENGINEER)
    out = tmp_path / "k.h5"
    argv = [
        "table",
        "--scene",
        str(scene_file),
        "--sizes",
        "6",
        "--St-range",
        "0.1",
        "0.4",
        "--Re-range",
        "80",
        "125",
        "--out",
        str(out),
    ]
    assert main(argv) == 0
    with h5py.File(out, "r") as f:
        assert f["gamma_a"].attrs["unit"] == "m^3/s"
        assert f["gamma_a"].shape == (f["stokes"].size, f["re_lambda"].size, 6, 6)
        assert f.attrs["particle_radius_m"] == pytest.approx(5e-6)
        assert f["cell_error"].attrs["unit"] == "-"
    table = KernelTable.load(out)
    scene = DesignInputs.from_toml(scene_file).scene
    st, re = scene.stokes, scene.turbulence.re_lambda
    direct = ZWWKernel.for_scene(scene_at(scene, st, re)).matrix(6)
    i, j = np.meshgrid(np.arange(1, 7), np.arange(1, 7), indexing="ij")
    got = table.kernel(i, j, st, re)
    err = np.max(np.abs(got / direct - 1))
    assert err <= table.interpolation_error["max_relative"]
    assert err < 0.01  # at 0.2 and 100 the cell's error is below 1 %


def test_infer_command_on_a_committed_run(tmp_path, capsys):
    from pathlib import Path

    run = Path(__file__).resolve().parents[2] / "dnsdem/data/dem_lean32_St5.8_Ad64"
    out = tmp_path / "theta.csv"
    argv = [
        "infer",
        str(run / "size_distribution.parquet"),
        "--bootstrap",
        "20",
        "--sizes",
        "20",
        "--out",
        str(out),
    ]
    assert main(argv) == 0
    text = capsys.readouterr().out
    assert "Theta = " in text and "bootstrap" in text
    assert {"t_s", "kappa", "kappa_std", "theta_t"} <= set(pd.read_csv(out).columns)


def test_sweep_subcommand_hands_over_to_the_sweep_cli(tmp_path, capsys):
    from smolagg.cli import main as cli_main

    assert cli_main(["sweep", str(tmp_path / "missing.toml")]) == 2
    err = capsys.readouterr().err
    assert "sweep" in err and "missing.toml" in err and "Traceback" not in err
    with pytest.raises(SystemExit) as e:
        cli_main(["sweep", "--help"])
    assert e.value.code == 0
    assert "--scheduler" in capsys.readouterr().out
