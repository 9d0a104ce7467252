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
# test-arduino compiles every example for the Uno (ATmega328P) with Debian's arduino-builder
# and arduino-core-avr, as the IDE would.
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
	sed 's|@VERSION@|$(VERSION)|' ports/arduino/library.properties.in > $(ARDUINO_LIB)/library.properties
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
	 for ino in $(ARDUINO_EXAMPLES); do \
	     name=$$(basename $$ino .ino); out=$(ARDUINO_OUT)/build-$$name; \
	     rm -rf $$out && mkdir -p $$out && echo "arduino-builder $(ARDUINO_FQBN): $$name" && \
	     nice $(ARDUINO_BUILDER) -build-path $(abspath $(ARDUINO_OUT))/build-$$name \
	         $(ARDUINO_LIB)/examples/$$name/$$name.ino || exit 1; \
	 done
TEST_GROUPS += test-arduino
