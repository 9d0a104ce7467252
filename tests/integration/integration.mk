# SPDX-License-Identifier: MIT
# Included by the top-level Makefile (which defines LIB_SRC, LIBQIMU, the cross flags, PYTHON,
# VENV and require). Linking the library into other builds: C++, the README's example, CMake,
# PlatformIO and the float-free Cortex-M0+ configuration.
#   make test-cxx             every public header guarded with extern "C" and included by qimu.h;
#                             both filters from C++ (g++ and clang++) against the C build
#   make test-readme-example  README.md's "Using the library" program, compiled and run as written
#   make dist-src             build/qimu-VERSION.tar.gz: the library's source release (CMakeLists.txt,
#                             cmake/, lib/, library.json, LICENSE), what CMake and PlatformIO take
#   make test-cmake           CMakeLists.txt by add_subdirectory, FetchContent and find_package from
#                             that archive, and cross for Cortex-M4F and M0+ with cmake/*.cmake
# ---------------------------------------------------------------------------------------------
INT_OUT   := $(BUILD)/integration
CXX_FLAGS := -std=c++11 -Wall -Wextra -pedantic -Werror

# filter_run.c built as C by the Makefile: what the C++ and CMake builds must print.
FILTER_RUN_REF := $(INT_OUT)/filter_run_c.out
$(FILTER_RUN_REF): tests/integration/filter_run.c $(LIBQIMU)
	@mkdir -p $(@D)
	$(CC) -std=c99 -pedantic -Wall -Wextra -Werror -Ilib/include $< $(LIBQIMU) -lm -o $(@:.out=)
	$(@:.out=) > $@

.PHONY: test-cxx test-readme-example
test-cxx: $(FILTER_RUN_REF)
	@$(call require,g++,g++); $(call require,clang++,clang); \
	 tests/integration/check_headers.sh --self-test && \
	 mkdir -p $(INT_OUT)/cxx && \
	 for cxx in g++ clang++; do \
	     $$cxx $(CXX_FLAGS) -Ilib/include -x c++ tests/integration/filter_run.c -x none $(LIBQIMU) \
	         -lm -o $(INT_OUT)/cxx/filter_run_$$cxx || exit 1; done && \
	 for p in g++ clang++; do $(INT_OUT)/cxx/filter_run_$$p > $(INT_OUT)/cxx/$$p.out || exit 1; done && \
	 $(PYTHON) tests/integration/compare_runs.py $(FILTER_RUN_REF) $(INT_OUT)/cxx/g++.out \
	     $(INT_OUT)/cxx/clang++.out

test-readme-example: $(LIBQIMU)
	@mkdir -p $(INT_OUT)/readme && \
	 $(PYTHON) tests/integration/readme_example.py extract README.md using-the-library \
	     $(INT_OUT)/readme/example.c && \
	 $(CC) -std=c99 -pedantic -Wall -Wextra -Werror -Ilib/include $(INT_OUT)/readme/example.c \
	     $(LIBQIMU) -lm -o $(INT_OUT)/readme/example && \
	 $(INT_OUT)/readme/example > $(INT_OUT)/readme/example.out && \
	 $(PYTHON) tests/integration/readme_example.py check README.md using-the-library \
	     $(INT_OUT)/readme/example.out
TEST_GROUPS += test-cxx test-readme-example

# The source release: what a CMake or PlatformIO project takes (no tests, ports or tools).
DIST_SRC  := $(BUILD)/qimu-$(VERSION).tar.gz
DIST_FILES := CMakeLists.txt cmake lib library.json LICENSE
.PHONY: dist-src test-cmake test-cmake-cross
dist-src: $(DIST_SRC)
$(DIST_SRC): CMakeLists.txt $(wildcard cmake/* lib/*.* lib/include/qimu/*.h lib/src/*) library.json LICENSE
	tar -czf $@ --sort=name --transform 's,^,qimu-$(VERSION)/,' $(DIST_FILES)

# The three ways on the host (tests/integration/cmake_test.sh), then the cross builds; the sources
# and flags of every CMake build checked against the Makefile's (check_cmake_build.py).
CMAKE_OUT := $(INT_OUT)/cmake
test-cmake: $(DIST_SRC) $(FILTER_RUN_REF)
	@$(call require,cmake,cmake); \
	 $(PYTHON) tests/integration/readme_example.py same-as README.md cmake \
	     tests/integration/cmake/fetchcontent.cmake && \
	 tests/integration/cmake_test.sh $(CMAKE_OUT) $(DIST_SRC) $(FILTER_RUN_REF) && \
	 $(PYTHON) tests/integration/check_cmake_build.py --make-src '$(LIB_SRC)' \
	     --flags '$(LIB_WARN)' $(foreach w,subdirectory fetchcontent package,$(CMAKE_OUT)/$(w)/compile_commands.json) && \
	 $(MAKE) --no-print-directory test-cmake-cross

test-cmake-cross:
	@$(call require,$(ARM_CC),gcc-arm-none-eabi); \
	 $(MAKE) --no-print-directory cross > /dev/null && \
	 for t in $(TARGETS); do \
	     d=$(CMAKE_OUT)/cross-$$t; rm -rf $$d; \
	     cmake -S . -B $$d -DCMAKE_TOOLCHAIN_FILE=cmake/arm-none-eabi-$$t.cmake -DQIMU_STRICT_WARNINGS=ON \
	         -DCMAKE_EXPORT_COMPILE_COMMANDS=ON > $$d.log 2>&1 && cmake --build $$d >> $$d.log 2>&1 || \
	         { cat $$d.log; echo "test-cmake: the $$t cross build failed"; exit 1; }; \
	     flags="$$($(MAKE) --no-print-directory -s print-arm-flags T=$$t)"; \
	     $(PYTHON) tests/integration/check_cmake_build.py --make-src '$(LIB_SRC)' --flags "$$flags" \
	         --size-tool arm-none-eabi-size --make-objects $(BUILD)/$$t/lib \
	         --cmake-archive $$d/libqimu.a $$d/compile_commands.json || exit 1; \
	 done && \
	 tests/tools/check_symbols.sh --fixed arm-none-eabi-nm \
	     $(patsubst lib/src/%.c,$(CMAKE_OUT)/cross-cortex-m0plus/CMakeFiles/qimu.dir/lib/src/%.c.obj,$(FIXED_SRC))
print-arm-flags:
	@echo $(ARM_FLAGS_$(T)) $(ARM_OPT) $(LIB_WARN)
TEST_GROUPS += test-cmake

# PlatformIO (PyPI platformio, in a virtual environment of its own: its pins stay out of the host
# tools'). pio_pack.py runs `pio pkg pack` on library.json (its SPDX licence lookup served from
# the PyPI package license-expression instead of the network, and the licence checked against
# LICENSE and pyproject.toml), then the README's `pio pkg install --library` command, as written,
# puts the package into a project, and the installed library is built as its library.json says
# and runs the filter program.
# Not tested: `pio run`, whose platforms and toolchains come from the PlatformIO registry.
PIO_VENV := $(BUILD)/pio-venv
PIO_OUT  := $(INT_OUT)/platformio
# (no telemetry and no upgrade check: nothing of it needs the network)
PIO_ENV  := PLATFORMIO_CORE_DIR=$(abspath $(PIO_OUT))/core PLATFORMIO_SETTING_ENABLE_TELEMETRY=no \
            PLATFORMIO_DISABLE_UPGRADE_CHECK=true
$(PIO_VENV)/.installed:
	$(PYTHON) -m venv $(PIO_VENV)
	$(PIO_VENV)/bin/pip install --quiet 'platformio==6.2.0' 'license-expression==30.4.4'
	touch $@

.PHONY: pio-pack test-platformio
pio-pack: $(PIO_VENV)/.installed
	$(PIO_ENV) $(PIO_VENV)/bin/python tests/integration/pio_pack.py $(PIO_OUT)

test-platformio: $(FILTER_RUN_REF)
	@set -o pipefail; $(MAKE) --no-print-directory pio-pack | grep -v '^\*\|^- \|^If you like' && \
	 p=$(PIO_OUT)/project; rm -rf $$p && mkdir -p $$p/src && \
	 cp tests/integration/platformio/platformio.ini $$p/ && \
	 cp tests/integration/filter_run.c $$p/src/main.c && \
	 $(PYTHON) tests/integration/readme_example.py extract README.md platformio $$p/install.sh && \
	 (cd $$p && export $(PIO_ENV) PATH=$(abspath $(PIO_VENV))/bin:$$PATH \
	     QIMU_PACKAGE=$(abspath $(PIO_OUT))/qimu-$(VERSION).tar.gz && sh -e install.sh) && \
	 grep -qx "lib_deps = qimu=file://$(abspath $(PIO_OUT))/qimu-$(VERSION).tar.gz" $$p/platformio.ini || \
	     { echo "test-platformio: the README's command added no lib_deps to platformio.ini"; exit 1; }; \
	 $(PIO_VENV)/bin/python tests/integration/pio_pack.py build $$p/.pio/libdeps/native/qimu \
	     $$p/src/main.c $$p/app && \
	 $$p/app > $$p/app.out && \
	 $(PYTHON) tests/integration/compare_runs.py $(FILTER_RUN_REF) $$p/app.out
TEST_GROUPS += test-platformio

# The fixed-point filter configured with no floating point on the target: `qimu config --q30`
# (host_tools/src/qimu/config.py) emits the qimu_cf_config_q30 that qimu_cf_config_to_q30()
# computes. The firmware's configurations are committed, generated by `make config-headers`:
# the Cortex-M example's and the bench's (both at 100 Hz, BENCH_RATE_HZ).
#   make test-config-q30   the tool against the library, field by field, for defaults, eight
#                          other configurations and twelve refused ones (config_q30_test.py);
#                          the committed headers are what the tool emits now
#   make test-m0-float-free  the Cortex-M0+ example firmware and the bench's cf_q30 firmware
#                          link no __aeabi_f* / __aeabi_d* (nor other soft-float) helper
CONFIG_Q30_EXAMPLE := --q30 --sample-rate-hz 100 --name uart_quat_config
CONFIG_BENCH_HZ    := $(shell sed -n 's/^\#define BENCH_RATE_HZ \([0-9]*\)$$/\1/p' bench/bench.h)
CONFIG_Q30_BENCH   := --q30 --sample-rate-hz $(CONFIG_BENCH_HZ) --name bench_cf_q30_config
CONFIG_Q30_MEAN    := --q30 --sample-rate-hz $(CONFIG_BENCH_HZ) --rest-tau-s 8 --name bench_cf_q30_config_long_mean
CONFIG_HEADERS     := ports/cortex-m/examples/uart_quat_config.h bench/cases/cf_q30_config.h
# $(1): where to write them ("" for the tree).
write_config_headers = mkdir -p $(1)ports/cortex-m/examples $(1)bench/cases && \
    $(VENV)/bin/qimu config $(CONFIG_Q30_EXAMPLE) -o $(1)ports/cortex-m/examples/uart_quat_config.h && \
    { $(VENV)/bin/qimu config $(CONFIG_Q30_BENCH) && $(VENV)/bin/qimu config $(CONFIG_Q30_MEAN); } \
        > $(1)bench/cases/cf_q30_config.h

.PHONY: config-headers test-config-q30 test-m0-float-free
config-headers: $(VENV)/.installed
	$(call write_config_headers,)

test-config-q30: $(VENV)/.installed $(LIBQIMU)
	@$(VENV)/bin/qimu config --q30 > /dev/null && \
	 $(VENV)/bin/python tests/integration/config_q30_test.py - $(LIBQIMU) $(INT_OUT)/config && \
	 rm -rf $(INT_OUT)/config/tree && $(call write_config_headers,$(INT_OUT)/config/tree/) && \
	 for h in $(CONFIG_HEADERS); do \
	     diff -u $$h $(INT_OUT)/config/tree/$$h || { echo "test-config-q30: $$h is not what" \
	         "qimu config emits now: make config-headers"; exit 1; }; done && \
	 echo "test-config-q30: $(CONFIG_HEADERS) are what qimu config emits"

M0_OUT := $(INT_OUT)/bench
M0_ELF := $(M0_OUT)/examples/cortex-m0plus/uart_quat.elf $(M0_OUT)/cortex-m0plus/minimal-qimu_cf_q30.elf
# libgcc's soft-float helpers: the ARM EABI names and the generic ones.
SOFT_FLOAT_RE := ^__aeabi_[fd]|^__(add|sub|mul|div|neg|cmp|eq|ne|lt|le|gt|ge|un)[sd]f[23]$$|^__(fix|float)(uns)?[sd]i|^__(extend|trunc)[sd]f
test-m0-float-free:
	@$(call require,$(ARM_CC),gcc-arm-none-eabi); \
	 $(MAKE) --no-print-directory BENCH_OUT=$(M0_OUT) BENCH_PEERS=no $(M0_ELF) > /dev/null && \
	 for elf in $(M0_ELF); do \
	     found=$$(arm-none-eabi-nm $$elf | awk '{print $$NF}' | grep -E '$(SOFT_FLOAT_RE)'); \
	     if [ -n "$$found" ]; then echo "test-m0-float-free: $$elf links" $$found; exit 1; fi; \
	     echo "$$elf: no soft-float helper; $$(arm-none-eabi-size $$elf | awk 'NR == 2 {print $$1 " bytes .text, " $$2 " .data, " $$3 " .bss"}')"; \
	 done
TEST_GROUPS += test-config-q30 test-m0-float-free
# The example firmware includes its configuration (bench.mk's rule lists ports/cortex-m/*.h only).
$(foreach t,$(TARGETS),$(EXAMPLE_OUT)/$(t)/uart_quat.elf): ports/cortex-m/examples/uart_quat_config.h
