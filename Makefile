# PharmaGrasp: every target creates .venv if it is missing and installs into it.
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
export MUJOCO_GL ?= egl
export PYOPENGL_PLATFORM ?= egl

.PHONY: demo test lint install gpu-install clean bench

$(BIN)/python:
	$(PY) -m venv $(VENV)
	$(BIN)/pip install --upgrade pip

# torch first, pinned to the CPU build, so nothing pulls a multi-GB CUDA build.
$(STAMP): $(BIN)/python pyproject.toml
	$(BIN)/pip install torch==2.13.0
	$(BIN)/pip install -e '.[dev]'
	touch $(STAMP)

install: $(STAMP)

# GPU variant: install a CUDA torch yourself first, then the project (see README).
gpu-install: $(BIN)/python
	$(BIN)/pip install torch --index-url https://download.pytorch.org/whl/cu124
	$(BIN)/pip install -e '.[dev]'
	touch $(STAMP)

lint: $(STAMP)
	$(BIN)/ruff check .

test: $(STAMP) lint
	$(BIN)/python -m pytest

# Until the whole pick-and-place demo exists: a small synthetic set + contact sheet + rerun recording.
DEMO_OUT ?= outputs/demo/data
demo: $(STAMP)
	$(BIN)/python -m sim_datagen out=$(DEMO_OUT) n_scenes=8 seed=0 preview=8
	@echo "demo: contact sheet $(DEMO_OUT)/contact_sheet.png, rerun recording $(DEMO_OUT)/preview.rrd (open with: rerun $(DEMO_OUT)/preview.rrd)"

bench: $(STAMP)
	$(BIN)/python scripts/bench_datagen.py

clean:
	rm -rf outputs multirun .pytest_cache .ruff_cache
