"""The committed DNS-DEM reference runs (dnsdem/data/dem_*): each summary agrees with its own
tables, and the 128³ paper scene agrees with the seed paper within the stated margins."""

import json
import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

DATA = Path(__file__).resolve().parents[2] / "dnsdem" / "data"
RUNS = sorted(p for p in DATA.glob("dem_*") if p.is_dir())
BOX_VOLUME = (2.0 * math.pi) ** 3


def _load(run: Path):
    meta = json.loads((run / "metadata.json").read_text())
    collisions = pd.read_parquet(run / "collisions.parquet")
    sizes = pd.read_parquet(run / "size_distribution.parquet")
    return meta, collisions, sizes


def test_the_paper_runs_are_committed():
    names = {p.name for p in RUNS}
    assert {"dem_paper128_St5.8_Ad1.3", "dem_paper128_St5.8_Ad64"} <= names


@pytest.mark.parametrize("run", RUNS, ids=lambda p: p.name)
def test_summary_matches_the_tables(run):
    meta, col, sizes = _load(run)
    s = meta["summary"]
    n = meta["scene"]["scene"]["n_particles"]
    # the summary's window is [0, t_end): an event logged at the end of the last step is out
    inter = col[~col["intra"] & (col["time"] < meta["time"])]
    assert s["collisions"] == len(inter)
    # Γ = 2 ṅ_c / n0² with ṅ_c = N_c/(V t) and n0 = N/V
    gamma = 2.0 * len(inter) * BOX_VOLUME / (n**2 * meta["time"])
    assert gamma == pytest.approx(s["gamma"], rel=1e-9)
    assert s["gamma_over_gamma0"] == pytest.approx(s["gamma"] / meta["gamma0"], rel=1e-9)
    assert s["mean_v_cn"] == pytest.approx(float(inter["v_cn"].mean()), rel=1e-9)
    if not math.isnan(s["sticking_fraction"]):
        assert s["sticking_fraction"] == pytest.approx(float(inter["stuck"].mean()), rel=1e-9)
    # every snapshot holds all primaries
    mass = (sizes["size"] * sizes["count"]).groupby(sizes["time"]).sum()
    assert np.all(mass.to_numpy() == n)


def test_paper_scene_against_the_seed_paper():
    weak = pd.read_parquet(DATA / "dem_paper128_St5.8_Ad1.3" / "kernel.parquet")
    ratio = float(weak["gamma_over_gamma0"].iloc[1:].mean())  # t = 1–20
    assert ratio == pytest.approx(11.1, rel=0.10)  # seed: 11.1 in the weak-adhesion limit
    meta, _col, _sizes = _load(DATA / "dem_paper128_St5.8_Ad64")
    fit = meta["fractal_fits"]["20"]
    assert fit["D_f"] == pytest.approx(1.64, rel=0.10)  # seed: χ = D_f = 1.64
    assert fit["chi"] == pytest.approx(1.64, rel=0.20)
    assert meta["summary"]["sticking_fraction"] > 0.99  # strong adhesion: every hit sticks
