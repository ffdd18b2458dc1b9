# Python binding of the core (trainer/nl.py over the cffi module trainer._nl):
# its tests, and the cffi-vs-pure-Python speed comparison.
#   make test-python-core   pytest of trainer.nl and of the pure-Python
#                           reference agreeing with the C core decision by decision
#   make bench-cffi         steps/s of a Python loop driving the C agent through
#                           cffi vs the pure-Python reference, side by side

.PHONY: test-python-core bench-cffi

TEST_TARGETS += test-python-core
BENCH_TARGETS += bench-cffi

test-python-core: $(VENV)/.built
	$(PY) -m pytest tests/trainer/test_nl.py tests/trainer/test_reference.py

bench-cffi: $(VENV)/.built
	$(PY) bench/bench_cffi.py
