# The two commands of the README: `make run` (the main job) and `make test` (the suite).
# Each creates the virtualenv it needs. TORCH picks the torch requirement installed first:
# the pinned release is a CPU wheel on the project's build machines; elsewhere pip fetches it
# as usual, and `make TORCH=torch` takes the newest.
PYTHON ?= python3
VENV ?= .venv
TORCH ?= torch==2.13.0
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed

SEEDS ?= 0 1 2
STAMP_TIME := $(shell date +%Y%m%d-%H%M%S)

.PHONY: run test bench paper clean

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet "$(TORCH)"
	$(PY) -m pip install --quiet -e ".[dev]"
	touch $(STAMP)

run: $(STAMP)
	$(VENV)/bin/evolve train --preset quick --out runs/quick-$(STAMP_TIME)

test: $(STAMP)
	$(PY) -m pytest -q

bench: $(STAMP)
	$(PY) bench/bench_kinematic.py
	$(PY) bench/bench_cnn.py
	$(PY) bench/bench_generation.py
	$(PY) bench/bench_mujoco.py
	$(PY) bench/bench_placement.py

# Table II of the paper on the kinematic backend: 3 seeds x (one-step, two-step), then the table.
# An interrupted `make paper` picks up where it stopped (finished runs are kept as they are).
paper: $(STAMP)
	for task in one-step two-step; do for s in $(SEEDS); do \
	  out=runs/paper-$$task-s$$s; \
	  if [ -f $$out/final.json ]; then continue; \
	  elif [ -f $$out/config.json ]; then $(VENV)/bin/evolve train --out $$out --resume; \
	  else $(VENV)/bin/evolve train --preset paper-$$task --seed $$s --out $$out; fi || exit 1; \
	done; done
	$(PY) results/collect.py runs/paper-one-step-s* runs/paper-two-step-s*

clean:
	rm -rf $(VENV) out
