# SPDX-License-Identifier: MIT
# Included by the top-level Makefile (which defines LIB_SRC, LIBQIMU, the cross flags, PYTHON,
# VENV and require). Linking the library into other builds: C++, the README's example, CMake,
# PlatformIO and the float-free Cortex-M0+ configuration.
#   make test-cxx             every public header guarded with extern "C" and included by qimu.h;
#                             both filters from C++ (g++ and clang++) against the C build
#   make test-readme-example  README.md's "Using the library" program, compiled and run as written
# ---------------------------------------------------------------------------------------------
INT_OUT   := $(BUILD)/integration
CXX_FLAGS := -std=c++11 -Wall -Wextra -pedantic -Werror

.PHONY: test-cxx test-readme-example
test-cxx: $(LIBQIMU)
	@$(call require,g++,g++); $(call require,clang++,clang); \
	 tests/integration/check_headers.sh --self-test && \
	 mkdir -p $(INT_OUT)/cxx && \
	 $(CC) -std=c99 -pedantic -Wall -Wextra -Werror -Ilib/include tests/integration/filter_run.c \
	     $(LIBQIMU) -lm -o $(INT_OUT)/cxx/filter_run_c && \
	 for cxx in g++ clang++; do \
	     $$cxx $(CXX_FLAGS) -Ilib/include -x c++ tests/integration/filter_run.c -x none $(LIBQIMU) \
	         -lm -o $(INT_OUT)/cxx/filter_run_$$cxx || exit 1; done && \
	 for p in c g++ clang++; do $(INT_OUT)/cxx/filter_run_$$p > $(INT_OUT)/cxx/$$p.out || exit 1; done && \
	 $(PYTHON) tests/integration/compare_runs.py $(INT_OUT)/cxx/c.out $(INT_OUT)/cxx/g++.out \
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
