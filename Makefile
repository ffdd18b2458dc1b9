# needsbot: one Makefile at the root; each area adds its own targets in
# mk/<area>.mk and appends them to TEST_TARGETS / BENCH_TARGETS / CLEAN_FILES.
#
#   make train   set up, then train a quadruped gait in simulation (main job)
#   make test    every test: C core (native, ASan/UBSan, aarch64, armhf),
#                Python, firmware, tools
#   make bench   benchmarks, printed as ratios measured side by side
#   make clean   remove build products (keeps .venv and runs/)

SHELL := /bin/bash
.DEFAULT_GOAL := help

PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
PIP := $(VENV)/bin/pip
BUILD := build

CC ?= gcc
# Portable C99 for every C target; -ffp-contract=off keeps a*b+c from being
# fused into an FMA on one machine and not on another, so results are the
# same bit for bit on x86-64, aarch64 and armhf.
NL_CFLAGS := -std=c99 -pedantic -Wall -Wextra -Werror -ffp-contract=off \
             -D_POSIX_C_SOURCE=200809L
OPT ?= -O2 -g

TEST_TARGETS :=
BENCH_TARGETS :=
CLEAN_FILES := $(BUILD)

.PHONY: help test bench clean setup pyenv distclean

help:
	@echo "make train    train a quadruped gait in simulation (sets up first)"
	@echo "make test     run every test"
	@echo "make bench    run the benchmarks"
	@echo "make clean    remove build products"

# System packages (apt, as root or through sudo) for the given purpose.
setup:
	bash scripts/setup.sh test

# The Python environment: a venv with the project installed editable; the
# cffi module is rebuilt whenever a C source it compiles changes.
$(VENV)/.deps: pyproject.toml setup.py
	$(PYTHON) -m venv $(VENV)
	$(PIP) install -q --upgrade pip setuptools wheel cffi
	$(PIP) install -q -e '.[dev]'
	touch $@

CFFI_INPUTS := $(wildcard shared/*.c shared/*.h sim/native/*.c sim/native/*.h \
                 trainer/cdef/*.h) trainer/_build.py
$(VENV)/.built: $(VENV)/.deps $(CFFI_INPUTS)
	$(PIP) install -q --no-deps --no-build-isolation -e .
	touch $@

pyenv: $(VENV)/.built

include $(sort $(wildcard mk/*.mk))

# `make test` sets up first (a no-op when every package is there), so the
# README's command works on a fresh machine.
test: setup $(TEST_TARGETS)
	@echo "make test: all test groups passed ($(TEST_TARGETS))"

bench: $(BENCH_TARGETS)

clean:
	rm -rf $(CLEAN_FILES)
	find . -path ./.venv -prune -o -name '__pycache__' -type d -print0 | xargs -0 rm -rf
	rm -f trainer/_nl*.so trainer/_nl.c trainer/_nl.o
	rm -f $(VENV)/.built

distclean: clean
	rm -rf $(VENV)
