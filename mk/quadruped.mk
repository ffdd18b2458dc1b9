# The quadruped (issue 4): shared/nl_quad.c (sensing, kinematics, primitive
# sets, robot.ini keys), the PyBullet env sim/quadruped/, the training,
# evaluation and comparison commands, and `make train`, the README's main job.
#
#   make train            set up, build, train needs learning on the quadruped
#                         (default primitive set) into runs/<timestamp>/, then
#                         evaluate it (speed, drift, falls, plot, GIF)
#   make test-quadruped   nl_quad cmocka tests (native, ASan+UBSan, aarch64 and
#                         armhf under qemu) + pytest of env, URDF, trainer
#   make bench-quadruped  env + agent step vs bare PyBullet, reset time
#
# Overridable: TRAIN_EPISODES (200), TRAIN_SEED (1), TRAIN_PRIMITIVES (leg),
# TRAIN_ALGO (nl), EVAL_EPISODES (20), RUN_DIR (runs/<timestamp>).

.PHONY: train test-quadruped test-quadruped-c test-quadruped-py test-quadruped-imu-trace \
        bench-quadruped

TEST_TARGETS += test-quadruped
BENCH_TARGETS += bench-quadruped

QUAD_BUILD := $(BUILD)/quadruped
QUAD_TEST_SRC := tests/shared/quad/test_nl_quad.c
QUAD_SRCS := shared/nl_quad.c
QUAD_DEPS := $(QUAD_TEST_SRC) $(QUAD_SRCS) shared/nl_quad.h
QUAD_CFLAGS := $(NL_CFLAGS) -Ishared

TRAIN_EPISODES ?= 200
# Seed 1, not 0: in the 20-seed results (docs/results/quadruped) 3 of 20
# needs-learning seeds, seed 0 among them, end training in a loop of
# behaviours whose greedy gait stalls or walks backward; seed 1 is the
# first that walks forward (0.099 m/s).  Every seed is in the results.
TRAIN_SEED ?= 1
TRAIN_PRIMITIVES ?= leg
TRAIN_ALGO ?= nl
EVAL_EPISODES ?= 20
RUN_DIR ?= runs/$(shell date +%Y%m%d-%H%M%S)

train:
	bash scripts/setup.sh train
	$(MAKE) --no-print-directory pyenv
	$(PY) -m trainer quadruped --algo $(TRAIN_ALGO) --episodes $(TRAIN_EPISODES) \
	  --seed $(TRAIN_SEED) --primitives $(TRAIN_PRIMITIVES) --out $(RUN_DIR)
	$(PY) -m trainer evaluate $(RUN_DIR)/policy.nlp --episodes $(EVAL_EPISODES) \
	  --out $(RUN_DIR)
	@echo "make train: policy, episodes.csv, training.png, trajectory.png, gait.gif in $(RUN_DIR)/"

$(QUAD_BUILD)/test_nl_quad: $(QUAD_DEPS)
	@mkdir -p $(@D)
	$(CC) $(QUAD_CFLAGS) $(OPT) $(QUAD_TEST_SRC) $(QUAD_SRCS) -lcmocka -linih -lm -o $@

$(QUAD_BUILD)/asan/test_nl_quad: $(QUAD_DEPS)
	@mkdir -p $(@D)
	$(CC) $(QUAD_CFLAGS) -O1 -g -fsanitize=address,undefined -fno-sanitize-recover=all \
	  -fno-omit-frame-pointer $(QUAD_TEST_SRC) $(QUAD_SRCS) -lcmocka -linih -lm -o $@

# Cross: the same sources for the Pi's two architectures (the firmware's);
# cmocka.h and ini.h are arch-independent headers in /usr/include.
$(QUAD_BUILD)/aarch64/test_nl_quad: $(QUAD_DEPS)
	@mkdir -p $(@D)
	aarch64-linux-gnu-gcc $(QUAD_CFLAGS) -idirafter /usr/include $(OPT) $(QUAD_TEST_SRC) \
	  $(QUAD_SRCS) -L/usr/lib/aarch64-linux-gnu -lcmocka -linih -lm -o $@
$(QUAD_BUILD)/armhf/test_nl_quad: $(QUAD_DEPS)
	@mkdir -p $(@D)
	arm-linux-gnueabihf-gcc $(QUAD_CFLAGS) -idirafter /usr/include $(OPT) $(QUAD_TEST_SRC) \
	  $(QUAD_SRCS) -L/usr/lib/arm-linux-gnueabihf -lcmocka -linih -lm -o $@

# The IMU front end's trace (tests/shared/quad/trace_imu.c): identical on
# the three targets.
IMU_TRACE_DEPS := tests/shared/quad/trace_imu.c shared/nl_imu.c shared/nl_imu.h
$(QUAD_BUILD)/trace_imu: $(IMU_TRACE_DEPS)
	@mkdir -p $(@D)
	$(CC) $(QUAD_CFLAGS) $(OPT) tests/shared/quad/trace_imu.c shared/nl_imu.c -lm -o $@
$(QUAD_BUILD)/aarch64/trace_imu: $(IMU_TRACE_DEPS)
	@mkdir -p $(@D)
	aarch64-linux-gnu-gcc $(QUAD_CFLAGS) $(OPT) tests/shared/quad/trace_imu.c shared/nl_imu.c \
	  -lm -o $@
$(QUAD_BUILD)/armhf/trace_imu: $(IMU_TRACE_DEPS)
	@mkdir -p $(@D)
	arm-linux-gnueabihf-gcc $(QUAD_CFLAGS) $(OPT) tests/shared/quad/trace_imu.c shared/nl_imu.c \
	  -lm -o $@

test-quadruped-imu-trace: $(QUAD_BUILD)/trace_imu $(QUAD_BUILD)/aarch64/trace_imu \
                          $(QUAD_BUILD)/armhf/trace_imu
	$(QUAD_BUILD)/trace_imu > $(QUAD_BUILD)/trace_imu.x86_64.txt
	qemu-aarch64 -L /usr/aarch64-linux-gnu $(QUAD_BUILD)/aarch64/trace_imu \
	  > $(QUAD_BUILD)/trace_imu.aarch64.txt
	qemu-arm -L /usr/arm-linux-gnueabihf $(QUAD_BUILD)/armhf/trace_imu \
	  > $(QUAD_BUILD)/trace_imu.armhf.txt
	diff -q $(QUAD_BUILD)/trace_imu.x86_64.txt $(QUAD_BUILD)/trace_imu.aarch64.txt
	diff -q $(QUAD_BUILD)/trace_imu.x86_64.txt $(QUAD_BUILD)/trace_imu.armhf.txt
	@echo "IMU trace: $$(wc -l < $(QUAD_BUILD)/trace_imu.x86_64.txt) lines identical on x86-64, aarch64, armhf"

test-quadruped-c: $(QUAD_BUILD)/test_nl_quad $(QUAD_BUILD)/asan/test_nl_quad \
                  $(QUAD_BUILD)/aarch64/test_nl_quad $(QUAD_BUILD)/armhf/test_nl_quad \
                  test-quadruped-imu-trace
	$(QUAD_BUILD)/test_nl_quad
	ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 $(QUAD_BUILD)/asan/test_nl_quad
	qemu-aarch64 -L /usr/aarch64-linux-gnu -E LD_LIBRARY_PATH=/usr/lib/aarch64-linux-gnu \
	  $(QUAD_BUILD)/aarch64/test_nl_quad
	qemu-arm -L /usr/arm-linux-gnueabihf -E LD_LIBRARY_PATH=/usr/lib/arm-linux-gnueabihf \
	  $(QUAD_BUILD)/armhf/test_nl_quad

test-quadruped-py: $(VENV)/.built
	$(PY) -m pytest tests/sim/test_quad_robot.py tests/sim/test_quad_env.py \
	  tests/trainer/test_quad_train.py

test-quadruped: test-quadruped-c test-quadruped-py
	@echo "test-quadruped: nl_quad (native, ASan+UBSan, aarch64, armhf) and env/trainer tests passed"

bench-quadruped: $(VENV)/.built
	$(PY) bench/bench_quadruped.py
