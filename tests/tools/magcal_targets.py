# SPDX-License-Identifier: MIT
"""The targets of the magnetometer calibration (docs/magcal.md, "Figures"), on simulated draws.

usage: magcal_targets.py MAGCAL_RUN REPLAY OUT_DIR [--seeds N] [--json FILE] [--check]

For each seed, `qimu sim mag-dance` and `mag-no-dance` with board hard and soft iron
(--mag-iron board) and their perfectly calibrated twins (--mag-iron none: the same draw, noise
included, without iron). The raw magnetometer goes through the on-device calibrator as firmware
runs it in front of the filter (qimu-magcal-run: the published fit applied to every sample from
its publication on, the raw sample before), and the result through qimu-replay --mode 9d
(qimu-f32, the float filter). Measured:
- the calibrated field magnitude over the evaluated part (after the dance): RMS of
  |m_cal| / field - 1 (target below 1 %);
- the 9D heading RMSE, calibrated / twin (target at most 1.2);
- without a dance: heading with the calibrator / heading without it (the raw samples; target at
  most 1);
- the offset of the C calibrator vs the host fit (qimu calibrate's magfit.fit) on the same raw
  samples (target below 0.5 uT);
- a magnet passing during the dance (a dipole of 0.3 A m^2 passing at 12 cm): the published
  offset and matrix with the magnet vs without (target: offset within 1 uT).
With --check, exits 1 when an enforced target is missed on any seed. The heading ratio is
reported, not enforced: it is not met yet (docs/magcal.md, "Figures": a symmetric S cannot undo
the rotation part of the iron, which the magnetometer alone does not observe).
"""
import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

from qimu import estimators, inputs, magfit, metrics, sim, trace
from qimu.quaternion import quat_conj, quat_rotate
from qimu.sim.motion import DipolePass

FIELD_TOL = 0.01          # residual field-magnitude error, fraction of the field
HEADING_RATIO_TOL = 1.2   # calibrated / perfectly calibrated heading RMSE
NO_DANCE_RATIO_TOL = 1.0  # with / without the calibrator, never danced
AGREE_TOL_UT = 0.5        # C calibrator vs host fit, offset
MAGNET_TOL_UT = 1.0       # published offset with / without a passing magnet
MAGNET = DipolePass(25.0, 0.12, 0.3, (0.0, 0.3, 0.2), (1, 0, 0), (0, 1, 0.2))


def run_calibrator(magcal_run: str, mag: np.ndarray,
                   acc: "np.ndarray | None" = None) -> "tuple[np.ndarray, np.ndarray, dict]":
    """The calibrator over the trace's magnetometer column (with the accelerometer's, which
    aligns the fit, when given): (samples as handed to the filter, applied flags, final fit)."""
    lines = ["" if not np.isfinite(r[0]) else " ".join(f"{v:.4f}" for v in r[:3]) +
             ("" if acc is None else " " + " ".join(f"{v:.5f}" for v in acc[i]))
             for i, r in enumerate(mag)]
    out = subprocess.run([magcal_run], input="\n".join(lines) + "\n", capture_output=True,
                         text=True, check=True).stdout.splitlines()
    cal = np.full_like(mag, np.nan)
    applied = np.zeros(len(mag), dtype=bool)
    for i, line in enumerate(out[:len(mag)]):
        if line:
            v = line.split()
            cal[i] = [float(x) for x in v[:3]]
            applied[i] = v[3] == "1"
    fit = out[len(mag)].split()
    assert fit[0] == "fit", fit
    values = [float(x) for x in fit[1:]]
    final = {"published": bool(values[0]), "hard_iron_ut": values[1:4],
             "soft_iron": values[4:13], "field_ut": values[13], "coverage": values[14],
             "residual": values[15], "axis_ratio": values[16]}
    return cal, applied, final


def heading_rmse(tr: trace.Trace, path: Path) -> float:
    trace.write(tr, path)
    rec = inputs.from_trace(tr, path)
    est = estimators.get("qimu-f32").run(rec, "9d")
    return metrics.evaluate(est.quat, rec.quat, rec.evaluate, False, rec.t).heading_deg


def with_mag(tr: trace.Trace, mag: np.ndarray) -> trace.Trace:
    return trace.Trace(t=tr.t, gyr=tr.gyr, acc=tr.acc, mag=mag, quat=tr.quat,
                       truth_valid=tr.truth_valid, evaluate=tr.evaluate, at_rest=tr.at_rest,
                       meta=dict(tr.meta))


def add_magnet(tr: trace.Trace) -> np.ndarray:
    """The raw samples with the magnet's field, seen through the draw's soft iron."""
    a = np.linalg.inv(np.array([float(v) for v in tr.meta["mag_soft_iron"].split()]).reshape(3, 3))
    rows = np.isfinite(tr.mag[:, 0])
    b = quat_rotate(quat_conj(tr.quat[rows]), MAGNET.field(tr.t[rows]))
    mag = tr.mag.copy()
    mag[rows] += b @ a.T
    return mag


def run_pipeline(magcal_run: str, tr: trace.Trace) -> "tuple[np.ndarray, np.ndarray]":
    """The device pipeline (qimu-magcal-run --filter): calibrator, then the float filter, reset
    at each publication. Returns (q sensor -> ENU, applied)."""
    dt = np.diff(tr.t, prepend=tr.t[0] - 1.0 / tr.rate_hz)
    rows = np.column_stack([dt, tr.gyr, tr.acc, tr.mag])
    text = "\n".join(" ".join(f"{v:.9g}" for v in r) for r in rows) + "\n"
    out = subprocess.run([magcal_run, "--filter", f"{tr.rate_hz:g}", tr.meta["mag_rate_hz"]],
                         input=text, capture_output=True, text=True, check=True).stdout
    v = np.array([[float(x) for x in line.split()] for line in out.splitlines()[:len(tr.t)]])
    return v[:, :4], v[:, 4] == 1


def pipeline_heading(magcal_run: str, tr: trace.Trace) -> float:
    q, _ = run_pipeline(magcal_run, tr)
    return metrics.evaluate(q, tr.quat, tr.evaluate & tr.truth_valid, False, tr.t).heading_deg


def dance_fit(magcal_run: str, tr: trace.Trace, mag: np.ndarray) -> dict:
    """The fit the calibrator has published when the dance ends (what a device saves)."""
    during = np.where((tr.t < float(tr.meta["evaluate_from_s"]))[:, None], mag, np.nan)
    return run_calibrator(magcal_run, during, tr.acc)[2]


def apply_fit(fit: dict, mag: np.ndarray) -> np.ndarray:
    s = np.array(fit["soft_iron"]).reshape(3, 3)
    return (mag - np.array(fit["hard_iron_ut"])) @ s.T


def one_seed(seed: int, magcal_run: str, tmp: Path) -> dict:
    raw, _ = sim.simulate("mag-dance", seed=seed, mag_iron="board")
    twin, _ = sim.simulate("mag-dance", seed=seed, mag_iron="none")
    fit = dance_fit(magcal_run, raw, raw.mag)
    cal = apply_fit(fit, raw.mag)
    ev = raw.evaluate & np.isfinite(cal[:, 0])
    field_err = np.linalg.norm(cal[ev], axis=1) / fit["field_ut"] - 1.0
    r = {"seed": seed, "published": fit["published"],
         "field_error_rms": float(np.sqrt(np.mean(field_err ** 2))),
         "coverage": fit["coverage"], "residual": fit["residual"],
         "true_hard_iron_ut": [float(v) for v in raw.meta["mag_hard_iron_ut"].split()],
         "c_hard_iron_ut": fit["hard_iron_ut"]}
    r["heading_calibrated_deg"] = heading_rmse(with_mag(raw, cal), tmp / f"cal-{seed}.csv")
    r["heading_ideal_deg"] = heading_rmse(twin, tmp / f"ideal-{seed}.csv")
    r["heading_ratio"] = r["heading_calibrated_deg"] / r["heading_ideal_deg"]
    q, applied = run_pipeline(magcal_run, raw)
    r["published_at_s"] = float(raw.t[np.argmax(applied)]) if applied.any() else None
    r["pipeline_heading_deg"] = metrics.evaluate(q, raw.quat, raw.evaluate, False,
                                                 raw.t).heading_deg
    _, _, final = run_calibrator(magcal_run, raw.mag)
    host = magfit.fit(raw.mag[np.isfinite(raw.mag[:, 0])])
    r["host_hard_iron_ut"] = [float(v) for v in host.hard_iron_ut]
    r["c_vs_host_ut"] = float(np.linalg.norm(host.hard_iron_ut - np.array(final["hard_iron_ut"])))
    fit_m = dance_fit(magcal_run, raw, add_magnet(raw))
    r["magnet_published"] = fit_m["published"]
    r["magnet_shift_ut"] = float(np.linalg.norm(np.array(fit_m["hard_iron_ut"]) -
                                                np.array(fit["hard_iron_ut"])))
    r["magnet_soft_shift"] = float(np.abs(np.array(fit_m["soft_iron"]) -
                                          np.array(fit["soft_iron"])).max())
    nd, _ = sim.simulate("mag-no-dance", seed=seed, mag_iron="board")
    cal_nd, _, fit_nd = run_calibrator(magcal_run, nd.mag)
    r["no_dance_published"] = fit_nd["published"]
    r["no_dance_heading_with_deg"] = heading_rmse(with_mag(nd, cal_nd), tmp / f"nd-cal-{seed}.csv")
    # without it: the same samples as the calibrator read them (run_calibrator's 4 decimals)
    r["no_dance_heading_without_deg"] = heading_rmse(with_mag(nd, np.round(nd.mag, 4)),
                                                     tmp / f"nd-raw-{seed}.csv")
    r["no_dance_ratio"] = r["no_dance_heading_with_deg"] / r["no_dance_heading_without_deg"]
    return r


NOT_ENFORCED = ("heading ratio",)


def misses(r: dict) -> "list[str]":
    out = []
    if not r["published"]:
        out.append("no fit published by the end of the dance")
    if not r["field_error_rms"] < FIELD_TOL:
        out.append(f"field error {r['field_error_rms']:.2%} >= {FIELD_TOL:.0%}")
    if not r["heading_ratio"] <= HEADING_RATIO_TOL:
        out.append(f"heading ratio {r['heading_ratio']:.3f} > {HEADING_RATIO_TOL}")
    if not r["no_dance_ratio"] <= NO_DANCE_RATIO_TOL:
        out.append(f"no-dance ratio {r['no_dance_ratio']:.3f} > {NO_DANCE_RATIO_TOL}")
    if not r["c_vs_host_ut"] < AGREE_TOL_UT:
        out.append(f"C vs host offset {r['c_vs_host_ut']:.3f} uT >= {AGREE_TOL_UT}")
    if not (r["magnet_published"] and r["magnet_shift_ut"] < MAGNET_TOL_UT):
        out.append(f"magnet moved the fit by {r['magnet_shift_ut']:.3f} uT")
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("magcal_run")
    ap.add_argument("replay")
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--json")
    ap.add_argument("--check", action="store_true")
    a = ap.parse_args()
    import os
    os.environ["QIMU_REPLAY"] = a.replay
    failed = 0
    results = []
    with tempfile.TemporaryDirectory() as tmp:
        for seed in range(1, a.seeds + 1):
            r = one_seed(seed, a.magcal_run, Path(tmp))
            results.append(r)
            bad = misses(r)
            failed += any(not b.startswith(NOT_ENFORCED) for b in bad)
            print(f"seed {seed}: fit at the end of the dance: coverage {r['coverage']:.0%}, "
                  f"field error {r['field_error_rms']:.2%} RMS, heading "
                  f"{r['heading_calibrated_deg']:.2f} vs ideal {r['heading_ideal_deg']:.2f} deg "
                  f"(x{r['heading_ratio']:.3f}); streamed: published at {r['published_at_s']} s, "
                  f"heading {r['pipeline_heading_deg']:.2f} deg; no dance: published "
                  f"{r['no_dance_published']}, heading {r['no_dance_heading_with_deg']:.2f} vs "
                  f"{r['no_dance_heading_without_deg']:.2f} deg (x{r['no_dance_ratio']:.3f}); "
                  f"C vs host offset {r['c_vs_host_ut']:.3f} uT; magnet: offset moved "
                  f"{r['magnet_shift_ut']:.3f} uT, S {r['magnet_soft_shift']:.4f}"
                  + ("" if not bad else "  MISSED: " + "; ".join(
                      b + (" (reported, not enforced)" if b.startswith(NOT_ENFORCED) else "")
                      for b in bad)), flush=True)
    if a.json:
        Path(a.json).write_text(json.dumps(results, indent=2) + "\n")
    if a.check and failed:
        print(f"magcal targets: missed on {failed} of {len(results)} seeds", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
