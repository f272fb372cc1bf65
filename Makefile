# Two commands on a fresh machine with python3 and make:
#   make demo   creates .venv, installs relaytune, runs the demo on built-in defaults
#   make test   same set-up with the dev extras, then lint, import layers, types and the full test suite
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
PYTEST_ARGS ?=

.PHONY: demo test lint clean benchmarks warmup

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip

# Re-install when the package metadata changes.
$(VENV)/.installed-demo: pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install --quiet -e ".[ml]"
	touch $@

$(VENV)/.installed-dev: pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install --quiet -e ".[dev]"
	touch $@ $(VENV)/.installed-demo

# the first demo after an install compiles the kernels it runs (it says so, and about how long)
demo: $(VENV)/.installed-demo
	$(BIN)/relaytune demo

# compile every simulation kernel ahead (once per install), in two processes
warmup: $(VENV)/.installed-demo
	$(BIN)/relaytune warmup

lint: $(VENV)/.installed-dev
	$(BIN)/ruff check src tests benchmarks scripts examples
	$(BIN)/lint-imports
	$(BIN)/mypy

# Two pytest workers on two cores: one BLAS thread each, or the workers' BLAS threads
# spin against each other (scipy's expm becomes ~20x slower on small matrices).
test: lint
	OPENBLAS_NUM_THREADS=1 OMP_NUM_THREADS=1 $(BIN)/python -m pytest -n 2 $(PYTEST_ARGS)

benchmarks: $(VENV)/.installed-dev
	for b in benchmarks/*.py; do $(BIN)/python $$b || exit 1; done

# also numba's compiled kernels: wherever numba keeps them (NUMBA_CACHE_DIR, a user cache),
# asked of the engine while the venv exists, and the in-tree caches
clean:
	if [ -x $(BIN)/python ]; then $(BIN)/python -c 'from relaytune._engine import cache; cache.main()'; fi
	rm -rf $(VENV) build dist src/*.egg-info .pytest_cache .ruff_cache .mypy_cache
	find src \( -name '*.nbi' -o -name '*.nbc' -o -name 'relaytune-engine-*' \) -delete
