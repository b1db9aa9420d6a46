# Self-installing entry points: `make run` (main job) and `make test`.
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed

.PHONY: install run test bench table1 clean

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --upgrade pip
	# torch first and pinned: an unpinned torch pulls a multi-GB CUDA build
	$(PY) -m pip install torch==2.13.0
	$(PY) -m pip install -e ".[test]"
	touch $(STAMP)

install: $(STAMP)

run: $(STAMP)
	MUJOCO_GL=egl $(PY) -m ipf_env.scenarios fig3_finite_feet --out runs/fig3_finite_feet

test: $(STAMP)
	MUJOCO_GL=egl $(PY) -m pytest -q

table1: $(STAMP)
	$(PY) -m benchmarks.table1 --out runs/table1

clean:
	rm -rf $(VENV) runs
