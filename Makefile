# PharmaGrasp: every target creates .venv if it is missing and installs into it.
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
export MUJOCO_GL ?= egl
export PYOPENGL_PLATFORM ?= egl

.PHONY: demo test lint install gpu-install clean bench reliability weights

$(BIN)/python:
	$(PY) -m venv $(VENV)
	$(BIN)/pip install --upgrade pip

# torch first, pinned to the CPU build, so nothing pulls a multi-GB CUDA build.
$(STAMP): $(BIN)/python pyproject.toml constraints.txt
	$(BIN)/pip install torch==2.13.0
	$(BIN)/pip install -e '.[dev]' -c constraints.txt
	touch $(STAMP)

install: $(STAMP)

# GPU variant: install a CUDA torch yourself first, then the project (see README).
gpu-install: $(BIN)/python
	$(BIN)/pip install torch --index-url https://download.pytorch.org/whl/cu124
	$(BIN)/pip install -e '.[dev]' -c constraints.txt
	touch $(STAMP)

lint: $(STAMP)
	$(BIN)/ruff check .

test: $(STAMP) lint
	$(BIN)/python -m pytest

# A small synthetic set + contact sheet + rerun recording, then one simulated pick-and-place episode.
DEMO_OUT ?= outputs/demo/data
DEMO_RUN ?= outputs/demo/episode
demo: $(STAMP)
	$(BIN)/python -m sim_datagen out=$(DEMO_OUT) n_scenes=8 seed=0 preview=8
	@echo "demo: contact sheet $(DEMO_OUT)/contact_sheet.png, rerun recording $(DEMO_OUT)/preview.rrd (open with: rerun $(DEMO_OUT)/preview.rrd)"
	@rm -rf $(DEMO_RUN); \
	if D=$$($(BIN)/python -m inference.model_dir segmenter,grasp,sr); then P=learned; S=paper; \
	elif D=$$($(BIN)/python -m inference.model_dir segmenter,grasp); then P=learned; S=no_sr; \
	else P=oracle; S=no_sr; D="none (neither models/ nor weights/ holds yolo_easb.json + iaffga.json)"; fi; \
	echo "demo: one pick-and-place episode on a 10-drug pile, perception=$$P pipeline=$$S, models from $$D"; \
	$(BIN)/python -m inference perception=$$P pipeline=$$S episodes=1 n_drugs=10 seed=0 strip=true progress=false out=$(DEMO_RUN)

bench: $(STAMP)
	$(BIN)/python scripts/bench_datagen.py

# Reliability suite (issue 11; not part of `make test`): corrupt inputs for every reader, datagen and training
# killed and resumed, 10^4 planner problems, the episode loop's faults; one table -> outputs/reports/reliability/
RELIABILITY_ARGS ?=
reliability: $(STAMP)
	OMP_NUM_THREADS=1 $(BIN)/python -m evaluation.reliability $(RELIABILITY_ARGS)

# The shipped default models (issue 12): fresh data, the CPU recipes of SRCNN / YOLO-EASB / IAFFGA-Net, export,
# fp16 above 40 MB, into weights/. Hours of CPU, resumable; WEIGHTS_ARGS=--dry-run prints the commands.
WEIGHTS_ARGS ?=
weights: $(STAMP)
	$(BIN)/python scripts/make_weights.py $(WEIGHTS_ARGS)

clean:
	rm -rf outputs multirun .pytest_cache .ruff_cache
