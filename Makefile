# Two commands on a fresh machine: `make demo` and `make test`. Both build .venv when missing.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: demo test lint bench soak clean

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip

# Reinstall only when the project description changed (quick and quiet otherwise).
$(STAMP): pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install -q -e '.[dev,dask]'
	touch $(STAMP)

demo: $(STAMP)
	$(BIN)/tourplan plan data/auv_mines_geo/targets.csv --vehicles data/auv_mines_geo/vehicles.csv --out demo-plan --report

test: $(STAMP)
	$(BIN)/python -m pytest

lint: $(STAMP)
	$(BIN)/ruff check tourplan tests benchmarks examples

bench: $(STAMP)
	$(BIN)/python -m benchmarks all

soak: $(STAMP)
	TOURPLAN_SOAK=1 $(BIN)/python -m pytest tests/test_properties.py

clean:
	rm -rf $(VENV) demo-plan .pytest_cache .ruff_cache
