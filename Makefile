# `make demo` and `make test` each create .venv and install what they need.
# Installs are keyed on pyproject.toml, so a second run skips them.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin

.PHONY: demo test lint bench docs clean

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip

$(VENV)/.dev: pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install --quiet -e ".[dev]"
	touch $@

$(VENV)/.docs: pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install --quiet -e ".[docs]"
	touch $@

AEON_PLUGIN := plugins/pdm2learn-aeon-classifiers

# The aeon classifier plugin too, so bench_classifiers.py compares it with BOSS.
$(VENV)/.bench: pyproject.toml $(AEON_PLUGIN)/pyproject.toml $(VENV)/.dev
	$(BIN)/python -m pip install --quiet -e ".[dev,bench]"
	$(BIN)/python -m pip install --quiet --no-deps -e $(AEON_PLUGIN)
	touch $@

demo: $(VENV)/.dev
	$(BIN)/pdm2 demo --output-dir demo-output

test: $(VENV)/.dev
	$(BIN)/ruff check .
	$(BIN)/python -m pytest -n 2 -q tests pdm2learn notebooks --doctest-modules --nbmake

lint: $(VENV)/.dev
	$(BIN)/ruff check .

bench: $(VENV)/.bench
	$(BIN)/python benchmarks/bench_subsample.py
	$(BIN)/python benchmarks/bench_tof.py

# The user guide and the API reference, warnings as errors, in docs/_build/html.
docs: $(VENV)/.docs
	$(BIN)/python -m sphinx -W --keep-going -b html docs docs/_build/html

clean:
	rm -rf $(VENV) demo-output docs/_build docs/api
