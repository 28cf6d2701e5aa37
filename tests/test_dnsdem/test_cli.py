"""Command line: Taylor–Green JSON output and exit code 2 with one stderr line on bad input."""

import json
import subprocess
import sys

import pytest

from dnsdem.__main__ import main


def test_taylor_green_prints_json(capsys):
    rc = main(["taylor-green", "--N", "16", "--nu", "0.000625", "--dt", "0.01", "--T", "0.02",
               "--scheme", "ab2"])  # fmt: skip
    assert rc == 0
    out = json.loads(capsys.readouterr().out)
    assert out["scheme"] == "ab2" and 0.1249 < out["kinetic_energy"] < 0.125


@pytest.mark.parametrize(
    "argv",
    [
        ["taylor-green", "--N", "3"],
        ["taylor-green", "--scheme", "euler"],
        ["taylor-green", "--T", "-1"],
        ["taylor-green", "--N", "16", "--dt", "0.01", "--T", "0.004"],  # no step
        ["taylor-green", "--N", "32", "--dt", "10", "--T", "20"],  # CFL 51: NaN energy
        ["taylor-green", "--N", "15"],  # odd N
        ["spinup", "--N", "16", "--q0", "-0.1", "--steps", "1", "--average-steps", "0"],
    ],
)
def test_bad_values_exit_2(argv, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("dnsdem: error:")


def test_bad_syntax_exit_2_without_traceback():
    r = subprocess.run(
        [sys.executable, "-m", "dnsdem", "taylor-green", "--N", "x"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert r.returncode == 2
    assert "Traceback" not in r.stderr and r.stderr.count("\n") == 1


def test_particle_commands_go_to_the_dem_cli(capsys):
    from dnsdem.__main__ import main

    assert main(["presets"]) == 0
    assert "paper-St5.8-Ad64" in capsys.readouterr().out
    assert main(["run", "/nonexistent/scene.toml"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "scene" in err[0]
