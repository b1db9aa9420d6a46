# Self-installing entry points: `make run` (main job) and `make test`.
# Both install the exact dependency set of requirements.lock into .venv on first use (and
# again, into a fresh .venv, whenever the lock changes). `make lock` regenerates the lock.
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
LOCK := requirements.lock
STAMP := $(VENV)/.installed
# pip-tools that compiles the lock (in a throwaway venv, never in .venv)
PIP_TOOLS := pip-tools==7.5.3
# e.g. `make lock LOCK_ARGS=--upgrade` to move every pin to the newest allowed release
LOCK_ARGS ?=
export MUJOCO_GL ?= egl

.PHONY: install lock lint test test-fast check-wheel run fig3 table1 bench clean

$(STAMP): $(LOCK)
	rm -rf $(VENV)
	$(PYTHON) -m venv $(VENV)
	# the locked set, torch included (pinned to its CPU build: an unpinned torch pulls CUDA)
	$(PY) -m pip install -r $(LOCK)
	# the project itself, editable, built with the locked setuptools
	$(PY) -m pip install --no-deps --no-build-isolation -e .
	touch $(STAMP)

install: $(STAMP)

# Regenerate requirements.lock from pyproject.toml's ranges and requirements.in's pins.
# Existing pins are kept unless LOCK_ARGS=--upgrade (or --upgrade-package NAME).
lock:
	rm -rf .lockenv
	$(PYTHON) -m venv .lockenv
	.lockenv/bin/python -m pip install --quiet $(PIP_TOOLS)
	.lockenv/bin/pip-compile --quiet --extra rl --extra test --extra ray --strip-extras --allow-unsafe \
	    --no-emit-index-url --no-emit-find-links --no-emit-trusted-host $(LOCK_ARGS) \
	    --output-file $(LOCK) pyproject.toml requirements.in
	rm -rf .lockenv

lint: $(STAMP)
	$(VENV)/bin/ruff check .

# Main job: hand-tuned vs best-constant vs the shipped learned schedulers on short push sweeps
# (8 directions x 2 onsets, forces by 30 N) of the MuJoCo robot (plus Table II with adaptive step
# timing) and of the point-feet IPF, and their fall rates over 60 paired episodes of the randomised
# robot (ComanVersatile-v0); tables and plots in runs/compare/<env>/.
run: $(STAMP)
	$(PY) -m tuning.compare --controllers hand-tuned best-constant learned hand-tuned@nmpc=finite_feet_timing \
	    --env ipf_env/ComanPush-v1 --forces 0:300:30 --directions 8 --phases 2 --seed 7 --out runs/compare/ComanPush-v1
	$(PY) -m tuning.compare --controllers hand-tuned best-constant learned \
	    --env ipf_env/IPFPushPointFeet-v0 \
	    --forces 0:300:30 --directions 8 --phases 2 --seed 7 --out runs/compare/IPFPushPointFeet-v0
	$(PY) -m tuning.compare --controllers hand-tuned hand-tuned@nmpc=finite_feet_timing best-constant learned \
	    --env ipf_env/ComanVersatile-v0 --episodes 60 --out runs/compare/ComanVersatile-v0

# The test suite: lint, then pytest (everything, slow tests included). What CI runs.
test: lint
	$(PY) -m pytest -q

# The unit tier (no slow end-to-end tests): what to run while working.
test-fast: $(STAMP)
	$(PY) -m pytest -q -m "not slow"

# A wheel of the project, installed alone (dependencies at the locked versions) into a fresh
# venv outside the checkout, finds its shipped data: scenario, NMPC configs, MJCF, policies.
check-wheel: $(STAMP)
	PY=$(abspath $(PY)) PYTHON=$(PYTHON) bash .ci/check_wheel

fig3: $(STAMP)
	$(PY) -m ipf_env.scenarios fig3_finite_feet --out runs/fig3_finite_feet

table1: $(STAMP)
	$(PY) -m benchmarks.table1 --out runs/table1

bench: $(STAMP)
	$(PY) -m benchmarks.coman_speed
	$(PY) -m benchmarks.env_speed

clean:
	rm -rf $(VENV) .lockenv runs
