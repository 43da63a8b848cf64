# Two commands do all the set-up on a fresh machine: `make demo` and `make test`.
# Both build .venv from pyproject.toml + constraints.txt on first use, and numba's cache of the
# compiled code (`emdp-drive compile`), so the demo and the test workers load it instead of
# each compiling it.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: demo test lint format bench clean-venv

$(STAMP): pyproject.toml constraints.txt
	@echo "building $(VENV) (first run only: the pinned packages of constraints.txt, a few minutes; pip lists each package; then numba's cache of the compiled code)"
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	$(BIN)/pip install --progress-bar on -c constraints.txt -e '.[all]'
	$(BIN)/emdp-drive compile || echo "emdp-drive compile did not finish the cache (see above); each process compiles what it needs on first use instead"
	touch $(STAMP)

demo: $(STAMP)
	$(BIN)/python examples/demo.py

test: $(STAMP) lint
	$(BIN)/python -m pytest -n 2 --durations=15

lint: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .
	$(BIN)/mypy

format: $(STAMP)
	$(BIN)/ruff format .
	$(BIN)/ruff check --fix .

bench: $(STAMP)
	$(BIN)/python benchmarks/bench_step.py

clean-venv:
	rm -rf $(VENV)
