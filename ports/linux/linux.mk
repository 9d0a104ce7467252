# SPDX-License-Identifier: MIT
# The Linux port (ports/linux): the daemon qimud over i2c-dev and libgpiod. Included from the
# top-level Makefile.
#
#   make qimud          build/<variant>/bin/qimud against the libgpiod that pkg-config reports
#                       (GPIOD_API=1: the 1.6 API of Debian 12's libgpiod-dev; GPIOD_API=2:
#                       the 2.x API), and build/<variant>/bin/qimud-gpiod2 against libgpiod 2.x
#                       built from the C sources in the PyPI source distribution of gpiod
#                       (downloaded into build/gpiod2/, never committed)
#   make test-linux     the daemon against the emulated sensor (tests/linux/, fast)
#
# GPIOD_API overrides the choice: `make qimud GPIOD_API=2` builds qimud itself against 2.x.

LINUX_BIN     := $(OUT)/bin
QIMUD         := $(LINUX_BIN)/qimud
QIMUD_GPIOD2  := $(LINUX_BIN)/qimud-gpiod2
LINUX_WARN    := -std=gnu11 -Wall -Wextra -Werror -Wshadow -Wconversion -Wstrict-prototypes \
                 -Wmissing-prototypes
LINUX_INC     := -Ilib/include -Iports/host -Iports/sensors -Iports/linux
# The daemon: options, sensor loop and start-up in ports/linux; the trace writer, the wire
# stream and the command-line pieces come from $(LIBQIMU_HOST) (the top-level Makefile).
LINUX_SRC     := ports/linux/qimud.c ports/linux/qimud_options.c ports/linux/qimud_loop.c \
                 ports/linux/i2c_dev.c ports/linux/drdy.c
LINUX_LIBS    := $(LIBSENSORS) $(LIBQIMU_HOST) $(LIBQIMU)
LINUX_DEPS    := $(LINUX_SRC) $(wildcard ports/linux/*.h ports/host/*.h ports/sensors/*.h) \
                 $(LINUX_LIBS)

# libgpiod 2.x from the gpiod source distribution: its include/ and lib/ hold the C library.
GPIOD2_VERSION := 2.2.1
GPIOD2_SHA256  := 802dad3a89016339a231c462c6da2d56c820f5fb11519728ff86cdff0a16da96
GPIOD2_DIR     := $(BUILD)/gpiod2
GPIOD2_SRCDIR  := $(GPIOD2_DIR)/gpiod-$(GPIOD2_VERSION)
GPIOD2_LIB     := $(GPIOD2_DIR)/libgpiod.a
GPIOD2_TAR     := $(GPIOD2_DIR)/gpiod-$(GPIOD2_VERSION).tar.gz

GPIOD_SYS_VERSION := $(shell pkg-config --modversion libgpiod 2>/dev/null)
GPIOD_API ?= $(if $(GPIOD_SYS_VERSION),$(firstword $(subst ., ,$(GPIOD_SYS_VERSION))),2)
ifeq ($(filter 1 2,$(GPIOD_API)),)
$(error GPIOD_API must be 1 or 2, got '$(GPIOD_API)')
endif
GPIOD2_FLAGS := -DQIMU_GPIOD_API=2 -I$(GPIOD2_SRCDIR)/include
# qimud links the system library when it has the chosen API, else the one built here.
ifeq ($(GPIOD_API),1)
QIMUD_GPIOD := -DQIMU_GPIOD_API=1 $(shell pkg-config --cflags libgpiod 2>/dev/null)
QIMUD_LIBS  := $(shell pkg-config --libs libgpiod 2>/dev/null)
QIMUD_PRE   :=
else ifeq ($(firstword $(subst ., ,$(GPIOD_SYS_VERSION))),2)
QIMUD_GPIOD := -DQIMU_GPIOD_API=2 $(shell pkg-config --cflags libgpiod)
QIMUD_LIBS  := $(shell pkg-config --libs libgpiod)
QIMUD_PRE   :=
else
QIMUD_GPIOD := $(GPIOD2_FLAGS)
QIMUD_LIBS  := $(GPIOD2_LIB)
QIMUD_PRE   := $(GPIOD2_LIB)
endif

.PHONY: qimud gpiod2
qimud: $(QIMUD) $(QIMUD_GPIOD2)
gpiod2: $(GPIOD2_LIB)

$(GPIOD2_TAR):
	@mkdir -p $(@D)
	$(PYTHON) -m pip download --quiet gpiod==$(GPIOD2_VERSION) --no-deps --no-binary :all: -d $(@D)
	echo '$(GPIOD2_SHA256)  $@' | sha256sum -c --quiet

# The library's own version string comes with its sources (libgpiod-version.txt).
$(GPIOD2_LIB): $(GPIOD2_TAR)
	rm -rf $(GPIOD2_SRCDIR) $(GPIOD2_DIR)/obj && mkdir -p $(GPIOD2_DIR)/obj
	tar -xzf $< -C $(GPIOD2_DIR)
	for f in $(GPIOD2_SRCDIR)/lib/*.c; do \
	    $(CC) -std=gnu11 -O2 -g -D_GNU_SOURCE -w \
	        -DGPIOD_VERSION_STR="\"$$(cat $(GPIOD2_SRCDIR)/libgpiod-version.txt)\"" \
	        -I$(GPIOD2_SRCDIR)/include -I$(GPIOD2_SRCDIR)/lib -c $$f \
	        -o $(GPIOD2_DIR)/obj/$$(basename $$f .c).o || exit 1; \
	done
	$(AR) rcs $@ $(GPIOD2_DIR)/obj/*.o

$(QIMUD): $(LINUX_DEPS) $(QIMUD_PRE)
	@mkdir -p $(@D)
	$(CC) $(LINUX_WARN) $(OPT) $(LINUX_INC) $(QIMUD_GPIOD) $(LINUX_SRC) $(LINUX_LIBS) \
	    $(QIMUD_LIBS) -lm -o $@

$(QIMUD_GPIOD2): $(LINUX_DEPS) $(GPIOD2_LIB)
	@mkdir -p $(@D)
	$(CC) $(LINUX_WARN) $(OPT) $(LINUX_INC) $(GPIOD2_FLAGS) $(LINUX_SRC) $(LINUX_LIBS) \
	    $(GPIOD2_LIB) -lm -o $@

# The daemon's tests (tests/linux): both builds, against the preloaded i2c-dev emulator of
# tests/emu ($(I2CEMU_SO) of sensors.mk), with qimu-replay and the Python stream decoder as
# references.
.PHONY: test-linux
I2C_DEV_READ := $(OUT)/tests/i2c_dev_read
GPIOEMU_SO   := $(OUT)/lib/libqimu_gpioemu.so

# An emulated GPIO chip with a toggling data-ready line, for the libgpiod path of both builds.
$(GPIOEMU_SO): tests/linux/gpioemu_preload.c
	@mkdir -p $(@D)
	$(CC) $(TEST_WARN) $(OPT) -fPIC -shared $< -ldl -lpthread -o $@

$(I2C_DEV_READ): tests/linux/i2c_dev_read.c ports/linux/i2c_dev.c ports/linux/i2c_dev.h
	@mkdir -p $(@D)
	$(CC) $(LINUX_WARN) $(OPT) -Iports/sensors -Iports/linux $(filter %.c,$^) -o $@

test-linux: $(QIMUD) $(QIMUD_GPIOD2) $(REPLAY) $(I2CEMU_SO) $(GPIOEMU_SO) $(I2C_DEV_READ) \
            $(VENV)/.installed
	$(VENV)/bin/python -m pytest -q tests/linux
