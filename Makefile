# khepera-hil: the two commands a new user needs are `make demo` and `make test`.
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed

.PHONY: demo replicate replicate-all architectures test lint format test-slow test-all bench tables clean

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[test,plot]'
	touch $(STAMP)

## make demo: the pipeline end to end on the built-in mock robot, served on a pty
demo: $(STAMP)
	$(VENV)/bin/khepera demo

## make replicate: the paper's replication in one command, in both placements (worlds evorobot and paper), on the
## tables measured from the mock robot: evolve, test on fresh lives in simulation, 4 lives per individual on the mock
## robot (1 over a pty, 3 on its virtual clock), the transfer; writes out/replication/report.md (docs/replication.md)
replicate: $(STAMP)
	$(VENV)/bin/khepera replicate --out out/replication --no-real

## make replicate-all: the same with the real Evorobot sweeps as a second table set (another robot's sensors on the
## mock robot; about twice the time), when ../shared/data/evorobot-samples is there ($$KHEPERA_SAMPLES_DIR)
replicate-all: $(STAMP)
	$(VENV)/bin/khepera replicate --out out/replication-all

## make architectures: the paper's section 6 comparison: its perceptron against a hidden layer (5-4-4), an Elman
## layer (5-4-4) and more sensors (9-4, 9-4-4), evolve/experiments/architectures/*.toml, 10 replicates x 300
## generations each (runs in out/architectures/, resumed if interrupted); writes docs/architectures/report.md
architectures: $(STAMP)
	$(VENV)/bin/khepera architectures --runs out/architectures --out docs/architectures

## make test: install the test dependencies and run the whole (fast) suite
test: $(STAMP)
	$(PY) -m pytest -q

## make lint: ruff's lint rules and its format check (settings in pyproject.toml); CI runs it before the tests
lint: $(STAMP)
	$(VENV)/bin/ruff check .
	$(VENV)/bin/ruff format --check .

## make format: apply ruff's fixes and format
format: $(STAMP)
	$(VENV)/bin/ruff check --fix .
	$(VENV)/bin/ruff format .

## make test-slow: the tests marked slow (longer runs), not part of `make test`
test-slow: $(STAMP)
	$(PY) -m pytest -q -m slow

test-all: $(STAMP)
	$(PY) -m pytest -q -m ''

## make tables: regenerate the embedded default tables from the built-in mock robot (through the real routines)
tables: $(STAMP)
	$(PY) -m calibration.make_default_tables

## make bench: every benchmark script, one figure a line
bench: $(STAMP)
	@for b in benchmarks/*.py; do $(PY) $$b || exit 1; done

clean:
	rm -rf $(VENV) build *.egg-info .pytest_cache .hypothesis
