# SPDX-License-Identifier: MIT
"""The simulator's validation: exact truth, specific force, noise statistics, determinism."""
import subprocess
import sys

import numpy as np
import pytest

from qimu import trace
from qimu.sim import scenarios, sensors, simulate
from qimu.quaternion import quat_conj as qconj, quat_mul as qmul, quat_rotate as qrot
from qimu.sim.motion import GRAVITY_M_S2, Motion, Sine, Spin, Step

GYRO_INTEGRATION_TOL_RAD = 1e-6   # the brief: whole-scenario error of the integrated ideal gyro
SPECIFIC_FORCE_TOL_M_S2 = 1e-6    # finite-difference truth vs the ideal accelerometer
ALLAN_TOL = 0.10                  # relative, for Allan slopes and levels


def integrate_rk4(t, omega, q0):
    """q' = q (0, omega) / 2 by classic RK4 with steps of two samples, the middle sample
    serving as the midpoint rate (uniform sampling). Returns q at the even samples.

    The equation is linear with the rate multiplying from the right, so an RK4 step from q is
    q times the RK4 step from the identity: the steps P_k are computed all at once and
    chained by a prefix product (Hillis-Steele scan, log2(n) vectorized passes)."""
    w0, w1, w2 = omega[0:-2:2], omega[1:-1:2], omega[2::2]
    h = (t[2::2] - t[0:-2:2])[:, None]
    one = np.tile([1.0, 0.0, 0.0, 0.0], (len(h), 1))

    def deriv(q, w):
        return 0.5 * qmul(q, np.concatenate([np.zeros((len(w), 1)), w], axis=1))
    k1 = deriv(one, w0)
    k2 = deriv(one + 0.5 * h * k1, w1)
    k3 = deriv(one + 0.5 * h * k2, w1)
    k4 = deriv(one + h * k3, w2)
    p = one + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
    p /= np.linalg.norm(p, axis=1, keepdims=True)
    p = np.concatenate([q0[None, :], p])
    d = 1
    while d < len(p):
        p[d:] = qmul(p[:-d], p[d:])
        d *= 2
    return p / np.linalg.norm(p, axis=1, keepdims=True)


def angle_between(qa, qb):
    """Rotation angle of qa* qb, accurate near zero (atan2, not arccos)."""
    d = qmul(qconj(qa), qb)
    return 2.0 * np.arctan2(np.linalg.norm(d[:, 1:], axis=1), np.abs(d[:, 0]))


def ideal(name, rate=None, duration=None):
    return simulate(name, preset="ideal+mag", seed=1, rate_hz=rate, duration_s=duration)[0]


# Rates for the integration check: the long scenarios lower (a short Python loop), the fast
# and vibrating ones higher, so that the RK4 step (two samples) resolves the motion; the
# integrator's own error falls 16x per halving of the step.
INTEGRATION_RATE = {"static-long": 20.0, "bias-drift-30min": 40.0, "vehicle": 50.0,
                    "fast-rotations": 1600.0, "vibration": 4000.0}


@pytest.mark.parametrize("name", list(scenarios.SCENARIOS))
def test_integrating_the_ideal_gyro_reproduces_the_truth(name):
    tr = ideal(name, rate=INTEGRATION_RATE.get(name))
    n = len(tr.t) - (len(tr.t) - 1) % 2
    q = integrate_rk4(tr.t[:n], tr.gyr[:n], tr.quat[0])
    err = angle_between(q, tr.quat[:n:2])
    assert err.max() < GYRO_INTEGRATION_TOL_RAD, f"max error {err.max():.3g} rad"


def test_integration_check_catches_a_wrong_rate():
    """The check above would fail if the body rate were off by 1e-4 of itself."""
    tr = ideal("slow-rotations")
    q = integrate_rk4(tr.t, tr.gyr * (1 + 1e-4), tr.quat[0])
    assert angle_between(q, tr.quat[::2][:len(q)]).max() > 10 * GYRO_INTEGRATION_TOL_RAD


@pytest.mark.parametrize("name", list(scenarios.SCENARIOS))
def test_ideal_accelerometer_is_the_specific_force_of_the_truth(name):
    """Independent route: acceleration by 4th-order central differences of the truth velocity
    (error ~ h^4 v^(5) / 30, and ~ h^2 where the snap of a step jumps: below 1e-8 here),
    rotated
    into the sensor frame with the truth quaternion read back from the trace."""
    rng = np.random.Generator(np.random.PCG64(1))
    sc = scenarios.get(name, rng)
    tr = ideal(name, rate=INTEGRATION_RATE.get(name))
    h = 2e-6
    v = sc.motion.velocity
    a_fd = (-v(tr.t + 2 * h) + 8 * v(tr.t + h) - 8 * v(tr.t - h) + v(tr.t - 2 * h)) / (12 * h)
    f = qrot(qconj(tr.quat), a_fd + np.array([0.0, 0.0, GRAVITY_M_S2]))
    err = np.abs(f - tr.acc).max()
    assert err < SPECIFIC_FORCE_TOL_M_S2, f"max error {err:.3g} m/s^2"


def test_rest_flag_matches_the_motion():
    tr = ideal("rotations-rests")
    moving = np.linalg.norm(tr.gyr, axis=1) > 0
    assert not np.any(tr.at_rest & moving)
    assert np.all(tr.at_rest[tr.t < 3.0])
    assert 0.2 < np.mean(tr.at_rest) < 0.9


def test_profiles_derivatives_are_consistent():
    t = np.linspace(0, 10, 20001)
    for prof in (Step(1, 2, 3.0), Spin(1, 0.5, 2, 5.0), Sine(1, 9, 0.7, 1.3, 1.5, 0.4)):
        v, d1, d2 = prof.eval(t)
        np.testing.assert_allclose(np.gradient(v, t), d1, atol=1e-5 * max(1, abs(d1).max()))
        np.testing.assert_allclose(np.gradient(d1, t), d2, atol=1e-3 * max(1, abs(d2).max()))


def test_fast_rotations_reach_1000_deg_s_and_vehicle_has_sustained_acceleration():
    tr = ideal("fast-rotations")
    assert np.degrees(np.linalg.norm(tr.gyr, axis=1).max()) == pytest.approx(1000, rel=1e-6)
    sc = scenarios.get("vehicle", np.random.Generator(np.random.PCG64(1)))
    t = np.arange(0, 180, 0.1)
    lateral = np.linalg.norm(sc.motion.linear_acceleration(t)[:, :2], axis=1)
    assert np.count_nonzero(lateral > 1.0) * 0.1 > 40  # > 40 s above 1 m/s^2


def test_pitch_passes_through_plus_and_minus_90():
    tr = ideal("pitch-90")
    # body x axis in the earth frame: its z component is sin(pitch)
    xz = qrot(tr.quat, np.tile([1.0, 0.0, 0.0], (len(tr.t), 1)))[:, 2]
    assert xz.max() > 1 - 1e-9 and xz.min() < -1 + 1e-9


def test_magnet_disturbs_the_field_and_saturates():
    tr, info = simulate("magnetic-disturbance", seed=1)
    norm = np.linalg.norm(tr.mag[~np.isnan(tr.mag[:, 0])], axis=1)
    assert norm.min() < 45 and norm.max() > 300
    assert info["saturated"]["mag"] > 0


def allan(y, fs, taus):
    """Overlapping Allan deviation (IEEE Std 952-1997, annex C) of rate samples y (n,)."""
    theta = np.concatenate([[0.0], np.cumsum(y)]) / fs
    out = []
    for tau in taus:
        m = int(round(tau * fs))
        d = theta[2 * m:] - 2 * theta[m:-m] + theta[:-2 * m]
        out.append(np.sqrt(np.mean(d * d) / (2 * (m / fs) ** 2)))
    return np.array(out)


def fit_loglog(taus, adev):
    slope, icpt = np.polyfit(np.log(taus), np.log(adev), 1)
    return slope, np.exp(icpt)


@pytest.mark.parametrize("part,triad,seed", [("lsm6dsox", "gyr", 7), ("mpu6050", "gyr", 8),
                                             ("icm42688p", "gyr", 9), ("lsm6dsox", "acc", 10)])
def test_allan_deviation_of_a_long_static_trace_matches_the_configuration(part, triad, seed):
    """White noise: slope -1/2 and sigma(tau) sqrt(tau) = N. Bias random walk: slope +1/2 and
    sigma(tau) / sqrt(tau / 3) = K. The random walk is set so that the two cross at
    tau_c = 1 s; an 8.3 h trace at 40 Hz then has a white region (2-4 samples, random walk
    <= 1 % of the variance) and a random-walk region (10-30 s, white noise <= 1 %) with 1000+
    clusters. The Allan variance is averaged over the three axes. Quantization is off here."""
    fs, seconds, tau_c = 40.0, 30000.0, 1.0
    spec0 = getattr(sensors.get_preset(part), triad)
    n_w = spec0.noise_density
    k_rw = np.sqrt(3) * n_w / tau_c
    spec = sensors.replace(spec0, bias_rw=k_rw, bias_tol=0.0, scale_tol=0.0, cross_tol=0.0)
    rng = np.random.Generator(np.random.PCG64(seed))  # the output scales with N: vary seeds
    tri = sensors.Triad(spec, rng, quantize=False)
    t = np.arange(int(seconds * fs)) / fs
    y, _ = tri.measure(np.zeros((len(t), 3)), t, fs, rng)

    def adev(taus):
        return np.sqrt(np.mean([allan(y[:, a], fs, taus) ** 2 for a in range(3)], axis=0))

    white = np.array([2.0, 3.0, 4.0]) / fs
    slope, _ = fit_loglog(white, adev(white))
    level = np.mean(adev(white) * np.sqrt(white))
    assert abs(slope + 0.5) < 0.5 * ALLAN_TOL, f"white slope {slope:.3f}"
    assert abs(level / n_w - 1) < ALLAN_TOL, f"white level {level / n_w:.3f} of N"
    walk = np.array([10.0, 15.0, 20.0, 30.0]) * tau_c
    slope, _ = fit_loglog(walk, adev(walk))
    level = np.mean(adev(walk) / np.sqrt(walk / 3))
    assert abs(slope - 0.5) < 0.5 * ALLAN_TOL, f"random-walk slope {slope:.3f}"
    assert abs(level / k_rw - 1) < ALLAN_TOL, f"random-walk level {level / k_rw:.3f} of K"


def test_quantized_output_is_whole_lsbs_and_saturates_at_full_scale():
    tr, info = simulate("tapping", seed=2)
    lsb = float(tr.meta["acc_range_m_s2"]) / 32768
    counts = tr.acc / lsb
    assert np.abs(counts - np.rint(counts)).max() < 1e-3  # 6 written decimals of a 2.4e-3 LSB
    assert info["saturated"]["acc"] > 0
    assert counts.max() <= 32767 + 1e-3 and counts.min() >= -32768 - 1e-3
    at_limit = np.isclose(counts, 32767, atol=1e-3) | np.isclose(counts, -32768, atol=1e-3)
    assert np.count_nonzero(at_limit) >= info["saturated"]["acc"]


def test_same_seed_same_trace_other_seed_other_trace():
    a = trace.format_text(simulate("slow-rotations", seed=5, duration_s=20)[0])
    b = trace.format_text(simulate("slow-rotations", seed=5, duration_s=20)[0])
    c = trace.format_text(simulate("slow-rotations", seed=6, duration_s=20)[0])
    assert a == b and a != c


def test_mag_has_its_own_rate_and_rows_are_dropped_and_jittered():
    tr, info = simulate("high-rate", seed=3)
    has = ~np.isnan(tr.mag[:, 0])
    assert np.mean(np.diff(tr.t[has])) == pytest.approx(0.01, rel=0.01)
    assert info["dropped"] > 0
    dt = np.diff(tr.t)
    assert 0 < np.std(dt[dt < 0.0015]) < 0.0001
    assert dt.max() > 0.0019  # a gap where a row was dropped


def run_cli(*args):
    return subprocess.run([sys.executable, "-m", "qimu", "sim", *args], capture_output=True,
                          text=True)


def test_cli_writes_a_readable_trace(tmp_path):
    out = tmp_path / "x.csv.gz"
    r = run_cli("pitch-90", "--preset", "mpu6050", "--seed", "4", "--duration", "5", "-o",
                str(out))
    assert r.returncode == 0, r.stderr
    tr = trace.read(out)
    assert tr.meta["scenario"] == "pitch-90" and tr.meta["preset"] == "mpu6050"
    assert not tr.has_mag and tr.t[-1] > 4.9


def test_cli_list_and_help():
    r = run_cli("--list")
    assert r.returncode == 0
    for name in scenarios.SCENARIOS:
        assert name in r.stdout
    assert "lsm6dsox+lis3mdl" in r.stdout
    r = run_cli("--help")
    assert r.returncode == 0 and "--preset" in r.stdout and "default: 0" in r.stdout


@pytest.mark.parametrize("args,message", [
    (["nope", "-o", "x.csv"], "unknown scenario 'nope'"),
    (["vehicle", "--preset", "bmi088", "-o", "x.csv"], "unknown preset 'bmi088'"),
    (["vehicle"], "give an output file"),
    ([], "give a SCENARIO"),
    (["vehicle", "--rate", "-5", "-o", "x.csv"], "--rate must be in"),
    (["vehicle", "--drop", "0.9", "-o", "x.csv"], "--drop must be in"),
    (["vehicle", "--seed", "x", "-o", "x.csv"], "invalid int value"),
    (["vehicle", "-o", "/nonexistent-dir/x.csv"], "cannot write"),
])
def test_cli_bad_arguments_give_one_line_errors(args, message):
    r = run_cli(*args)
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert message in lines[-1]
    if "invalid int" not in message:  # argparse's own errors come after its usage lines
        assert len(lines) == 1, r.stderr
