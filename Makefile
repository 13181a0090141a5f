# Every target bootstraps .venv from pyproject.toml when it is missing or older than pyproject.toml.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed

.PHONY: test check lint format bench bench-algorithms reproduce learned examples clean

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip
	$(BIN)/python -m pip install -q -e ".[dev]"
	touch $(STAMP)

# one pytest worker per core (at most 4; 2 on CI): compiling is most of the suite's time and XLA
# compiles one program mostly on one core. Tests sharing an expensive fixture run on one worker
# (tests/conftest.py groups them), so it is computed once.
PYTEST = $(BIN)/python -m pytest -q -n auto --maxprocesses 4 --dist loadgroup

# the whole suite, what CI and the README run: the lint and format check, then every test
test: $(STAMP) lint
	$(PYTEST)

# the inner loop: every unit, reference and brute-force check, without the end-to-end tests
# (scripts, notebooks, sweeps, several processes: the e2e marker)
check: $(STAMP)
	$(PYTEST) -m "not e2e"

lint: $(STAMP)
	$(BIN)/ruff check jaxlidar experiments tests examples
	$(BIN)/ruff format --check jaxlidar experiments tests examples

format: $(STAMP)
	$(BIN)/ruff check --fix jaxlidar experiments tests examples
	$(BIN)/ruff format jaxlidar experiments tests examples

# The experiment targets run with glibc's malloc mapping large buffers in transparent huge pages
# (experiments/common.py: HUGE_PAGES says why; the same numbers, fewer TLB misses), added to any
# tunables already set; elsewhere the variable is ignored.
HUGE_PAGES_ENV = GLIBC_TUNABLES=$(if $(GLIBC_TUNABLES),$(GLIBC_TUNABLES):,)glibc.malloc.hugetlb=1
EXPERIMENT = $(HUGE_PAGES_ENV) $(BIN)/python -m

bench: $(STAMP)
	$(EXPERIMENT) experiments.bench_visibility
	$(EXPERIMENT) experiments.bench_env
	$(EXPERIMENT) experiments.bench_compile

bench-algorithms: $(STAMP)
	$(EXPERIMENT) experiments.bench_algorithms

# make reproduce BEYOND=1 adds the methods beyond the paper (VDN) and their tables (into a finished
# results/, only those run); make reproduce QUICK=1 runs the same pipeline on tiny budgets into results-quick/; SEEDS=50 runs
# the protocol with 50 seeds per (map, K) into results-seeds50/ (results-quick-seeds50/ with QUICK)
REPRODUCE_OUT = results$(if $(QUICK),-quick,)$(if $(SEEDS),-seeds$(SEEDS),)
reproduce: $(STAMP)
	$(EXPERIMENT) experiments.reproduce $(if $(QUICK),--quick,) $(if $(SEEDS),--seeds $(SEEDS),) $(if $(BEYOND),--beyond,) --out $(REPRODUCE_OUT)

# learned placement, every test set x method (experiments.learned, learned_baselines, learned_large
# in turn, each resuming what is done), then one table and figure: results/learned/learned_all.*
learned: $(STAMP)
	$(EXPERIMENT) experiments.learned_all $(if $(QUICK),--quick,)

# the three example sites (maps drawn by examples/make_examples.py) and their plans in examples/plans/
examples: $(STAMP)
	$(BIN)/python -m examples.make_examples
	$(BIN)/jaxlidar place --map examples/office.yaml --sensor livox-mid70:2 --sensor vlp16:1 --cell 0.10 \
	    --mount near-walls:0.3 --min-spacing 1.5 --out examples/plans/office
	$(BIN)/jaxlidar place --map examples/warehouse.yaml --sensor sick-tim571:4 --mount near-walls:0.3 \
	    --out examples/plans/warehouse
	$(BIN)/jaxlidar place --map examples/intersection.yaml --sensor ouster-os1:1 --sensor livox-avia:2 --cell 0.2 \
	    --mount near-walls:0.4 --min-spacing 2 --out examples/plans/intersection

clean:
	rm -rf $(VENV) .pytest_cache
