# SPDX-License-Identifier: MIT
# qimu: one Makefile, read top to bottom.
#
#   make / make lib     build/host/libqimu.a and build/host/bin/qimu-replay (with
#                       build/host/libqimu_host.a, the ports/host code it shares)
#   make demo           the main job: a recorded trace fed to an emulated IMU that qimud reads,
#                       streamed over a pty, recorded, plotted and checked against the truth
#                       (build/demo/)
#   make test           every test of the project (C and Python), every group even after a
#                       failure, then a summary of all of them; the README's test command
#   make cross          the library for Cortex-M4F and Cortex-M0+, with a size table
#   make install        headers, static library and qimu.pc under PREFIX
#   make check          cppcheck, the strict-warning build with gcc and clang, format check
#   make format         clang-format the C sources
#   make accuracy       docs/accuracy.md: every estimator on BROAD and the simulated traces
#   make accuracy-draws docs/accuracy-draws.md: the same on five more draws of each scenario
#   make accuracy-bank  docs/accuracy-bank.md: every estimator on draws of failure classes
#   make readme-figures the demo transcripts README.md quotes, rerun and rewritten
#
# Build variants (VARIANT=host|o0|asan|m32) go to build/<variant>/; `make test` runs them all.

.DEFAULT_GOAL := lib
SHELL := /bin/bash

# ---------------------------------------------------------------------------------------------
# Toolchain and flags
# ---------------------------------------------------------------------------------------------
CC      ?= cc
AR      ?= ar
PYTHON  ?= python3
PREFIX  ?= /usr/local
VARIANT ?= host
BUILD   := build
OUT     := $(BUILD)/$(VARIANT)

# Warnings are errors for lib/. Every variant and every compiler builds with these.
LIB_WARN := -std=c99 -pedantic -Wall -Wextra -Werror -Wconversion -Wdouble-promotion -Wshadow \
            -Wcast-qual -Wstrict-prototypes -Wmissing-prototypes -Wundef -Wfloat-equal
TEST_WARN := -std=gnu11 -Wall -Wextra -Werror -Wno-unused-parameter

OPT_host := -O2 -g
OPT_o0   := -O0 -g
# 32-bit x86 (Debian: gcc-multilib): the library and the filter mix only, since Criterion has no
# 32-bit build in Debian (STYLE.md's -m32 variant, where a 64-bit assumption would show).
OPT_m32  := -O2 -g -m32
# asan: AddressSanitizer and every UB check, the first report fatal. -fsanitize=undefined leaves
# out float-cast-overflow (a float outside an integer type's range cast to it), float-divide-by-
# zero and, in gcc, bounds-strict (trailing arrays too); all three are on. lib/ never divides by
# a float zero on purpose (it checks divisors and writes HUGE_VALF where it wants infinity), so a
# division by zero is a bug. clang has no bounds-strict.
ASAN_CHECKS = address,undefined,float-cast-overflow,float-divide-by-zero$(if $(CC_IS_CLANG),,$(ASAN_GCC))
ASAN_GCC    = ,bounds-strict
CC_IS_CLANG = $(shell $(CC) --version 2>/dev/null | grep -q clang && echo yes)
OPT_asan = -O1 -g -fsanitize=$(ASAN_CHECKS) -fno-sanitize-recover=all -fno-omit-frame-pointer
OPT      := $(OPT_$(VARIANT))
ifeq ($(OPT),)
$(error unknown VARIANT '$(VARIANT)': use host, o0, asan or m32)
endif

# ---------------------------------------------------------------------------------------------
# The library: every lib/src/*.c is one module with one public header in lib/include/qimu/.
# Fixed-point modules (fix*.c, *_q30.c) must not use floating point or division at all.
# The sources are listed once, in lib/sources.txt, which CMakeLists.txt reads too.
# ---------------------------------------------------------------------------------------------
LIB_SRC   := $(addprefix lib/,$(shell grep -v '^\#' lib/sources.txt))
FIXED_SRC := $(wildcard lib/src/fix*.c lib/src/*_q30.c)
LIB_OBJ   := $(patsubst lib/src/%.c,$(OUT)/lib/%.o,$(LIB_SRC))
LIBQIMU   := $(OUT)/libqimu.a
VERSION   := $(shell sed -n 's/^\#define QIMU_VERSION_STRING "\(.*\)"/\1/p' lib/include/qimu/version.h)

.PHONY: all lib
all lib: $(LIBQIMU)

$(OUT)/lib/%.o: lib/src/%.c $(wildcard lib/include/qimu/*.h lib/src/*.h) | $(OUT)/lib
	$(CC) $(LIB_WARN) $(OPT) -Ilib/include -c $< -o $@

$(LIBQIMU): $(LIB_OBJ)
	$(AR) rcs $@ $^

$(OUT)/lib $(OUT)/tests:
	mkdir -p $@

# ---------------------------------------------------------------------------------------------
# Host tools (ports/host): qimu-replay runs the filter over a trace (built by `make`).
# The rest of ports/host (trace reader and writer, wire stream, serial output, the command-line
# and filter pieces) is host-OS code shared by qimu-replay, qimud and the C tests: built once per
# variant as $(LIBQIMU_HOST), with the strict warnings of every program that links it.
# ---------------------------------------------------------------------------------------------
HOST_BIN     := $(OUT)/bin
REPLAY       := $(HOST_BIN)/qimu-replay
HOST_WARN    := -std=c99 -D_POSIX_C_SOURCE=200809L -Wall -Wextra -Werror -Wconversion -Wshadow \
                -Wstrict-prototypes -Wmissing-prototypes
HOST_LIB_SRC := $(filter-out ports/host/replay.c,$(wildcard ports/host/*.c))
HOST_LIB_OBJ := $(patsubst ports/host/%.c,$(OUT)/ports/host/%.o,$(HOST_LIB_SRC))
LIBQIMU_HOST := $(OUT)/libqimu_host.a

all lib: $(REPLAY)

$(OUT)/ports/host/%.o: ports/host/%.c $(wildcard ports/host/*.h lib/include/qimu/*.h)
	@mkdir -p $(@D)
	$(CC) $(HOST_WARN) $(OPT) -Ilib/include -Iports/host -c $< -o $@

$(LIBQIMU_HOST): $(HOST_LIB_OBJ)
	$(AR) rcs $@ $^

$(REPLAY): ports/host/replay.c $(wildcard ports/host/*.h) $(LIBQIMU_HOST) $(LIBQIMU)
	@mkdir -p $(@D)
	$(CC) $(HOST_WARN) $(OPT) -Ilib/include -Iports/host $< $(LIBQIMU_HOST) $(LIBQIMU) -lm -o $@

# ---------------------------------------------------------------------------------------------
# C tests: all of tests/c/*.c is one Criterion binary per variant, linked against libqimu.a and
# $(LIBQIMU_HOST) (the trace reader and the stream frames it tests). TEST_LINK: more sources
# and libraries of the binary (sensors.mk adds the drivers and the emulated parts).
# ---------------------------------------------------------------------------------------------
TEST_SRC  := $(wildcard tests/c/*.c)
TEST_LINK :=
TEST_BIN  := $(OUT)/tests/qimu_tests

$(TEST_BIN): $(TEST_SRC) $(wildcard tests/c/*.h ports/host/*.h) $(LIBQIMU_HOST) $(LIBQIMU) | $(OUT)/tests
	$(CC) $(TEST_WARN) $(OPT) -Ilib/include -Iports/host -Itests/c $(TEST_SRC) $(TEST_LINK) \
	    $(LIBQIMU_HOST) $(LIBQIMU) -lcriterion -lm -o $@

# Skip with a message naming the Debian package when a tool is missing; under CI=true a skip
# fails. Use as the first command of a recipe line: $(call require,COMMAND,PACKAGE); ...
# COMMAND may be pkg:MODULE for a library found by pkg-config, or file:PATH for a file.
require = tests/tools/require.sh $(1) $(2) || { [ $$? = 77 ] && exit 0; exit 1; }
# The same for a build target (make cross, make examples): a missing tool is an error naming
# the Debian package. Use as the first command of a recipe: $(call require_build,COMMAND,PACKAGE)
require_build = tests/tools/require.sh --build $(1) $(2)

# `make test` runs every group below, one after the other, each as `make GROUP` (usable alone),
# whatever the earlier groups did; then it prints which passed, failed or skipped, with their
# times and the end of each failed group's log (all logs in build/test-logs/), and fails if any
# group failed. test-kernel joins the list where tests/kernel/kernel.mk is included.
TEST_GROUPS := test-c-host test-c-o0 test-c-asan test-symbols test-clang test-cross test-install \
               test-python test-budgets test-traces fuzz test-cf-q30-traces test-target-replay \
               test-examples test-accuracy test-sensors test-linux test-readme-figures

.PHONY: test test-c test-c-host test-c-o0 test-c-asan test-c-variant test-symbols test-clang \
        test-cross test-install test-python
test:
	@MAKE='$(MAKE)' tests/tools/run_groups.sh $(BUILD)/test-logs $(TEST_GROUPS)

# The C tests in every variant (make test-c-host, test-c-o0, test-c-asan: one of them).
test-c: test-c-host test-c-o0 test-c-asan
test-c-host test-c-o0 test-c-asan: test-c-%:
	$(MAKE) --no-print-directory VARIANT=$* test-c-variant

test-c-variant:
	@$(call require,pkg:criterion,libcriterion-dev); \
	 $(MAKE) --no-print-directory $(TEST_BIN) && $(TEST_BIN) --jobs 2

# No heap and no stdio anywhere in lib/, on the host build (the checker tests itself first).
test-symbols: $(LIBQIMU)
	tests/tools/check_symbols_selftest.sh
	tests/tools/check_symbols.sh nm $(LIB_OBJ)

# lib/ builds warning-free with clang too.
test-clang:
	@$(call require,clang,clang); $(MAKE) --no-print-directory CC=clang VARIANT=host OUT=$(BUILD)/clang lib

# ---------------------------------------------------------------------------------------------
# Cross builds: Cortex-M4F (hard float) and Cortex-M0+ (no FPU), size table per object.
# ---------------------------------------------------------------------------------------------
ARM_CC   := arm-none-eabi-gcc
ARM_FLAGS_cortex-m4f    := -mcpu=cortex-m4 -mthumb -mfpu=fpv4-sp-d16 -mfloat-abi=hard
ARM_FLAGS_cortex-m0plus := -mcpu=cortex-m0plus -mthumb -mfloat-abi=soft
ARM_OPT  := -O2 -ffunction-sections -fdata-sections
TARGETS  := cortex-m4f cortex-m0plus

.PHONY: cross cross-build
cross:
	@$(call require_build,$(ARM_CC),gcc-arm-none-eabi) && $(MAKE) --no-print-directory cross-build
cross-build: $(foreach t,$(TARGETS),$(BUILD)/$(t)/libqimu.a)
	@for t in $(TARGETS); do echo "== $$t"; arm-none-eabi-size $(BUILD)/$$t/lib/*.o; done

define cross_target
$(BUILD)/$(1)/lib/%.o: lib/src/%.c $(wildcard lib/include/qimu/*.h lib/src/*.h)
	@mkdir -p $$(@D)
	$(ARM_CC) $(ARM_FLAGS_$(1)) $(LIB_WARN) $(ARM_OPT) -Ilib/include -c $$< -o $$@
$(BUILD)/$(1)/libqimu.a: $(patsubst lib/src/%.c,$(BUILD)/$(1)/lib/%.o,$(LIB_SRC))
	arm-none-eabi-ar rcs $$@ $$^
endef
$(foreach t,$(TARGETS),$(eval $(call cross_target,$(t))))

# Both targets build; no heap or stdio; the fixed-point objects for M0+ use no float at all.
test-cross:
	@$(call require,$(ARM_CC),gcc-arm-none-eabi); \
	 $(MAKE) --no-print-directory cross && \
	 tests/tools/check_symbols.sh arm-none-eabi-nm $(BUILD)/cortex-m4f/lib/*.o $(BUILD)/cortex-m0plus/lib/*.o && \
	 $(if $(FIXED_SRC),tests/tools/check_symbols.sh --fixed arm-none-eabi-nm $(patsubst lib/src/%.c,$(BUILD)/cortex-m0plus/lib/%.o,$(FIXED_SRC)),echo 'no fixed-point objects to check')

# ---------------------------------------------------------------------------------------------
# Benchmarks and on-target checks: make bench, make test-budgets (bench/bench.mk).
# ---------------------------------------------------------------------------------------------
include bench/bench.mk
# The wire tests with the encoder's nibble CRC table: make test-wire-nibble.
include tests/c/wire_variants.mk

# ---------------------------------------------------------------------------------------------
# Install: headers, static library, pkg-config file.
# ---------------------------------------------------------------------------------------------
.PHONY: install
install: $(BUILD)/host/libqimu.a
	install -d $(DESTDIR)$(PREFIX)/include/qimu $(DESTDIR)$(PREFIX)/lib/pkgconfig
	install -m 644 lib/include/qimu/*.h $(DESTDIR)$(PREFIX)/include/qimu/
	install -m 644 $(BUILD)/host/libqimu.a $(DESTDIR)$(PREFIX)/lib/
	sed -e 's|@PREFIX@|$(PREFIX)|' -e 's|@VERSION@|$(VERSION)|' lib/qimu.pc.in \
	    > $(DESTDIR)$(PREFIX)/lib/pkgconfig/qimu.pc

# A program outside the tree compiles and links against an installed qimu via pkg-config.
test-install:
	@$(call require,pkg-config,pkg-config); \
	 rm -rf $(BUILD)/install-test && \
	 $(MAKE) --no-print-directory install PREFIX=$(abspath $(BUILD)/install-test) && \
	 export PKG_CONFIG_PATH=$(abspath $(BUILD)/install-test)/lib/pkgconfig && \
	 $(CC) -std=c99 -Wall -Werror tests/install/consumer.c $$(pkg-config --cflags --libs qimu) \
	     -o $(BUILD)/install-test/consumer && \
	 $(BUILD)/install-test/consumer

# ---------------------------------------------------------------------------------------------
# Python host tools: a virtual environment in build/venv from host_tools/pyproject.toml.
# ---------------------------------------------------------------------------------------------
VENV := $(BUILD)/venv

# Every extra (peers, plot, capture) and the test tools, through host_tools/constraints.txt (the
# versions the tests need exactly); the install compiles the C extension qimu._core from lib/.
# The extension's build needs the Python headers (Debian: python3-dev).
PY_INCLUDE = $(shell $(PYTHON) -c 'import sysconfig; print(sysconfig.get_paths()["include"])')
$(VENV)/.installed: host_tools/pyproject.toml host_tools/constraints.txt host_tools/setup.py
	@test -f $(PY_INCLUDE)/Python.h || { echo "venv: $(PY_INCLUDE)/Python.h is missing: the qimu extension needs it (apt-get install python3-dev)" >&2; exit 1; }
	$(PYTHON) -m venv $(VENV)
	$(VENV)/bin/pip install --quiet --upgrade pip 'setuptools>=77'
	$(VENV)/bin/pip install --quiet -c host_tools/constraints.txt -e 'host_tools[all,test]'
	touch $@

.PHONY: venv demo
venv: $(VENV)/.installed

# The main job on the built-in default: tests/data/rotations-rests.csv.gz feeds an emulated
# MPU-6050 on /dev/i2c-N (the i2c-dev preload emulator), qimud reads it and streams into a pty,
# read back by `qimu demo`. DEMO_ARGS adds options (--source replay: qimu-replay instead).
demo: $(VENV)/.installed $(REPLAY) $(HOST_BIN)/qimud $(OUT)/lib/libqimu_i2cemu.so
	$(VENV)/bin/qimu demo --qimud $(HOST_BIN)/qimud --emulator $(OUT)/lib/libqimu_i2cemu.so \
	    --replay $(REPLAY) $(DEMO_ARGS)

# The figures README.md quotes are transcripts of `make demo` and `make demo DEMO_ARGS="--source
# replay"` (tests/tools/readme_figures.py names the commands): `make readme-figures` reruns them
# and rewrites README.md's blocks; test-readme-figures reruns them and requires the README's
# figures, each within one unit of its last printed decimal (about 1.5 minutes: the daemon demo
# runs in real time).
README_FIGURES := $(BUILD)/readme-figures

.PHONY: readme-figures test-readme-figures
readme-figures: $(VENV)/.installed
	MAKE='$(MAKE)' $(VENV)/bin/python tests/tools/readme_figures.py run $(README_FIGURES)
	$(VENV)/bin/python tests/tools/readme_figures.py update README.md $(README_FIGURES)

test-readme-figures: $(VENV)/.installed
	$(VENV)/bin/python tests/tools/readme_figures.py --self-test README.md
	MAKE='$(MAKE)' $(VENV)/bin/python tests/tools/readme_figures.py run $(README_FIGURES)
	$(VENV)/bin/python tests/tools/readme_figures.py check README.md $(README_FIGURES)

test-python: $(VENV)/.installed $(LIBQIMU) $(REPLAY)
	$(VENV)/bin/python -m pytest -q tests/python
test-python: i2cemu  # qimu capture's tests preload the /dev/i2c-N emulator (sensors.mk)
test-python: $(HOST_BIN)/qimud  # the demo test runs qimud on that emulator (linux.mk)

# ---------------------------------------------------------------------------------------------
# Simulated traces: tests/data/<scenario>.csv.gz, one per scenario of `qimu sim --list`, seed 1,
# each scenario's own preset, rates and duration. `make traces` rewrites them; test-traces
# regenerates them into build/traces and compares them with the committed files by value
# (tests/tools/compare_traces.py, which tests itself first): identical header and flags, every
# column within one unit of its last written decimal, the truth quaternion up to its sign. Not
# byte for byte: numpy's SIMD paths differ between CPUs in the last bit of some values.
# ---------------------------------------------------------------------------------------------
SIM_SCENARIOS := static-long slow-rotations fast-rotations rotations-rests translations vehicle \
                 vibration tapping magnetic-disturbance pitch-90 bias-drift-30min high-rate \
                 mag-dance mag-no-dance
SIM_SEED      := 1
TRACE_DIR     ?= tests/data

.PHONY: traces test-traces
traces: $(VENV)/.installed
	@mkdir -p $(TRACE_DIR)
	@for s in $(SIM_SCENARIOS); do \
	    $(VENV)/bin/qimu sim $$s --seed $(SIM_SEED) -o $(TRACE_DIR)/$$s.csv.gz || exit 1; done

test-traces: $(VENV)/.installed
	$(VENV)/bin/python tests/tools/compare_traces.py --self-test tests/data/rotations-rests.csv.gz
	rm -rf $(BUILD)/traces
	$(MAKE) --no-print-directory traces TRACE_DIR=$(BUILD)/traces
	$(VENV)/bin/python tests/tools/compare_traces.py $(BUILD)/traces tests/data $(SIM_SCENARIOS)

# ---------------------------------------------------------------------------------------------
# Fixed vs float filter: on every committed trace (6D and 9D) the cf_q30 orientation stays
# within CF_Q30_AGREE_DEG RMS of cf_f32 (issue target 0.1 deg; measured worst 0.003 deg).
# ---------------------------------------------------------------------------------------------
CF_Q30_AGREE_DEG := 0.1

.PHONY: test-cf-q30-traces
test-cf-q30-traces: $(REPLAY)
	$(PYTHON) tests/tools/cf_q30_agreement.py $(REPLAY) $(CF_Q30_AGREE_DEG) tests/data/*.csv.gz

# ---------------------------------------------------------------------------------------------
# Wire protocol (docs/wire-protocol.md): host programs that send and decode the stream, the
# stream tests over a real pty, and the decoder fuzzer.
# ---------------------------------------------------------------------------------------------
PORT_WARN   := -std=gnu11 -Wall -Wextra -Werror -Wshadow -Wstrict-prototypes -Wmissing-prototypes
WIRE_EMIT   := $(OUT)/qimu-wire-emit
WIRE_DECODE := $(OUT)/qimu-wire-decode

$(WIRE_EMIT): tests/tools/wire_emit.c ports/host/serial_out.h $(LIBQIMU_HOST) $(LIBQIMU)
	$(CC) $(PORT_WARN) $(OPT) -Ilib/include -Iports/host $< $(LIBQIMU_HOST) $(LIBQIMU) -lm -o $@

$(WIRE_DECODE): tests/tools/wire_decode.c $(LIBQIMU)
	$(CC) $(PORT_WARN) $(OPT) -Ilib/include $< $(LIBQIMU) -o $@

.PHONY: wire-tools fuzz
wire-tools: $(WIRE_EMIT) $(WIRE_DECODE)

# libFuzzer over the C decoder for FUZZ_SECONDS, seeded with the golden frames, then over the
# two complementary filters (tests/fuzz/fuzz_cf.c: cf_f32 against cf_q30 on the same stream)
# for FUZZ_SECONDS, each input limited to FUZZ_TIMEOUT s (a longer one is a hang). The filter
# fuzzer runs in fork mode and keeps going after a failure; every failing input, and every seed
# (fork mode leaves failing seeds out silently), is replayed and its checks printed
# (tests/fuzz/cf_figures.sh). Needs clang and its fuzzer runtime
# (Debian: libclang-rt-14-dev). make fuzz-long: FUZZ_LONG_SECONDS for the filter fuzzer (both
# filters, then the fixed point alone, which a float hang cannot stop) and MIX_LONG_EPISODES
# of the seeded mix. The mix (tests/fuzz/mix.c) runs MIX_EPISODES in make test.
FUZZ_SECONDS      ?= 30
FUZZ_TIMEOUT      ?= 10
FUZZ_LONG_SECONDS ?= 600
MIX_EPISODES      ?= 40
MIX_LONG_EPISODES ?= 2000
FUZZ_DIR     := $(BUILD)/fuzz
FUZZ_BIN     := $(FUZZ_DIR)/fuzz_wire_decoder
FUZZ_CF_BIN  := $(FUZZ_DIR)/fuzz_cf
MIX_BIN      := $(OUT)/tests/mix
FUZZ_CF_LIB  := $(filter-out lib/src/wire.c lib/src/version.c,$(LIB_SRC))
FUZZ_CF_DEPS := tests/fuzz/cf_pair.h tests/c/cf_truth_f64.h tests/c/quat_ref_f64.h \
                $(wildcard lib/include/qimu/*.h lib/src/*.h)
FUZZ_FLAGS   := -g -O1 -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=all

$(FUZZ_BIN): tests/fuzz/fuzz_wire_decoder.c lib/src/wire.c lib/include/qimu/wire.h
	@mkdir -p $(@D)
	clang -std=c99 $(FUZZ_FLAGS) -Ilib/include tests/fuzz/fuzz_wire_decoder.c lib/src/wire.c -o $@

$(FUZZ_CF_BIN): tests/fuzz/fuzz_cf.c $(FUZZ_CF_LIB) $(FUZZ_CF_DEPS)
	@mkdir -p $(@D)
	clang -std=gnu11 $(FUZZ_FLAGS) -Wall -Wextra -Werror -Ilib/include -Itests/c -Itests/fuzz \
	    tests/fuzz/fuzz_cf.c $(FUZZ_CF_LIB) -lm -o $@

$(MIX_BIN): tests/fuzz/mix.c $(FUZZ_CF_DEPS) $(LIBQIMU) | $(OUT)/tests
	$(CC) $(TEST_WARN) $(OPT) -Ilib/include -Itests/c -Itests/fuzz tests/fuzz/mix.c $(LIBQIMU) \
	    -lm -o $@

.PHONY: fuzz-wire fuzz-cf fuzz-long test-cf-mix
fuzz:
	@$(call require,clang,clang); \
	 $(call require,file:$$(clang -print-file-name=libclang_rt.fuzzer-$$(uname -m).a),libclang-rt-14-dev); \
	 rc=0; $(MAKE) --no-print-directory fuzz-wire || rc=1; \
	 $(MAKE) --no-print-directory fuzz-cf || rc=1; exit $$rc

fuzz-wire: $(FUZZ_BIN)
	@rm -rf $(FUZZ_DIR)/corpus && mkdir -p $(FUZZ_DIR)/corpus && \
	 $(PYTHON) tests/fuzz/seed_corpus.py tests/data/wire/vectors.txt $(FUZZ_DIR)/corpus && \
	 echo "fuzz: wire decoder, $(FUZZ_SECONDS) s" && \
	 $(FUZZ_BIN) -max_total_time=$(FUZZ_SECONDS) -max_len=2048 -print_final_stats=1 \
	     -artifact_prefix=$(FUZZ_DIR)/ \
	     $(FUZZ_DIR)/corpus 2> $(FUZZ_DIR)/fuzz.log; rc=$$?; \
	 grep -E '^(stat::number_of_executed_units|stat::peak_rss_mb)|ERROR|SUMMARY' $(FUZZ_DIR)/fuzz.log; \
	 exit $$rc

# One filter fuzzer run: FUZZ_CF_SECONDS, FUZZ_CF_ONLY (empty, f32 or q30), FUZZ_CF_RUN (a name).
FUZZ_CF_SECONDS ?= $(FUZZ_SECONDS)
FUZZ_CF_RUN     ?= cf
fuzz-cf: $(FUZZ_CF_BIN)
	@d=$(FUZZ_DIR)/$(FUZZ_CF_RUN); rm -rf $$d && mkdir -p $$d/corpus $$d/seeds $$d/artifacts && \
	 $(PYTHON) tests/fuzz/seed_cf.py $$d/seeds && \
	 echo "fuzz: cf_f32 vs cf_q30$(if $(FUZZ_CF_ONLY), ($(FUZZ_CF_ONLY) alone)), $(FUZZ_CF_SECONDS) s, $(FUZZ_TIMEOUT) s per input" && \
	 QIMU_FUZZ_CF_ONLY=$(FUZZ_CF_ONLY) $(FUZZ_CF_BIN) -fork=1 -ignore_crashes=1 -ignore_timeouts=1 \
	     -ignore_ooms=1 -max_total_time=$(FUZZ_CF_SECONDS) -timeout=$(FUZZ_TIMEOUT) -max_len=4096 \
	     -artifact_prefix=$$d/artifacts/ $$d/corpus $$d/seeds > $$d/fuzz.log 2>&1; \
	 QIMU_FUZZ_CF_ONLY=$(FUZZ_CF_ONLY) tests/fuzz/cf_figures.sh $(FUZZ_CF_BIN) $$d $(FUZZ_TIMEOUT)

test-cf-mix: $(MIX_BIN)
	$(MIX_BIN) $(MIX_EPISODES)
TEST_GROUPS += test-cf-mix

# Both filters built for 32-bit x86 through the same mix (VARIANT=m32).
.PHONY: test-m32
test-m32:
	@$(call require,file:/usr/lib32/libc.so,gcc-multilib); \
	 $(MAKE) --no-print-directory VARIANT=m32 test-cf-mix
TEST_GROUPS += test-m32

fuzz-long:
	@rc=0; $(MAKE) --no-print-directory fuzz-cf FUZZ_CF_SECONDS=$(FUZZ_LONG_SECONDS) FUZZ_CF_RUN=cf-long || rc=1; \
	 $(MAKE) --no-print-directory fuzz-cf FUZZ_CF_SECONDS=$(FUZZ_LONG_SECONDS) FUZZ_CF_RUN=cf-long-q30 \
	     FUZZ_CF_ONLY=q30 || rc=1; \
	 $(MAKE) --no-print-directory test-cf-mix MIX_EPISODES=$(MIX_LONG_EPISODES) || rc=1; exit $$rc

# The Python tests drive the stream through these programs (tests/python/test_wire_*.py).
test-python: $(WIRE_EMIT) $(WIRE_DECODE)

# ---------------------------------------------------------------------------------------------
# Accuracy report: docs/accuracy.md is generated, never edited by hand. It runs every estimator
# on BROAD (../shared/datasets/broad, beside the repository) and on the committed traces of
# tests/data; about 15 minutes of CPU, so two parallel jobs at low priority.
# ---------------------------------------------------------------------------------------------
BROAD_DIR        := ../shared/datasets/broad
ACCURACY_TRACES  := $(BROAD_DIR) $(wildcard tests/data/*.csv.gz)
ACCURACY_OUT     := $(BUILD)/accuracy

.PHONY: accuracy
accuracy: $(VENV)/.installed $(REPLAY)
	@test -d $(BROAD_DIR) || { echo "accuracy: $(BROAD_DIR) is missing"; exit 1; }
	mkdir -p $(ACCURACY_OUT)
	nice $(VENV)/bin/qimu eval -j 2 --markdown docs/accuracy.md --json $(ACCURACY_OUT)/accuracy.json \
	    --plot $(ACCURACY_OUT)/plots $(ACCURACY_TRACES)

include tests/accuracy/accuracy.mk
# The scenario bank of failure classes: make accuracy-bank (docs/accuracy-bank.md).
include tests/accuracy/bank.mk
# The Python bindings of lib/ rebuilt with it; make bench-python (samples/s vs qimu-replay).
include host_tools/python.mk
include ports/sensors/sensors.mk
# The Linux daemon qimud (i2c-dev, libgpiod): make qimud, make test-linux.
include ports/linux/linux.mk
# The Arduino library (make arduino) and the ATmega328P runs in simavr: ports/arduino/arduino.mk.
include ports/arduino/arduino.mk
# Firmware that streams wire frames from qemu over a pty (make test-stream, make run-example).
include ports/cortex-m/stream.mk
# The real-kernel test (qemu, gpio-sim, an emulated MPU-6050, qimud inside): make test-kernel.
include tests/kernel/kernel.mk
TEST_GROUPS += test-kernel
# Linking qimu into other builds (C++, CMake, PlatformIO, the float-free M0+ configuration).
include tests/integration/integration.mk
# qimu view, the live 3D view in the browser, in headless Chromium: make test-view.
include tests/view/view.mk
# Magnetometer calibration: qimu-magcal-run, make test-magcal (docs/magcal.md).
include magcal.mk

# ---------------------------------------------------------------------------------------------
# Static analysis and formatting
# ---------------------------------------------------------------------------------------------
C_FORMAT_SRC := $(wildcard lib/src/*.c lib/src/*.h lib/include/qimu/*.h tests/c/*.c tests/c/*.h ports/host/*.c ports/host/*.h)

.PHONY: check format
check:
	@$(call require,cppcheck,cppcheck); \
	 cppcheck --quiet --error-exitcode=1 --enable=warning,performance,portability \
	     --std=c99 --inline-suppr -Ilib/include lib/src
	$(MAKE) --no-print-directory CC=gcc VARIANT=host OUT=$(BUILD)/check-gcc lib
	$(MAKE) --no-print-directory test-clang
	@$(call require,clang-format,clang-format); clang-format --dry-run --Werror $(C_FORMAT_SRC)

format:
	clang-format -i $(C_FORMAT_SRC)

.PHONY: clean
clean:
	rm -rf $(BUILD)
