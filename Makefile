# Every target bootstraps .venv from pyproject.toml when it is missing or older than pyproject.toml.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed

.PHONY: test bench bench-algorithms reproduce clean

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip
	$(BIN)/python -m pip install -q -e ".[dev]"
	touch $(STAMP)

test: $(STAMP)
	$(BIN)/python -m pytest -q

bench: $(STAMP)
	$(BIN)/python -m experiments.bench_visibility
	$(BIN)/python -m experiments.bench_env
	$(BIN)/python -m experiments.bench_compile

bench-algorithms: $(STAMP)
	$(BIN)/python -m experiments.bench_algorithms

# make reproduce QUICK=1 runs the same pipeline on tiny budgets
reproduce: $(STAMP)
	$(BIN)/python -m experiments.reproduce $(if $(QUICK),--quick --out results-quick,)

clean:
	rm -rf $(VENV) .pytest_cache
