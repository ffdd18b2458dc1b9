# The experiment runner (trainer/runner.py: a process pool or Ray for every
# compare and sweep) and the PPO baseline (trainer/baseline_*.py).
#
#   make test-runner          both backends (a Ray head on 127.0.0.1, 2 CPUs, started
#                             and stopped by the tests), resume, killed workers, the
#                             baseline report and the baseline command without its extra
#   make bench-runner         runs/s with 1 and 2 workers on each backend (short
#                             quadruped compare runs), Ray's overhead per run
#   make test-baselines       installs the baselines extra (Stable-Baselines3, PyTorch)
#                             into .venv, then smoke-runs `needsbot baseline ppo` on
#                             every task and action mode; not part of make test
#   make results-baselines    the cart-pole comparison into docs/results/baselines/cartpole
#                             (NL, QL through the runner; PPO 5 seeds; ~30 min on 2 free cores)
#   make results-baselines-quadruped   the same on the quadruped (PPO both action modes,
#                             5 seeds, PPO_QUAD_BUDGET ticks each; ~20 min on 2 free cores)

.PHONY: test-runner bench-runner test-baselines results-baselines

TEST_TARGETS += test-runner
BENCH_TARGETS += bench-runner

test-runner: $(VENV)/.built
	$(PY) -m pytest tests/trainer/test_runner.py tests/trainer/test_baseline_report.py

bench-runner: $(VENV)/.built
	$(PY) tests/trainer/bench_runner.py

$(VENV)/.baselines: $(VENV)/.built pyproject.toml
	@echo "baselines: installing Stable-Baselines3 and PyTorch into $(VENV) (large; log: $(PYENV_LOG))"
	@$(PIP) install -e '.[dev,cluster,baselines]' > $(PYENV_LOG) 2>&1 || \
	  { tail -n 40 $(PYENV_LOG) >&2; echo "baselines: install failed; see $(PYENV_LOG)" >&2; exit 1; }
	@touch $@

test-baselines: $(VENV)/.baselines
	$(PY) -m pytest tests/trainer/test_baseline_ppo.py

BASELINES := docs/results/baselines
BASELINE_RUNS := $(BUILD)/runs/baselines
BASELINE_JOBS ?= 2
results-baselines: $(VENV)/.baselines
	$(VENV)/bin/needsbot compare cartpole --seeds 5 --jobs $(BASELINE_JOBS) --no-plots --no-progress \
	    --out $(BASELINE_RUNS)/cp-paper
	$(VENV)/bin/needsbot compare cartpole --seeds 5 --jobs $(BASELINE_JOBS) --no-plots --no-progress \
	    --config docs/results/cartpole/best.toml --algos nl --out $(BASELINE_RUNS)/cp-nl-best
	$(VENV)/bin/needsbot compare cartpole --seeds 5 --jobs $(BASELINE_JOBS) --no-plots --no-progress \
	    --eta 0.1 --gamma 0.99 --algos ql --out $(BASELINE_RUNS)/cp-ql-tuned
	$(VENV)/bin/needsbot baseline ppo --task cartpole --seeds 5 --budget $(PPO_CARTPOLE_BUDGET) \
	    --eval-episodes 100 --jobs $(BASELINE_JOBS) --no-progress --out $(BASELINE_RUNS)/ppo-cartpole
	$(VENV)/bin/needsbot baseline report --task cartpole --out $(BASELINES)/cartpole \
	    --learner "needs learning, paper settings=$(BASELINE_RUNS)/cp-paper/runs:nl" \
	    --learner "Q-learning, paper settings=$(BASELINE_RUNS)/cp-paper/runs:ql" \
	    --learner "needs learning, best swept settings=$(BASELINE_RUNS)/cp-nl-best/runs:nl" \
	    --learner "Q-learning, tuned (eta 0.1, gamma 0.99)=$(BASELINE_RUNS)/cp-ql-tuned/runs:ql" \
	    --learner "PPO (SB3 defaults)=$(BASELINE_RUNS)/ppo-cartpole/runs:ppo"
PPO_CARTPOLE_BUDGET ?= 100000

# The quadruped comparison (docs/results/baselines/quadruped): PPO on both
# action modes, 5 seeds, beside the 20-seed needs-learning and Q-learning
# runs of docs/results/quadruped.  PPO_QUAD_BUDGET control ticks per seed:
# 300k, 1.6x the needs learner's 183k (its 200 episodes) and past PPO's 90%
# point in both modes; measured here 146-168 CPU s a seed with the leg
# primitives, 241-262 with the joint targets, so the target takes about 20
# minutes on 2 free cores (BASELINE_JOBS=2).
PPO_QUAD_BUDGET ?= 300000
QUAD_RESULTS := docs/results/quadruped
.PHONY: results-baselines-quadruped
results-baselines-quadruped: $(VENV)/.baselines
	$(VENV)/bin/needsbot baseline ppo --task quadruped --actions leg --seeds 5 \
	    --budget $(PPO_QUAD_BUDGET) --eval-episodes 5 --jobs $(BASELINE_JOBS) --no-progress \
	    --out $(BASELINE_RUNS)/ppo-quadruped-leg
	$(VENV)/bin/needsbot baseline ppo --task quadruped --actions joints --seeds 5 \
	    --budget $(PPO_QUAD_BUDGET) --eval-episodes 5 --jobs $(BASELINE_JOBS) --no-progress \
	    --out $(BASELINE_RUNS)/ppo-quadruped-joints
	$(VENV)/bin/needsbot baseline report --task quadruped --out $(BASELINES)/quadruped \
	    --learner "needs learning=$(QUAD_RESULTS)/runs:nl" \
	    --learner "Q-learning=$(QUAD_RESULTS)/runs:ql" \
	    --learner "PPO, leg primitives=$(BASELINE_RUNS)/ppo-quadruped-leg/runs:ppo" \
	    --learner "PPO, joint targets every tick=$(BASELINE_RUNS)/ppo-quadruped-joints/runs:ppo"
