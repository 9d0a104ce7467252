# SPDX-License-Identifier: MIT
"""`qimu calibrate` and the host fit (qimu.magfit): known hard and soft iron recovered from a
simulated calibration dance, agreement with the on-device calibrator on the same samples, the
file formats and their conversions, the C initializer restored by the C library, live from the
stream, and bad input refused with one line."""
import json
import os
import socket
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

from qimu import magfit, sim, trace, wire
from conftest import REPO

QIMU = [sys.executable, "-m", "qimu"]
HARD_TOL_UT = 0.3        # recovered offset vs the draw's true one
SHAPE_TOL = 0.01         # S^T S / det^(2/3) vs the true one, per element
AGREE_TOL_UT = 0.5       # issue target: host fit vs the on-device calibrator, offset
FIELD_TOL = 0.01         # issue target: residual field-magnitude error after the dance
FORMAT_TOL = 1e-5        # a calibration written and read back (printed decimals)
# aligned S vs the draw's: angle of S A from a multiple of I (the accelerometer's zero-g
# offset, LSM6DSOX +-20 mg, tilts the gravity it aligns to by up to 1.2 deg)
ALIGN_TOL_DEG = 0.5
LIVE_TOL_UT = 1e-3       # the fit of the samples received vs of the same samples in a file
MAGCAL_RUN = REPO / "build" / "host" / "qimu-magcal-run"
LIBQIMU = REPO / "build" / "host" / "libqimu.a"


@pytest.fixture(scope="module")
def dance():
    tr, _ = sim.simulate("mag-dance", seed=3, mag_iron="board")
    return tr


def truth(tr):
    h = np.array([float(v) for v in tr.meta["mag_hard_iron_ut"].split()])
    s = np.array([float(v) for v in tr.meta["mag_soft_iron"].split()]).reshape(3, 3)
    return h, s


def shape(s):
    return s.T @ s / abs(np.linalg.det(s)) ** (2 / 3)


def mags(tr):
    return tr.mag[np.isfinite(tr.mag[:, 0])]


def qimu(*args, **kw):
    return subprocess.run([*QIMU, *map(str, args)], capture_output=True, text=True, timeout=120,
                          **kw)


def test_the_fit_recovers_the_draws_hard_and_soft_iron(dance):
    h, s = truth(dance)
    cal = magfit.fit(mags(dance))
    assert np.linalg.norm(cal.hard_iron_ut - h) < HARD_TOL_UT, cal.hard_iron_ut
    assert np.abs(shape(cal.soft_iron) - shape(s)).max() < SHAPE_TOL
    assert np.allclose(cal.soft_iron, cal.soft_iron.T)
    r = cal.residuals(mags(dance))
    assert np.sqrt(np.mean(r ** 2)) < FIELD_TOL
    assert cal.coverage > magfit.MIN_COVERAGE


def test_field_option_scales_s_to_the_field(dance):
    cal = magfit.fit(mags(dance), field_ut=50.0)
    assert cal.field_ut == pytest.approx(50.0)
    assert np.median(np.linalg.norm(cal.apply(mags(dance)), axis=1)) == pytest.approx(50.0, rel=0.01)


def test_host_fit_and_on_device_calibrator_agree_on_the_offset(dance):
    if not MAGCAL_RUN.exists():
        pytest.skip(f"{MAGCAL_RUN} not built (make magcal-run)")
    m = mags(dance)
    text = "\n".join(f"{x:.4f} {y:.4f} {z:.4f}" for x, y, z in m) + "\n"
    out = subprocess.run([str(MAGCAL_RUN)], input=text, capture_output=True, text=True,
                         check=True).stdout.splitlines()
    fit = out[len(m)].split()
    assert fit[0] == "fit" and fit[1] == "1", "the on-device calibrator published nothing"
    c_offset = np.array([float(v) for v in fit[2:5]])
    host = magfit.fit(m)
    assert np.linalg.norm(host.hard_iron_ut - c_offset) < AGREE_TOL_UT, (host.hard_iron_ut, c_offset)


def test_committed_dance_trace_calibrates_within_the_targets():
    """Trace test: the committed mag-dance trace (its magnetometer the residual after a
    calibration, a 1 uT offset and 3 % soft iron) fits with a small residual and full-enough
    coverage, and the no-dance trace is refused."""
    r = qimu("calibrate", REPO / "tests" / "data" / "mag-dance.csv.gz")
    assert r.returncode == 0, r.stderr
    cal = re_fit(REPO / "tests" / "data" / "mag-dance.csv.gz")
    assert np.linalg.norm(cal.hard_iron_ut) < 5.0 and cal.residual < FIELD_TOL
    assert "coverage" in r.stdout and f"{cal.coverage:.0%}" in r.stdout
    r = qimu("calibrate", REPO / "tests" / "data" / "mag-no-dance.csv.gz")
    assert r.returncode == 2
    assert "less than --min-coverage 50%: turn the device" in r.stderr


def re_fit(path):
    return magfit.fit(mags(trace.read(path)))


def test_every_format_written_reads_back(tmp_path, dance):
    path = tmp_path / "dance.csv.gz"
    trace.write(dance, path)
    files = {fmt: tmp_path / f"cal.{fmt}" for fmt in ("json", "fusion", "motioncal", "magneto")}
    r = qimu("calibrate", path, "--json", files["json"], "--fusion", files["fusion"],
             "--motioncal", files["motioncal"], "--magneto", files["magneto"],
             "--c", tmp_path / "cal.c", "--plot", tmp_path / "cal.png")
    assert r.returncode == 0, r.stderr
    assert "% of " in r.stderr and "coverage" in r.stderr  # the progress lines
    assert (tmp_path / "cal.png").stat().st_size > 10000
    want = magfit.fit(mags(dance))
    assert magfit.align(want, mags(dance), dance.acc[np.isfinite(dance.mag[:, 0])]) > 0.5
    for fmt, f in files.items():
        got = magfit.from_text(f.read_text(), fmt, str(f))
        assert np.abs(got.hard_iron_ut - want.hard_iron_ut).max() < 1e-3, fmt
        assert np.abs(got.soft_iron - want.soft_iron).max() < FORMAT_TOL * 10, fmt
    d = json.loads(files["fusion"].read_text())
    assert set(d) == {"softIronMatrix", "hardIronOffset"}
    # converting: Fusion's has no field, so --field is needed for the C initializer
    r = qimu("calibrate", "--from", "fusion", files["fusion"], "--c", tmp_path / "x.c")
    assert r.returncode == 2 and "give it with --field UT" in r.stderr
    r = qimu("calibrate", "--from", "motioncal", files["motioncal"], "--json", tmp_path / "m.json")
    assert r.returncode == 0, r.stderr
    back = json.loads((tmp_path / "m.json").read_text())
    assert back["field_ut"] == pytest.approx(want.field_ut, abs=1e-3)


def test_alignment_recovers_the_draws_rotation():
    """The ellipsoid fit gives S up to a rotation; the accelerometer fixes it: S A (A the
    draw's distortion) is then a multiple of the identity to within ALIGN_TOL_DEG."""
    dance, _ = sim.simulate("mag-dance", seed=1, mag_iron="board")
    h, s = truth(dance)
    a_true = np.linalg.inv(s)
    cal = magfit.fit(mags(dance))
    angles = []
    for step in range(2):
        sa = cal.soft_iron @ a_true
        sa /= np.cbrt(np.linalg.det(sa))
        angles.append(np.degrees(np.arccos(np.clip((np.trace(sa) - 1) / 2, -1, 1))))
        magfit.align(cal, mags(dance), dance.acc[np.isfinite(dance.mag[:, 0])])
    assert angles[0] > 1.0 and angles[1] < ALIGN_TOL_DEG, angles


def test_c_initializer_restores_in_the_c_library(tmp_path, dance):
    if not LIBQIMU.exists():
        pytest.skip(f"{LIBQIMU} not built (make)")
    cal = magfit.fit(mags(dance))
    (tmp_path / "saved.c").write_text(magfit.to_c(cal, "saved"))
    probe = [(10.0, -60.0, 20.0), (-30.0, 5.0, -80.0)]
    (tmp_path / "main.c").write_text(
        '#include <stdio.h>\n#include "qimu/magcal.h"\n'
        "extern const qimu_magcal_saved_f32 saved;\n"
        "int main(void) {\n qimu_magcal_config_f32 cfg; qimu_magcal_f32 mc;\n"
        " qimu_magcal_config_default_f32(&cfg);\n"
        " int rc = qimu_magcal_restore_f32(&mc, &cfg, &saved);\n printf(\"%d\\n\", rc);\n"
        + "".join(f" {{ qimu_vec3_f32 m = {{{x}f, {y}f, {z}f}}, c; qimu_magcal_apply_f32(&mc, &m, &c);"
                  " printf(\"%.6f %.6f %.6f\\n\", c.x, c.y, c.z); }\n" for x, y, z in probe)
        + " return 0;\n}\n")
    exe = tmp_path / "restore"
    subprocess.run(["cc", "-std=c99", "-Wall", "-Werror", "-I", str(REPO / "lib" / "include"),
                    str(tmp_path / "main.c"), str(tmp_path / "saved.c"), str(LIBQIMU), "-lm",
                    "-o", str(exe)], check=True)
    out = subprocess.run([str(exe)], capture_output=True, text=True, check=True).stdout.split("\n")
    assert out[0] == "0", "qimu_magcal_restore_f32 refused the initializer"
    got = np.array([[float(v) for v in line.split()] for line in out[1:3]])
    assert np.abs(got - cal.apply(np.array(probe))).max() < 1e-3


def serve_once(data):
    """A TCP server that sends data to its first client (after a moment: pyserial's socket://
    discards what arrived while it opened) and closes."""
    srv = socket.socket()
    srv.bind(("127.0.0.1", 0))
    srv.listen(1)

    def serve():
        conn, _ = srv.accept()
        time.sleep(1.0)
        conn.sendall(data)
        conn.close()
        srv.close()

    threading.Thread(target=serve, daemon=True).start()
    return f"socket://127.0.0.1:{srv.getsockname()[1]}"


def test_live_from_the_raw_frames_of_the_stream(tmp_path, dance):
    lsb = float(dance.meta["mag_range_ut"]) / 32768
    enc = wire.Encoder()
    data = wire.DELIMITER.to_bytes(1, "little")
    m = mags(dance)
    counts = np.rint(m / lsb).astype(int)
    for k, c in enumerate(counts):
        data += enc.encode(wire.Raw((0, 0, 0), (0, 0, 2048), tuple(int(v) for v in c),
                                    1e-3, 1 / 2048, lsb, wire.RFLAG_MAG_VALID), 40000 * k)
    r = qimu("calibrate", "--port", serve_once(data), "--no-reopen", "--json", tmp_path / "l.json")
    assert r.returncode == 0, r.stderr
    got = json.loads((tmp_path / "l.json").read_text())
    want = magfit.fit(counts * lsb)
    assert np.abs(np.array(got["hard_iron_ut"]) - want.hard_iron_ut).max() < LIVE_TOL_UT
    assert got["samples"] == len(m)


@pytest.mark.parametrize("lines,message", [
    (["1 2 3"] * 10, "too few magnetometer samples: 10"),
    (["1 2 3"] * 60 + ["nan 2 3"], "magnetometer sample 61 is not finite"),
    (["20.0 -30.0 40.0"] * 200, "the field is constant"),
    (["1 2"], ":1: expected 3 values, got 2"),
    (["a b c"], ":1: expected 'mx my mz' numbers"),
])
def test_bad_samples_are_refused_with_one_line(tmp_path, lines, message):
    f = tmp_path / "s.txt"
    f.write_text("\n".join(lines) + "\n")
    r = qimu("calibrate", f)
    assert r.returncode == 2
    assert len(r.stderr.strip().splitlines()) == 1 and message in r.stderr, r.stderr


@pytest.mark.parametrize("args,message", [
    ([], "give INPUT (a trace or a text file of samples) or --port PORT"),
    (["x.txt", "--port", "loop://"], "give INPUT"),
    (["x.txt", "--min-coverage", "2"], "--min-coverage must be in [0, 1]"),
    (["x.txt", "--json", "/nonexistent/dir/c.json"], "the folder /nonexistent/dir does not exist"),
    (["x.txt", "--plot", "c.pdf"], "the name must end in .png"),
    (["x.txt", "--c-name", "1bad"], "--c-name must be a C identifier"),
    (["--from", "fusion", "/nonexistent.json"], "cannot read /nonexistent.json"),
])
def test_bad_arguments_are_refused_with_one_line(args, message):
    r = qimu("calibrate", *args)
    assert r.returncode == 2
    assert len(r.stderr.strip().splitlines()) == 1 and message in r.stderr, r.stderr


def test_a_broken_calibration_file_is_refused(tmp_path):
    f = tmp_path / "f.json"
    f.write_text('{"softIronMatrix": [[1, 0, 0], [0, 0, 0], [0, 0, 0]], "hardIronOffset": [1, 2, 3]}')
    r = qimu("calibrate", "--from", "fusion", f)
    assert r.returncode == 2 and "the soft-iron matrix is singular" in r.stderr
    f.write_text("not json")
    r = qimu("calibrate", "--from", "fusion", f)
    assert r.returncode == 2 and "not a fusion calibration" in r.stderr


def test_help_has_examples():
    r = qimu("calibrate", "--help")
    assert r.returncode == 0
    assert "examples:" in r.stdout and "qimu calibrate dance.csv.gz --json" in r.stdout
    assert "--port /dev/ttyACM0" in r.stdout and "--from motioncal" in r.stdout


def test_sim_iron_levels_are_one_draw_with_and_without_iron():
    a, _ = sim.simulate("mag-no-dance", seed=5, mag_iron="none", duration_s=10.0)
    b, _ = sim.simulate("mag-no-dance", seed=5, mag_iron="board", duration_s=10.0)
    assert np.array_equal(a.gyr, b.gyr) and np.array_equal(a.acc, b.acc)
    h, s = truth(b)
    rows = np.isfinite(a.mag[:, 0])
    lsb = float(b.meta["mag_range_ut"]) / 32768
    back = (b.mag[rows] - h) @ s.T
    # the twin is the same noise without iron: equal to within the quantization seen through S
    assert np.abs(back - a.mag[rows]).max() < 2 * lsb
    assert 10.0 <= np.linalg.norm(h) <= 200.0
    scales = np.linalg.svd(np.linalg.inv(s), compute_uv=False)
    assert 0.7 < scales.min() and scales.max() < 1.35
    assert "raw: board hard and soft iron" in b.meta["mag_calibration"]


def test_sim_rejects_two_magnetometer_models(tmp_path):
    r = qimu("sim", "mag-dance", "--raw-mag", "--mag-iron", "board", "-o", tmp_path / "x.csv")
    assert r.returncode == 2 and "--raw-mag and --mag-iron" in r.stderr
