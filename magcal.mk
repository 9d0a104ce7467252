# SPDX-License-Identifier: MIT
# Magnetometer calibration (docs/magcal.md): the on-device calibrator lib/src/magcal_f32.c is
# built with the library (LIB_SRC); this fragment adds its stream runner and its tests.
#   make magcal-run      build/<variant>/qimu-magcal-run: the calibrator over magnetometer
#                        samples on stdin, alone or in front of the filter, as firmware runs
#                        it (tests/tools/magcal_run.c)
#   make test-magcal     the targets on simulated draws (tests/tools/magcal_targets.py)
# Its C tests are tests/c/test_magcal.c (make test-c-*), qimu calibrate's Python tests
# tests/python/test_calibrate.py (make test-python), its bench cases bench/cases/magcal.c.
# ---------------------------------------------------------------------------------------------
MAGCAL_RUN := $(OUT)/qimu-magcal-run

$(MAGCAL_RUN): tests/tools/magcal_run.c $(LIBQIMU)
	$(CC) $(PORT_WARN) $(OPT) -Ilib/include $< $(LIBQIMU) -lm -o $@

.PHONY: magcal-run
magcal-run: $(MAGCAL_RUN)

# The targets of issue 14 on MAGCAL_SEEDS simulated draws (tests/tools/magcal_targets.py):
# field-magnitude error after the dance, heading vs the perfectly calibrated twin (reported),
# no dance no worse, on-device vs host offset, a passing magnet. About 5 s per seed.
MAGCAL_SEEDS ?= 4

.PHONY: test-magcal
test-magcal: $(VENV)/.installed $(MAGCAL_RUN) $(REPLAY)
	nice $(VENV)/bin/python tests/tools/magcal_targets.py $(MAGCAL_RUN) $(REPLAY) \
	    --seeds $(MAGCAL_SEEDS) --json $(BUILD)/magcal-targets.json --check
TEST_GROUPS += test-magcal

# qimu calibrate's tests (tests/python/test_calibrate.py) compare with the on-device calibrator.
test-python: $(MAGCAL_RUN)
