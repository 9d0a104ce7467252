# SPDX-License-Identifier: MIT
# The Python bindings (host_tools/ext/qimu_core.c, built by host_tools/setup.py from lib/):
# the venv's editable install compiles them once; this rebuilds them in place whenever the C
# sources change, so that the Python tests run the library of this tree.
CORE_SRC := host_tools/ext/qimu_core.c host_tools/setup.py ports/host/filter_run.c \
            ports/host/filter_run.h lib/sources.txt $(LIB_SRC) \
            $(wildcard lib/src/*.h lib/include/qimu/*.h)

$(VENV)/.core: $(VENV)/.installed $(CORE_SRC)
	cd host_tools && ../$(VENV)/bin/python setup.py --quiet build_ext --inplace
	touch $@

test-python: $(VENV)/.core

# Samples per second from Python: the bindings against the qimu-replay subprocess they replace,
# beside VQF and imufusion on the same trace (bench/python_rates.py; reported, not asserted).
PY_RATE_TRACE ?= tests/data/rotations-rests.csv.gz

.PHONY: bench-python
bench-python: $(VENV)/.core $(REPLAY)
	nice $(VENV)/bin/python bench/python_rates.py $(REPLAY) $(PY_RATE_TRACE) \
	    --markdown $(BUILD)/python-rates.md

# Every target that runs qimu's filters from Python (qimu eval, the accuracy budgets).
test-accuracy accuracy accuracy-draws accuracy-show accuracy-budgets accuracy-bank: $(VENV)/.core
