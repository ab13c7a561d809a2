# The two commands of the README: `make run` (the main job) and `make test` (the suite).
# Each creates the virtualenv it needs. TORCH picks the torch requirement installed first:
# the pinned release is a CPU wheel on the project's build machines; elsewhere pip fetches it
# as usual, and `make TORCH=torch` takes the newest.
PYTHON ?= python3
VENV ?= .venv
TORCH ?= torch==2.13.0
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed

.PHONY: run test bench clean

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet "$(TORCH)"
	$(PY) -m pip install --quiet -e ".[dev]"
	touch $(STAMP)

run: $(STAMP)
	$(PY) -m mjthread tasks --moves 1 --count 8 --seed 0 --out out/tasks-one-step.png
	$(PY) -m mjthread tasks --moves 2 --count 8 --seed 0 --out out/tasks-two-step.png

test: $(STAMP)
	$(PY) -m pytest -q

bench: $(STAMP)
	$(PY) bench/bench_kinematic.py
	$(PY) bench/bench_mujoco.py

clean:
	rm -rf $(VENV) out
