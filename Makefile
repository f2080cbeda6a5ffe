# Two-command set-up: `make demo` (main job on a default case) and `make test` (the tests).
# Both create .venv and install the package with its dependencies from PyPI on first use.

PYTHON ?= python3
VENV   ?= .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed-stamp
CASE   ?= problems/flexible_base/flexible_2r.yaml

.PHONY: install demo test lint bench clean

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[test,robots]'
	touch $(STAMP)

install: $(STAMP)

demo: $(STAMP)
	$(BIN)/planner validate $(CASE)
	$(BIN)/planner solve $(CASE)

test: $(STAMP)
	$(BIN)/ruff check planner tests
	$(BIN)/python -m pytest -n 2 -q

lint: $(STAMP)
	$(BIN)/ruff check planner tests

bench: $(STAMP)
	$(BIN)/planner bench dynamics
	$(BIN)/planner bench solve

clean:
	rm -rf $(VENV) .pytest_cache .ruff_cache *.egg-info
