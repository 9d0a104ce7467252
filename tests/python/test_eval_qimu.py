# SPDX-License-Identifier: MIT
"""qimu's own filters in `qimu eval` (qimu-f32, qimu-q30 through the bindings, qimu.Filter), the
stored estimate of a version 2 trace, the metrics added for them (error after convergence, bias
error after rests) and the target checks."""
import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from qimu import estimators, inputs, metrics, quaternion, targets
from qimu.eval import figures

REPO = Path(__file__).resolve().parents[2]
DATA = REPO / "tests" / "data"
REPLAY = REPO / "build" / "host" / "bin" / "qimu-replay"
needs_replay = pytest.mark.skipif(not REPLAY.exists(), reason="qimu-replay not built (run make)")
OURS = ("qimu-f32", "qimu-q30")
# A filter in the right frame follows rotations-rests to a few degrees (measured 1.8 deg 6D,
# 2.5 deg 9D); an ENU/NED/NWU mix-up gives at least 90 deg of heading error in 9D.
FRAME_TOL_DEG = 5.0
# Issue 7: the fixed-point filter stays within 0.1 deg RMS of the float one.
AGREE_DEG = 0.1


def qimu(*args, env=None):
    return subprocess.run([sys.executable, "-m", "qimu", *map(str, args)], capture_output=True,
                          text=True, cwd=REPO, env=env)


@pytest.fixture(scope="module")
def rests():
    return inputs.load(DATA / "rotations-rests.csv.gz")


def test_our_filters_are_registered():
    for name in OURS:
        est = estimators.get(name)
        assert est.modes == ("6d", "9d") and "qimu.Filter" in est.description
    r = qimu("eval", "--list")
    assert all(name in r.stdout for name in OURS)


@pytest.mark.parametrize("name", OURS)
@pytest.mark.parametrize("mode", ["6d", "9d"])
def test_our_filters_follow_recorded_motion_in_enu(rests, name, mode):
    out = estimators.get(name).run(rests, mode)
    assert out.quat.shape == (len(rests), 4)
    assert out.gyro_bias.shape == (len(rests), 3) and np.isfinite(out.gyro_bias).all()
    r = metrics.evaluate(out.quat, rests.quat, rests.eval_mask, mode == "6d", rests.t)
    assert r.total_deg < FRAME_TOL_DEG, r


def test_fixed_point_agrees_with_float(rests):
    a = estimators.get("qimu-f32").run(rests, "9d").quat
    b = estimators.get("qimu-q30").run(rests, "9d").quat
    diff = metrics.evaluate(b, a, np.ones(len(a), bool), six_d=False)
    assert diff.total_deg < AGREE_DEG


def test_a_cropped_recording_gives_the_same_floats_as_the_whole(rests):
    cropped = rests.crop(None, 40.0)
    assert cropped.source == ""
    for name in OURS:
        out = estimators.get(name).run(cropped, "9d").quat
        full = estimators.get(name).run(rests, "9d").quat[: len(cropped)]
        np.testing.assert_array_equal(out, full)  # the same samples, the header's config


@needs_replay
def test_eval_of_a_replay_output_measures_the_stored_estimate(tmp_path):
    """qimu-replay's output is a trace: `qimu eval` reads it and, by default, measures the
    estimate it carries beside the filters it runs; that estimate is the one qimu-q30 gives."""
    out = tmp_path / "est.csv"
    subprocess.run([str(REPLAY), "--filter", "q30", "--mode", "6d", DATA / "translations.csv.gz",
                    "-o", str(out)], check=True)
    r = qimu("eval", "-q", "-e", "qimu-q30", "-e", "estimate", "--json", tmp_path / "r.json", out)
    assert r.returncode == 0, r.stderr
    runs = {(x["estimator"], x["mode"]): x for x in json.loads((tmp_path / "r.json").read_text())["runs"]}
    assert set(runs) == {("qimu-q30", "6d"), ("qimu-q30", "9d"), ("estimate", "6d")}
    assert runs["estimate", "6d"]["total_deg"] == pytest.approx(runs["qimu-q30", "6d"]["total_deg"],
                                                               abs=1e-5)  # 9 digits stored
    r = qimu("eval", "-q", "-e", "estimate", DATA / "translations.csv.gz")
    assert r.returncode == 2 and "no input has estimate columns" in r.stderr


def test_replay_path_defaults_to_the_build_tree(monkeypatch):
    monkeypatch.delenv(estimators.REPLAY_ENV, raising=False)
    assert Path(estimators.replay_path()) == REPLAY


@pytest.mark.parametrize("text, message", [
    ("t,qw,qx,qy\n0,1,0,0\n", "no column 'qz'"),
    ("t,qw,qx,qy,qz\n0,1,0,0,0\n", "printed 1 quaternions for 2 samples"),
    ("t,qw,qx,qy,qz\n0,1,0,0,0\n1,1,0,x,0\n", "bad output"),
    ("", "printed nothing"),
])
def test_named_csv_errors(text, message):
    with pytest.raises(estimators.EstimatorError, match=message):
        estimators.parse_named_csv(text, 2, "p", ("qw", "qx", "qy", "qz"))


def test_named_csv_takes_columns_by_name():
    text = "bias_x,qz,qy,qx,qw,bias_y,bias_z\n0.1,0,0,0,1,0.2,0.3\n0.4,1,0,0,0,0.5,0.6\n"
    est = estimators.parse_named_csv(text, 2, "p", ("qw", "qx", "qy", "qz"),
                                     ("bias_x", "bias_y", "bias_z"))
    np.testing.assert_array_equal(est.quat, [[1, 0, 0, 0], [0, 0, 0, 1]])
    np.testing.assert_array_equal(est.gyro_bias, [[0.1, 0.2, 0.3], [0.4, 0.5, 0.6]])


# ---------------------------------------------------------------------------------------------
# Metrics: after convergence, bias after rests
# ---------------------------------------------------------------------------------------------
def _about_z(deg):
    return quaternion.quat_from_axis_angle([1.0, 0.0, 0.0], np.radians(deg))


def test_error_after_convergence_starts_at_the_convergence_time():
    t = np.arange(1000) * 0.01
    err = np.where(t < 2.0, 20.0, 1.0)
    err[500] = 3.0  # 3 deg at t = 5 s
    q_ref = np.tile([1.0, 0.0, 0.0, 0.0], (len(t), 1))
    r = metrics.evaluate(_about_z(err), q_ref, np.ones(len(t), bool), False, t)
    assert r.converge_s == pytest.approx(2.0)
    assert r.n_after == 800
    assert r.max_total_after_deg == pytest.approx(3.0)
    assert r.total_after_deg == pytest.approx(math.sqrt((799 + 9) / 800))
    assert r.inclination_after_deg == pytest.approx(r.total_after_deg)  # tilt about x only
    assert r.max_total_deg == pytest.approx(20.0)


def test_error_after_convergence_when_it_never_converges():
    t = np.arange(300) * 0.01
    q_ref = np.tile([1.0, 0.0, 0.0, 0.0], (len(t), 1))
    r = metrics.evaluate(_about_z(np.full(len(t), 10.0)), q_ref, np.ones(len(t), bool), False, t)
    assert r.converge_s is None
    assert r.n_after == r.n_eval and r.total_after_deg == pytest.approx(10.0)


def test_rest_segments_and_bias_error():
    t = np.arange(1000) * 0.01
    rest = np.zeros(len(t), bool)
    rest[0:300] = True  # 2.99 s
    rest[400:500] = True  # 0.99 s: too short
    rest[600:1000] = True  # to the end
    assert metrics.rest_segments(t, rest) == [(0, 299), (600, 999)]
    gyr = np.zeros((len(t), 3))
    gyr[:, 0] = np.radians(0.5)  # the bias the gyro shows at rest
    bias = np.zeros((len(t), 3))
    bias[299, 0] = np.radians(0.4)  # 0.1 deg/s short at the end of the first rest
    bias[999, 0] = np.radians(0.5)  # exact at the end of the last
    errs = metrics.rest_bias_errors(bias, gyr, t, rest)
    assert errs == pytest.approx([0.1, 0.0], abs=1e-12)


@needs_replay
def test_eval_figures_carry_the_new_keys(rests):
    out = estimators.get("qimu-f32").run(rests, "6d")
    fig, _ = figures(rests, out, "6d")
    assert fig["n_rests"] == 13  # rotations-rests: the start and twelve 5 s rests
    assert 0.0 <= fig["rest_bias_rms_deg_s"] <= fig["rest_bias_max_deg_s"]
    assert fig["total_after_deg"] <= fig["max_total_after_deg"]


# ---------------------------------------------------------------------------------------------
# Targets
# ---------------------------------------------------------------------------------------------
def _run(est, trace, mode, total, dataset="simulated", scenario=None):
    return {"estimator": est, "trace": trace, "mode": mode, "total_deg": total,
            "dataset": dataset, "groups": [scenario or trace]}


def test_scenario_targets_best_peer_and_strict_scenarios():
    runs = [_run("vqf", "slow", "9d", 2.0), _run("madgwick", "slow", "9d", 1.0),
            _run("qimu-f32", "slow", "9d", 1.09),
            _run("vqf", "vehicle", "9d", 3.0), _run("qimu-f32", "vehicle", "9d", 3.0),
            _run("vqf", "magnetic-disturbance", "6d", 1.0),
            _run("qimu-f32", "magnetic-disturbance", "6d", 1.05)]
    names = ["vqf", "madgwick", "qimu-f32"]
    cs = {(c["trace"], c["mode"]): c for c in targets.scenario_checks(runs, names)}
    slow = cs[("slow", "9d")]
    assert slow["best_peer"] == "madgwick" and slow["met"]
    assert slow["margin"] == pytest.approx(0.01)
    veh = cs[("vehicle", "9d")]
    assert not veh["met"] and "better than every peer" in veh["target"]  # equal is not better
    # the magnetic disturbance rule is 9D only: 6D gets the 10 % rule
    assert cs[("magnetic-disturbance", "6d")]["met"]
    text = "\n".join(targets.markdown(runs, [], names))
    assert "**missed** by 0.00 deg" in text and "`qimu-f32`: 2 of 3 scenario checks met" in text


def test_draw_targets_use_the_mean_over_draws_and_count_single_draws():
    # two draws of "slow": madgwick is best on draw a, vqf on draw b; by the mean vqf is best
    runs = [_run("vqf", "slow-a", "6d", 1.2, scenario="slow"),
            _run("madgwick", "slow-a", "6d", 1.0, scenario="slow"),
            _run("qimu-f32", "slow-a", "6d", 1.15, scenario="slow"),
            _run("vqf", "slow-b", "6d", 1.0, scenario="slow"),
            _run("madgwick", "slow-b", "6d", 1.6, scenario="slow"),
            _run("qimu-f32", "slow-b", "6d", 1.05, scenario="slow"),
            # a single trace of another scenario is not a set of draws
            _run("vqf", "tapping", "6d", 1.0), _run("qimu-f32", "tapping", "6d", 1.0),
            # vehicle: the strict rule applies to the means as well
            _run("vqf", "vehicle-a", "9d", 3.0, scenario="vehicle"),
            _run("qimu-f32", "vehicle-a", "9d", 2.0, scenario="vehicle"),
            _run("vqf", "vehicle-b", "9d", 3.0, scenario="vehicle"),
            _run("qimu-f32", "vehicle-b", "9d", 4.1, scenario="vehicle")]
    names = ["vqf", "madgwick", "qimu-f32"]
    cs = {(c["scenario"], c["mode"]): c for c in targets.draw_checks(runs, names)}
    assert set(cs) == {("slow", "6d"), ("vehicle", "9d")}
    slow = cs[("slow", "6d")]
    assert slow["best_peer"] == "vqf" and slow["best_peer_deg"] == pytest.approx(1.1)
    assert slow["value"] == pytest.approx(1.1) and slow["met"]
    # draw a: 1.15 > 1.1 x 1.0 (missed); draw b: 1.05 <= 1.1 x 1.0 (met)
    assert slow["n_draws"] == 2 and slow["draws_met"] == 1
    assert slow["worst_ratio"] == pytest.approx(1.15)
    veh = cs[("vehicle", "9d")]
    assert veh["value"] == pytest.approx(3.05) and not veh["met"] and veh["draws_met"] == 1
    text = "\n".join(targets.markdown(runs, [], names))
    assert "### Scenarios over several draws" in text
    assert "`qimu-f32`: 1 of 2 mean-over-draws checks met: missed on vehicle 9D." in text
    # a peer missing a draw is left out of the comparison: madgwick is then the only peer
    cs = {(c["scenario"], c["mode"]): c for c in targets.draw_checks(
        [r for r in runs if (r["estimator"], r["trace"]) != ("vqf", "slow-b")], names)}
    slow = cs[("slow", "6d")]
    assert slow["best_peer"] == "madgwick" and slow["n_peers_left_out"] == 1
    assert slow["best_peer_deg"] == pytest.approx(1.3) and slow["met"]
    # one of ours missing a draw fails the check, it does not vanish
    cs = {(c["scenario"], c["mode"]): c for c in targets.draw_checks(
        [r for r in runs if (r["estimator"], r["trace"]) != ("qimu-f32", "slow-b")], names)}
    slow = cs[("slow", "6d")]
    assert not slow["met"] and slow["missing_draws"] == 1 and slow["n_draws"] == 2
    assert slow["value"] == pytest.approx(1.15)  # the mean over the draw it has
    text = "\n".join(targets.markdown(
        [r for r in runs if (r["estimator"], r["trace"]) != ("qimu-f32", "slow-b")], [], names))
    assert "**missed**: no result on 1 of 2 draws" in text
    # the strict rule on means: equal is not better
    eq = [_run("vqf", "vehicle-a", "9d", 3.0, scenario="vehicle"),
          _run("qimu-f32", "vehicle-a", "9d", 2.0, scenario="vehicle"),
          _run("vqf", "vehicle-b", "9d", 3.0, scenario="vehicle"),
          _run("qimu-f32", "vehicle-b", "9d", 4.0, scenario="vehicle")]
    (veh,) = targets.draw_checks(eq, ["vqf", "qimu-f32"])
    assert veh["value"] == pytest.approx(3.0) and not veh["met"]


def test_broad_targets_against_vqf_and_the_others():
    def g(est, mode, total, incl):
        return {"dataset": "BROAD", "estimator": est, "mode": mode, "group": "all",
                "total_deg": total, "inclination_deg": incl}
    groups = [g("vqf", "9d", 2.3, 0.7), g("fusion", "9d", 11.0, 4.8), g("madgwick-broad", "9d", 4.8, 2.9),
              g("qimu-f32", "9d", 2.0, 0.8)]
    cs = targets.broad_checks(groups, ["vqf", "fusion", "madgwick-broad", "qimu-f32"])
    by = {c["target"]: c for c in cs}
    assert by["BROAD 9D mean total RMSE <= vqf"]["met"]
    assert by["BROAD 9D mean total RMSE <= vqf"]["margin"] == pytest.approx(0.3)
    assert not by["BROAD 9D mean inclination RMSE <= vqf"]["met"]
    other = [c for c in cs if "Fusion" in c["target"]][0]
    assert other["bound"] == pytest.approx(targets.CLEARLY_BELOW * 4.8) and other["met"]
    assert targets.markdown([], groups, ["vqf"]) == []  # no filter of ours: no section


@needs_replay
def test_eval_report_has_our_rows_and_the_targets(tmp_path):
    js, md = tmp_path / "r.json", tmp_path / "r.md"
    r = qimu("eval", "-q", "-e", "qimu-f32,qimu-q30,vqf", "--json", js, "--markdown", md,
             DATA / "translations.csv.gz", DATA / "vehicle.csv.gz")
    assert r.returncode == 0, r.stderr
    doc = __import__("json").loads(js.read_text())
    checks = doc["targets"]
    # two traces x two modes x two filters, each against vqf (the only peer of this run)
    assert len(checks) == 8 and {c["best_peer"] for c in checks} == {"vqf"}
    veh = [c for c in checks if c["trace"] == "vehicle"]
    assert all("better than every peer" in c["target"] for c in veh)
    for c in checks:
        run = [x for x in doc["runs"] if (x["estimator"], x["trace"], x["mode"])
               == (c["estimator"], c["trace"], c["mode"])][0]
        assert c["value"] == run["total_deg"]  # the figure of this run, not a typed-in one
    text = md.read_text()
    assert "## Targets of qimu's filters (issue 7)" in text and "| `qimu-q30` |" in text
    assert "bias error after rests" in text
