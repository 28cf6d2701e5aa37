"""The scripts in examples/ run and print what they promise."""

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
EXAMPLES = ROOT / "examples"


def run_example(name: str, *args: str) -> str:
    env = {**os.environ, "OPENBLAS_NUM_THREADS": "1", "MPLBACKEND": "Agg"}
    proc = subprocess.run(
        [sys.executable, str(EXAMPLES / name), *args],
        capture_output=True,
        text=True,
        env=env,
        cwd=ROOT,
        check=False,
    )
    assert proc.returncode == 0, proc.stderr
    assert "Traceback" not in proc.stderr
    return proc.stdout


def test_design_call_for_the_engineers_scene(tmp_path):
    out = run_example("design_engineer.py", str(tmp_path / "eng"))
    assert "at t = 10 s" in out  # the answer in seconds, at the time asked for
    frac = float(re.search(r"answer at t = 10 s: ([\d.]+) %", out).group(1))
    assert 95.0 < frac <= 100.0
    defect = float(re.search(r"mass defect\| ([\d.e+-]+);", out).group(1))
    assert defect < 1e-6
    assert "CAVEAT: gelation" in out and "re-solved with sizes up to" in out
    assert "defaults used:" in out and "youngs_modulus" in out
    assert (tmp_path / "eng" / "summary.md").exists()
    assert (tmp_path / "eng" / "columns.json").exists()


def test_kernel_table_read_back_as_a_cfd_code(tmp_path):
    out = run_example("kernel_table_cfd.py", str(tmp_path / "k.h5"))
    assert "Gamma_a in m^3/s" in out and "r_p = 5e-06 m" in out
    diff = float(re.search(r"difference to direct evaluation ([\d.e+-]+)", out).group(1))
    stated = float(re.search(r"stated error ([\d.e+-]+)", out).group(1))
    assert diff <= stated


@pytest.mark.parametrize("run", ["dem_paper128_St5.8_Ad1.3"])
def test_theta_inference_from_a_committed_dnsdem_run(run):
    out = run_example("infer_theta_dnsdem.py", str(ROOT / "dnsdem" / "data" / run))
    m = re.search(r"Theta = ([\d.]+) \+/- ([\d.e+-]+)", out)
    theta, std = float(m.group(1)), float(m.group(2))
    assert 0.05 < theta < 0.3 and 0 < std < 0.05  # Ad = 1.3 sticks rarely
    assert "bootstrap" in out
