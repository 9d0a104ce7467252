# SPDX-License-Identifier: MIT
"""The budget check of `make test-budgets`: our deterministic figures against
bench/budgets.json."""
import json

from common import record_key


def check_budgets(path, records):
    with open(path) as fh:
        spec = json.load(fh)
    index = {record_key(r): r["value"] for r in records}
    bad, lines = [], []
    for b in spec["budgets"]:
        key = record_key(b)
        name = " ".join(k for k in key if k is not None)
        if "pending" in b:
            lines.append(f"pending  {name} <= {b['max']}: {b['pending']}")
            continue
        if key not in index:
            bad.append(f"{name}: not measured (budget {b['max']})")
            continue
        v = index[key]
        if v > b["max"]:
            bad.append(f"{name}: {v:g} exceeds the budget {b['max']}")
        else:
            lines.append(f"ok       {name} = {v:g} <= {b['max']}")
    return bad, lines
