# The two set-up commands of the README. Each creates .venv if missing and installs into it.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin

.PHONY: demo test lint bench

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --upgrade pip

demo: $(BIN)/python
	$(BIN)/python -m pip install .
	MUJOCO_GL=egl $(BIN)/wheelchair-testbed demo --out out/demo

test: $(BIN)/python
	$(BIN)/python -m pip install -e ".[test]"
	$(BIN)/ruff check .
	MUJOCO_GL=egl $(BIN)/python -m pytest -q -n 2 --dist loadgroup

bench: $(BIN)/python
	$(BIN)/python -m pip install -e .
	$(BIN)/python benchmarks/env_step.py
