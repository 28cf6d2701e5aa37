"""A design call for an engineer's scene, read from a scene file.

Run: python examples/design_engineer.py [output folder]
"""

import sys
import time
import warnings
from pathlib import Path

from smolagg.design import DesignInputs, design_call
from smolagg.pbe import GelationWarning

# --- parameters ---------------------------------------------------------------------------
HERE = Path(__file__).resolve().parent
scene_file = HERE / "engineer_scene.toml"
out = Path(sys.argv[1]) if len(sys.argv) > 1 else Path("output/engineer")

# --- design call --------------------------------------------------------------------------
start, cpu = time.perf_counter(), time.process_time()
inputs = DesignInputs.from_toml(scene_file)
with warnings.catch_warnings():
    warnings.simplefilter("ignore", GelationWarning)  # the caveat is in the headline
    result = design_call(inputs)
paths = result.write(out)
elapsed, cpu = time.perf_counter() - start, time.process_time() - cpu

# --- report -------------------------------------------------------------------------------
last = result.timeseries.iloc[-1]
print(result.headline())
for note in result.solver_notes:
    print(f"solver: {note}")
print(f"defaults used: {'; '.join(inputs.defaults_used)}")
print(
    f"answer at t = {last.t_s:g} s: {100 * last.fraction_in_agglomerates:.1f} % of the "
    f"primaries are in agglomerates; max |mass defect| "
    f"{abs(result.timeseries.mass_defect).max():.1e}; {elapsed:.1f} s in all ({cpu:.1f} s CPU)"
)
print(f"files in {out}: {', '.join(p.name for p in paths.values())}")
