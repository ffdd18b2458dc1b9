# Robustness of the commands (issue 11): Ctrl-C anywhere, bad input files.
#
#   make test-sigint      a real SIGINT sent by pid at each landing point of
#                         train quadruped / train cartpole / compare / sweep
#                         (tests/trainer/sigint_driver.py pauses the command
#                         there), then --resume or the same command again:
#                         the same bytes as a run never stopped
#   make test-bad-input   the table of bad inputs (every file kind, every
#                         command): exit status, one line naming the file and
#                         the key, a fix, no traceback, nothing left behind

.PHONY: test-sigint test-bad-input

TEST_TARGETS += test-sigint test-bad-input

test-sigint: $(VENV)/.built
	$(PY) -m pytest tests/trainer/test_sigint_resume.py

test-bad-input: $(VENV)/.built $(BUILD)/firmware/host/needsbotd
	NEEDSBOT_FW=$(abspath $(BUILD)/firmware/host/needsbotd) \
	  $(PY) -m pytest tests/package/test_bad_input.py
