# SPDX-License-Identifier: MIT
# Magnetometer calibration (docs/magcal.md): the on-device calibrator lib/src/magcal_f32.c is
# built with the library (LIB_SRC); this fragment adds its stream runner and its tests.
#   qimu-magcal-run      the calibrator over magnetometer samples on stdin, as firmware runs
#                        it in front of the filter (tests/tools/magcal_run.c)
#   make test-magcal     the Python tests of qimu calibrate and the calibrator on simulated
#                        draws, and the targets (tests/tools/magcal_targets.py)
# ---------------------------------------------------------------------------------------------
MAGCAL_RUN := $(OUT)/qimu-magcal-run

$(MAGCAL_RUN): tests/tools/magcal_run.c $(LIBQIMU)
	$(CC) $(PORT_WARN) $(OPT) -Ilib/include $< $(LIBQIMU) -lm -o $@

.PHONY: magcal-run
magcal-run: $(MAGCAL_RUN)
