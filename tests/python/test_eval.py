# SPDX-License-Identifier: MIT
"""qimu eval and import-broad: peer frames on synthetic motion, BROAD figures, the CLI."""
import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from qimu import broad, estimators, inputs, metrics, quaternion, trace
from qimu.cli import main
from qimu.imu_data import Recording

REPO = Path(__file__).resolve().parents[2]
BROAD_DIR = REPO.parent / "shared" / "datasets" / "broad"
needs_broad = pytest.mark.skipif(not BROAD_DIR.is_dir(),
                                 reason="../shared/datasets/broad is absent")

# A peer that runs in the right frame tracks a noise-free rotation to well under a degree (the
# one-sample lag of first-order integration in ahrs/Fusion costs ~0.2 deg at 0.6 rad/s, 100 Hz);
# a frame mix-up (ENU/NWU/NED) gives at least 90 deg of heading error in 9D.
SYNTH_TOL_DEG = 1.0
# VQF with defaults on the 24 BROAD trials: 9D total RMSE mean about 2.3 deg (VQF paper, BROAD).
VQF_BROAD_9D_MEAN_DEG = 2.3
VQF_BROAD_TOL_DEG = 0.2
MAG_ENU_UT = np.array([0.0, 20.0, -45.0])  # north and down, like central Europe
G_M_S2 = 9.81


def synthetic(seconds=30.0, rate=100.0, name="synthetic", mag_every=1):
    """Noise-free constant-rate rotation from a tilted, turned start; truth sensor->ENU."""
    n = int(seconds * rate)
    t = np.arange(n) / rate
    q0 = quaternion.quat_normalize(np.array([0.8, 0.2, -0.3, 0.45]))
    w = np.array([0.3, -0.2, 0.5])
    q = quaternion.quat_mul(q0, quaternion.quat_from_axis_angle(w, np.linalg.norm(w) * t))
    acc = quaternion.quat_rotate(quaternion.quat_conj(q), np.array([0.0, 0.0, G_M_S2]))
    mag = quaternion.quat_rotate(quaternion.quat_conj(q), MAG_ENU_UT)
    mag[np.arange(n) % mag_every != 0] = np.nan
    ev = t >= seconds - 5.0
    return Recording(name, t, np.tile(w, (n, 1)), acc, mag, q, ev, np.zeros(n, bool), rate_hz=rate)


# qimu's filters pass this constant-rate rotation too since their rest detector declares no
# rest while the gyro low-pass is beyond the bias limit (lib/src/cf_f32.c, cf_q30.c).
@pytest.mark.parametrize("name", sorted(set(estimators.ESTIMATORS) - {estimators.STORED}))
@pytest.mark.parametrize("mode", ["6d", "9d"])
def test_peer_output_is_sensor_to_enu(name, mode):
    rec = synthetic()
    out = estimators.get(name).run(rec, mode)
    assert out.quat.shape == (len(rec), 4)
    r = metrics.evaluate(out.quat, rec.quat, rec.eval_mask, six_d=(mode == "6d"))
    assert r.total_deg < SYNTH_TOL_DEG, (name, mode, r)


def test_slow_magnetometer_is_held_between_samples():
    rec = synthetic(mag_every=10)
    held = rec.mag_held()
    assert np.isfinite(held).all()
    np.testing.assert_array_equal(held[5], rec.mag[0])
    out = estimators.get("vqf").run(rec, "9d")
    assert metrics.evaluate(out.quat, rec.quat, rec.eval_mask, False).total_deg < SYNTH_TOL_DEG


def test_frames_conversion_round_trip():
    q = quaternion.quat_normalize(np.random.default_rng(0).normal(size=(5, 4)))
    np.testing.assert_allclose(estimators.enu_to_nwu(estimators.nwu_to_enu(q)), q, atol=1e-15)
    # north is ENU y and NWU x
    north_nwu = quaternion.quat_rotate(quaternion.quat_conj(estimators.Q_ENU_NWU), [0.0, 1.0, 0.0])
    np.testing.assert_allclose(north_nwu, [1.0, 0.0, 0.0], atol=1e-15)


def test_initial_orientation_from_accel_and_mag():
    rec = synthetic(1.0)
    q0 = estimators.initial_enu(rec.acc[0], rec.mag[0])
    r = metrics.evaluate(q0[None], rec.quat[:1], [True], six_d=False)
    assert r.total_deg < 1e-9
    q0 = estimators.initial_enu(rec.acc[0])
    assert metrics.evaluate(q0[None], rec.quat[:1], [True], six_d=True).total_deg < 1e-9
    upside_down = estimators.initial_enu([0.0, 0.0, -G_M_S2])
    np.testing.assert_allclose(quaternion.quat_rotate(upside_down, [0, 0, -1.0]), [0, 0, 1.0],
                               atol=1e-12)


def test_9d_without_magnetometer_is_an_error():
    rec = synthetic(2.0)
    rec.mag = None
    with pytest.raises(estimators.EstimatorError, match="magnetometer"):
        estimators.get("vqf").run(rec, "9d")


def test_unknown_estimator():
    with pytest.raises(estimators.EstimatorError, match="unknown estimator 'nope'"):
        estimators.get("nope")


# ---------------------------------------------------------------------------------------------
# External estimators: a program reads the trace and prints quaternions
# ---------------------------------------------------------------------------------------------
ECHO_TRUTH = """\
import sys
sys.path.insert(0, {src!r})
from qimu import trace
tr = trace.read(sys.argv[2])
print("w,x,y,z")
for q in tr.quat:
    print(",".join(repr(float(x)) for x in q))
"""


def test_external_estimator_runs_a_program(tmp_path):
    script = tmp_path / "echo_truth.py"
    script.write_text(ECHO_TRUTH.format(src=str(REPO / "host_tools" / "src")))
    est = estimators.external("echo", "truth echo", [sys.executable, str(script), "{mode}", "{trace}"])
    rec = synthetic(3.0)  # not from a file: written to a temporary trace first
    out = est.run(rec, "9d")
    r = metrics.evaluate(out.quat, rec.quat, rec.eval_mask, six_d=False)
    assert r.total_deg < 1e-3  # the trace stores 8 decimals


def test_external_estimator_errors(tmp_path):
    missing = estimators.external("x", "x", [str(tmp_path / "no-such-program")])
    with pytest.raises(estimators.EstimatorError, match="not found"):
        missing.run(synthetic(1.0), "6d")
    failing = estimators.external("x", "x", [sys.executable, "-c", "import sys; sys.exit('boom')"])
    with pytest.raises(estimators.EstimatorError, match="exit status 1: boom"):
        failing.run(synthetic(1.0), "6d")
    short = estimators.external("x", "x", [sys.executable, "-c", "print('1,0,0,0')"])
    with pytest.raises(estimators.EstimatorError, match="printed 1 quaternions for 100 samples"):
        short.run(synthetic(1.0), "6d")


# ---------------------------------------------------------------------------------------------
# CLI
# ---------------------------------------------------------------------------------------------
def qimu(*args):
    return subprocess.run([sys.executable, "-m", "qimu", *map(str, args)], capture_output=True,
                          text=True, cwd=REPO)


@pytest.fixture(scope="module")
def trace_files(tmp_path_factory):
    d = tmp_path_factory.mktemp("traces")
    a = synthetic(12.0, name="a")
    b = synthetic(12.0, name="b")
    b.mag = None
    trace.write_recording(a, d / "a.csv", {"source": "sim", "scenario": "spin"})
    trace.write_recording(b, d / "b.csv.gz", {"source": "sim", "scenario": "spin-6d"})
    return d


@pytest.mark.parametrize("cmd", ["eval", "import-broad"])
def test_help(cmd):
    r = qimu(cmd, "--help")
    assert r.returncode == 0
    assert f"usage: qimu {cmd}" in r.stdout


@pytest.mark.parametrize("args, message", [
    (["eval", "-e", "nope", "x.csv"], "unknown estimator 'nope'"),
    (["eval", "no-such-file.csv"], "no-such-file.csv: no such file or folder"),
    (["eval"], "no TRACE given"),
    (["eval", "README.md"], "not a trace"),
    (["eval", "--crop", "5:2", "x.csv"], "STOP must be after START"),
    (["eval", "--jobs", "0", "x.csv"], "expected a positive integer"),
    (["import-broad", "README.md"], "not a BROAD trial"),
    (["import-broad", "no-such.npz"], "no such file or folder"),
])
def test_bad_arguments_give_one_line_errors(args, message):
    r = qimu(*args)
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert message in lines[-1]
    assert len([ln for ln in lines if "error" in ln]) == 1


def test_bad_trace_file_is_one_line_error(tmp_path):
    bad = tmp_path / "bad.csv"
    bad.write_text("# qimu-trace 9\n")
    r = qimu("eval", bad)
    assert r.returncode == 2
    assert r.stderr.count("\n") == 1 and "unknown" in r.stderr and "bad.csv:1" in r.stderr


def test_mode_9d_needs_a_magnetometer(trace_files):
    r = qimu("eval", "--mode", "9d", trace_files / "b.csv.gz")
    assert r.returncode == 2
    assert "has no magnetometer" in r.stderr


def test_not_a_broad_npz(tmp_path):
    p = tmp_path / "x.npz"
    np.savez(p, gyr=np.zeros((3, 3)))
    r = qimu("eval", p)
    assert r.returncode == 2 and "not a BROAD trial: missing" in r.stderr


def test_list_names_every_estimator():
    r = qimu("eval", "--list")
    assert r.returncode == 0
    for name in estimators.ESTIMATORS:
        assert name in r.stdout


def test_eval_outputs(trace_files, tmp_path, capsys):
    js, md, plots = tmp_path / "r.json", tmp_path / "r.md", tmp_path / "plots"
    rc = main(["eval", "-e", "vqf,madgwick-broad", "-q", "--per-trace", "--json", str(js),
               "--markdown", str(md), "--plot", str(plots), str(trace_files)])
    assert rc == 0
    out = capsys.readouterr().out
    assert "vqf" in out and "madgwick-broad" in out and "mean (all)" in out
    doc = json.loads(js.read_text())
    runs = doc["runs"]
    # a: 6d and 9d, b (no magnetometer): 6d only; two estimators
    assert sorted((r["trace"], r["mode"]) for r in runs) == sorted(
        [("a", "6d"), ("a", "9d"), ("b", "6d")] * 2)
    for r in runs:
        for key in ("estimator", "trace", "mode", "total_deg", "heading_deg", "inclination_deg"):
            assert key in r
        assert r["total_deg"] < SYNTH_TOL_DEG
        assert r["dataset"] == "simulated"
    means = [g for g in doc["groups"] if g["group"] == "all" and g["mode"] == "6d"]
    for g in means:
        rs = [r["total_deg"] for r in runs if r["estimator"] == g["estimator"] and r["mode"] == "6d"]
        assert g["total_deg"] == pytest.approx(np.mean(rs))
    text = md.read_text()
    assert "qimu eval -e vqf,madgwick-broad" in text
    assert "## simulated (2 traces)" in text and "| spin-6d |" in text
    pngs = sorted(p.name for p in plots.iterdir())
    assert pngs == ["a.png", "b.png", "groups-simulated-6d.png", "groups-simulated-9d.png"]
    assert all((plots / p).read_bytes()[:4] == b"\x89PNG" for p in pngs)


def test_group_figures_are_plain_means():
    runs = [{"dataset": "d", "estimator": "e", "mode": "9d", "groups": ["g"] if i < 2 else [],
             "total_deg": float(i), "heading_deg": 0.0, "inclination_deg": 0.0} for i in range(4)]
    from qimu.eval import group_figures

    g = {x["group"]: x for x in group_figures(runs)}
    assert g["g"]["total_deg"] == pytest.approx(0.5) and g["g"]["n_traces"] == 2
    assert g["all"]["total_deg"] == pytest.approx(1.5)


# ---------------------------------------------------------------------------------------------
# BROAD
# ---------------------------------------------------------------------------------------------
@needs_broad
def test_vqf_reproduces_its_broad_accuracy():
    """All 24 trials (VQF is compiled: about 2 s)."""
    files = sorted(BROAD_DIR.glob("*.npz"))
    assert len(files) == 24
    r9 = []
    for f in files:
        rec = broad.load(f)
        out = estimators.get("vqf").run(rec, "9d")
        r9.append(metrics.evaluate(out.quat, rec.quat, rec.eval_mask, six_d=False).total_deg)
    assert np.mean(r9) == pytest.approx(VQF_BROAD_9D_MEAN_DEG, abs=VQF_BROAD_TOL_DEG)


@needs_broad
def test_import_broad_round_trip(tmp_path):
    src = BROAD_DIR / "02_undisturbed_slow_rotation_B.npz"
    r = qimu("import-broad", "-q", src, "-o", tmp_path / "t.csv.gz")
    assert r.returncode == 0, r.stderr
    tr = trace.read(tmp_path / "t.csv.gz")
    assert tr.meta["dataset"] == "BROAD" and tr.meta["groups"].split()[0] == "undisturbed"
    a, b = broad.load(src), inputs.load(tmp_path / "t.csv.gz")
    assert (b.name, b.groups, b.dataset) == (a.name, a.groups, a.dataset)
    np.testing.assert_allclose(b.gyr, a.gyr, atol=5e-7)
    np.testing.assert_allclose(b.mag, a.mag, atol=5e-5)
    np.testing.assert_array_equal(b.eval_mask, a.eval_mask)
    np.testing.assert_array_equal(b.truth_valid, a.truth_valid)
    # the same figures from the trace as from the .npz
    ra = metrics.evaluate(estimators.get("vqf").run(a, "9d").quat, a.quat, a.eval_mask, False)
    rb = metrics.evaluate(estimators.get("vqf").run(b, "9d").quat, b.quat, b.eval_mask, False)
    assert rb.total_deg == pytest.approx(ra.total_deg, abs=0.01)


@needs_broad
def test_pure_python_peers_on_a_broad_slice(tmp_path):
    """ahrs filters are slow in pure Python: 30 s around the start of the movement phase."""
    js = tmp_path / "r.json"
    r = qimu("eval", "-q", "-e", "madgwick-broad,mahony-broad,fusion-tuned", "--crop", "25:55",
             "--json", js, BROAD_DIR / "01_undisturbed_slow_rotation_A.npz")
    assert r.returncode == 0, r.stderr
    runs = json.loads(js.read_text())["runs"]
    assert len(runs) == 6
    for run in runs:
        # a wrong frame or metric gives tens of degrees; these filters stay within a few
        assert 0.1 < run["total_deg"] < 10.0, run
        assert run["converge_s"] is not None
