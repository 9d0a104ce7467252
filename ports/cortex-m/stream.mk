# SPDX-License-Identifier: MIT
# Included by the top-level Makefile after bench/bench.mk (ARM_CC, ARM_FLAGS_<target>, TARGETS,
# BOARD_<target>, UART_<target>, MINI_SRC, <target>_LIB_OBJ, BENCH_OUT, VENV, require).
# ---------------------------------------------------------------------------------------------
# Firmware that streams (ports/cortex-m/examples/uart_stream.c): STREAM_SAMPLES rows of
# STREAM_TRACE from row STREAM_START through cf_q30 (9D), sent over the board's UART as wire
# frames (device info, raw, orientation, status).
#   make test-stream   both boards in qemu, the UART on a pty, `qimu record` on the other end:
#                      every frame arrived, every orientation equal to the host build's
#                      (ports/cortex-m/stream_check.py)
#   make run-example   the same for one board (EXAMPLE_BOARD, default mps2-an386) with
#                      `qimu monitor` on the pty, interactive (Ctrl-C ends it), over a longer
#                      slice (EXAMPLE_SAMPLES)
# The firmware sends a sample per nominal period (SysTick), as a device would: the test's
# 600 samples take 6 s per board.
# qemu needs -semihosting-config enable=on,target=native for the firmware's end (without it,
# "qemu: fatal: Lockup"); stream_check.py passes it, and -S with `cont` once the reader is on.
# ---------------------------------------------------------------------------------------------
STREAM_TRACE   := tests/data/rotations-rests.csv.gz
STREAM_START   := 250
STREAM_SAMPLES := 600
STREAM_BUILD   := $(BUILD)/bench-stream
STREAM_OUT      = $(BENCH_OUT)/stream
EXAMPLE_BOARD  ?= mps2-an386
# The processor clocks qemu gives the boards (SysTick paces the samples): mps2-an386 25 MHz
# (Arm AN386, 3.3), the micro:bit's nRF51 16 MHz.
CPU_HZ_cortex-m4f    := 25000000
CPU_HZ_cortex-m0plus := 16000000

$(STREAM_OUT)/trace_data.c: bench/check/trace_to_c.py $(STREAM_TRACE)
	@mkdir -p $(@D)
	$(PYTHON) bench/check/trace_to_c.py --start $(STREAM_START) $@ $(STREAM_SAMPLES) $(STREAM_TRACE)

define stream_target
$(STREAM_OUT)/$(1)/uart_stream.elf: ports/cortex-m/examples/uart_stream.c ports/cortex-m/uart_common.c \
        $(UART_$(1)) $(MINI_SRC) $(STREAM_OUT)/trace_data.c bench/check/trace_check.h \
        $(wildcard ports/cortex-m/*.h) $$($(1)_LIB_OBJ)
	@mkdir -p $$(@D)
	$(ARM_CC) $(ARM_FLAGS_$(1)) $(BENCH_WARN) -Wshadow $(ARM_OPT) --specs=nano.specs \
	    -nostartfiles -Lports/cortex-m -T ports/cortex-m/$(BOARD_$(1)).ld -Wl,--gc-sections \
	    -DBOARD_CPU_HZ=$(CPU_HZ_$(1))u -Ilib/include -Iports/cortex-m -Ibench/check \
	    $$(filter %.c %.o,$$^) -lm -o $$@
endef
$(foreach t,$(TARGETS),$(eval $(call stream_target,$(t))))

STREAM_ELF = $(STREAM_BUILD)/stream/$(1)/uart_stream.elf
STREAM_RUN = $(VENV)/bin/python ports/cortex-m/stream_check.py --qimu $(VENV)/bin/qimu \
             --host $(STREAM_BUILD)/stream/host_check --trace $(STREAM_TRACE) \
             --start $(STREAM_START) --samples $(STREAM_SAMPLES)

.PHONY: stream-build test-stream run-example stream-example
stream-build:
	@$(call require,$(QEMU_ARM),qemu-system-arm); $(call require,$(ARM_CC),gcc-arm-none-eabi); \
	 $(MAKE) --no-print-directory BENCH_OUT=$(STREAM_BUILD) BENCH_PEERS=no \
	     $(foreach t,$(TARGETS),$(call STREAM_ELF,$(t))) $(STREAM_BUILD)/stream/host_check && \
	 $(MAKE) --no-print-directory venv

test-stream: stream-build
	$(STREAM_RUN) $(foreach t,$(TARGETS),--target $(BOARD_$(t))=$(call STREAM_ELF,$(t)))
TEST_GROUPS += test-stream

# run-example: a longer slice (EXAMPLE_SAMPLES, 30 s at the trace's 100 Hz), built apart.
EXAMPLE_SAMPLES ?= 3000
run-example:
	@$(MAKE) --no-print-directory stream-example STREAM_BUILD=$(BUILD)/bench-stream-example \
	    STREAM_SAMPLES=$(EXAMPLE_SAMPLES)

stream-example: stream-build
	@$(STREAM_RUN) --interactive \
	    --target $(EXAMPLE_BOARD)=$(call STREAM_ELF,$(firstword $(foreach t,$(TARGETS),$(if $(filter $(EXAMPLE_BOARD),$(BOARD_$(t))),$(t)))))
