# SPDX-License-Identifier: MIT
# Sensor drivers (ports/sensors), the emulated parts (tests/emu) and their tests.
# Included from the top-level Makefile after the C-test rules.
#
#   make sensors              $(OUT)/libqimu_sensors.a (portable C99, strict warnings)
#   make i2cemu               $(OUT)/lib/libqimu_i2cemu.so, the LD_PRELOAD /dev/i2c-N emulator,
#                             and the client program its test runs
#   make test-sensors         the drivers for Cortex-M4F/M0+ and with clang (no heap, no stdio),
#                             then the preload emulator through the real open/ioctl calls
# The driver tests against the models in-process (tests/c/test_sensor_*.c) are part of the
# Criterion binary of test-c, which links the driver library and compiles tests/emu/*.c in.

SENSORS_SRC := $(wildcard ports/sensors/*.c)
SENSORS_HDR := $(wildcard ports/sensors/*.h) lib/include/qimu/conventions.h
SENSORS_OBJ := $(patsubst ports/sensors/%.c,$(OUT)/sensors/%.o,$(SENSORS_SRC))
LIBSENSORS  := $(OUT)/libqimu_sensors.a
EMU_SRC     := $(filter-out tests/emu/i2cemu_%.c,$(wildcard tests/emu/*.c))
EMU_HDR     := $(wildcard tests/emu/*.h)

.PHONY: sensors i2cemu test-sensors test-sensors-cross test-sensors-preload
sensors: $(LIBSENSORS)

$(OUT)/sensors/%.o: ports/sensors/%.c $(SENSORS_HDR)
	@mkdir -p $(@D)
	$(CC) $(LIB_WARN) $(OPT) -Ilib/include -Iports/sensors -c $< -o $@

$(LIBSENSORS): $(SENSORS_OBJ)
	$(AR) rcs $@ $^

# The Criterion binary also holds the sensor tests: the driver library, the register models and
# their include paths are added to its recipe (target-specific, so nothing else changes).
$(TEST_BIN): $(LIBSENSORS) $(EMU_SRC) $(EMU_HDR) $(SENSORS_HDR)
$(TEST_BIN): private TEST_LINK += $(EMU_SRC) $(LIBSENSORS)
$(TEST_BIN): private OPT += -Iports/sensors -Itests/emu

# Cross builds of the drivers with the library's warnings; no heap or stdio on either target.
define sensors_cross
$(BUILD)/$(1)/sensors/%.o: ports/sensors/%.c $(SENSORS_HDR)
	@mkdir -p $$(@D)
	$(ARM_CC) $(ARM_FLAGS_$(1)) $(LIB_WARN) $(ARM_OPT) -Ilib/include -Iports/sensors -c $$< -o $$@
endef
$(foreach t,$(TARGETS),$(eval $(call sensors_cross,$(t))))
SENSORS_CROSS_OBJ := $(foreach t,$(TARGETS),$(patsubst ports/sensors/%.c,$(BUILD)/$(t)/sensors/%.o,$(SENSORS_SRC)))

test-sensors-cross:
	@$(call require,$(ARM_CC),gcc-arm-none-eabi); \
	 $(MAKE) --no-print-directory $(SENSORS_CROSS_OBJ) && \
	 tests/tools/check_symbols.sh arm-none-eabi-nm $(SENSORS_CROSS_OBJ)
	@$(call require,clang,clang); \
	 $(MAKE) --no-print-directory CC=clang VARIANT=host OUT=$(BUILD)/clang sensors
	$(MAKE) --no-print-directory VARIANT=host sensors && \
	 tests/tools/check_symbols.sh nm $(patsubst ports/sensors/%.c,$(BUILD)/host/sensors/%.o,$(SENSORS_SRC))

test-sensors: test-sensors-cross

# The LD_PRELOAD i2c-dev emulator and the client its test runs (host variant only: a sanitized
# library would need its runtime preloaded first).
I2CEMU_SO     := $(OUT)/lib/libqimu_i2cemu.so
I2CEMU_CLIENT := $(OUT)/tests/i2cemu_client
I2CEMU_SRC    := tests/emu/i2cemu_preload.c $(EMU_SRC) ports/host/trace_csv.c ports/host/numfmt.c
I2CEMU_INC    := -Iports/sensors -Iports/host -Itests/emu
i2cemu: $(I2CEMU_SO) $(I2CEMU_CLIENT)

$(I2CEMU_SO): $(I2CEMU_SRC) $(EMU_HDR) $(SENSORS_HDR) ports/host/trace_csv.h
	@mkdir -p $(@D)
	$(CC) $(TEST_WARN) $(OPT) -fPIC -shared $(I2CEMU_INC) $(I2CEMU_SRC) -ldl -lpthread -lm -o $@

$(I2CEMU_CLIENT): tests/emu/i2cemu_client.c tests/emu/emu_trace.c ports/host/trace_csv.c \
                  ports/host/numfmt.c $(EMU_HDR) $(LIBSENSORS)
	@mkdir -p $(@D)
	$(CC) $(TEST_WARN) $(OPT) $(I2CEMU_INC) tests/emu/i2cemu_client.c tests/emu/emu_trace.c \
	    ports/host/trace_csv.c ports/host/numfmt.c $(LIBSENSORS) -lm -o $@

test-sensors-preload:
	$(MAKE) --no-print-directory VARIANT=host i2cemu && \
	 tests/emu/run_i2cemu_tests.sh $(BUILD)/host/lib/libqimu_i2cemu.so $(BUILD)/host/tests/i2cemu_client

test-sensors: test-sensors-preload
