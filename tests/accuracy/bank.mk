# SPDX-License-Identifier: MIT
# ---------------------------------------------------------------------------------------------
# The scenario bank (issue 12): families of failure classes (host_tools/src/qimu/sim/bank.py),
# each simulated on tuning draws (seeds 101, 102, ...) and evaluation draws (201, 202, ...),
# every estimator of qimu eval on every draw (qimu bank; host_tools/src/qimu/bank.py).
#   make accuracy-bank                   every family: docs/accuracy-bank.md and
#                                        build/accuracy/accuracy-bank.json (at most 20 minutes)
#   make accuracy-bank QUICK=1           one family (FAMILY, default car-drive), DRAWS tuning
#                                        draws (default 1): build/accuracy/bank-quick.md
#   make accuracy-bank REPLAY_ALT=PROG   also qimu-f32-alt and qimu-q30-alt from another
#                                        qimu-replay build (a before/after comparison)
# The tests of the bank are in tests/python/test_bank.py (make test-python).
# ---------------------------------------------------------------------------------------------
FAMILY ?= car-drive
DRAWS  ?= 1
BANK_REPORT = $(if $(QUICK),$(ACCURACY_OUT)/bank-quick,docs/accuracy-bank)
BANK_ARGS   = $(if $(QUICK),--family $(FAMILY) --split tune --draws $(DRAWS)) \
              $(if $(REPLAY_ALT),--replay-alt $(REPLAY_ALT))

.PHONY: accuracy-bank
accuracy-bank: $(VENV)/.installed $(REPLAY)
	@mkdir -p $(ACCURACY_OUT)
	nice $(VENV)/bin/qimu bank -j 2 $(BANK_ARGS) --out $(ACCURACY_OUT)/bank \
	    --markdown $(BANK_REPORT).md --json $(ACCURACY_OUT)/$(notdir $(BANK_REPORT)).json
