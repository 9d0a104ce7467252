# SPDX-License-Identifier: MIT
# Included by bench/bench.mk (it uses that file's peer, case and flag lists).
# ---------------------------------------------------------------------------------------------
# Phase firmware (bench/firmware/phases.c): every 6D / 9D filter through the phase sequences of
# bench/gen_inputs.py --phases, one counted region per update, for the maximum, the 99th
# percentile and the median of each phase (bench/phases.py). Built twice per target: with
# -ffp-contract=off and with -ffp-contract=fast, everything (the library, the peers, the cases)
# with the same flag, so that every float implementation is compared with the same freedom to
# fuse a*b+c. The library's own build (make cross, -std=c99) is the "off" one: ISO C mode makes
# GCC's default off; qimu's explicit fmaf() calls fuse in both.
# ---------------------------------------------------------------------------------------------
PHASE_CONTRACTS := off fast
PHASE_INPUTS    := $(BENCH_OUT)/phase_inputs.c
PHASE_JSON      := $(BENCH_OUT)/phases.json
PHASE_SRC       := bench/firmware/phases.c bench/firmware/markers.c bench/runner.c \
                   bench/cases/registry.c

$(PHASE_INPUTS): bench/gen_inputs.py
	@mkdir -p $(@D)
	$(PYTHON) bench/gen_inputs.py --phases $(PHASE_JSON) $@
$(PHASE_JSON): $(PHASE_INPUTS)

# phase_target(target, contraction)
define phase_target
PHASE_DIR_$(1)_$(2) := $(BENCH_OUT)/phase-$(2)/$(1)
$$(PHASE_DIR_$(1)_$(2))/lib/%.o: lib/src/%.c $(wildcard lib/include/qimu/*.h lib/src/*.h)
	@mkdir -p $$(@D)
	$(TCC_$(1)) $(TFLAGS_$(1)) $(LIB_WARN) $(ARM_OPT) -ffp-contract=$(2) -Ilib/include -c $$< -o $$@
$$(PHASE_DIR_$(1)_$(2))/obj/%.o: %.c $(wildcard bench/*.h bench/*/*.h ports/cortex-m/*.h lib/include/qimu/*.h) $(BENCH_STAMP)
	@mkdir -p $$(@D)
	$(TCC_$(1)) $(TFLAGS_$(1)) $$(call bench_cflags,$$<) $(ARM_OPT) -ffp-contract=$(2) $(BENCH_DEFS_$(1)) \
	    $(BENCH_INC) -Ibench/firmware -DBENCH_TARGET='"$(1)"' -c $$< -o $$@
$$(PHASE_DIR_$(1)_$(2))/obj/%.o: %.cpp $(wildcard bench/*.h) $(BENCH_STAMP)
	@mkdir -p $$(@D)
	$(TCXX_$(1)) $(TFLAGS_$(1)) $(BENCH_CXX) $(ARM_OPT) -ffp-contract=$(2) -DNDEBUG $(BENCH_DEFS_$(1)) \
	    $(BENCH_INC) -c $$< -o $$@
$$(PHASE_DIR_$(1)_$(2))/obj/%.o: %.S
	@mkdir -p $$(@D)
	$(TCC_$(1)) $(TFLAGS_$(1)) -c $$< -o $$@
$$(PHASE_DIR_$(1)_$(2))/phases.elf: \
        $(patsubst lib/src/%.c,$$(PHASE_DIR_$(1)_$(2))/lib/%.o,$(LIB_SRC)) \
        $(patsubst %,$$(PHASE_DIR_$(1)_$(2))/obj/%.o,$(basename $(PEER_SRC_$(1)) $(CASE_SRC_$(1)) \
            $(PHASE_SRC) $(STARTUP_SRC_$(1)) $(PHASE_INPUTS))) $(LDSCRIPTS_$(1))
	$$($(1)_LINK) $$(filter %.o,$$^) -lm -o $$@
PHASE_ELFS += $$(PHASE_DIR_$(1)_$(2))/phases.elf
endef
$(foreach t,$(BENCH_TARGETS),$(foreach c,$(PHASE_CONTRACTS),$(eval $(call phase_target,$(t),$(c)))))

.PHONY: bench-phases
bench-phases: $(PHASE_ELFS) $(PHASE_JSON) $(BENCH_OUT)/insn_count.so
