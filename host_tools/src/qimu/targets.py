# SPDX-License-Identifier: MIT
"""The accuracy targets of qimu's filters (issue 7), checked against the peers of the same run.

Every figure comes from the runs handed in (records of qimu.eval); nothing here holds a number
of its own except the target rules:

- BROAD, one parameter set: the mean total RMSE in 9D and in 6D (heading offset removed) at or
  below VQF's, the mean inclination RMSE at or below VQF's, and clearly below Fusion, Madgwick
  and Mahony (taken here as at most CLEARLY_BELOW times the best of their settings).
- Simulated scenarios: on each trace and mode, the total RMSE no worse than the best peer by
  more than SCENARIO_SLACK; better than every peer on the scenarios of STRICT_SCENARIOS (in the
  modes named there).
- Several draws of one scenario (the same motion simulated with other seeds, i.e. other sensor
  errors and noise; `make accuracy-draws`): the same rule on the mean over the draws, and how
  many single draws meet it. One draw's calibration residual or scale-factor error can favour
  one filter; the mean over draws is the figure that does not depend on that luck.

A check is `met` when the value is within its bound; the margin is bound - value (positive:
met with room to spare; negative: missed by that much), also in percent of the bound.
"""
from collections import OrderedDict
from typing import Any, Iterable, Optional, Sequence

# JSON records of qimu eval (docs/evaluation.md): runs, groups, checks.
Records = list[dict[str, Any]]

OURS_PREFIX = "qimu-"
REFERENCE_PEER = "vqf"
# "Clearly below" Fusion, Madgwick and Mahony on BROAD: at most this fraction of their best.
CLEARLY_BELOW = 0.9
OTHER_PEER_FAMILIES = ("fusion", "madgwick", "mahony")
# No worse than the best peer by more than 10 % on each simulated scenario.
SCENARIO_SLACK = 0.10
# Scenarios on which our filters must beat every peer, with the modes the rule applies to: the
# vehicle's sustained acceleration tilts a filter in 6D and 9D alike; a magnetic disturbance
# only reaches the estimate through the magnetometer (9D).
STRICT_SCENARIOS = OrderedDict([
    ("vehicle", ("sustained acceleration", ("6d", "9d"))),
    ("magnetic-disturbance", ("magnetic disturbance", ("9d",))),
])
BROAD_DATASET = "BROAD"
SIM_DATASET = "simulated"


def ours(names: Iterable[str]) -> "list[str]":
    return [n for n in names if n.startswith(OURS_PREFIX)]


def peers(names: Iterable[str]) -> "list[str]":
    return [n for n in names if not n.startswith(OURS_PREFIX)]


def _check(what, estimator, value, bound, bound_text):
    margin = bound - value
    return {
        "target": what,
        "estimator": estimator,
        "value": value,
        "bound": bound,
        "bound_text": bound_text,
        "met": bool(value <= bound),
        "margin": margin,
        "margin_pct": 100.0 * margin / bound if bound else float("nan"),
    }


def _group(groups, dataset, est, mode, key):
    for g in groups:
        if (g["dataset"], g["estimator"], g["mode"], g["group"]) == (dataset, est, mode, "all"):
            return g[key]
    return None


def broad_checks(groups: Records, names: Sequence[str]) -> Records:
    """Checks of the BROAD targets (empty when BROAD, VQF or our filters are not in the run)."""
    out = []
    others = [n for n in peers(names) if n.split("-")[0] in OTHER_PEER_FAMILIES]
    for est in ours(names):
        for mode in ("9d", "6d"):
            for key, label in (("total_deg", "total"), ("inclination_deg", "inclination")):
                v = _group(groups, BROAD_DATASET, est, mode, key)
                ref = _group(groups, BROAD_DATASET, REFERENCE_PEER, mode, key)
                if v is None or ref is None:
                    continue
                out.append(_check(f"BROAD {mode.upper()} mean {label} RMSE <= {REFERENCE_PEER}",
                                  est, v, ref, f"`{REFERENCE_PEER}` {ref:.2f}"))
                vals = [(_group(groups, BROAD_DATASET, p, mode, key), p) for p in others]
                vals = [x for x in vals if x[0] is not None]
                if vals and key == "total_deg":
                    best, who = min(vals)
                    out.append(_check(
                        f"BROAD {mode.upper()} mean total RMSE <= {CLEARLY_BELOW:g} x best of "
                        "Fusion, Madgwick, Mahony", est, v, CLEARLY_BELOW * best,
                        f"{CLEARLY_BELOW:g} x `{who}` {best:.2f}"))
    return out


def scenario_checks(runs: Records, names: Sequence[str]) -> Records:
    """Per simulated trace and mode: each of our filters against the best peer of the run."""
    out = []
    sim = [r for r in runs if r["dataset"] == SIM_DATASET]
    traces = list(OrderedDict.fromkeys(r["trace"] for r in sim))
    pnames = peers(names)
    for tr in traces:
        for mode in ("6d", "9d"):
            by = {r["estimator"]: r["total_deg"] for r in sim if r["trace"] == tr and r["mode"] == mode}
            pv = [(by[p], p) for p in pnames if p in by]
            if not pv:
                continue
            best, who = min(pv)
            scenario = next(_scenario_of(r) for r in sim if r["trace"] == tr)
            text, factor, strict = _rule(scenario, mode)
            for est in ours(names):
                if est not in by:
                    continue
                bound_text = f"< `{who}` {best:.2f}" if strict else f"{factor:g} x `{who}` {best:.2f}"
                c = _check(f"{tr} {mode.upper()}: {text}", est, by[est], factor * best, bound_text)
                if strict:
                    c["met"] = bool(by[est] < best)
                c.update(trace=tr, mode=mode, best_peer=who, best_peer_deg=best)
                out.append(c)
    return out


def _scenario_of(run):
    return run["groups"][0] if run["groups"] else run["trace"]


def _rule(scenario, mode):
    """(text, bound factor, strict) of the scenario rule for one scenario and mode."""
    strict = STRICT_SCENARIOS.get(scenario)
    if strict and mode in strict[1]:
        return f"better than every peer ({strict[0]})", 1.0, True
    return f"<= best peer + {100 * SCENARIO_SLACK:g} %", 1.0 + SCENARIO_SLACK, False


def draw_checks(runs: Records, names: Sequence[str],
                singles: Optional[Records] = None) -> Records:
    """Per simulated scenario with more than one trace (draws) and mode: each of our filters'
    mean total RMSE over the draws against the best peer's mean over the same draws, with the
    number of draws on which the single-trace check is met. A peer that misses a draw is left
    out of the comparison (n_peers_left_out); one of our filters that misses a draw fails the
    check (missing_draws), with its mean over the draws it has. singles: the scenario_checks of
    the same runs, when the caller has them."""
    out = []
    sim = [r for r in runs if r["dataset"] == SIM_DATASET]
    if singles is None:
        singles = scenario_checks(runs, names)
    per_trace = {(c["trace"], c["mode"], c["estimator"]): c for c in singles}
    for scenario in OrderedDict.fromkeys(_scenario_of(r) for r in sim):
        for mode in ("6d", "9d"):
            sel = [r for r in sim if _scenario_of(r) == scenario and r["mode"] == mode]
            traces = list(OrderedDict.fromkeys(r["trace"] for r in sel))
            by = {(r["estimator"], r["trace"]): r["total_deg"] for r in sel}
            ran = [n for n in names if any(r["estimator"] == n for r in sel)]
            rpeers = [p for p in peers(ran) if all((p, t) in by for t in traces)]
            if len(traces) < 2 or not rpeers:
                continue
            mean = {p: sum(by[(p, t)] for t in traces) / len(traces) for p in rpeers}
            best, who = min((mean[p], p) for p in rpeers)
            text, factor, strict = _rule(scenario, mode)
            for est in ours(ran):
                have = [t for t in traces if (est, t) in by]
                value = sum(by[(est, t)] for t in have) / len(have)
                missing = len(traces) - len(have)
                bound_text = f"< `{who}` {best:.2f}" if strict else f"{factor:g} x `{who}` {best:.2f}"
                c = _check(f"{scenario} {mode.upper()}, mean of {len(traces)} draws: {text}", est,
                           value, factor * best, bound_text)
                if strict:
                    c["met"] = bool(value < best)
                c["met"] = c["met"] and not missing
                met_draws = [per_trace[(t, mode, est)]["met"] for t in have]
                c.update(scenario=scenario, mode=mode, best_peer=who, best_peer_deg=best,
                         n_draws=len(traces), draws_met=sum(met_draws), missing_draws=missing,
                         n_peers_left_out=len(peers(ran)) - len(rpeers),
                         worst_ratio=max(by[(est, t)] / max(min(by[(p, t)] for p in rpeers),
                                                            1e-12) for t in have))
                out.append(c)
    return out


def _verdict(c):
    if c.get("missing_draws"):
        return f"**missed**: no result on {c['missing_draws']} of {c['n_draws']} draws"
    word = "met" if c["met"] else "**missed**"
    return f"{word} by {abs(c['margin']):.2f} deg ({abs(c['margin_pct']):.0f} %)"


def markdown(runs: Records, groups: Records, names: Sequence[str]) -> "list[str]":
    """The targets section of docs/accuracy.md (a list of lines; empty without our filters)."""
    if not ours(names) or not peers(names):
        return []
    lines = ["## Targets of qimu's filters (issue 7)", "",
             "Measured in this run, beside the peers. *margin* = bound - value: met when the "
             "value is within its bound; the percentage is of the bound.", ""]
    bc = broad_checks(groups, names)
    if bc:
        lines += ["### BROAD", "",
                  f"Mean over the trials, one parameter set. \"Clearly below\" Fusion, Madgwick "
                  f"and Mahony is taken as at most {CLEARLY_BELOW:g} x the best of their settings.",
                  "", "| target | estimator | value [deg] | bound [deg] | result |",
                  "|---|---|---|---|---|"]
        lines += [f"| {c['target']} | `{c['estimator']}` | {c['value']:.2f} | {c['bound_text']} | "
                  f"{_verdict(c)} |" for c in bc]
        n_met = sum(c["met"] for c in bc)
        lines += ["", f"{n_met} of {len(bc)} BROAD checks met.", ""]
    sc = scenario_checks(runs, names)
    if sc:
        strict = "; ".join(f"`{k}` ({v[0]}, {'/'.join(m.upper() for m in v[1])})"
                           for k, v in STRICT_SCENARIOS.items())
        pn = peers(names)
        lines += ["### Simulated scenarios (total RMSE [deg])", "",
                  f"Target: on each trace and mode no worse than the best peer by more than "
                  f"{100 * SCENARIO_SLACK:g} %; better than every peer on {strict}. Peers: "
                  + ", ".join(f"`{p}`" for p in pn) + ".", ""]
        header = ["trace", "mode"] + [f"`{p}`" for p in pn] + ["best peer"]
        for est in ours(names):
            header += [f"`{est}`", f"`{est}` target"]
        rows = []
        keyed: "OrderedDict[tuple[str, str], dict[str, Any]]" = OrderedDict()
        for c in sc:
            keyed.setdefault((c["trace"], c["mode"]), {})[c["estimator"]] = c
        for (tr, mode), cs in keyed.items():
            by = {r["estimator"]: r["total_deg"] for r in runs
                  if r["dataset"] == SIM_DATASET and r["trace"] == tr and r["mode"] == mode}
            any_c = next(iter(cs.values()))
            row = [tr, mode.upper()] + [f"{by[p]:.2f}" if p in by else "-" for p in pn]
            row.append(f"`{any_c['best_peer']}` {any_c['best_peer_deg']:.2f}")
            for est in ours(names):
                got = cs.get(est)
                row += [f"{got['value']:.2f}", _verdict(got)] if got else ["-", "-"]
            rows.append(row)
        lines += ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
        lines += ["| " + " | ".join(r) + " |" for r in rows]
        for est in ours(names):
            mine = [c for c in sc if c["estimator"] == est]
            miss = [c for c in mine if not c["met"]]
            lines += ["", f"`{est}`: {len(mine) - len(miss)} of {len(mine)} scenario checks met"
                      + (": missed on " + ", ".join(f"{c['trace']} {c['mode'].upper()}"
                                                    for c in miss) if miss else "") + "."]
        lines.append("")
    dc = draw_checks(runs, names, sc)
    if dc:
        lines += ["### Scenarios over several draws (mean total RMSE [deg])", "",
                  "The same motion simulated with other seeds (other sensor errors, calibration "
                  "residuals and noise); each estimator's mean over the draws, the same rule on "
                  "the means. *draws met*: single draws on which the per-trace check is met; "
                  "*worst ratio*: the largest value / best peer of one draw.", "",
                  "| scenario | mode | draws | estimator | mean | bound | result | draws met | "
                  "worst ratio |", "|---|---|---|---|---|---|---|---|---|"]
        lines += [f"| {c['scenario']} | {c['mode'].upper()} | {c['n_draws']} | `{c['estimator']}` "
                  f"| {c['value']:.2f} | {c['bound_text']} | {_verdict(c)} | "
                  f"{c['draws_met']} of {c['n_draws']} | {c['worst_ratio']:.2f} |" for c in dc]
        for est in ours(names):
            mine = [c for c in dc if c["estimator"] == est]
            miss = [c for c in mine if not c["met"]]
            lines += ["", f"`{est}`: {len(mine) - len(miss)} of {len(mine)} mean-over-draws checks "
                      "met" + (": missed on " + ", ".join(f"{c['scenario']} {c['mode'].upper()}"
                                                          for c in miss) if miss else "") + "."]
        lines.append("")
    return lines


def all_checks(runs: Records, groups: Records, names: Sequence[str]) -> Records:
    sc = scenario_checks(runs, names)
    return broad_checks(groups, names) + sc + draw_checks(runs, names, sc)
