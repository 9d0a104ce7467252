# SPDX-License-Identifier: MIT
# The wire encoder's compile-time CRC table option (lib/src/wire.c): the wire tests built and run
# once more with the 64-byte nibble table (-DQIMU_WIRE_CRC_NIBBLE_TABLE) instead of the default
# 256-entry one; the golden frames and the textbook comparison must hold for both.
WIRE_NIBBLE_DIR := $(OUT)/wire-nibble
WIRE_NIBBLE_BIN := $(WIRE_NIBBLE_DIR)/test_wire

$(WIRE_NIBBLE_BIN): tests/c/test_wire.c lib/src/wire.c lib/include/qimu/wire.h
	@mkdir -p $(@D)
	$(CC) $(LIB_WARN) $(OPT) -DQIMU_WIRE_CRC_NIBBLE_TABLE -Ilib/include -c lib/src/wire.c \
	    -o $(WIRE_NIBBLE_DIR)/wire.o
	$(CC) $(TEST_WARN) $(OPT) -Ilib/include tests/c/test_wire.c $(WIRE_NIBBLE_DIR)/wire.o \
	    -lcriterion -o $@

.PHONY: test-wire-nibble
test-wire-nibble: $(WIRE_NIBBLE_BIN)
	@$(call require,file:/usr/include/criterion/criterion.h,libcriterion-dev); $(WIRE_NIBBLE_BIN)
TEST_GROUPS += test-wire-nibble
