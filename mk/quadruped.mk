# The quadruped: the PyBullet env (sim/quadruped/), the training, evaluation
# and comparison commands, and `make train`, the README's main job.  Its C
# (shared/nl_quad.c) is tested with the rest of shared/ (mk/shared.mk).
#
#   make train            set up, build, train needs learning on the quadruped
#                         (the gait primitive set, a robot drawn from
#                         robots.ini [robot.random] per episode) into
#                         runs/<timestamp>/, then evaluate it on robot.ini's
#                         robot (speed, drift, falls, plot, GIF) and over the
#                         robustness set of robots beside the open-loop trot
#   make test-quadruped   pytest of the env, the URDF and the trainer commands
#   make bench-quadruped  env + agent step vs bare PyBullet, reset time
#   make results-onrobot  on-robot learning in SITL (the firmware's --learn, one
#                         run per episode) into docs/results/quadruped/on-robot/
#
# Overridable: TRAIN_EPISODES (200), TRAIN_SEED (1), TRAIN_PRIMITIVES (gait),
# TRAIN_ROBOTS (random; none = robot.ini's robot only), TRAIN_ALGO (nl),
# EVAL_EPISODES (20), ROBUST_EPISODES (10; 0 skips the robustness table),
# RUN_DIR (runs/<timestamp>).

.PHONY: train test-quadruped bench-quadruped

TEST_TARGETS += test-quadruped
BENCH_TARGETS += bench-quadruped

TRAIN_EPISODES ?= 200
# Seed 1: the committed default gait (docs/results/quadruped/gait/runs/
# nl-seed1, 0.165 m/s, its robustness table and the SITL fixture
# nl-gait-seed1).  It was chosen with the leg set, where seed 0 was one of
# 3 of 20 seeds whose greedy gait stalls or walks backward; with the gait
# set 1 of 20 does (seed 13), seed 0 walks 0.205 m/s.  Every seed is in
# the results.
TRAIN_SEED ?= 1
TRAIN_PRIMITIVES ?= gait
TRAIN_ROBOTS ?= random
TRAIN_ALGO ?= nl
EVAL_EPISODES ?= 20
ROBUST_EPISODES ?= 10
# One time stamp per make run (:=), however often RUN_DIR is expanded.
TRAIN_STAMP := $(shell date +%Y%m%d-%H%M%S)
RUN_DIR ?= runs/$(TRAIN_STAMP)

train:
	@bash scripts/setup.sh train
	@$(MAKE) --no-print-directory -s pyenv
	@echo "make train: needsbot train quadruped --algo $(TRAIN_ALGO) --episodes $(TRAIN_EPISODES)" \
	  "--seed $(TRAIN_SEED) --primitives $(TRAIN_PRIMITIVES) --robots $(TRAIN_ROBOTS) --out $(RUN_DIR)"
	@$(VENV)/bin/needsbot train quadruped --algo $(TRAIN_ALGO) --episodes $(TRAIN_EPISODES) \
	  --seed $(TRAIN_SEED) --primitives $(TRAIN_PRIMITIVES) --robots $(TRAIN_ROBOTS) --out $(RUN_DIR)
	@echo "make train: needsbot evaluate $(RUN_DIR)/policy.nlp --episodes $(EVAL_EPISODES)"
	@$(VENV)/bin/needsbot evaluate $(RUN_DIR)/policy.nlp --episodes $(EVAL_EPISODES) \
	  --out $(RUN_DIR)
	@if [ "$(ROBUST_EPISODES)" != 0 ]; then \
	  echo "make train: needsbot evaluate $(RUN_DIR)/policy.nlp --robots robustness --episodes $(ROBUST_EPISODES)"; \
	  $(VENV)/bin/needsbot evaluate $(RUN_DIR)/policy.nlp --robots robustness \
	    --episodes $(ROBUST_EPISODES) --out $(RUN_DIR)/robustness; fi
	@echo "make train: policy, episodes.csv, training.png, trajectory.png, gait.gif in $(RUN_DIR)/," \
	  "the robustness table in $(RUN_DIR)/robustness/robustness.md"

test-quadruped: $(VENV)/.built
	$(PY) -m pytest tests/sim/test_quad_robot.py tests/sim/test_quad_env.py tests/sim/test_quad_robots.py \
	  tests/trainer/test_quad_train.py

bench-quadruped: $(VENV)/.built
	$(PY) tests/sim/bench_quadruped.py

# On-robot learning in SITL (issue 10 item 6): the sim-trained nl-seed1..3 on
# robots of robots.ini, as shipped (exploration cap 0.1, no floor) and with
# an exploration floor of 0.3.  Resumable: what episodes.csv holds is not run
# again (the plot and report are rewritten); remove a folder's episodes.csv to
# measure it afresh.  About 25 min per setting on one core here.
ONROBOT := docs/results/quadruped/on-robot
ONROBOT_ROBOTS ?= slow,weak,bumpy
ONROBOT_EPISODES ?= 100
ONROBOT_FLOOR ?= 0.3
.PHONY: results-onrobot
results-onrobot: $(VENV)/.built $(BUILD)/firmware/host/needsbotd
	$(VENV)/bin/needsbot onrobot --robots $(ONROBOT_ROBOTS) --episodes $(ONROBOT_EPISODES) \
	    --no-progress --out $(ONROBOT)/shipped --work $(BUILD)/onrobot/shipped
	$(VENV)/bin/needsbot onrobot --robots $(ONROBOT_ROBOTS) --episodes $(ONROBOT_EPISODES) \
	    --exploration-cap $(ONROBOT_FLOOR) --exploration-floor $(ONROBOT_FLOOR) \
	    --no-progress --out $(ONROBOT)/floor-$(ONROBOT_FLOOR) --work $(BUILD)/onrobot/floor-$(ONROBOT_FLOOR)
