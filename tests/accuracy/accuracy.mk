# SPDX-License-Identifier: MIT
# ---------------------------------------------------------------------------------------------
# Accuracy budgets of our filters on the committed traces (tests/accuracy/budgets.json):
# error after convergence (RMS and max, total and inclination), bias error at the end of each
# rest, convergence time, per trace, filter (qimu-f32, qimu-q30) and mode; and the fixed vs float
# bound CF_Q30_AGREE_DEG on every trace. About 10 s; no peers, no BROAD.
#   make test-accuracy       measure and check against the budgets (part of make test)
#   make accuracy-show       every figure: measured, budget and the basis it was set from
#   make accuracy-budgets    re-set the budgets from a new measurement (refuses to loosen one;
#                            ACCEPT_WORSE='reason' allows it and records the reason)
#   make accuracy-draws      docs/accuracy-draws.md: every estimator on each scenario of
#                            tests/data simulated with DRAW_SEEDS as well (other sensor errors,
#                            calibration residuals and noise; the committed traces are seed 1),
#                            the targets on the mean over the draws; about 15 minutes of CPU
# ---------------------------------------------------------------------------------------------
ACC_BUDGETS = $(VENV)/bin/python tests/accuracy/budgets.py --replay $(REPLAY) \
              --agree-deg $(CF_Q30_AGREE_DEG)

.PHONY: test-accuracy accuracy-show accuracy-budgets
test-accuracy: $(VENV)/.installed $(REPLAY)
	$(ACC_BUDGETS) check

accuracy-show: $(VENV)/.installed $(REPLAY)
	$(ACC_BUDGETS) show

accuracy-budgets: $(VENV)/.installed $(REPLAY)
	$(ACC_BUDGETS) propose $(if $(ACCEPT_WORSE),--accept-worse '$(ACCEPT_WORSE)')

DRAW_SEEDS     := 2 3 4 5 6
DRAW_DIR       := $(ACCURACY_OUT)/draws
DRAW_SCENARIOS := $(basename $(basename $(notdir $(wildcard tests/data/*.csv.gz))))
DRAW_TRACES    := $(foreach c,$(DRAW_SCENARIOS),$(foreach s,$(DRAW_SEEDS),$(DRAW_DIR)/$(c)-seed$(s).csv.gz))

.PHONY: accuracy-draws
accuracy-draws: $(VENV)/.installed $(REPLAY) $(DRAW_TRACES)
	nice $(VENV)/bin/qimu eval -j 2 --markdown docs/accuracy-draws.md \
	    --json $(ACCURACY_OUT)/accuracy-draws.json $(wildcard tests/data/*.csv.gz) $(DRAW_TRACES)

# SCENARIO-seedN.csv.gz: the scenario's own rate, preset and duration, seed N.
$(DRAW_DIR)/%.csv.gz: $(VENV)/.installed $(wildcard host_tools/src/qimu/sim/*.py)
	@mkdir -p $(@D)
	f=$*; $(VENV)/bin/qimu sim "$${f%-seed*}" --seed "$${f##*-seed}" -o $@
