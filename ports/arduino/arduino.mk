# SPDX-License-Identifier: MIT
# Included by the top-level Makefile (it defines BUILD, LIB_SRC, VERSION, PYTHON, require).
# ---------------------------------------------------------------------------------------------
# Arduino library: `make arduino` lays out build/arduino/qimu/ as the Arduino library
# specification (1.5 format) wants it, and zips it (build/arduino/qimu-VERSION.zip, for the
# IDE's "Add .ZIP Library"):
#   library.properties     from ports/arduino/library.properties.in
#   src/qimu.h             the entry header a sketch includes (ports/arduino/qimu.h)
#   src/qimu/*.h           the public headers, as #include "qimu/..." expects them
#   src/*.c, src/*.h       lib/src as it is (the private headers beside the sources)
#   examples/NAME/NAME.ino ports/arduino/examples
# test-arduino compiles every example, and the sketch in README.md's "Use it in your firmware"
# (the block after its arduino-snippet marker), for the Uno (ATmega328P) with Debian's
# arduino-builder and arduino-core-avr, as the IDE would, then runs the MPU6050 example in
# simavr against an emulated MPU-6050 (test-arduino-run, below).
#
# Debian's AVR core 1.8.7 does not build with Debian's avr-gcc 5.4 as is: WString.cpp sizes a
# buffer with DECIMAL_DIG, and gcc 5's <float.h> defines DECIMAL_DIG for C99 only (the C++11
# condition came with gcc 6), so in C++ the name is undeclared and the array size not constant
# ("size of array 'buf' is not an integral constant-expression"). One build property supplies
# it from the compiler's own value, __DECIMAL_DIG__: ARDUINO_PREFS below (also what to put in
# the IDE's platform.local.txt: compiler.cpp.extra_flags=-DDECIMAL_DIG=__DECIMAL_DIG__).
# ---------------------------------------------------------------------------------------------
ARDUINO_OUT      := $(BUILD)/arduino
ARDUINO_LIB      := $(ARDUINO_OUT)/qimu
ARDUINO_ZIP      := $(ARDUINO_OUT)/qimu-$(VERSION).zip
ARDUINO_EXAMPLES := $(wildcard ports/arduino/examples/*/*.ino)
ARDUINO_HW       := /usr/share/arduino/hardware
ARDUINO_FQBN     ?= arduino:avr:uno
# library.properties' url (required by the specification): the project's home page, which this
# tree does not name; set it for a release (make arduino ARDUINO_URL=...).
ARDUINO_URL      ?= https://example.invalid/qimu
ARDUINO_PREFS    := compiler.cpp.extra_flags=-DDECIMAL_DIG=__DECIMAL_DIG__
ARDUINO_BUILDER   = arduino-builder -hardware $(ARDUINO_HW) -hardware /usr/share/arduino-builder \
                    -tools /usr/bin -libraries $(abspath $(ARDUINO_OUT)) -fqbn $(ARDUINO_FQBN) \
                    -prefs '$(ARDUINO_PREFS)' -warnings default

.PHONY: arduino test-arduino
arduino: $(ARDUINO_ZIP)

$(ARDUINO_ZIP): ports/arduino/arduino.mk ports/arduino/library.properties.in ports/arduino/qimu.h \
                $(LIB_SRC) $(wildcard lib/src/*.h lib/include/qimu/*.h) $(ARDUINO_EXAMPLES) LICENSE
	rm -rf $(ARDUINO_LIB) $@
	mkdir -p $(ARDUINO_LIB)/src/qimu $(ARDUINO_LIB)/examples
	sed -e 's|@VERSION@|$(VERSION)|' -e 's|@URL@|$(ARDUINO_URL)|' ports/arduino/library.properties.in \
	    > $(ARDUINO_LIB)/library.properties
	cp LICENSE $(ARDUINO_LIB)/
	cp ports/arduino/qimu.h $(LIB_SRC) $(wildcard lib/src/*.h) $(ARDUINO_LIB)/src/
	cp lib/include/qimu/*.h $(ARDUINO_LIB)/src/qimu/
	cp -r ports/arduino/examples/. $(ARDUINO_LIB)/examples/
	cd $(ARDUINO_OUT) && $(PYTHON) -m zipfile -c $(notdir $@) qimu

# Every example, each in a build directory of its own; the zip must hold the laid-out tree.
test-arduino:
	@$(call require,arduino-builder,arduino-builder); $(call require,avr-gcc,gcc-avr); \
	 $(call require,file:$(ARDUINO_HW)/arduino/avr/platform.txt,arduino-core-avr); \
	 $(call require,file:/usr/lib/avr/include/avr/io.h,avr-libc); \
	 $(MAKE) --no-print-directory arduino && \
	 $(PYTHON) ports/arduino/check_zip.py $(ARDUINO_ZIP) $(ARDUINO_LIB) && \
	 rm -rf $(ARDUINO_OUT)/readme && mkdir -p $(ARDUINO_OUT)/readme && \
	 sed -n '/^<!-- arduino-snippet/,/^```$$/p' README.md | sed '1,2d;$$d' > $(ARDUINO_OUT)/readme/readme.ino && \
	 test -s $(ARDUINO_OUT)/readme/readme.ino || { echo "README.md has no arduino-snippet block"; exit 1; }; \
	 for ino in $(ARDUINO_LIB)/examples/*/*.ino $(ARDUINO_OUT)/readme/readme.ino; do \
	     name=$$(basename $$ino .ino); out=$(abspath $(ARDUINO_OUT))/build-$$name; \
	     rm -rf $$out && mkdir -p $$out && echo "arduino-builder $(ARDUINO_FQBN): $$ino" && \
	     nice $(ARDUINO_BUILDER) -build-path $$out $$ino || exit 1; \
	 done && \
	 $(MAKE) --no-print-directory test-arduino-run
TEST_GROUPS += test-arduino


# ---------------------------------------------------------------------------------------------
# The filter on the ATmega328P, in simavr (cycle-exact; Debian's libsimavr, driven by
# ports/arduino/sim/simavr_run.c). AVR_SAMPLES rows of AVR_TRACE from row AVR_START (rest, then
# the first rotations; the magnetometer at 50 Hz) go into flash (PROGMEM) through
# bench/check/trace_to_c.py; ports/arduino/sim/avr_replay.c runs one filter over them per
# firmware, and avr_check.py compares every step with the host build of bench/check (fixed
# point bit for bit, float within AVR_F32_TOL_RAD) and reports flash, RAM and cycles per update.
#   make test-avr     qimu cf_f32 and cf_q30, 6D and 9D (in make test)
#   make bench-avr    the same beside x-io Fusion (fetched as make bench fetches it) and
#                     docs/avr-performance.md, generated from the figures
# cf_q30 does not fit the ATmega328P's 32 KB of flash (avr-gcc lowers its 64-bit products to
# library calls and long inline sequences), and cf_f32 beside the 200 rows of the replay
# firmware no longer does either (the float update's inlined rest path and first update: +3.9 KB
# of soft-float calls; the filter alone still fits, as test-arduino's Uno sketches show): both
# run on the ATmega1284P, the same AVR core with the same instruction timings (16-bit program
# counter) and 128 KB, so their cycles are the 328P's; the report says so. Fusion and the empty
# firmware run on the ATmega328P.
# The library is built with LIB_WARN except -Wdouble-promotion: avr-libc's float functions are
# macros for the double ones, and double is IEEE single on AVR (no promotion happens).
# ---------------------------------------------------------------------------------------------
AVR_OUT      := $(BUILD)/avr
AVR_CC       := avr-gcc
AVR_OPT      := -Os -ffunction-sections -fdata-sections
AVR_LIB_WARN := $(filter-out -Wdouble-promotion,$(LIB_WARN))
AVR_TRACE    := tests/data/rotations-rests.csv.gz
AVR_START    := 250
AVR_SAMPLES  := 200
AVR_DATA     := $(AVR_OUT)/trace_data.c
SIMAVR_RUN   := $(AVR_OUT)/simavr_run
AVR_HOST     := $(AVR_OUT)/host_check
AVR_MODES    := 6d 9d
AVR_OWN      := none f32 q30
AVR_IMPL_none := 0
AVR_IMPL_f32  := 1
AVR_IMPL_q30  := 2
AVR_IMPL_fusion := 3
AVR_MCU_none   := atmega328p
AVR_MCU_f32    := atmega1284p
AVR_MCU_q30    := atmega1284p
AVR_MCU_fusion := atmega328p
AVR_NAME_none   := none
AVR_NAME_f32    := qimu-f32
AVR_NAME_q30    := qimu-q30
AVR_NAME_fusion := fusion
AVR_FUSION_SRC := $(FUSION_DIR)/FusionAhrs.c $(FUSION_DIR)/FusionBias.c
AVR_FW_DEPS    := ports/arduino/sim/avr_replay.c bench/check/trace_check.h bench/cases/fusion.c \
                  $(wildcard lib/include/qimu/*.h)

$(AVR_DATA): bench/check/trace_to_c.py $(AVR_TRACE)
	@mkdir -p $(@D)
	$(PYTHON) bench/check/trace_to_c.py --start $(AVR_START) $@ $(AVR_SAMPLES) $(AVR_TRACE)

$(SIMAVR_RUN): ports/arduino/sim/simavr_run.c
	@mkdir -p $(@D)
	$(CC) -std=gnu11 -O2 -Wall -Wextra -Werror $< -lsimavr -o $@

# The host build of bench/check over the samples of a DIR/trace_data.c, for the comparisons
# here and in ports/cortex-m/stream.mk.
%/host_check: bench/check/trace_check.c bench/check/host_main.c bench/check/trace_check.h \
              %/trace_data.c $(BUILD)/host/libqimu.a
	$(CC) $(BENCH_WARN) $(OPT_host) -Ilib/include -Ibench -Ibench/check $(filter %.c,$^) \
	    $(BUILD)/host/libqimu.a -lm -o $@

# The library per part (both avr5: the code is the same, built apart for clarity), and Fusion.
define avr_mcu
$(AVR_OUT)/$(1)/lib/%.o: lib/src/%.c $(wildcard lib/include/qimu/*.h lib/src/*.h)
	@mkdir -p $$(@D)
	$(AVR_CC) -mmcu=$(1) $(AVR_LIB_WARN) $(AVR_OPT) -Ilib/include -c $$< -o $$@
$(AVR_OUT)/$(1)/fusion/%.o: $(FUSION_DIR)/%.c
	@mkdir -p $$(@D)
	$(AVR_CC) -mmcu=$(1) -std=c99 -w $(AVR_OPT) -I$(FUSION_DIR) -c $$< -o $$@
endef
$(foreach m,atmega328p atmega1284p,$(eval $(call avr_mcu,$(m))))

# One replay and one footprint firmware per implementation and mode.
define avr_firmware
$(1)_AVR_OBJ := $(patsubst lib/src/%.c,$(AVR_OUT)/$(AVR_MCU_$(1))/lib/%.o,$(LIB_SRC)) \
                $(if $(filter fusion,$(1)),$(patsubst $(FUSION_DIR)/%.c,$(AVR_OUT)/$(AVR_MCU_$(1))/fusion/%.o,$(AVR_FUSION_SRC)))
$(1)_AVR_CFLAGS = -mmcu=$(AVR_MCU_$(1)) -std=gnu99 -Wall -Wextra -Werror $(AVR_OPT) \
                  -DAVR_IMPL=$(AVR_IMPL_$(1)) -Ilib/include -Ibench/check $(if $(filter fusion,$(1)),-Ibench -I$(FUSION_DIR))
$(AVR_OUT)/replay-$(1)-%.elf: $(AVR_FW_DEPS) $(AVR_DATA) $$($(1)_AVR_OBJ)
	$(AVR_CC) $$($(1)_AVR_CFLAGS) -DAVR_9D=$$(if $$(filter 9d,$$*),1,0) -DAVR_FOOTPRINT=0 \
	    -DTRACE_CHECK_ROM=PROGMEM -include avr/pgmspace.h ports/arduino/sim/avr_replay.c $(AVR_DATA) \
	    $$($(1)_AVR_OBJ) -Wl,--gc-sections -lm -o $$@
$(AVR_OUT)/footprint-$(1)-%.elf: $(AVR_FW_DEPS) $$($(1)_AVR_OBJ)
	$(AVR_CC) $$($(1)_AVR_CFLAGS) -DAVR_9D=$$(if $$(filter 9d,$$*),1,0) -DAVR_FOOTPRINT=1 \
	    ports/arduino/sim/avr_replay.c $$($(1)_AVR_OBJ) -Wl,--gc-sections -lm -o $$@
endef
$(foreach i,none f32 q30 fusion,$(eval $(call avr_firmware,$(i))))
.SECONDARY: $(foreach i,none f32 q30 fusion,$($(i)_AVR_OBJ))

avr_elves = $(foreach i,$(1),$(foreach m,$(AVR_MODES),$(AVR_OUT)/replay-$(i)-$(m).elf $(AVR_OUT)/footprint-$(i)-$(m).elf))
avr_args  = $(foreach i,$(1),$(foreach m,$(AVR_MODES),--run $(AVR_NAME_$(i)) $(m) $(AVR_MCU_$(i)) \
                $(AVR_OUT)/replay-$(i)-$(m).elf $(AVR_OUT)/footprint-$(i)-$(m).elf))
AVR_CHECK = $(PYTHON) ports/arduino/sim/avr_check.py --harness $(SIMAVR_RUN) --host $(AVR_HOST) \
            --trace '$(notdir $(AVR_TRACE)) rows $(AVR_START)-$(shell echo $$(($(AVR_START) + $(AVR_SAMPLES) - 1)))'

.PHONY: test-avr bench-avr bench-avr-measure
test-avr:
	@$(call require,$(AVR_CC),gcc-avr); $(call require,file:/usr/lib/avr/include/avr/io.h,avr-libc); \
	 $(call require,file:/usr/include/simavr/sim_avr.h,libsimavr-dev); \
	 $(MAKE) --no-print-directory $(SIMAVR_RUN) $(AVR_HOST) $(call avr_elves,$(AVR_OWN)) && \
	 $(AVR_CHECK) $(call avr_args,$(AVR_OWN)) --json $(AVR_OUT)/avr.json
TEST_GROUPS += test-avr

AVR_REPORT ?= docs/avr-performance.md
bench-avr:
	@$(call require,$(AVR_CC),gcc-avr); $(call require,file:/usr/lib/avr/include/avr/io.h,avr-libc); \
	 $(call require,file:/usr/include/simavr/sim_avr.h,libsimavr-dev); \
	 bench/fetch_peers.sh $(PEER_DIR) && grep -q '^imufusion ok' $(PEER_DIR)/status || \
	     { echo "bench-avr: x-io Fusion could not be fetched ($(PEER_DIR)/status)"; exit 1; }; \
	 $(MAKE) --no-print-directory bench-avr-measure

bench-avr-measure: $(SIMAVR_RUN) $(AVR_HOST) $(call avr_elves,$(AVR_OWN) fusion)
	$(AVR_CHECK) $(call avr_args,$(AVR_OWN) fusion) --json $(AVR_OUT)/avr.json \
	    --markdown $(AVR_REPORT) --command 'make bench-avr'

# The MPU6050 example run on the simulated Uno against an emulated MPU-6050 (simavr's TWI; the
# part served SKETCH_SAMPLES rows of AVR_TRACE from row AVR_START), in its text build and in
# its wire build (-DQIMU_STREAM_WIRE=true), both compared with qimu-replay
# (ports/arduino/sim/sketch_check.py).
SKETCH_SAMPLES := 400
SIMAVR_MPU     := $(AVR_OUT)/simavr_mpu6050
SKETCH_WIRE    := $(abspath $(ARDUINO_OUT))/build-MPU6050-wire

$(SIMAVR_MPU): ports/arduino/sim/simavr_mpu6050.c
	@mkdir -p $(@D)
	$(CC) -std=gnu11 -O2 -Wall -Wextra -Werror $< -lsimavr -o $@

.PHONY: test-arduino-run
test-arduino-run: $(SIMAVR_MPU) $(REPLAY)
	@$(call require,file:/usr/include/simavr/sim_avr.h,libsimavr-dev); \
	 rm -rf $(SKETCH_WIRE) $(ARDUINO_OUT)/sketch-run && mkdir -p $(SKETCH_WIRE) $(ARDUINO_OUT)/sketch-run && \
	 echo "arduino-builder $(ARDUINO_FQBN): MPU6050 with QIMU_STREAM_WIRE=true" && \
	 nice $(subst $(ARDUINO_PREFS),$(ARDUINO_PREFS) -DQIMU_STREAM_WIRE=true,$(ARDUINO_BUILDER)) \
	     -build-path $(SKETCH_WIRE) $(ARDUINO_LIB)/examples/MPU6050/MPU6050.ino && \
	 PYTHONPATH=host_tools/src $(PYTHON) ports/arduino/sim/sketch_check.py --harness $(SIMAVR_MPU) \
	     --replay $(REPLAY) --wire-elf $(SKETCH_WIRE)/MPU6050.ino.elf \
	     --text-elf $(abspath $(ARDUINO_OUT))/build-MPU6050/MPU6050.ino.elf --trace $(AVR_TRACE) \
	     --start $(AVR_START) --samples $(SKETCH_SAMPLES) --tmp $(ARDUINO_OUT)/sketch-run
