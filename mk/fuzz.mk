# libFuzzer targets for every parser that reads a file or a wire
# (tests/fuzz/fuzz_<name>.c), built with clang -fsanitize=fuzzer,address,
# undefined over the units they parse with:
#
#   policy  the core's policy decoder (shared/nl_policy.c, policy.nlp)
#   robot   robot.ini (firmware/fw_robot.c, nl_quad's key table)
#   task    the policy's task settings, policy.ini (fw_robot.c, nl_quad)
#   config  needsbot.ini (firmware/fw_config.c)
#   servo   servo_calibration.ini (fw_config.c, nl_servo's key table)
#   imu     imu.ini (fw_config.c, nl_imu's key table)
#   pipe    the SITL pipe protocol's replies (firmware/i2c_pipe.c)
#
# Each has committed seeds (tests/fuzz/corpus/<name>/), an INI harness a
# dictionary of its sections and keys (tests/fuzz/dict/<name>.dict), and
# every input that once crashed it (tests/fuzz/regressions/<name>/).
#
#   make test-fuzz        per harness: replay its regressions, then
#                         FUZZ_TEST_TIME (10) s of fuzzing over a copy of
#                         its seeds; fails on any crash, leak, OOM, timeout
#   make fuzz             per harness in turn, FUZZ_TIME s (default 3600)
#                         growing build/fuzz/corpus/<name>; FUZZ_RUNS=N
#                         stops each after N executions instead
#   make fuzz-<name>      one harness so (e.g. make fuzz-robot FUZZ_RUNS=1e7)
#   make fuzz-corpus      regenerate the policy seeds from real encoded
#                         policies (tests/fuzz/gen_corpus.c)

FUZZ_HARNESSES := policy robot task config servo imu pipe

.PHONY: test-fuzz fuzz fuzz-corpus $(addprefix test-fuzz-,$(FUZZ_HARNESSES)) \
        $(addprefix fuzz-,$(FUZZ_HARNESSES))

TEST_TARGETS += test-fuzz

FUZZ_BUILD := $(BUILD)/fuzz
FUZZ_CC := clang
# NL_CFLAGS as everywhere; clang accepts all of them, and the fuzzer entry
# points are declared in the harnesses, so -pedantic stays on.
FUZZ_SAN := -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=all \
            -fno-omit-frame-pointer
FUZZ_SEEDS := tests/fuzz/corpus
FUZZ_TEST_TIME := 10
FUZZ_TIME ?= 3600
FUZZ_RUNS ?=

# What each harness links besides its own source (shared/'s portable C in
# all: no file I/O module, the harnesses read from memory) and its libs.
FUZZ_INI_SRCS := firmware/fw_ini.c firmware/fw_config.c firmware/fw_robot.c
FUZZ_SRCS_policy :=
FUZZ_SRCS_robot := $(FUZZ_INI_SRCS)
FUZZ_SRCS_task := $(FUZZ_INI_SRCS)
FUZZ_SRCS_config := $(FUZZ_INI_SRCS)
FUZZ_SRCS_servo := $(FUZZ_INI_SRCS)
FUZZ_SRCS_imu := $(FUZZ_INI_SRCS) firmware/fw_safety.c
FUZZ_SRCS_pipe := firmware/i2c_pipe.c firmware/i2c.c
FUZZ_LIBS_policy :=
FUZZ_LIBS_pipe :=
FUZZ_LIBS_DEFAULT := -linih
# -max_len: inputs may grow to about twice the largest seed (the policy
# seeds ~2 KB, robot.ini ~4 KB; a pipe session's replies ~1 KB).
FUZZ_MAXLEN_DEFAULT := 8192
FUZZ_MAXLEN_pipe := 4096
FUZZ_MAXLEN_robot := 16384
# libFuzzer limits: -timeout per input (s) catches hangs, -rss_limit_mb
# catches runaway memory (the policy harness caps blocks at 64 MiB).
FUZZ_LIMITS = -rss_limit_mb=1024 -timeout=10 \
              -max_len=$(or $(FUZZ_MAXLEN_$(1)),$(FUZZ_MAXLEN_DEFAULT))
FUZZ_DICT = $(if $(wildcard tests/fuzz/dict/$(1).dict),-dict=tests/fuzz/dict/$(1).dict)
FUZZ_REGRESSIONS = $(wildcard tests/fuzz/regressions/$(1)/*)

# $(call FUZZ_HARNESS,NAME): build/fuzz/fuzz_NAME, test-fuzz-NAME and
# fuzz-NAME.  libFuzzer exits non-zero on any crash (the input saved under
# build/fuzz/artifacts/NAME/), so the recipes fail with it; the bounded run
# fuzzes a fresh copy of the seeds (the committed ones are never written).
define FUZZ_HARNESS
$(FUZZ_BUILD)/fuzz_$(1): tests/fuzz/fuzz_$(1).c $(wildcard tests/fuzz/*.h) \
                         $(FUZZ_SRCS_$(1)) $(SHARED_NOIO_SRCS) $(SHARED_HDRS) \
                         $(wildcard firmware/*.h)
	@mkdir -p $$(@D)
	@echo "  CLANG   $$@"
	$(Q)$(FUZZ_CC) $(NL_CFLAGS) -O1 -g $(FUZZ_SAN) -Ishared -Ifirmware \
	  -Itests/fuzz tests/fuzz/fuzz_$(1).c $(FUZZ_SRCS_$(1)) $(SHARED_NOIO_SRCS) \
	  $(if $(filter undefined,$(origin FUZZ_LIBS_$(1))),$(FUZZ_LIBS_DEFAULT),$(FUZZ_LIBS_$(1))) \
	  -lm -o $$@

test-fuzz-$(1): $(FUZZ_BUILD)/fuzz_$(1)
	@rm -rf $(FUZZ_BUILD)/work/$(1) && mkdir -p $(FUZZ_BUILD)/work/$(1) $(FUZZ_BUILD)/artifacts/$(1)
	@cp $(FUZZ_SEEDS)/$(1)/* $(FUZZ_BUILD)/work/$(1)/
	@: > $(FUZZ_BUILD)/test-fuzz-$(1).log
	@$(if $(call FUZZ_REGRESSIONS,$(1)),$(FUZZ_BUILD)/fuzz_$(1) $(call FUZZ_LIMITS,$(1)) \
	  $(call FUZZ_REGRESSIONS,$(1)) >> $(FUZZ_BUILD)/test-fuzz-$(1).log 2>&1 || \
	  { tail -n 40 $(FUZZ_BUILD)/test-fuzz-$(1).log >&2; \
	    echo "test-fuzz-$(1): a regression input crashes again (tests/fuzz/regressions/$(1)/)" >&2; exit 1; },true)
	@$(FUZZ_BUILD)/fuzz_$(1) $(FUZZ_BUILD)/work/$(1) -seed=1 \
	  -max_total_time=$(FUZZ_TEST_TIME) $(call FUZZ_LIMITS,$(1)) $(call FUZZ_DICT,$(1)) \
	  -artifact_prefix=$(FUZZ_BUILD)/artifacts/$(1)/ -print_final_stats=1 \
	  >> $(FUZZ_BUILD)/test-fuzz-$(1).log 2>&1 || \
	  { tail -n 60 $(FUZZ_BUILD)/test-fuzz-$(1).log >&2; \
	    echo "test-fuzz-$(1): crash; input saved in $(FUZZ_BUILD)/artifacts/$(1)/" >&2; exit 1; }
	@echo "test-fuzz-$(1): $(words $(call FUZZ_REGRESSIONS,$(1))) regression inputs, then" \
	  "$$$$(sed -n 's/^stat::number_of_executed_units: *//p' $(FUZZ_BUILD)/test-fuzz-$(1).log)" \
	  "executions in $(FUZZ_TEST_TIME) s from $$$$(ls $(FUZZ_SEEDS)/$(1) | wc -l) seeds, no crash"

fuzz-$(1): $(FUZZ_BUILD)/fuzz_$(1)
	@mkdir -p $(FUZZ_BUILD)/corpus/$(1) $(FUZZ_BUILD)/artifacts/$(1)
	$(FUZZ_BUILD)/fuzz_$(1) $(FUZZ_BUILD)/corpus/$(1) $(FUZZ_SEEDS)/$(1) \
	  -max_total_time=$(FUZZ_TIME) $(if $(FUZZ_RUNS),-runs=$(FUZZ_RUNS)) \
	  $(call FUZZ_LIMITS,$(1)) $(call FUZZ_DICT,$(1)) \
	  -artifact_prefix=$(FUZZ_BUILD)/artifacts/$(1)/ -print_final_stats=1
endef
$(foreach h,$(FUZZ_HARNESSES),$(eval $(call FUZZ_HARNESS,$(h))))

test-fuzz: $(addprefix test-fuzz-,$(FUZZ_HARNESSES))
	@echo "test-fuzz: $(words $(FUZZ_HARNESSES)) harnesses ($(FUZZ_HARNESSES)), no crash"

# One harness after the other (each is one process: the machine's cores
# stay for the rest).
fuzz:
	@$(foreach h,$(FUZZ_HARNESSES),$(MAKE) --no-print-directory fuzz-$(h) &&) true

$(FUZZ_BUILD)/gen_corpus: tests/fuzz/gen_corpus.c $(SHARED_SRCS) $(SHARED_HDRS)
	@mkdir -p $(@D)
	$(CC) $(NL_CFLAGS) $(OPT) -Ishared $< $(SHARED_SRCS) -lm -o $@

fuzz-corpus: $(FUZZ_BUILD)/gen_corpus
	@mkdir -p $(FUZZ_SEEDS)/policy
	$(FUZZ_BUILD)/gen_corpus $(FUZZ_SEEDS)/policy
	@ls -l $(FUZZ_SEEDS)/policy
