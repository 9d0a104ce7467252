# SPDX-License-Identifier: MIT
"""The committed simulated traces: one per scenario, each valid and true to its header.
(That they regenerate with the same values is `make test-traces`.)"""
import re

import numpy as np
import pytest

from qimu import trace
from qimu.sim import scenarios
from conftest import REPO

DATA = REPO / "tests" / "data"


def test_the_makefile_lists_every_scenario():
    text = (REPO / "Makefile").read_text()
    block = re.search(r"^SIM_SCENARIOS\s*:=((?:.*\\\n)*.*)$", text, re.M).group(1)
    assert block.replace("\\", " ").split() == list(scenarios.SCENARIOS)


@pytest.mark.parametrize("name", list(scenarios.SCENARIOS))
def test_committed_trace_is_valid_and_matches_its_scenario(name):
    tr = trace.read(DATA / f"{name}.csv.gz")
    assert tr.meta["scenario"] == name and tr.meta["seed"] == "1" and tr.meta["source"] == "sim"
    assert tr.has_truth and np.all(tr.truth_valid)
    duration = tr.t[-1] - tr.t[0]
    assert duration > 0.98 * scenarios.get(name, np.random.Generator(np.random.PCG64(1))).duration_s
    assert np.any(tr.evaluate) and not np.all(tr.evaluate)


def test_thirty_minute_trace_and_one_kilohertz_trace():
    tr = trace.read(DATA / "bias-drift-30min.csv.gz")
    assert tr.t[-1] >= 1800.0 - 0.1
    tr = trace.read(DATA / "high-rate.csv.gz")
    assert tr.rate_hz == 1000.0 and float(tr.meta["mag_rate_hz"]) == 100.0
    assert np.median(np.diff(tr.t)) == pytest.approx(1e-3, rel=0.01)


def test_committed_traces_are_a_few_megabytes():
    total = sum(p.stat().st_size for p in DATA.glob("*.csv.gz"))
    assert total < 6e6, f"{total / 1e6:.1f} MB"
