# Self-installing entry points: `make run` (main job) and `make test`.
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed
export MUJOCO_GL ?= egl

.PHONY: install run test fig3 table1 bench clean

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --upgrade pip
	# torch first and pinned: an unpinned torch pulls a multi-GB CUDA build
	$(PY) -m pip install torch==2.13.0
	$(PY) -m pip install -e ".[test]"
	touch $(STAMP)

install: $(STAMP)

# Main job: hand-tuned vs best-constant vs the shipped learned schedulers on short push sweeps
# (8 directions x 2 onsets x 11 forces) of both IPF envs; tables and plots in runs/compare/<env>/.
run: $(STAMP)
	$(PY) -m tuning.compare --controllers hand-tuned best-constant learned \
	    --env ipf_env/IPFPushPointFeet-v0 \
	    --forces 0:300:30 --directions 8 --phases 2 --seed 7 --out runs/compare/IPFPushPointFeet-v0
	$(PY) -m tuning.compare --controllers hand-tuned best-constant learned \
	    --env ipf_env/IPFPush-v0 --forces 0:300:30 --directions 8 --phases 2 --seed 7 --out runs/compare/IPFPush-v0

test: $(STAMP)
	$(PY) -m pytest -q

fig3: $(STAMP)
	$(PY) -m ipf_env.scenarios fig3_finite_feet --out runs/fig3_finite_feet

table1: $(STAMP)
	$(PY) -m benchmarks.table1 --out runs/table1

bench: $(STAMP)
	$(PY) -m benchmarks.coman_speed
	$(PY) -m benchmarks.env_speed

clean:
	rm -rf $(VENV) runs
