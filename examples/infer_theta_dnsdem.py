"""Θ from a committed dnsdem run's size distributions (seed Eq. 16), with a bootstrap.

Run: python examples/infer_theta_dnsdem.py [run folder]
"""

import sys
from pathlib import Path

from smolagg.inference import infer_from_table

# --- parameters ---------------------------------------------------------------------------
ROOT = Path(__file__).resolve().parent.parent
run = Path(sys.argv[1]) if len(sys.argv) > 1 else ROOT / "dnsdem/data/dem_paper128_St5.8_Ad1.3"
table = run / "size_distribution.parquet"  # dnsdem's: time in T0, one row per (time, size)

# --- inference ----------------------------------------------------------------------------
result = infer_from_table(table, time_unit="T0", sizes=30, n_bootstrap=40, seed=1)

# --- report -------------------------------------------------------------------------------
print(result.summary())
print(result.frame().round(4).to_string(index=False))
