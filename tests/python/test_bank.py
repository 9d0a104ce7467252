# SPDX-License-Identifier: MIT
"""The scenario bank (qimu.sim.bank) and its runner (qimu bank): every family draws valid,
physically consistent traces quickly, each family has the property that makes it its class,
and the runner's report holds the figures of its runs."""
import json
import time

import numpy as np
import pytest

from qimu import cli, inputs, trace
from qimu import bank as runner
from qimu.quaternion import quat_conj as qconj, quat_rotate as qrot
from qimu.sim import bank, sensors, simulate
from qimu.sim.motion import GRAVITY_M_S2
from test_sim import angle_between, integrate_rk4

SHORT_S = 16.0                  # a short draw: past the settle time and the first events
SHORT_DRAW_S = 2.0              # wall time of one short draw, generous for a loaded machine
GYRO_INTEGRATION_TOL_RAD = 1e-6  # as test_sim: integrated ideal gyro vs the truth
SPECIFIC_FORCE_TOL_M_S2 = 1e-6
# At rest the drawn parts read |acc| = g within their offset and scale tolerance (20 mg and
# 1 % at 3 sigma, sensors.py) and the noise averaged over the rest.
REST_NORM_TOL_M_S2 = 0.5
# Rates at which the RK4 check (steps of two samples) resolves each family's fastest motion.
IDEAL_RATE_HZ = {"multirotor": 8000.0, "gyro-over-range": 4000.0, "handheld-fast": 4000.0}
FAMILIES = list(bank.FAMILIES)


def ideal(name, seed):
    return simulate(name, preset="ideal+mag", seed=seed, duration_s=SHORT_S,
                    rate_hz=IDEAL_RATE_HZ.get(name, 400.0))[0]


@pytest.mark.parametrize("name", FAMILIES)
def test_a_short_draw_is_a_valid_trace_and_quick(name, tmp_path):
    t0 = time.perf_counter()
    tr, info = simulate(name, seed=101, duration_s=SHORT_S)
    assert time.perf_counter() - t0 < SHORT_DRAW_S
    path = tmp_path / f"{name}.csv.gz"
    trace.write(tr, str(path))
    rec = inputs.load(str(path))
    assert len(rec) == info["rows"] > 0.9 * SHORT_S * float(tr.meta["rate_hz"])
    assert np.isfinite(rec.gyr).all() and np.isfinite(rec.acc).all()
    assert rec.eval_mask.any() and not rec.eval_mask[rec.t < bank.SETTLE_S].any()
    assert tr.meta["scenario"] == name and tr.meta["description"] == bank.FAMILIES[name].description
    rest = tr.at_rest
    if rest.any():
        norm = np.linalg.norm(tr.acc[rest], axis=1)
        assert abs(norm.mean() - GRAVITY_M_S2) < REST_NORM_TOL_M_S2


@pytest.mark.parametrize("name", FAMILIES)
def test_integrating_the_ideal_gyro_reproduces_the_truth(name):
    tr = ideal(name, 102)
    n = len(tr.t) - (len(tr.t) - 1) % 2
    q = integrate_rk4(tr.t[:n], tr.gyr[:n], tr.quat[0])
    err = angle_between(q, tr.quat[:n:2])
    assert err.max() < GYRO_INTEGRATION_TOL_RAD, f"max error {err.max():.3g} rad"


@pytest.mark.parametrize("name", FAMILIES)
def test_ideal_accelerometer_is_the_specific_force_of_the_truth(name):
    """Central differences of the truth velocity, rotated into the sensor frame with the truth
    quaternion of the trace (as test_sim)."""
    tr = ideal(name, 103)
    sc = bank.get(name, np.random.Generator(np.random.PCG64(103)))
    h = 2e-6
    v = sc.motion.velocity
    a_fd = (-v(tr.t + 2 * h) + 8 * v(tr.t + h) - 8 * v(tr.t - h) + v(tr.t - 2 * h)) / (12 * h)
    f = qrot(qconj(tr.quat), a_fd + np.array([0.0, 0.0, GRAVITY_M_S2]))
    err = np.abs(f - tr.acc).max()
    assert err < SPECIFIC_FORCE_TOL_M_S2 * max(1.0, np.abs(tr.acc).max() / 10), \
        f"max error {err:.3g} m/s^2"


def test_draws_differ_with_the_seed_and_repeat_with_it():
    a = trace.format_text(simulate("car-drive", seed=5, duration_s=10)[0])
    b = trace.format_text(simulate("car-drive", seed=5, duration_s=10)[0])
    c = trace.format_text(simulate("car-drive", seed=6, duration_s=10)[0])
    assert a == b and a != c


# ------------------------------------------------------------------------------------------
# What makes each class its class
# ------------------------------------------------------------------------------------------
def _motion(name, seed):
    return bank.get(name, np.random.Generator(np.random.PCG64(seed))).motion


@pytest.mark.parametrize("seed", [101, 201])
def test_car_drive_turns_at_5_to_15_deg_s_with_a_norm_of_about_10_5(seed):
    sc = bank.get("car-drive", np.random.Generator(np.random.PCG64(seed)))
    t = np.arange(0.0, sc.duration_s, 0.05)
    q, omega = sc.motion.orientation(t)
    yaw_rate = np.degrees(np.abs(sc.motion.heading(t)[1]))
    turning = yaw_rate > 4.9
    assert 10.0 < np.count_nonzero(turning) * 0.05 < 0.7 * sc.duration_s
    assert yaw_rate.max() < 15.0 + 1e-9
    norm = np.linalg.norm(sc.motion.specific_force(t, q)[turning], axis=1)
    assert 10.1 < np.median(norm) < 10.9
    assert not np.any(np.linalg.norm(omega, axis=1) < 1e-6)  # never at rest


@pytest.mark.parametrize("seed", [104, 105, 201])
def test_over_range_swings_exceed_the_configured_full_scale_for_0_4_to_1_1_s(seed):
    tr, info = simulate("gyro-over-range", seed=seed)
    fs = float(tr.meta["gyr_range_rad_s"])
    sc = bank.get("gyro-over-range", np.random.Generator(np.random.PCG64(seed)))
    assert fs == pytest.approx(sc.gyr_range_rad_s, abs=1e-6) and fs < np.radians(1001)
    # each swing: the rate above the range for 0.4-1.1 s (the hand's own motion adds a little)
    over = np.diff(np.concatenate([[0], np.linalg.norm(info["omega"], axis=1) > fs, [0]]).astype(int))
    spans = tr.t[np.flatnonzero(over == -1) - 1] - tr.t[np.flatnonzero(over == 1)]
    assert len(spans) >= 2 and np.all((spans > 0.38) & (spans < 1.12)), spans
    # the part clips at the range it is configured to
    assert info["saturated"]["gyr"] > 0 and np.abs(tr.gyr).max() <= fs * (1 + 1e-4)


def test_over_range_width_is_the_share_above_the_range():
    u = np.linspace(0.0, 1.0, 200001)
    rate = 140.0 * (u * (1 - u)) ** 3 / bank.STEP_PEAK_SLOPE
    for ratio in (1.3, 2.0, 2.5):
        assert np.mean(rate * ratio > 1.0) == pytest.approx(bank.over_range_width(ratio), abs=1e-4)


def test_multirotor_vibrates_at_150_to_200_hz_from_the_first_sample():
    tr, _ = simulate("multirotor", seed=105, duration_s=4.0)
    assert tr.meta["rate_hz"] == "1000" and not tr.at_rest.any()
    acc = tr.acc - tr.acc.mean(axis=0)
    spec = np.abs(np.fft.rfft(acc, axis=0)).sum(axis=1)
    f = np.fft.rfftfreq(len(acc), 1e-3)
    assert 150.0 <= f[np.argmax(spec[f > 20]) + np.count_nonzero(f <= 20)] <= 200.0


def test_slow_turns_turn_at_1_to_4_deg_s_between_rests():
    tr = simulate("slow-turns", seed=106, preset="ideal+mag")[0]
    rate = np.degrees(np.linalg.norm(tr.gyr, axis=1))
    assert rate.max() < 4.0 + 1e-9 and np.mean(rate > 0.99) > 0.3 and np.mean(tr.at_rest) > 0.1


def test_no_rest_start_has_no_rest_and_no_magnetometer():
    tr, _ = simulate("no-rest-start", seed=107)
    assert not tr.at_rest.any() and np.isnan(tr.mag).all()
    assert np.degrees(np.linalg.norm(tr.gyr[:5], axis=1)).min() > 1.0


def test_sustained_acceleration_lasts_tens_of_seconds():
    m = _motion("sustained-accel", 108)
    t = np.arange(0.0, 120.0, 0.1)
    assert np.count_nonzero(np.linalg.norm(m.linear_acceleration(t), axis=1) > 1.0) * 0.1 > 40


def test_slow_magnetic_change_moves_the_field_by_several_ut():
    m = _motion("mag-slow-change", 109)
    t = np.arange(0.0, 120.0, 0.5)
    b = m.field(t)
    assert np.linalg.norm(b - b[0], axis=1).max() > 5.0
    # slow: at most 50 uT (from one 25 uT disturbance to the opposite one) over 10 s or more,
    # STEP_PEAK_SLOPE * 5 uT/s at the steepest; a passing magnet makes hundreds of uT/s
    assert np.abs(np.diff(b, axis=0)).max() / 0.5 < bank.STEP_PEAK_SLOPE * 5.0


def test_temperature_drift_moves_the_gyro_bias_as_drawn():
    sc = bank.get("temp-drift", np.random.Generator(np.random.PCG64(124)))  # 0.26 deg/s
    tr, info = simulate("temp-drift", seed=124)
    err = tr.gyr - info["omega"]  # at rest: the bias and the noise
    first = tr.at_rest & (tr.t < bank.SETTLE_S)
    last = tr.at_rest & (tr.t > tr.t[np.flatnonzero(tr.at_rest)[-1]] - 5.0)
    measured = err[last].mean(axis=0) - err[first].mean(axis=0)
    drawn = sc.gyr_bias_extra(tr.t[last]).mean(axis=0) - sc.gyr_bias_extra(tr.t[first]).mean(axis=0)
    # beside the drift: the part's own bias random walk (4 sigma over the time between the
    # windows) and its scale errors (3 % of the drift, sensors.py)
    walk = 4.0 * sensors.get_preset(tr.meta["preset"]).gyr.bias_rw * np.sqrt(tr.t[last].mean())
    assert np.abs(drawn).max() > 3 * walk
    np.testing.assert_allclose(measured, drawn, atol=0.03 * np.abs(drawn).max() + walk)


def test_timing_faults_jitter_drop_and_leave_gaps():
    tr, info = simulate("timing-faults", seed=111)
    dt = np.diff(tr.t) * float(tr.meta["rate_hz"])
    assert float(tr.meta["jitter_periods"]) >= 0.05 and info["dropped"] > 0.005 * len(tr.t)
    assert dt.max() > 0.05 * float(tr.meta["rate_hz"])  # a gap of 50 ms or more
    assert np.std(dt[dt < 1.5]) > 0.05


def test_mounted_angle_turns_the_sensor_away_from_the_car():
    tr = simulate("mounted-angle", seed=112, preset="ideal+mag")[0]
    up_sensor = tr.acc[tr.at_rest].mean(axis=0)
    assert tr.at_rest[tr.t < bank.SETTLE_S].all()
    tilt = np.degrees(np.arccos(up_sensor[2] / np.linalg.norm(up_sensor)))
    sc = bank.get("mounted-angle", np.random.Generator(np.random.PCG64(112)))
    mount_deg = np.degrees(sc.motion.chain[3][1].value)
    assert 0.0 <= mount_deg <= 180.0 and tilt > 1.0


# ------------------------------------------------------------------------------------------
# The runner
# ------------------------------------------------------------------------------------------
def test_runner_reports_means_worst_draws_targets_and_the_alternative_build(tmp_path, capsys):
    from qimu import estimators

    js, md = tmp_path / "b.json", tmp_path / "b.md"
    argv = ["bank", "--family", "no-rest-start,mounted-angle", "--draws", "1", "--split", "tune",
            "--max-duration", "12", "-e", "qimu-f32,qimu-q30,vqf,fusion", "-q",
            "--replay-alt", estimators.replay_path(), "--out", str(tmp_path / "draws"),
            "--json", str(js), "--markdown", str(md)]
    assert cli.main(argv) == 0
    doc = json.loads(js.read_text())
    runs = doc["runs"]
    names = {"qimu-f32", "qimu-q30", "vqf", "fusion", "qimu-f32-alt", "qimu-q30-alt"}
    assert {r["estimator"] for r in runs} == names
    assert {(r["family"], r["mode"]) for r in runs} == {
        ("no-rest-start", "6d"), ("mounted-angle", "6d"), ("mounted-angle", "9d")}
    assert doc["seeds"] == {"tune": [runner.TUNE_SEED_BASE + 1]}
    by = {(r["family"], r["mode"], r["estimator"]): r for r in runs}
    for key, r in by.items():  # the same build twice: the same figures
        if key[2].endswith("-alt"):
            base = by[(key[0], key[1], key[2][:-4])]
            assert r["total_deg"] == base["total_deg"] and r["inclination_deg"] == base["inclination_deg"]
    for s in doc["summary"]:
        r = by[(s["family"], s["mode"], s["estimator"])]
        assert s["mean_total_deg"] == s["worst_total_deg"] == r["total_deg"]
    assert len(doc["agreement"]) == 6 and all(a["rms_deg"] < runner.AGREE_DEG for a in doc["agreement"])
    checks = doc["family_checks"]
    assert {(c["family"], c["mode"]) for c in checks} == {
        ("no-rest-start", "6d"), ("mounted-angle", "6d"), ("mounted-angle", "9d")}
    for c in checks:
        peer = min(("vqf", "fusion"), key=lambda n: by[(c["family"], c["mode"], n)][c["figure"]])
        assert c["best_peer"] == peer
        assert c["ratio"] == pytest.approx(by[(c["family"], c["mode"], c["estimator"])][c["figure"]]
                                           / by[(c["family"], c["mode"], peer)][c["figure"]])
    text = md.read_text()
    assert "## Targets, tuning draws" in text and "## Summary, tuning draws" in text
    assert "### mounted-angle" in text and "evaluation draws" not in text.split("## Targets")[1]
    # the report again from the JSON alone: the same text
    md2 = tmp_path / "again.md"
    assert cli.main(["bank", "--from-json", str(js), "--markdown", str(md2), "-q"]) == 0
    assert md2.read_text() == text


def test_catastrophic_needs_twice_the_best_peer_and_5_deg():
    base = {"family": "f", "split": "eval", "seed": 201, "draw": "d", "mode": "6d"}
    rs = [dict(base, estimator="vqf", total_deg=2.0, inclination_deg=1.0),
          dict(base, estimator="fusion", total_deg=3.0, inclination_deg=4.0),
          dict(base, estimator="qimu-f32", total_deg=5.5, inclination_deg=4.5)]
    cat = runner.catastrophic(rs)
    assert [(c["estimator"], c["figure"]) for c in cat] == [("qimu-f32", "total_deg")]
    rs[2]["total_deg"] = 4.9
    assert runner.catastrophic(rs) == []


@pytest.mark.parametrize("argv,message", [
    (["bank", "--family", "nonesuch"], "unknown family 'nonesuch'"),
    (["bank", "--draws", "0"], "expected a positive integer"),
    (["bank", "--replay-alt", "/nonexistent/qimu-replay"], "not an executable file"),
])
def test_runner_bad_input_is_one_line_and_exit_2(argv, message, capsys):
    try:
        code = cli.main(argv)
    except SystemExit as e:  # argparse's own errors
        code = e.code
    assert code == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1


def test_line_progress_prints_each_tenth_once(capsys):
    with runner.LineProgress(quiet=False) as prog:
        task = prog.add_task("evaluating", total=35)
        for _ in range(35):
            prog.advance(task)
    lines = capsys.readouterr().err.splitlines()
    assert [ln.split(" (")[0] for ln in lines] == [
        f"evaluating: {k} of 35" for k in (4, 7, 11, 14, 18, 21, 25, 28, 32, 35)]


def test_every_description_fits_the_c_trace_reader():
    """The description is a header value of every draw: qimu-replay's reader keeps at most
    QIMU_TRACE_MAX_VALUE - 1 characters of one (ports/host/trace_csv.h)."""
    import re
    from conftest import REPO

    text = (REPO / "ports" / "host" / "trace_csv.h").read_text()
    limit = int(re.search(r"#define QIMU_TRACE_MAX_VALUE\s+(\d+)", text).group(1))
    for fam in bank.FAMILIES.values():
        assert len(fam.description) < limit, fam.name
