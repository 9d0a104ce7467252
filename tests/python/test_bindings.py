# SPDX-License-Identifier: MIT
"""The Python bindings of the C library (qimu.Filter, qimu.core): the same floats as qimu-replay,
bit for bit, on committed traces (6D and 9D, float and fixed point), the C defaults as keyword
defaults, the per-sample and batch paths agreeing, and the quaternion functions against the
double-precision helpers of qimu.quaternion."""
import inspect
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import qimu
from qimu import _core, core, replay, trace
from qimu.filter import FLAGS, Filter, default_config
from qimu.quaternion import quat_from_axis_angle, quat_mul, quat_rotate

REPO = Path(__file__).resolve().parents[2]
DATA = REPO / "tests" / "data"
REPLAY = REPO / "build" / "host" / "bin" / "qimu-replay"
needs_replay = pytest.mark.skipif(not REPLAY.exists(), reason="qimu-replay not built (run make)")
# Traces that reach every path of the run: dropped rows and jitter (per-sample dt), a slower
# magnetometer (mag_rate_hz), a disturbed field, gimbal lock, a rate of 1 kHz.
TRACES = ("vehicle", "magnetic-disturbance", "pitch-90", "high-rate", "rotations-rests")
# Float quaternion functions against the double helpers: a few float roundings [-].
F32_TOL = 2e-6
# Q2.30 against float: the fixed-point core's error bounds are a few LSB (quat_q30.h); 1e-6 is
# 1000 LSB, far below any wrong formula.
Q30_TOL = 1e-6
F32 = np.float32


def c_replay(path, tmp_path, *args):
    out = tmp_path / "est.csv"
    subprocess.run([str(REPLAY), *args, str(path), "-o", str(out)], check=True, timeout=120)
    return trace.read(out)


def assert_same_floats(stored, batch):
    """A version 2 trace's estimate (9 significant digits) against a Batch: the same float32
    values (the Batch's float64 arrays hold float32 values exactly), and the same flags."""
    for a in (batch.quat, batch.bias_rad_s):
        np.testing.assert_array_equal(a.astype(F32).astype(float), a)
    np.testing.assert_array_equal(stored.quat.astype(F32), batch.quat.astype(F32))
    np.testing.assert_array_equal(stored.bias_rad_s.astype(F32), batch.bias_rad_s.astype(F32))
    np.testing.assert_array_equal(stored.flags, batch.flags.astype(np.int64))


@needs_replay
@pytest.mark.parametrize("name", TRACES)
@pytest.mark.parametrize("arithmetic", ["f32", "q30"])
@pytest.mark.parametrize("mode", ["6d", "9d"])
def test_the_bindings_give_qimu_replays_floats(tmp_path, name, arithmetic, mode):
    path = DATA / f"{name}.csv.gz"
    ref = c_replay(path, tmp_path, "--filter", arithmetic, "--mode", mode)
    out = replay.run(trace.read(path), arithmetic, mode)
    assert_same_floats(ref.estimate, out)


@needs_replay
@pytest.mark.parametrize("arithmetic", ["f32", "q30"])
def test_fixed_rate_and_another_frame_too(tmp_path, arithmetic):
    path = DATA / "vehicle.csv.gz"
    ref = c_replay(path, tmp_path, "--filter", arithmetic, "--rate", "100", "--frame", "ned",
                   "--set", "tau_accel_s=2.5")
    out = replay.run(trace.read(path), arithmetic, "9d", "NED", 100.0, {"tau_accel_s": 2.5})
    assert_same_floats(ref.estimate, out)
    assert ref.meta["estimate_earth_frame"] == "NED"


@needs_replay
def test_qimu_replay_the_command_writes_what_the_c_tool_writes(tmp_path):
    path = DATA / "magnetic-disturbance.csv.gz"
    ref = c_replay(path, tmp_path, "--filter", "q30", "--mode", "6d")
    out = tmp_path / "py.csv.gz"
    r = subprocess.run([sys.executable, "-m", "qimu", "replay", "--filter", "q30", "--mode", "6d",
                        str(path), "-o", str(out)], capture_output=True, text=True, cwd=REPO)
    assert r.returncode == 0, r.stderr
    got = trace.read(out)
    np.testing.assert_array_equal(got.estimate.quat, ref.estimate.quat)
    np.testing.assert_array_equal(got.estimate.flags, ref.estimate.flags)
    np.testing.assert_array_equal(got.estimate.bias_rad_s, ref.estimate.bias_rad_s)
    src = trace.read(path)
    np.testing.assert_array_equal(got.gyr, src.gyr)
    np.testing.assert_array_equal(got.quat, src.quat)
    assert got.meta["estimate_mode"] == "6d" and got.meta["estimate_earth_frame"] == "ENU"


def test_every_keyword_default_is_the_c_default():
    c = _core.config_defaults()
    params = inspect.signature(Filter).parameters
    names = [n for n in params if n != "arithmetic"]
    assert set(names) == set(c), "a config field of cf_config.h is not a keyword"
    for name in names:
        mine = params[name].default
        if name == "earth_frame":
            assert mine == "ENU" and c[name] == 0
        elif name == "alignment":
            assert tuple(mine) == tuple(c[name])
        else:
            assert F32(mine) == F32(c[name]), name
    assert default_config()["earth_frame"] == "ENU"


def _motion(n=600, seed=3):
    rng = np.random.default_rng(seed)
    t = np.arange(n) / 100.0
    gyr = np.stack([0.3 * np.sin(t), 0.2 * np.cos(0.7 * t), 0.5 * np.sin(0.3 * t)], axis=1)
    acc = np.array([0.0, 0.0, 9.81]) + 0.05 * rng.standard_normal((n, 3))
    mag = np.array([20.0, 0.0, -40.0]) + 0.2 * rng.standard_normal((n, 3))
    mag[1::4] = np.nan  # a magnetometer at a quarter of the rate
    return gyr, acc, mag


@pytest.mark.parametrize("arithmetic", ["f32", "q30"])
def test_update_and_update_batch_agree(arithmetic):
    gyr, acc, mag = _motion()
    a = Filter(arithmetic=arithmetic, mag_rate_hz=75.0)
    rows = [a.update(g, x, None if np.isnan(m).all() else m, 0.01) for g, x, m in zip(gyr, acc, mag)]
    b = Filter(arithmetic=arithmetic, mag_rate_hz=75.0).update_batch(gyr, acc, mag, dt=0.01)
    np.testing.assert_array_equal(np.array([r.quat for r in rows]), b.quat)
    np.testing.assert_array_equal(np.array([r.flags for r in rows]), b.flags)
    np.testing.assert_array_equal(np.array([r.bias_rad_s for r in rows]), b.bias_rad_s)
    np.testing.assert_array_equal(a.quat, b.quat[-1])
    assert a.flags == b.flags[-1] and a.skipped == (0, 0, 0)


def test_float32_input_is_the_float64_input_rounded():
    gyr, acc, mag = _motion()
    a = Filter().update_batch(gyr.astype(F32), acc.astype(F32), mag.astype(F32))
    b = Filter().update_batch(gyr.astype(F32).astype(float), acc.astype(F32).astype(float),
                              mag.astype(F32).astype(float))
    np.testing.assert_array_equal(a.quat, b.quat)


def test_time_steps():
    gyr, acc, _ = _motion()
    fixed = Filter(sample_rate_hz=50.0).update_batch(gyr, acc)
    step = Filter(sample_rate_hz=50.0).update_batch(gyr, acc, dt=np.full(len(gyr), 0.02))
    other = Filter(sample_rate_hz=50.0).update_batch(gyr, acc, dt=0.01)
    # the same step two ways (the gains per sample are the configured ones, or scaled by 1)
    np.testing.assert_allclose(fixed.quat, step.quat, atol=1e-6)
    assert np.max(np.abs(fixed.quat - other.quat)) > 1e-3  # half the step: another rotation
    bad = Filter().update_batch(gyr[:2], acc[:2], dt=[0.01, 0.0])
    assert bad.flags[1] & FLAGS["dt_invalid"] and not bad.flags[0] & FLAGS["dt_invalid"]


@pytest.mark.parametrize("arithmetic", ["f32", "q30"])
def test_reset_forgets_the_orientation_and_keeps_the_bias(arithmetic):
    gyr, acc, mag = _motion()
    f = Filter(arithmetic=arithmetic)
    f.update_batch(gyr, acc, mag)
    bias = f.bias_rad_s
    f.set_quat(quat_from_axis_angle([1.0, 0.0, 0.0], 1.0))
    f.reset()
    np.testing.assert_array_equal(f.bias_rad_s, bias)
    after = f.update(gyr[0], acc[0])  # 6D: the first sample levels it, heading 0
    assert after.flags & FLAGS["initializing"]
    assert abs(core.quat_angle_between_f32(after.quat, (1.0, 0.0, 0.0, 0.0))) < 0.1  # level


def test_set_quat_and_set_bias():
    f = Filter(arithmetic="q30")
    f.set_bias((0.01, -0.02, 0.03))
    np.testing.assert_allclose(f.bias_rad_s, (0.01, -0.02, 0.03), atol=1e-7)  # Q25: 3e-8
    assert f.flags & FLAGS["bias_valid"]
    q = quat_from_axis_angle([0.0, 0.0, 1.0], 0.5)
    f.set_quat(q)
    np.testing.assert_allclose(f.quat, q, atol=1e-7)


@pytest.mark.parametrize("kwargs, message", [
    ({"tau_accel_s": -1.0}, "out of range"),
    ({"sample_rate_hz": 0.0}, "out of range"),
    ({"arithmetic": "f64"}, "arithmetic must be one of f32, q30"),
    ({"earth_frame": "XYZ"}, "earth_frame must be one of ENU, NED, NWU"),
    ({"alignment": (1.0, 0.0)}, "alignment must be a quaternion"),
])
def test_a_bad_configuration_is_a_value_error(kwargs, message):
    with pytest.raises(ValueError, match=message):
        Filter(**kwargs)


def test_bad_arrays_are_value_errors():
    f = Filter()
    with pytest.raises(ValueError, match=r"acc has shape \(3, 3\), expected \(2, 3\)"):
        f.update_batch(np.zeros((2, 3)), np.zeros((3, 3)))
    with pytest.raises(ValueError, match="gyr has shape"):
        f.update_batch(np.zeros((2, 4)), np.zeros((2, 3)))
    with pytest.raises(ValueError, match="gyr must have 3 values"):
        f.update([0.0, 0.0], [0.0, 0.0, 9.8])


def test_the_package_exports_the_api_lazily():
    assert qimu.Filter is Filter and qimu.core is core
    assert core.LIB_VERSION == qimu.__version__
    with pytest.raises(AttributeError):
        qimu.nothing  # noqa: B018


def _unit(rng):
    q = rng.standard_normal(4)
    return q / np.linalg.norm(q)


def test_float_quaternion_functions_match_the_double_helpers():
    rng = np.random.default_rng(7)
    for _ in range(50):
        p, q, v = _unit(rng), _unit(rng), rng.standard_normal(3)
        np.testing.assert_allclose(core.quat_mul_f32(p, q), quat_mul(p, q), atol=F32_TOL)
        np.testing.assert_allclose(core.quat_rotate_f32(q, v), quat_rotate(q, v),
                                   atol=F32_TOL * np.linalg.norm(v) * 4)
        back = core.quat_rotate_inv_f32(q, core.quat_rotate_f32(q, v))
        np.testing.assert_allclose(back, v, atol=F32_TOL * np.linalg.norm(v) * 8)
        axis, angle = core.quat_to_axis_angle_f32(core.quat_canonical_f32(q))
        np.testing.assert_allclose(core.quat_from_axis_angle_f32(axis, angle),
                                   core.quat_canonical_f32(q), atol=1e-5)
        yaw, pitch, roll = core.quat_to_euler_zyx_f32(q)
        r = core.quat_from_euler_zyx_f32(yaw, pitch, roll)
        assert abs(abs(core.quat_dot_f32(r, q)) - 1.0) < 1e-5
        assert core.quat_angle_between_f32(q, q) < 1e-3
        m = core.quat_to_matrix_f32(q)
        np.testing.assert_allclose(np.array(m) @ v, quat_rotate(q, v), atol=1e-5 * np.linalg.norm(v))
        assert abs(abs(core.quat_dot_f32(core.quat_from_matrix_f32(m), q)) - 1.0) < 1e-5
        np.testing.assert_allclose(core.quat_exp_f32(core.quat_log_f32(q)),
                                   core.quat_canonical_f32(q), atol=1e-5)
    half = core.quat_slerp_f32((1.0, 0.0, 0.0, 0.0), tuple(quat_from_axis_angle([0, 0, 1], 1.0)),
                               0.5)
    np.testing.assert_allclose(half, quat_from_axis_angle([0, 0, 1], 0.5), atol=F32_TOL)


def _q30(q):
    return tuple(int(round(x * core.Q30_ONE)) for x in q)


def test_fixed_point_quaternion_functions_match_the_float_ones():
    rng = np.random.default_rng(11)
    for _ in range(50):
        p, q = _unit(rng), _unit(rng)
        prod = np.array(core.quat_mul_q30(_q30(p), _q30(q))) / core.Q30_ONE
        np.testing.assert_allclose(prod, quat_mul(p, q), atol=Q30_TOL)
        v = rng.uniform(-100, 100, 3)
        vq = tuple(int(round(x * 2 ** core.ACCEL_FRAC)) for x in v)
        rot = np.array(core.quat_rotate_q30(_q30(q), vq)) / 2 ** core.ACCEL_FRAC
        np.testing.assert_allclose(rot, quat_rotate(q, v), atol=1e-3)  # Q16: 1.5e-5 per LSB
        assert abs(core.quat_norm_q30(_q30(q)) / core.Q30_ONE - 1.0) < Q30_TOL
    one_rad = int(round(1.0 * 2 ** core.ANGLE_FRAC))
    z = core.quat_from_axis_angle_q30((0, 0, core.Q30_ONE), one_rad)
    np.testing.assert_allclose(np.array(z) / core.Q30_ONE, quat_from_axis_angle([0, 0, 1], 1.0),
                               atol=Q30_TOL)
    yaw, pitch, roll = core.quat_to_euler_zyx_q30(z)
    assert math.isclose(yaw / 2 ** core.ANGLE_FRAC, 1.0, abs_tol=1e-5) and pitch == roll == 0
