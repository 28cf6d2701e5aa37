# All targets create .venv from nothing if it is missing, so `make test` alone sets up a fresh machine.
VENV ?= .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed
export OPENBLAS_NUM_THREADS ?= 1
export MPLBACKEND ?= Agg

.PHONY: run test test-nojit lint format bench validate clean

$(STAMP): pyproject.toml
	test -x $(PY) || python3 -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q -e '.[dev]'
	touch $(STAMP)

run: $(STAMP)
	$(VENV)/bin/smolagg run --out output/paper-default

test: $(STAMP)
	$(PY) -m pytest -q -m "not slow"
	$(PY) -m pytest -q -m slow tests/test_smolagg/test_sweep_dask.py tests/test_smolagg/test_lookup_dask.py tests/test_validation/test_refresh_dask.py  # the real Dask engine on localhost
	NUMBA_DISABLE_JIT=1 $(PY) -m pytest -q -m "numba and not slow" -p no:cacheprovider; rc=$$?; test $$rc -eq 0 -o $$rc -eq 5

lint: $(STAMP)
	$(PY) -m ruff check .
	$(PY) -m ruff format --check .

format: $(STAMP)
	$(PY) -m ruff format .
	$(PY) -m ruff check --fix .

bench: $(STAMP)
	$(PY) -m pip install -q lammps mpich || true  # optional: the LAMMPS JKR comparison
	$(PY) -m benchmarks.run

validate: $(STAMP)
	$(PY) -m validation

clean:
	rm -rf output .pytest_cache .ruff_cache
