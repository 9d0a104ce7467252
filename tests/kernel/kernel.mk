# SPDX-License-Identifier: MIT
# The real-kernel test (tests/kernel/, docs/kernel-test.md). Included from the top-level Makefile
# after ports/linux/linux.mk (it uses its QIMUD and QIMUD_GPIOD2).
#
#   make test-kernel    boot Debian's own kernel under qemu-system-x86_64 (TCG) with gpio-sim and
#                       an emulated MPU-6050 on an I2C adapter, run qimud inside (built against
#                       libgpiod 1.6, then 2.x), record its stream on the host with `qimu record`
#                       and check it against the trace's truth
#   make kernel-guest   only build what the guest needs (image, modules, initramfs)
#
# Everything is cached in build/kernel/: a second run only boots and checks.
# The image, the headers and the kernel source must be the same Debian version: bump KERNEL_ABI
# and KERNEL_VERSION together with the linux-headers/linux-source pins in .ci/run.

KERNEL_ABI     := 6.1.0-58
KERNEL_VERSION := 6.1.194-1
KERNEL_FLAVOUR := $(KERNEL_ABI)-amd64
KERNEL_HEADERS := /usr/src/linux-headers-$(KERNEL_FLAVOUR)
KERNEL_SOURCE  := /usr/src/linux-source-6.1.tar.xz

KT          := $(BUILD)/kernel
KT_FETCHED  := $(KT)/.fetched-$(KERNEL_VERSION)
KT_VMLINUZ  := $(KT)/image/boot/vmlinuz-$(KERNEL_FLAVOUR)
KT_KMOD     := $(KT)/image/lib/modules/$(KERNEL_FLAVOUR)/kernel
KT_GPIO_SIM := $(KT)/mod/gpio-sim/gpio-sim.ko
KT_EMU      := $(KT)/mod/mpu6050-emu/mpu6050-emu.ko
KT_FEEDER   := $(KT)/mpu6050-feeder
KT_WARN     := -std=gnu11 -Wall -Wextra -Werror -Wshadow -Wstrict-prototypes -Wmissing-prototypes

# The trace the guest plays (its first KT_DURATION seconds, in real time) and the daemon's rate.
KT_TRACE    := tests/data/rotations-rests.csv.gz
KT_DURATION := 20
KT_RATE_HZ  := 100
KT_DAEMON_ARGS := --rate $(KT_RATE_HZ)
# Guest time from the instruction count (8 ns each), idle time skipped: the sample timing the
# guest sees does not depend on how busy the host is (docs/kernel-test.md).
KT_ICOUNT   := shift=3,sleep=off
# Bound of the RMS orientation error against the truth over the evaluated samples [deg]
# (6D: the heading offset removed). Measured 0.438 (0.443 in the vanish run); qimu-replay on the
# same rows of the trace itself gives 0.438 (docs/kernel-test.md).
KT_MAX_RMS_DEG := 0.5
# qimu-replay over the recording vs the daemon's quaternions: float rounding only [deg].
KT_REPLAY_TOL_DEG := 0.01

# One run per libgpiod: qimud against Debian's libgpiod 1.6, qimud-gpiod2 against 2.x; and qimud
# (1.6) on the emulator's SMBus-only adapter, where it must fall back to SMBus I2C-block reads.
# KT_BUS_* is the transfer mode the daemon must report.
# `vanish`: qimud (1.6) while the chip drops off the bus for 0.2 s during the first rest and
# comes back powered on afresh: the daemon must re-probe and re-configure it, and go on.
KT_VARIANTS        := gpiod1 gpiod2 smbus vanish
KT_DAEMON_gpiod1   := $(QIMUD)
KT_DAEMON_gpiod2   := $(QIMUD_GPIOD2)
KT_DAEMON_smbus    := $(QIMUD)
KT_DAEMON_vanish   := $(QIMUD)
KT_LIBGPIOD_gpiod1 := libgpiod 1.
KT_LIBGPIOD_gpiod2 := libgpiod 2.
KT_LIBGPIOD_smbus  := libgpiod 1.
KT_LIBGPIOD_vanish := libgpiod 1.
KT_SMBUS_gpiod1    := 0
KT_SMBUS_gpiod2    := 0
KT_SMBUS_smbus     := 1
KT_SMBUS_vanish    := 0
KT_BUS_gpiod1      := i2c-rdwr
KT_BUS_gpiod2      := i2c-rdwr
KT_BUS_smbus       := smbus-block
KT_BUS_vanish      := i2c-rdwr
KT_FEEDER_vanish   := --vanish-at 1.0 --vanish-for 0.2

$(KT_FETCHED): tests/kernel/fetch.sh
	tests/kernel/fetch.sh $(KT) $(KERNEL_ABI) $(KERNEL_VERSION)
	touch $@

# Out-of-tree modules, built against the matching headers in a copy of their sources (kbuild
# writes next to them). MAKEFLAGS is cleared so that our command-line variables (CC=clang, ...)
# do not reach kbuild. A module whose vermagic differs from the image's would not load.
kt_kbuild = env -u MAKEFLAGS -u MFLAGS -u MAKELEVEL $(MAKE) -s -C $(KERNEL_HEADERS) M=$(abspath $(1)) modules && \
            test "$$(modinfo -F vermagic $(1)/$(2))" = "$$(modinfo -F vermagic $(KT_KMOD)/drivers/i2c/i2c-dev.ko)" || \
            { echo "$(2): vermagic differs from the image's"; exit 1; }

$(KT_GPIO_SIM): tests/kernel/gpio-sim/Kbuild tests/kernel/gpio-sim/irq_sim.c $(KT_FETCHED)
	rm -rf $(@D) && mkdir -p $(@D)
	cp tests/kernel/gpio-sim/Kbuild tests/kernel/gpio-sim/irq_sim.c $(KT)/src/drivers/gpio/gpiolib.h $(@D)/
	cp $(KT)/src/drivers/gpio/gpio-sim.c $(@D)/gpio-sim-upstream.c
	$(call kt_kbuild,$(@D),gpio-sim.ko)

$(KT_EMU): $(wildcard tests/kernel/mpu6050-emu/*) $(KT_FETCHED)
	rm -rf $(@D) && mkdir -p $(@D)
	cp tests/kernel/mpu6050-emu/* $(@D)/
	$(call kt_kbuild,$(@D),mpu6050-emu.ko)

# The feeder runs in the guest: static, so it needs no libraries there.
$(KT_FEEDER): tests/kernel/feeder.c tests/kernel/mpu6050-emu/mpu6050_emu.h ports/host/trace_csv.c \
              ports/host/trace_csv.h ports/host/numfmt.c $(KT_FETCHED)
	$(CC) $(KT_WARN) -O2 -static -Iports/host -Itests/kernel/mpu6050-emu tests/kernel/feeder.c \
	    ports/host/trace_csv.c ports/host/numfmt.c -lm -o $@

$(KT)/trace.csv: $(KT_TRACE)
	@mkdir -p $(@D)
	gzip -dc $< > $@

KT_GUEST := tests/kernel/init.sh tests/kernel/mkinitramfs.sh tests/kernel/kernel.mk $(KT_GPIO_SIM) $(KT_EMU) $(KT_FEEDER) \
            $(KT)/trace.csv

# Per variant: the initramfs with that daemon (and the shared libraries it links).
define kt_variant
$(KT)/$(1)/initramfs.cpio.gz: $(KT_GUEST) $(KT_DAEMON_$(1))
	@mkdir -p $$(@D)
	$(KT_DAEMON_$(1)) --version | grep -q '$(KT_LIBGPIOD_$(1))' || \
	    { echo "$(KT_DAEMON_$(1)) is not built against $(KT_LIBGPIOD_$(1))x"; exit 1; }
	printf '%s\n' 'DAEMON=$(notdir $(KT_DAEMON_$(1)))' 'DAEMON_ARGS="$(KT_DAEMON_ARGS)"' \
	    'DURATION=$(KT_DURATION)' 'SMBUS_ONLY=$(KT_SMBUS_$(1))' \
	    'FEEDER_ARGS="$(KT_FEEDER_$(1))"' > $$(@D)/kernel-test.env
	tests/kernel/mkinitramfs.sh $$@ --init tests/kernel/init.sh \
	    --module $(KT_KMOD)/fs/configfs/configfs.ko --module $(KT_KMOD)/drivers/i2c/i2c-dev.ko \
	    --module $(KT_GPIO_SIM) --module $(KT_EMU) --bin $(KT_FEEDER) --bin $(KT_DAEMON_$(1)) \
	    --file $(KT)/trace.csv=data/trace.csv --file $$(@D)/kernel-test.env=etc/kernel-test.env
endef
$(foreach v,$(KT_VARIANTS),$(eval $(call kt_variant,$(v))))

# One boot of the guest with VARIANT's initramfs, recorded and checked by run.py.
kt_run = echo "test-kernel: $(1): booting linux $(KERNEL_FLAVOUR) $(KERNEL_VERSION)" && \
         $(VENV)/bin/python tests/kernel/run.py --name $(1) --kernel $(KT_VMLINUZ) \
             --initrd $(KT)/$(1)/initramfs.cpio.gz --trace $(KT_TRACE) --out $(KT)/$(1) \
             --qimu $(VENV)/bin/qimu --replay $(REPLAY) --icount $(KT_ICOUNT) \
             --max-rms-deg $(KT_MAX_RMS_DEG) --replay-tol-deg $(KT_REPLAY_TOL_DEG) \
             --expect-bus $(KT_BUS_$(1)) $(if $(KT_FEEDER_$(1)),--expect-vanish)

.PHONY: kernel-guest test-kernel
kernel-guest: $(foreach v,$(KT_VARIANTS),$(KT)/$(v)/initramfs.cpio.gz)

test-kernel:
	@$(call require,qemu-system-x86_64,qemu-system-x86); $(call require,cpio,cpio); \
	 $(call require,modinfo,kmod); $(call require,file:/bin/busybox,busybox-static); \
	 $(call require,file:$(KERNEL_HEADERS)/Makefile,linux-headers-$(KERNEL_FLAVOUR)); \
	 $(call require,file:$(KERNEL_SOURCE),linux-source-6.1); \
	 $(call require,pkg:libgpiod,libgpiod-dev); \
	 $(MAKE) --no-print-directory kernel-guest $(VENV)/.installed $(REPLAY) && \
	 $(foreach v,$(KT_VARIANTS),$(call kt_run,$(v)) && ) \
	 echo "test-kernel: $(words $(KT_VARIANTS)) passed, 0 failed"
