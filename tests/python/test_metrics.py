# SPDX-License-Identifier: MIT
"""The BROAD error metrics on constructed quaternions with known errors."""
import math

import numpy as np
import pytest

from qimu import metrics as M
from qimu import quaternion as Q

ANGLE_TOL_DEG = 1e-9  # float64 round-off on angles built from known rotations
Z = [0.0, 0.0, 1.0]


def random_quats(n, seed=1):
    q = np.random.default_rng(seed).normal(size=(n, 4))
    return q / np.linalg.norm(q, axis=1, keepdims=True)


def horizontal_axes(n, seed=2):
    phi = np.random.default_rng(seed).uniform(-math.pi, math.pi, n)
    return np.stack([np.cos(phi), np.sin(phi), np.zeros(n)], axis=1)


def rotations(axes, angles_rad):
    return np.stack([Q.quat_from_axis_angle(a, t) for a, t in zip(axes, angles_rad)])


def with_error(q_ref, heading_rad, incl_rad, incl_axes):
    """q_est whose earth-frame error is q_z(heading) * q_incl: q_est = q_e * q_ref."""
    qe = Q.quat_mul(rotations([Z] * len(q_ref), heading_rad), rotations(incl_axes, incl_rad))
    return Q.quat_mul(qe, q_ref)


def test_quat_mul_is_hamilton():
    i, j, k = np.eye(4)[1], np.eye(4)[2], np.eye(4)[3]
    np.testing.assert_allclose(Q.quat_mul(i, j), k)
    np.testing.assert_allclose(Q.quat_mul(j, i), -k)
    np.testing.assert_allclose(Q.quat_mul(Q.quat_mul(i, j), k), [-1, 0, 0, 0])


def test_quat_rotate_maps_sensor_to_earth():
    q = Q.quat_from_axis_angle(Z, math.pi / 2)  # sensor x points to earth y
    np.testing.assert_allclose(Q.quat_rotate(q, [1.0, 0, 0]), [0, 1.0, 0], atol=1e-15)


def test_known_heading_and_inclination_errors():
    n = 200
    rng = np.random.default_rng(5)
    q_ref = random_quats(n)
    head = rng.uniform(-3.0, 3.0, n)
    incl = rng.uniform(-3.0, 3.0, n)
    q_est = with_error(q_ref, head, incl, horizontal_axes(n))
    total, heading, inclination = (np.degrees(a) for a in M.error_angles(M.error_quat(q_est, q_ref)))
    np.testing.assert_allclose(heading, np.degrees(np.abs(head)), atol=1e-8)
    np.testing.assert_allclose(inclination, np.degrees(np.abs(incl)), atol=1e-8)
    # the total angle of q_z(a) * q_h(b): cos(total/2) = cos(a/2) cos(b/2)
    expect = np.degrees(2 * np.arccos(np.abs(np.cos(head / 2) * np.cos(incl / 2))))
    np.testing.assert_allclose(total, expect, atol=1e-6)


def test_pure_rotation_about_vertical_is_all_heading():
    q_ref = random_quats(10)
    q_est = with_error(q_ref, np.full(10, 0.3), np.zeros(10), horizontal_axes(10))
    r = M.evaluate(q_est, q_ref, np.ones(10, bool), six_d=False)
    assert r.total_deg == pytest.approx(math.degrees(0.3), abs=ANGLE_TOL_DEG)
    assert r.heading_deg == pytest.approx(math.degrees(0.3), abs=ANGLE_TOL_DEG)
    assert r.inclination_deg == pytest.approx(0.0, abs=1e-6)


def test_sign_and_norm_of_inputs_do_not_matter():
    q_ref = random_quats(20)
    q_est = with_error(q_ref, np.full(20, 0.1), np.full(20, 0.2), horizontal_axes(20))
    a = M.evaluate(q_est, q_ref, np.ones(20, bool), six_d=False)
    b = M.evaluate(-3.0 * q_est, 0.5 * q_ref, np.ones(20, bool), six_d=False)
    assert a.total_deg == pytest.approx(b.total_deg, abs=ANGLE_TOL_DEG)
    assert a.heading_deg == pytest.approx(b.heading_deg, abs=ANGLE_TOL_DEG)


def test_rms_over_evaluated_valid_samples_only():
    n = 8
    q_ref = random_quats(n)
    incl = np.array([0.1, 0.2, 0.3, 0.4, 5.0, 0.0, 0.0, 0.0])
    q_est = with_error(q_ref, np.zeros(n), incl, horizontal_axes(n))
    mask = np.array([1, 1, 1, 1, 0, 1, 1, 1], bool)  # sample 4 is not evaluated
    q_ref[5] = np.nan  # no truth at sample 5: excluded
    r = M.evaluate(q_est, q_ref, mask, six_d=False)
    used = incl[[0, 1, 2, 3, 6, 7]]
    assert r.n_eval == 6
    assert r.inclination_deg == pytest.approx(math.degrees(math.sqrt(np.mean(used**2))), abs=1e-6)
    assert r.max_total_deg == pytest.approx(math.degrees(0.4), abs=1e-6)
    assert math.isnan(r.series_total_deg[5])


def test_6d_removes_constant_heading_offset_only():
    n = 500
    rng = np.random.default_rng(7)
    q_ref = random_quats(n)
    incl = rng.normal(0, 0.02, n)
    wobble = rng.normal(0, 0.01, n)
    wobble -= wobble.mean()
    q_est = with_error(q_ref, 0.7 + wobble, incl, horizontal_axes(n))
    r9 = M.evaluate(q_est, q_ref, np.ones(n, bool), six_d=False)
    r6 = M.evaluate(q_est, q_ref, np.ones(n, bool), six_d=True)
    assert r9.heading_deg > 39.0
    assert r6.heading_offset_deg == pytest.approx(math.degrees(0.7), abs=0.01)
    assert r6.heading_deg == pytest.approx(math.degrees(np.sqrt(np.mean(wobble**2))), rel=0.02)
    assert r6.inclination_deg == pytest.approx(r9.inclination_deg, abs=1e-9)


def test_6d_heading_offset_is_a_circular_mean():
    # heading errors of +179 and -179 deg average to 180 deg, leaving 1 deg, not 179 deg
    n = 100
    q_ref = random_quats(n)
    head = np.radians(np.where(np.arange(n) % 2 == 0, 179.0, -179.0))
    q_est = with_error(q_ref, head, np.zeros(n), horizontal_axes(n))
    r = M.evaluate(q_est, q_ref, np.ones(n, bool), six_d=True)
    assert abs(r.heading_offset_deg) == pytest.approx(180.0, abs=1e-6)
    assert r.heading_deg == pytest.approx(1.0, abs=1e-6)


def test_circular_mean():
    assert M.circular_mean(np.radians([10.0, 20.0, 30.0])) == pytest.approx(math.radians(20.0))
    assert math.isnan(M.circular_mean([]))


def test_convergence_time():
    t = np.arange(0, 10, 0.1)
    valid = np.ones_like(t, bool)
    err = np.where(t < 3.0, 20.0, 1.0)
    err[60] = 9.0  # a spike 3 s later does not matter with a 1 s hold
    assert M.convergence_time(t, err, valid, 5.0, 1.0) == pytest.approx(3.0)
    err[35] = 9.0  # a spike within 1 s of 3 s: settles right after it, at 3.6 s
    assert M.convergence_time(t, err, valid, 5.0, 1.0) == pytest.approx(3.6)
    assert M.convergence_time(t, np.full_like(t, 10.0), valid, 5.0, 1.0) is None
    # samples without truth neither break nor start a stretch: truth only from 4 s on
    err[35] = 1.0
    valid[:40] = False
    assert M.convergence_time(t, err, valid, 5.0, 1.0) == pytest.approx(4.0)
    err[:40] = 50.0  # what happens without truth is not seen
    assert M.convergence_time(t, err, valid, 5.0, 1.0) == pytest.approx(4.0)


def test_bias_error():
    true = np.zeros((4, 3))
    est = np.array([[0.0, 0.0, 0.01], [0.0, 0.01, 0.0], [0.01, 0.0, 0.0], [1.0, 1.0, 1.0]])
    mask = np.array([1, 1, 1, 0], bool)
    assert M.bias_error(est, true, mask) == pytest.approx(math.degrees(0.01))


def test_shape_mismatch_is_an_error():
    with pytest.raises(ValueError):
        M.evaluate(np.zeros((3, 4)), np.zeros((4, 4)), np.ones(3, bool), six_d=False)
