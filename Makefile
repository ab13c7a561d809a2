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

.PHONY: lint app app-screenshot solve-example cable-goals cable-model run test shelf docs bench paper improved closed-loop closed-loop-traced closed-loop-shift physics physics-start paper-setting supervised studies direct clean

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet "$(TORCH)"
	$(PY) -m pip install --quiet -e ".[dev]"
	touch $(STAMP)

# The main job: a short training run, then the shelf's best policy for the same task beside it on
# the same evaluation tasks, and a GIF of that policy playing (RUN/shelf-NAME.gif).
run: $(STAMP)
	$(VENV)/bin/evolve train --preset quick --out runs/quick-$(STAMP_TIME)
	$(VENV)/bin/evolve compare runs/quick-$(STAMP_TIME)

# The suite drives the page (tests/test_app.py) in Debian's Chromium, installed here when missing (as root).
CHROMIUM := /usr/bin/chromium
test: lint
	@[ -x $(CHROMIUM) ] || apt-get install -y -q chromium >/dev/null || (apt-get update -q >/dev/null && apt-get install -y -q chromium >/dev/null) \
	  || echo "could not install Chromium: the browser test will fail (apt-get install -y chromium)"
	$(PY) -m pytest -q

# The project's convention (ruff, configured in pyproject.toml); make test runs it first.
lint: $(STAMP)
	$(PY) -m ruff check .

# The page (evolve app): draw a goal, watch a shelf policy reach it, on http://127.0.0.1:7860.
app: $(STAMP)
	$(PY) -m pip install --quiet -e ".[app]"
	$(VENV)/bin/evolve app

# The README's screenshot of the page, made by the browser test.
app-screenshot: $(STAMP)
	APP_SCREENSHOT=docs/app.png $(PY) -m pytest -q tests/test_app.py -k browser

# Put the finished runs behind the reported numbers (runs/ of make paper, improved, paper-setting
# and physics-start) on the shipped shelf, evolve/shelf/, and check each against its results file.
shelf: $(STAMP)
	$(PY) -m lab.shelve

# Every results table of README.md and docs/*.md printed anew from results/*.json and the shelf.
docs: $(STAMP)
	$(PY) -m lab.docs

bench: $(STAMP)
	$(PY) bench/bench_kinematic.py
	$(PY) bench/bench_cnn.py
	$(PY) bench/bench_generation.py
	$(PY) bench/bench_mujoco.py
	$(PY) bench/bench_placement.py
	$(PY) bench/bench_act.py
	$(PY) bench/bench_app.py

# Remove the virtualenv (runs/ and results/ stay).
clean:
	rm -rf $(VENV) out

# ==== The studies: each recipe below makes the runs and results/*.json a page of docs/ quotes ====

# $(call train-or-resume,FOLDER,TRAIN OPTIONS): keep a finished run, resume an interrupted one, else start it.
# EXECUTOR picks where generations are evaluated; executors change no number,
# e.g. make physics EXECUTOR="--executor processes --workers 2".
EXECUTOR ?=
train-or-resume = if [ -f $(1)/final.json ]; then :; \
	  elif [ -f $(1)/config.json ]; then $(VENV)/bin/evolve train --out $(1) --resume $(EXECUTOR); \
	  else $(VENV)/bin/evolve train $(2) --out $(1) $(EXECUTOR); fi

# Table II of the paper on the kinematic backend: 3 seeds x (one-step, two-step), then the table.
# An interrupted `make paper` picks up where it stopped (finished runs are kept as they are).
paper: $(STAMP)
	for task in one-step two-step; do for s in $(SEEDS); do \
	  $(call train-or-resume,runs/paper-$$task-s$$s,--preset paper-$$task --seed $$s) || exit 1; \
	done; done
	$(PY) -m lab.collect runs/paper-one-step-s* runs/paper-two-step-s*

# The improved presets on the kinematic backend, 3 seeds each, collected the same way.
improved: $(STAMP)
	for task in one-step two-step; do for s in $(SEEDS); do \
	  $(call train-or-resume,runs/improved-$$task-s$$s,--preset improved-$$task --seed $$s) || exit 1; \
	done; done
	$(PY) -m lab.collect runs/improved-one-step-s* runs/improved-two-step-s*

# The closed loop (episodes of up to 4 actions, one-step tasks): closed-loop-one-step started from
# the last population of make improved's one-step run of the same seed (train that first).
closed-loop: $(STAMP)
	for s in $(SEEDS); do \
	  $(call train-or-resume,runs/closed-loop-one-step-warm-s$$s,--preset closed-loop-one-step --set init_from=runs/improved-one-step-s$$s --seed $$s) || exit 1; \
	done
	$(PY) -m lab.collect runs/closed-loop-one-step-warm-s*

# The traced policy in the closed loop (CNN picks on the traced thread, checked on a kinematic
# model), 3 seeds from scratch; then each on the cable, on two-step tasks and on random goals, and on
# the cable with its checks on the cable itself (--model world; results/*-world-*.json).
closed-loop-traced: $(STAMP)
	for s in $(SEEDS); do \
	  $(call train-or-resume,runs/closed-loop-traced-s$$s,--preset closed-loop-traced --seed $$s) || exit 1; \
	done
	$(PY) -m lab.collect runs/closed-loop-traced-s*
	for s in $(SEEDS); do \
	  $(VENV)/bin/evolve evaluate --policy closed-loop-traced-s$$s --backend mujoco --tasks 512 --json > results/closed-loop-traced-s$$s-on-mujoco.json && \
	  $(VENV)/bin/evolve evaluate --policy closed-loop-traced-s$$s --moves 2 --actions 6 --tasks 512 --json > results/closed-loop-traced-s$$s-two-step.json && \
	  $(VENV)/bin/evolve evaluate --policy closed-loop-traced-s$$s --goals random --actions 10 --tasks 512 --json > results/closed-loop-traced-s$$s-random.json && \
	  $(VENV)/bin/evolve evaluate --policy closed-loop-traced-s$$s --model world --backend mujoco --tasks 512 --json > results/closed-loop-traced-world-s$$s-on-mujoco.json || exit 1; \
	done
	# and through the shelf on an unseen task seed
	$(VENV)/bin/evolve verify --seed 20261218 closed-loop-traced-s0 closed-loop-traced-s1 closed-loop-traced-s2
	for s in $(SEEDS); do \
	  $(VENV)/bin/evolve evaluate --policy closed-loop-traced-s$$s --goals random --actions 10 --tasks 512 --seed 20261218 --json > results/closed-loop-traced-s$$s-random-unseen.json && \
	  $(VENV)/bin/evolve evaluate --policy closed-loop-traced-s$$s --model world --backend mujoco --tasks 512 --seed 20261218 --json > results/closed-loop-traced-world-s$$s-on-mujoco-unseen.json || exit 1; \
	done

# The traced policy with one input map (shift) and a 3 x 3 kernel, the hand rule's neighbourhood:
# the same evaluations as closed-loop-traced (--model world: checks on the cable), and -k16 with 16 checks
# (50 generations); then how much of a goal's node order the rasters hold (lab.orientation) and
# where it is lost (lab.inverse).
SHIFT := --preset closed-loop-traced --set kernel_size=3 --set 'layers=[[1, 2]]' --set 'policy.inputs=["shift"]'
closed-loop-shift: $(STAMP)
	for s in $(SEEDS); do \
	  $(call train-or-resume,runs/closed-loop-traced-shift-s$$s,$(SHIFT) --seed $$s) || exit 1; \
	  $(call train-or-resume,runs/closed-loop-traced-shift-k16-s$$s,$(SHIFT) --set policy.checks=16 --generations 50 --seed $$s) || exit 1; \
	done
	$(PY) -m lab.collect runs/closed-loop-traced-shift-s* runs/closed-loop-traced-shift-k16-s*
	for s in $(SEEDS); do for p in closed-loop-traced-shift closed-loop-traced-shift-k16; do \
	  $(VENV)/bin/evolve evaluate --policy $$p-s$$s --moves 2 --actions 6 --tasks 512 --json > results/$$p-s$$s-two-step.json && \
	  $(VENV)/bin/evolve evaluate --policy $$p-s$$s --goals random --actions 10 --tasks 512 --json > results/$$p-s$$s-random.json && \
	  $(VENV)/bin/evolve evaluate --policy $$p-s$$s --seed 20261218 --json > results/$$p-s$$s-unseen.json && \
	  $(VENV)/bin/evolve evaluate --policy $$p-s$$s --goals random --actions 10 --tasks 512 --seed 20261218 --json > results/$$p-s$$s-random-unseen.json || exit 1; \
	done; \
	  $(VENV)/bin/evolve evaluate --policy closed-loop-traced-shift-s$$s --model world --backend mujoco --tasks 512 --json > results/closed-loop-traced-shift-world-s$$s-on-mujoco.json && \
	  $(VENV)/bin/evolve evaluate --policy closed-loop-traced-shift-s$$s --model world --backend mujoco --tasks 512 --seed 20261218 --json > results/closed-loop-traced-shift-world-s$$s-on-mujoco-unseen.json || exit 1; \
	done
	$(PY) -m lab.orientation --seeds $(SEEDS) --tasks 128
	$(PY) -m lab.inverse --seeds $(SEEDS) --tasks 64

# The improved one-step preset trained on the physics backend (64 x 100 x 64), 3 seeds, collected the same way.
physics: $(STAMP)
	for s in $(SEEDS); do \
	  $(call train-or-resume,runs/mujoco-improved-one-step-s$$s,--preset improved-one-step --backend mujoco --generations 100 --seed $$s) || exit 1; \
	done
	$(PY) -m lab.collect runs/mujoco-improved-one-step-s*

# The physics target's configuration: the same preset with the heuristic's ranks as two more input
# maps, each physics run (64 x 100 x 64) starting from the last population of its kinematic run
# (64 x 200 x 64, trained first); 3 seeds, into results/physics-search.json (variant kinematic_start).
physics-start: $(STAMP)
	$(PY) -m lab.study physics-search --variants kinematic_start

# The paper presets and the improved presets at the thread setting the sweep and the
# paper-setting study found closest to the paper's (docs/results.md), 3 seeds each.
SETTING ?= --set backend_options.n_nodes=16 --set backend_options.extensible=true --set backend_options.max_angle=60.0
paper-setting: $(STAMP)
	for preset in paper-one-step paper-two-step improved-one-step improved-two-step; do for s in $(SEEDS); do \
	  $(call train-or-resume,runs/setting-$$preset-s$$s,--preset $$preset $(SETTING) --seed $$s) || exit 1; \
	done; done
	$(PY) -m lab.collect runs/setting-paper-*
	$(PY) -m lab.collect runs/setting-improved-*

# The supervised ceiling: the Table I CNN trained by backprop on the GA's task budget and on 10x it,
# and the improved presets' network (and a three-layer one) over the four input maps with both masks.
FOUR_MAPS := --inputs current goal current_only goal_only --pick-on-thread --place-on-goal
supervised: $(STAMP)
	for act in relu softmax; do \
	  $(PY) -m lab.supervised --tasks 12800 --epochs 4 --activation $$act --out results/supervised-12800-$$act.json && \
	  $(PY) -m lab.supervised --tasks 128000 --epochs 1 --activation $$act --out results/supervised-128000-$$act.json \
	  || exit 1; done
	$(PY) -m lab.supervised --tasks 12800 --epochs 4 --layers 4,2 --kernel-size 33 $(FOUR_MAPS) --out results/supervised-12800-one-layer-33-masks.json
	$(PY) -m lab.supervised --tasks 12800 --epochs 4 --layers 4,4 4,4 4,2 --kernel-size 17 $(FOUR_MAPS) --out results/supervised-12800-three-layers-17-masks.json

# Every study of docs/results.md and docs/beyond.md (lab/study.py; finished runs are kept),
# then the sweep of kinematic settings. Many hours: physics-search alone is more than a day on 2 cores.
STUDIES := ablation-one-step improved-search improved95-search two-step-search one-step-search lamarck \
           transfer paper-setting physics-search
studies: $(STAMP)
	for name in $(STUDIES); do $(PY) -m lab.study $$name || exit 1; done
	$(PY) -m lab.sweep

# The direct encoding: the paper's GA over raw kernels at the paper-one-step budget (200 generations), 3 seeds
# (compare with `make paper`'s runs: same tasks every generation, same final tasks).
direct: $(STAMP)
	for s in $(SEEDS); do out=results/direct-paper-one-step-s$$s.json; [ -f $$out ] || \
	  $(PY) -m lab.direct --preset paper-one-step --seed $$s --out $$out || exit 1; done

# The README's own-goal example: a drawn S (lab.drawn's), reached by a shelf policy from a random start,
# then the study of drawn goals on both backends (results/drawn-goals*.json).
solve-example: $(STAMP)
	$(PY) -m lab.drawn --example docs/drawn-goal.png
	$(VENV)/bin/evolve solve --policy closed-loop-traced-shift-k16-s0 --start random --goal docs/drawn-goal.png --seed 2 --out docs/solve.gif --record results/solve-example.json
	$(PY) -m lab.drawn --drawings 64 --policies closed-loop-traced-shift-k16-s0 closed-loop-traced-shift-k16-s1 \
	  closed-loop-traced-shift-k16-s2 closed-loop-traced-shift-s0 closed-loop-one-step-warm-s0
	$(PY) -m lab.drawn --drawings 16 --backend mujoco --policies closed-loop-traced-shift-s0:world closed-loop-traced-shift-k16-s0

# A model of the cable fitted to its manipulations (mjthread/models/cable.json, results/cable-model.json), then
# the traced policies on the cable's goals with no simulator in the loop (checks on the fitted model) and with
# checks on the cable itself, 256 tasks of the unseen seed; -fitted trains on the fitted model as its world,
# -oncable on the cable itself with its checks on the fitted model and the margin (25 generations of 32 tasks).
cable-model: $(STAMP)
	[ -f runs/cable-data.npz ] || $(PY) -m lab.cable_data --count 4096
	$(PY) -m lab.cable_model
FITTED := $(SHIFT) --set policy.checks=16 --generations 50 --set backend_options.max_angle=179.0 --set backend_options.substep=100.0
CABLE := --backend mujoco --tasks 256 --seed 20261218 --json
ONCABLE := $(SHIFT) --backend mujoco --set backend_options.observation=raster --set policy.checks=16 --set policy.model=cable \
  --set policy.margin=0.02 --generations 25 --tasks 32
K16 := closed-loop-traced-shift-k16
cable-goals: $(STAMP)
	for s in $(SEEDS); do \
	  $(VENV)/bin/evolve evaluate --policy $(K16)-s$$s $(CABLE) > results/$(K16)-s$$s-cable-kinematic.json && \
	  for m in "" "--margin 0.02"; do tag=$$( [ -n "$$m" ] && echo -margin ); \
	    $(VENV)/bin/evolve evaluate --policy $(K16)-s$$s --model cable $$m $(CABLE) > results/$(K16)-s$$s-cable-fitted$$tag.json && \
	    $(VENV)/bin/evolve evaluate --policy $(K16)-s$$s --model cable $$m --goals random --actions 10 $(CABLE) > results/$(K16)-s$$s-cable-fitted$$tag-random.json && \
	    $(VENV)/bin/evolve evaluate --policy $(K16)-s$$s --model cable $$m --goals shapes --actions 10 $(CABLE) > results/$(K16)-s$$s-cable-fitted$$tag-shapes.json || exit 1; \
	  done; \
	done
	for g in random shapes; do \
	  $(VENV)/bin/evolve evaluate --policy closed-loop-traced-shift-s0 --model world --goals $$g --actions 10 $(CABLE) > results/closed-loop-traced-shift-world-s0-cable-$$g.json || exit 1; \
	done
	$(call train-or-resume,runs/$(K16)-fitted-s0,$(FITTED) --seed 0)
	$(VENV)/bin/evolve evaluate runs/$(K16)-fitted-s0 --model cable $(CABLE) > results/$(K16)-fitted-s0-cable-fitted.json
	$(VENV)/bin/evolve evaluate runs/$(K16)-fitted-s0 --model cable --goals random --actions 10 $(CABLE) > results/$(K16)-fitted-s0-cable-fitted-random.json
	for s in $(SEEDS); do $(call train-or-resume,runs/$(K16)-oncable-s$$s,$(ONCABLE) --seed $$s) || exit 1; done
	for s in $(SEEDS); do for g in "" "--goals random --actions 10" "--goals shapes --actions 10"; do \
	  tag=$$(echo $$g | sed 's/--goals \([a-z]*\).*/-\1/'); \
	  $(VENV)/bin/evolve evaluate runs/$(K16)-oncable-s$$s $$g $(CABLE) > results/$(K16)-oncable-s$$s-cable-fitted-margin$$tag.json || exit 1; \
	done; done
	$(VENV)/bin/evolve evaluate runs/$(K16)-oncable-s0 --model world $(CABLE) > results/$(K16)-oncable-s0-cable-world.json
	for s in $(SEEDS); do for g in "" "--goals random --actions 10" "--goals shapes --actions 10"; do \
	  tag=$$(echo $$g | sed 's/--goals \([a-z]*\).*/-\1/'); \
	  $(VENV)/bin/evolve evaluate --policy $(K16)-oncable-s$$s --checks 32 --verify 8 $$g $(CABLE) > results/$(K16)-oncable-s$$s-cable-verify$$tag.json || exit 1; \
	done; done
	for shape in line arc u s zigzag loop; do \
	  $(VENV)/bin/evolve evaluate runs/$(K16)-oncable-s0 --goals shapes --shapes $$shape --actions 10 --backend mujoco --tasks 64 \
	    --seed 20261218 --json > results/$(K16)-oncable-s0-cable-shape-$$shape.json || exit 1; \
	done
	$(PY) -m lab.cable_levers
	$(PY) -m lab.cable_levers --rows cable-checks --policy $(K16)-oncable-s0 --out results/cable-levers-oncable.json
	$(PY) -m lab.cable_levers --rows random-margins --policy $(K16)-oncable-s0 --out results/cable-levers-margins.json
	for s in $(SEEDS); do for g in random shapes; do \
	  $(VENV)/bin/evolve evaluate --policy $(K16)-oncable-s$$s --checks 32 --verify 8 --margin 0.005 --goals $$g --actions 10 \
	    $(CABLE) > results/$(K16)-oncable-s$$s-cable-verify-margin-$$g.json || exit 1; \
	done; done
	$(PY) -m lab.estimate
	$(PY) -m lab.cable_levers --rows estimate --policy $(K16)-oncable-s0 --out results/cable-levers-estimate.json
	$(PY) -m lab.cable_levers --rows tracked-margins --policy $(K16)-oncable-s0 --out results/cable-levers-tracked-margins.json
	for g in random shapes; do for s in $(SEEDS); do \
	  $(VENV)/bin/evolve evaluate --policy $(K16)-oncable-s$$s --checks 32 --verify 8 --margin 0.005 --track --smooth 1 --goals $$g \
	    --actions 10 $(CABLE) > results/$(K16)-oncable-s$$s-cable-tracked-$$g.json || exit 1; \
	done; done
	for s in $(SEEDS); do for m in 0.02 0.03; do \
	  tag=$$(test $$m = 0.02 || echo -margin); \
	  $(VENV)/bin/evolve evaluate --policy $(K16)-oncable-s$$s --checks 32 --verify 8 --track --smooth 1 --margin $$m $(CABLE) \
	    > results/$(K16)-oncable-s$$s-cable-tracked$$tag.json || exit 1; \
	done; done
	for s in $(SEEDS); do $(VENV)/bin/evolve evaluate --policy $(K16)-oncable-s$$s --checks 32 --verify 16 --track --smooth 1 $(CABLE) \
	  > results/$(K16)-oncable-s$$s-cable-tracked-verify16.json || exit 1; done
	for s in $(SEEDS); do for g in "" "--goals random --actions 10" "--goals shapes --actions 10"; do \
	  tag=$$(echo $$g | sed 's/--goals \([a-z]*\).*/-\1/'); \
	  $(VENV)/bin/evolve evaluate --policy $(K16)-oncable-s$$s --track --smooth 1 $$g $(CABLE) > results/$(K16)-oncable-s$$s-cable-fitted-tracked$$tag.json || exit 1; \
	  $(VENV)/bin/evolve evaluate --policy $(K16)-oncable-s$$s --track --smooth 1 --lookahead 2 $$g $(CABLE) \
	    > results/$(K16)-oncable-s$$s-cable-fitted-lookahead$$tag.json || exit 1; \
	done; done
	for shape in line arc u s zigzag loop; do \
	  $(VENV)/bin/evolve evaluate --policy $(K16)-oncable-s0 --checks 32 --verify 8 --margin 0.005 --track --smooth 1 --goals shapes \
	    --shapes $$shape --actions 10 --backend mujoco --tasks 64 --seed 20261218 --json > results/$(K16)-oncable-s0-cable-tracked-shape-$$shape.json || exit 1; \
	done
