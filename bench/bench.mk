# SPDX-License-Identifier: MIT
# Included by the top-level Makefile, which defines the toolchain, flags, TARGETS, LIB_SRC,
# ARM_FLAGS_<target>, OPT_host and require.
# ---------------------------------------------------------------------------------------------
# Benchmarks (bench/, with the Cortex-M startup in ports/cortex-m/). Everything goes to
# $(BENCH_OUT); nothing is installed.
#   make bench          fetch the peers (pip download into build/bench/peers), then measure:
#                       instructions per update on Cortex-M4F (mps2-an386) and Cortex-M0+ code
#                       (microbit) in qemu, counted by our TCG plugin; host ns and callgrind
#                       instructions; footprint; on-target replay vs host. Writes
#                       build/bench/results.json and docs/performance.md.
#   make test-budgets   our own deterministic figures against bench/budgets.json (no peers, no
#                       network, no wall-clock time), and the on-target replay check.
#   make test-target-replay   recorded traces through qimu-f32/q30 on both targets vs the host
#   make examples / test-examples   ports/cortex-m/examples (UART output), run in qemu
# Also measured by make bench: wire encoder instructions per frame (bench/cases/wire.c), the
# Python decoder's frames/s and qimu-replay's samples/s (bench/host_rates.py).
# Adding an implementation: one case list in bench/cases/ (registry.c lists it).
# ---------------------------------------------------------------------------------------------
BENCH_OUT   ?= $(BUILD)/bench
BENCH_PEERS ?= yes
ARM_CXX     := arm-none-eabi-g++
CXX_HOST    ?= g++
QEMU_ARM    := qemu-system-arm
BENCH_WARN  := -std=c99 -Wall -Wextra -Werror
BENCH_CXX   := -std=c++14 -fno-exceptions -fno-rtti -fno-threadsafe-statics -DVQF_SINGLE_PRECISION
BOARD_cortex-m4f    := mps2-an386
BOARD_cortex-m0plus := microbit
# A third target, RV32IMC (ESP32-C3, CH32V, GD32V class), soft float: Debian's
# gcc-riscv64-unknown-elf with picolibc-riscv64-unknown-elf, run on qemu-system-riscv32 -M virt
# (qemu-system-misc), startup and linker script in ports/riscv. Debian's toolchain has no C++
# standard library for it, so VQF and BasicVQF are not built there.
RV_CC        := riscv64-unknown-elf-gcc
QEMU_RV32    := qemu-system-riscv32
BENCH_TARGETS := $(TARGETS) rv32imc
# Per bench target: compiler, target flags, startup sources, link command, peers.
$(foreach t,$(TARGETS),$(eval TCC_$(t) := $(ARM_CC))$(eval TCXX_$(t) := $(ARM_CXX)) \
    $(eval TFLAGS_$(t) := $(ARM_FLAGS_$(t))) \
    $(eval STARTUP_SRC_$(t) := ports/cortex-m/startup.c ports/cortex-m/semihost.c) \
    $(eval LDSCRIPTS_$(t) := ports/cortex-m/sections.ld ports/cortex-m/$(BOARD_$(t)).ld) \
    $(eval TLINK_$(t) := --specs=nano.specs -nostartfiles -Lports/cortex-m \
                          -T ports/cortex-m/$(BOARD_$(t)).ld -Wl,--gc-sections))
TCC_rv32imc         := $(RV_CC)
TFLAGS_rv32imc      := -march=rv32imc -mabi=ilp32 --specs=picolibc.specs
STARTUP_SRC_rv32imc := ports/riscv/start.S ports/cortex-m/semihost.c
LDSCRIPTS_rv32imc   := ports/riscv/virt.ld
TLINK_rv32imc       := -nostartfiles -T ports/riscv/virt.ld -Wl,--gc-sections
PEER_DIR    := $(BUILD)/bench/peers
FUSION_DIR  := $(PEER_DIR)/imufusion/Fusion
VQF_DIR     := $(PEER_DIR)/vqf/vqf/cpp

ifeq ($(BENCH_PEERS),yes)
BENCH_FUSION := $(wildcard $(FUSION_DIR)/FusionAhrs.c)
BENCH_VQF    := $(if $(BENCH_NO_VQF),,$(wildcard $(VQF_DIR)/vqf.cpp))
endif
BENCH_DEFS_C := $(if $(wildcard lib/src/quat_f32.c),-DBENCH_HAVE_QIMU_F32) \
                $(if $(wildcard lib/src/quat_q30.c),-DBENCH_HAVE_QIMU_Q30) \
                $(if $(wildcard lib/src/cf_q30.c),-DBENCH_HAVE_QIMU_CF_Q30) \
                $(if $(wildcard lib/src/wire.c),-DBENCH_HAVE_QIMU_WIRE) \
                $(if $(wildcard lib/src/magcal_f32.c),-DBENCH_HAVE_QIMU_MAGCAL) \
                $(if $(BENCH_FUSION),-DBENCH_HAVE_FUSION)
BENCH_DEFS := $(BENCH_DEFS_C) $(if $(BENCH_VQF),-DBENCH_HAVE_VQF)
BENCH_INC  := -Ilib/include -Ibench -Ibench/peers -Ibench/check -Iports/cortex-m \
              $(if $(BENCH_FUSION),-I$(FUSION_DIR)) $(if $(BENCH_VQF),-I$(VQF_DIR))
# Peer sources (ours in bench/peers, fetched ones in build/) and the case lists that use them.
PEER_SRC   := bench/peers/madgwick.c bench/peers/mahony.c \
              $(if $(BENCH_FUSION),$(FUSION_DIR)/FusionAhrs.c $(FUSION_DIR)/FusionBias.c) \
              $(if $(BENCH_VQF),$(VQF_DIR)/vqf.cpp $(VQF_DIR)/basicvqf.cpp)
CASE_SRC   := bench/cases/qimu.c bench/cases/wire.c bench/cases/magcal.c bench/cases/peers_ref.c \
              $(if $(BENCH_FUSION),bench/cases/fusion.c) $(if $(BENCH_VQF),bench/cases/vqf.cpp)
BENCH_OWN_LISTS := qimu_f32 qimu_q30 qimu_cf_q30 qimu_wire qimu_magcal madgwick mahony
CASE_LISTS := $(BENCH_OWN_LISTS) $(if $(BENCH_FUSION),fusion) $(if $(BENCH_VQF),vqf basicvqf)
# What each target builds of the above (rv32imc: no C++, so no VQF).
$(foreach t,$(TARGETS),$(eval PEER_SRC_$(t) := $(PEER_SRC))$(eval CASE_SRC_$(t) := $(CASE_SRC)) \
    $(eval CASE_LISTS_$(t) := $(CASE_LISTS))$(eval BENCH_DEFS_$(t) := $(BENCH_DEFS)))
PEER_SRC_rv32imc   := $(filter-out %.cpp,$(PEER_SRC))
CASE_SRC_rv32imc   := $(filter-out %.cpp,$(CASE_SRC))
CASE_LISTS_rv32imc := $(filter-out vqf basicvqf,$(CASE_LISTS))
BENCH_DEFS_rv32imc := $(BENCH_DEFS_C)
BENCH_SRC  := bench/cases/registry.c bench/runner.c bench/firmware/main.c bench/firmware/markers.c
MINI_SRC   := ports/cortex-m/startup.c ports/cortex-m/semihost.c
# On-target replay check (bench/check/): the first CHECK_SAMPLES samples of each trace, converted
# into a C array at build time, through qimu-f32 and qimu-q30 (6D, 9D) on both targets and on the
# host, compared by bench/check/trace_check.py.
CHECK_TRACES  := tests/data/rotations-rests.csv.gz tests/data/fast-rotations.csv.gz \
                 tests/data/magnetic-disturbance.csv.gz
CHECK_SAMPLES := 600
CHECK_DATA    := $(BENCH_OUT)/trace_data.c
CHECK_SRC     := bench/check/trace_check.c bench/check/target_main.c
bench_obj   = $(patsubst %,$(BENCH_OUT)/$(1)/obj/%.o,$(basename $(2)))
# Objects depend on a stamp named after the configuration, so they are rebuilt when the set of
# implementations compiled in changes (for example once the peers have been fetched).
BENCH_STAMP := $(BENCH_OUT)/config-$(shell echo '$(BENCH_DEFS)' | md5sum | cut -c1-12)
# The objects of one target's tree: $(call bench_obj,TARGET-DIR,SOURCES).
$(BENCH_STAMP):
	@mkdir -p $(@D) && rm -f $(BENCH_OUT)/config-* && touch $@
# Our bench code is built with warnings as errors; fetched peer code as it comes (-w).
bench_cflags = $(if $(filter bench/% ports/%,$(1)),$(BENCH_WARN),-std=c99 -w)

$(BENCH_OUT)/inputs.c: bench/gen_inputs.py
	@mkdir -p $(@D)
	$(PYTHON) bench/gen_inputs.py $@

$(BENCH_OUT)/insn_count.so: bench/plugin/insn_count.c
	@mkdir -p $(@D)
	$(CC) -std=gnu11 -O2 -Wall -Wextra -Werror -fPIC -shared -fvisibility=hidden $< -o $@

# Per target: the library built exactly as `make cross` builds it (plus -fstack-usage, which does
# not change the code), every other source with the same target and optimisation flags. Fetched
# C++ peers (VQF) need a C++ standard library, which only the Arm toolchain has.
define bench_target
$(BENCH_OUT)/$(1)/lib/%.o: lib/src/%.c $(wildcard lib/include/qimu/*.h lib/src/*.h)
	@mkdir -p $$(@D)
	$(TCC_$(1)) $(TFLAGS_$(1)) $(LIB_WARN) $(ARM_OPT) -fstack-usage -Ilib/include -c $$< -o $$@
$(BENCH_OUT)/$(1)/obj/%.o: %.c $(wildcard bench/*.h bench/*/*.h ports/cortex-m/*.h lib/include/qimu/*.h) $(BENCH_STAMP)
	@mkdir -p $$(@D)
	$(TCC_$(1)) $(TFLAGS_$(1)) $$(call bench_cflags,$$<) $(ARM_OPT) -fstack-usage $(BENCH_DEFS_$(1)) \
	    $(BENCH_INC) -Ibench/firmware -DBENCH_TARGET='"$(1)"' -c $$< -o $$@
$(BENCH_OUT)/$(1)/obj/%.o: %.S
	@mkdir -p $$(@D)
	$(TCC_$(1)) $(TFLAGS_$(1)) -c $$< -o $$@
$(BENCH_OUT)/$(1)/obj/%.o: %.cpp $(wildcard bench/*.h) $(BENCH_STAMP)
	@mkdir -p $$(@D)
	$(TCXX_$(1)) $(TFLAGS_$(1)) $(BENCH_CXX) $(ARM_OPT) -fstack-usage -DNDEBUG $(BENCH_DEFS_$(1)) \
	    $(BENCH_INC) -c $$< -o $$@
$(BENCH_OUT)/$(1)/obj/minimal-%.o: bench/firmware/minimal.c bench/bench.h $(BENCH_STAMP)
	@mkdir -p $$(@D)
	$(TCC_$(1)) $(TFLAGS_$(1)) $(BENCH_WARN) $(ARM_OPT) $(BENCH_INC) \
	    $$(if $$(filter-out none,$$*),-DBENCH_MINIMAL_LIST=bench_cases_$$*) -c $$< -o $$@
$(1)_LIB_OBJ  := $(patsubst lib/src/%.c,$(BENCH_OUT)/$(1)/lib/%.o,$(LIB_SRC))
$(1)_CORE_OBJ := $$($(1)_LIB_OBJ) $(call bench_obj,$(1),$(PEER_SRC_$(1)) $(CASE_SRC_$(1)))
$(1)_LINK     := $(TCC_$(1)) $(TFLAGS_$(1)) $(TLINK_$(1))
$(1)_STARTUP  := $(call bench_obj,$(1),$(STARTUP_SRC_$(1)))
$(BENCH_OUT)/$(1)/bench.elf: $$($(1)_CORE_OBJ) $(call bench_obj,$(1),$(BENCH_SRC) $(BENCH_OUT)/inputs.c) \
                             $$($(1)_STARTUP) $(LDSCRIPTS_$(1))
	$$($(1)_LINK) -Wl,-Map=$$(@:.elf=.map) $$(filter %.o,$$^) -lm -o $$@
$(BENCH_OUT)/$(1)/minimal-%.elf: $(BENCH_OUT)/$(1)/obj/minimal-%.o $$($(1)_CORE_OBJ) $$($(1)_STARTUP)
	$$($(1)_LINK) $$(filter %.o,$$^) -lm -o $$@
$(BENCH_OUT)/$(1)/check.elf: $$($(1)_LIB_OBJ) $(call bench_obj,$(1),$(CHECK_SRC) $(CHECK_DATA)) \
                             $$($(1)_STARTUP)
	$$($(1)_LINK) $$(filter %.o,$$^) -lm -o $$@
endef
$(foreach t,$(BENCH_TARGETS),$(eval $(call bench_target,$(t))))

# Host: the library as `make` builds it (-O2), everything else with the same -O2.
HOST_BENCH_OBJ := $(call bench_obj,host,$(PEER_SRC) $(CASE_SRC) $(BENCH_OUT)/inputs.c \
                  bench/cases/registry.c bench/runner.c bench/host/main.c)
$(BENCH_OUT)/host/obj/%.o: %.c $(wildcard bench/*.h bench/peers/*.h lib/include/qimu/*.h) $(BENCH_STAMP)
	@mkdir -p $(@D)
	$(CC) $(call bench_cflags,$<) $(OPT_host) $(BENCH_DEFS) $(BENCH_INC) -c $< -o $@
$(BENCH_OUT)/host/obj/%.o: %.cpp $(wildcard bench/*.h) $(BENCH_STAMP)
	@mkdir -p $(@D)
	$(CXX_HOST) $(BENCH_CXX) $(OPT_host) -DNDEBUG $(BENCH_DEFS) $(BENCH_INC) -c $< -o $@
$(BENCH_OUT)/host/bench_host: $(HOST_BENCH_OBJ) $(BUILD)/host/libqimu.a
	$(if $(BENCH_VQF),$(CXX_HOST),$(CC)) $^ -lm -o $@
# The Fusion harness (qimu-replay's job with Fusion, bench/host/fusion_replay.c) for
# bench/host_rates.py, built with the same -O2.
FUSION_REPLAY := $(if $(BENCH_FUSION),$(BENCH_OUT)/host/fusion_replay)
$(BENCH_OUT)/host/fusion_replay: $(call bench_obj,host,bench/host/fusion_replay.c bench/cases/fusion.c \
                                     $(FUSION_DIR)/FusionAhrs.c $(FUSION_DIR)/FusionBias.c)
	$(CC) $^ -lm -o $@
# The replay check on the host: the library as `make` builds it, and a second build whose
# cf_f32 takes the fmaf() path the Cortex-M4F takes (FP_FAST_FMAF), to show which float
# differences come from fused multiply-add alone.
$(CHECK_DATA): bench/check/trace_to_c.py $(CHECK_TRACES)
	@mkdir -p $(@D)
	$(PYTHON) bench/check/trace_to_c.py $@ $(CHECK_SAMPLES) $(CHECK_TRACES)
CHECK_HOST_SRC := bench/check/trace_check.c bench/check/host_main.c $(CHECK_DATA)
$(BENCH_OUT)/check/host-fma/lib/%.o: lib/src/%.c $(wildcard lib/include/qimu/*.h lib/src/*.h)
	@mkdir -p $(@D)
	$(CC) $(LIB_WARN) $(OPT_host) -DFP_FAST_FMAF=1 -Ilib/include -c $< -o $@
$(BENCH_OUT)/check/host/trace_check: $(CHECK_HOST_SRC) bench/check/trace_check.h $(BUILD)/host/libqimu.a
	@mkdir -p $(@D)
	$(CC) $(BENCH_WARN) $(OPT_host) -Ilib/include -Ibench -Ibench/check $(CHECK_HOST_SRC) $(BUILD)/host/libqimu.a -lm -o $@
$(BENCH_OUT)/check/host-fma/trace_check: $(CHECK_HOST_SRC) bench/check/trace_check.h \
                                         $(patsubst lib/src/%.c,$(BENCH_OUT)/check/host-fma/lib/%.o,$(LIB_SRC))
	$(CC) $(BENCH_WARN) $(OPT_host) -Ilib/include -Ibench -Ibench/check $(filter %.c %.o,$^) -lm -o $@
CHECK_ARTIFACTS := $(BENCH_OUT)/check/host/trace_check $(BENCH_OUT)/check/host-fma/trace_check \
                   $(foreach t,$(BENCH_TARGETS),$(BENCH_OUT)/$(t)/check.elf)

include bench/phases.mk

BENCH_ARTIFACTS := $(CHECK_ARTIFACTS) $(BENCH_OUT)/insn_count.so $(BENCH_OUT)/host/bench_host \
                   $(FUSION_REPLAY) \
                   $(PHASE_ELFS) $(PHASE_JSON) \
                   $(foreach t,$(BENCH_TARGETS),$(BENCH_OUT)/$(t)/bench.elf \
                       $(foreach l,none $(CASE_LISTS_$(t)),$(BENCH_OUT)/$(t)/minimal-$(l).elf))
BENCH_RUN := $(PYTHON) bench/run.py --out $(BENCH_OUT) --lists '$(CASE_LISTS)' \
             --lib-src '$(notdir $(basename $(LIB_SRC)))'

.SECONDARY: $(foreach t,$(BENCH_TARGETS),$(foreach l,none $(CASE_LISTS_$(t)),$(BENCH_OUT)/$(t)/obj/minimal-$(l).o))
.PHONY: bench bench-build test-budgets
bench-build: $(BENCH_ARTIFACTS)

# bench/preflight.sh names every missing tool and package first (and stops only for the ones
# nothing can be measured without); optional parts it reports as not measured. Peers that cannot
# be fetched are reported as such and our own figures are still measured. The measurement is a
# second make (bench-measure), so that it sees the peers just fetched and what preflight ruled
# out: without a C++ compiler for the target or the host (BENCH_NO_VQF=yes) VQF and BasicVQF are
# neither built nor measured, and the report says why.
BENCH_NOTES := $(BENCH_OUT)/preflight.txt
HOST_RATES  := $(BENCH_OUT)/host_rates.json
BENCH_REPORT ?= docs/performance.md
.PHONY: bench-measure
bench:
	@bench/preflight.sh $(BENCH_NOTES) || exit 1; \
	 skip() { grep -q "^skip $$1 " $(BENCH_NOTES); }; \
	 bench/fetch_peers.sh $(PEER_DIR) && cat $(PEER_DIR)/status && \
	 novqf=$$(skip vqf-target || skip vqf-host && echo yes); \
	 $(MAKE) --no-print-directory bench-measure BENCH_NO_VQF=$$novqf

bench-measure:
	@skip() { grep -q "^skip $$1 " $(BENCH_NOTES); }; \
	 $(MAKE) --no-print-directory bench-build && \
	 $(PYTHON) bench/check/trace_check.py --host $(BENCH_OUT)/check/host/trace_check \
	     --host-fma $(BENCH_OUT)/check/host-fma/trace_check \
	     $(foreach t,$(BENCH_TARGETS),--target $(t)=$(BENCH_OUT)/$(t)/check.elf) \
	     --json $(BENCH_OUT)/trace_check.json || exit 1; \
	 rm -f $(HOST_RATES); \
	 if ! skip venv; then \
	     if $(MAKE) --no-print-directory venv $(REPLAY) $(WIRE_EMIT); then \
	         nice $(VENV)/bin/python bench/host_rates.py --emit $(WIRE_EMIT) --replay $(REPLAY) \
	             $(if $(FUSION_REPLAY),--fusion-harness $(FUSION_REPLAY)) \
	             --trace tests/data/rotations-rests.csv.gz --json $(HOST_RATES) || rm -f $(HOST_RATES); \
	     else echo "skip venv make venv failed (pip needs the network): the Python decoder and" \
	               "qimu-replay throughput not measured" >> $(BENCH_NOTES); fi; \
	 fi; \
	 $(BENCH_RUN) --peers $(PEER_DIR)/status --host-timing --cycles $$(skip callgrind || echo --callgrind) \
	     --trace-check $(BENCH_OUT)/trace_check.json $$([ -f $(HOST_RATES) ] && echo --host-rates $(HOST_RATES)) \
	     --skipped $(BENCH_NOTES) --report $(BENCH_REPORT) --command 'make bench'

RV32_REQUIRE = $(call require,$(RV_CC),gcc-riscv64-unknown-elf); \
    $(call require,file:/usr/lib/picolibc/riscv64-unknown-elf/picolibc.specs,picolibc-riscv64-unknown-elf); \
    $(call require,$(QEMU_RV32),qemu-system-misc)
test-budgets:
	@$(call require,$(QEMU_ARM),qemu-system-arm); $(call require,$(ARM_CC),gcc-arm-none-eabi); \
	 $(RV32_REQUIRE); \
	 $(MAKE) --no-print-directory BENCH_OUT=$(BUILD)/bench-ci BENCH_PEERS=no bench-build && \
	 $(PYTHON) bench/run.py --out $(BUILD)/bench-ci --lists '$(BENCH_OWN_LISTS)' \
	     --lib-src '$(notdir $(basename $(LIB_SRC)))' --budgets bench/budgets.json

# On-target correctness (in `make test`): the replay check of bench/check/ on both targets, and
# the example firmware. Each built in a directory of its own (CHECK_OUT, EXAMPLES_OUT), so that
# no two of make bench, test-budgets, test-target-replay and test-examples, run at once (make -j),
# build the same file.
CHECK_OUT    := $(BUILD)/bench-check
EXAMPLES_OUT := $(BUILD)/bench-examples
.PHONY: test-target-replay
test-target-replay:
	@$(call require,$(QEMU_ARM),qemu-system-arm); $(call require,$(ARM_CC),gcc-arm-none-eabi); \
	 $(RV32_REQUIRE); \
	 $(MAKE) --no-print-directory BENCH_OUT=$(CHECK_OUT) BENCH_PEERS=no \
	     $(subst $(BENCH_OUT),$(CHECK_OUT),$(CHECK_ARTIFACTS)) && \
	 $(PYTHON) bench/check/trace_check.py --host $(CHECK_OUT)/check/host/trace_check \
	     --host-fma $(CHECK_OUT)/check/host-fma/trace_check \
	     $(foreach t,$(BENCH_TARGETS),--target $(t)=$(CHECK_OUT)/$(t)/check.elf) \
	     --json $(CHECK_OUT)/trace_check.json

# Example firmware (ports/cortex-m/examples): uart_quat prints the fixed-point filter's
# orientation over the board's UART; the test runs it in qemu with the serial port in a file.
# Linked with the library objects of $(BENCH_OUT) (built exactly as `make cross` builds them).
UART_cortex-m4f    := ports/cortex-m/uart_cmsdk.c
UART_cortex-m0plus := ports/cortex-m/uart_nrf51.c
EXAMPLE_OUT        := $(BENCH_OUT)/examples
define example_target
$(EXAMPLE_OUT)/$(1)/uart_quat.elf: ports/cortex-m/examples/uart_quat.c ports/cortex-m/uart_common.c \
        $(UART_$(1)) $(MINI_SRC) $(wildcard ports/cortex-m/*.h) $$($(1)_LIB_OBJ)
	@mkdir -p $$(@D)
	$(ARM_CC) $(ARM_FLAGS_$(1)) $(BENCH_WARN) -Wconversion -Wshadow $(ARM_OPT) --specs=nano.specs \
	    -nostartfiles -Lports/cortex-m -T ports/cortex-m/$(BOARD_$(1)).ld -Wl,--gc-sections \
	    -Ilib/include -Iports/cortex-m $$(filter %.c %.o,$$^) -lm -o $$@
endef
$(foreach t,$(TARGETS),$(eval $(call example_target,$(t))))

.PHONY: examples examples-build test-examples
examples:
	@$(call require_build,$(ARM_CC),gcc-arm-none-eabi) && \
	 $(call require_build,file:$$($(ARM_CC) -print-file-name=nano.specs),libnewlib-arm-none-eabi) && \
	 $(MAKE) --no-print-directory examples-build
examples-build: $(foreach t,$(TARGETS),$(EXAMPLE_OUT)/$(t)/uart_quat.elf)

test-examples:
	@$(call require,$(QEMU_ARM),qemu-system-arm); $(call require,$(ARM_CC),gcc-arm-none-eabi); \
	 $(MAKE) --no-print-directory BENCH_OUT=$(EXAMPLES_OUT) BENCH_PEERS=no examples && \
	 $(PYTHON) bench/check/uart_example.py \
	     $(foreach t,$(TARGETS),$(t)=$(EXAMPLES_OUT)/examples/$(t)/uart_quat.elf)
