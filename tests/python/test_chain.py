# SPDX-License-Identifier: MIT
"""Tools that chain: a replay's output is a trace (format version 2, the estimate beside the
truth) that `qimu plot` and `qimu eval` take; the plot overlays estimate and truth with their
error, draws quaternions sign-continuous, Euler angles without strokes at the +-180 deg wrap,
and legends outside the data; `qimu replay`'s command-line errors are one line."""
import json
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from qimu import inputs, plot, trace
from qimu.quaternion import quat_from_axis_angle, quat_mul

REPO = Path(__file__).resolve().parents[2]
DATA = REPO / "tests" / "data"
SMALL = DATA / "translations.csv.gz"


def qimu(*args):
    return subprocess.run([sys.executable, "-m", "qimu", *map(str, args)], capture_output=True,
                          text=True, cwd=REPO, timeout=300)


@pytest.fixture(scope="module")
def estimated(tmp_path_factory):
    out = tmp_path_factory.mktemp("chain") / "est.csv.gz"
    r = qimu("replay", SMALL, "-o", out)
    assert r.returncode == 0, r.stderr
    return out


def test_a_version_1_trace_stays_version_1_and_the_estimate_makes_version_2(estimated, tmp_path):
    src = trace.read(SMALL)
    assert src.estimate is None
    v1 = tmp_path / "v1.csv"
    trace.write(src, v1)
    assert v1.read_text().startswith("# qimu-trace 1\n")
    est = trace.read(estimated)
    assert est.estimate is not None and len(est.estimate.quat) == len(src)
    text = trace.format_text(est)
    assert text.startswith("# qimu-trace 2\n") and ",est_qw," in text
    again = tmp_path / "again.csv"
    trace.write(est, again)
    back = trace.read(again)
    np.testing.assert_array_equal(back.estimate.quat, est.estimate.quat)
    np.testing.assert_array_equal(back.estimate.flags, est.estimate.flags)
    assert back.meta == est.meta


def test_empty_flags_and_bias_read_as_none(estimated, tmp_path):
    est = trace.read(estimated)
    n = len(est)
    bare = replace(est, estimate=trace.Estimate(est.estimate.quat, np.full(n, -1),
                                                np.full((n, 3), np.nan)))
    p = tmp_path / "bare.csv"
    trace.write(bare, p)
    row = p.read_text().splitlines()[-1].split(",")
    assert row[-4:] == ["", "", "", ""]
    got = trace.read(p)
    assert np.all(got.estimate.flags == -1) and np.isnan(got.estimate.bias_rad_s).all()
    assert inputs.load(p).est_bias is None


def test_an_estimate_in_another_frame_is_brought_to_enu(estimated, tmp_path):
    est = trace.read(estimated)
    ned = quat_mul(quat_from_axis_angle([1.0, 1.0, 0.0], np.pi), est.estimate.quat)  # ENU->NED
    moved = replace(est, meta=dict(est.meta, estimate_earth_frame="NED"),
                    estimate=replace(est.estimate, quat=ned))
    p = tmp_path / "ned.csv"
    trace.write(moved, p)
    a, b = inputs.load(estimated), inputs.load(p)
    err = np.abs(np.abs(np.sum(a.est_quat * b.est_quat, axis=1)) - 1.0)
    assert err.max() < 1e-6  # the same rotation (a float estimate: norm 1 within 3e-7)


def test_the_writer_refuses_an_estimate_without_its_frame(estimated):
    est = trace.read(estimated)
    meta = {k: v for k, v in est.meta.items() if k != "estimate_earth_frame"}
    with pytest.raises(trace.TraceError, match="estimate_earth_frame"):
        trace.format_text(replace(est, meta=meta))


def test_sign_continuous_removes_the_jumps_and_follows_a_reference():
    t = np.linspace(0, 4 * np.pi, 400)
    q = quat_from_axis_angle(np.tile([0.0, 0.0, 1.0], (len(t), 1)), t)  # w changes sign at 2 pi
    q = np.where((np.arange(len(t)) % 7 == 0)[:, None], -q, q)  # and flipped rows
    q[50] = np.nan
    out = plot.sign_continuous(q)
    ok = np.all(np.isfinite(out), axis=1)
    steps = np.linalg.norm(np.diff(out[ok], axis=0), axis=1)
    assert steps.max() < 0.1  # 400 samples over 2 turns: 0.03 per step
    assert np.isnan(out[50]).all()
    ref = -out
    assert np.all(np.sum(plot.sign_continuous(q, ref)[ok] * ref[ok], axis=1) > 0)


def test_break_wraps_leaves_no_stroke_across_the_panel():
    t = np.arange(6.0)
    yaw = np.array([170.0, 175.0, 179.0, -179.0, -175.0, 178.0])
    t2, y2 = plot.break_wraps(t, yaw)
    assert np.isnan(y2).sum() == 2 and len(t2) == len(y2) == 8
    finite = np.isfinite(y2[:-1]) & np.isfinite(y2[1:])
    assert np.abs(np.diff(y2)[finite]).max() < 10


def _overlaps(a, b):
    return not (a.x1 <= b.x0 or b.x1 <= a.x0 or a.y1 <= b.y0 or b.y1 <= a.y0)


def test_plot_overlays_estimate_truth_and_error_with_legends_off_the_data(estimated):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    data = plot.load(estimated)
    assert data.est is not None and data.truth is not None
    fig = plot.figure(data, title="t")
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    labels = [ax.get_ylabel() for ax in fig.axes]
    assert labels == ["quaternion", "angle [deg]", "error [deg]", "flags"]
    quat_lines = {ln.get_label() for ln in fig.axes[0].get_lines()}
    assert {"w estimate", "w truth", "z estimate", "z truth"} <= quat_lines
    err = fig.axes[2].get_lines()[0].get_ydata()
    assert np.nanmax(err) > 0 and np.isfinite(err).any()
    for ax in fig.axes:
        leg = ax.get_legend()
        if leg is not None:
            assert not _overlaps(leg.get_window_extent(renderer), ax.get_window_extent(renderer))
    plt.close(fig)


def test_plot_and_eval_take_a_replay_output(estimated, tmp_path):
    r = qimu("plot", estimated, "-o", tmp_path / "p.png")
    assert r.returncode == 0 and "(estimate and truth)" in r.stdout, r.stderr
    assert (tmp_path / "p.png").stat().st_size > 10000
    r = qimu("eval", "-q", "--mode", "9d", "--crop", ":20", "--json", tmp_path / "r.json",
             estimated)
    assert r.returncode == 0, r.stderr
    runs = json.loads((tmp_path / "r.json").read_text())["runs"]
    by_name = {x["estimator"]: x["total_deg"] for x in runs}
    assert "estimate" in by_name and "vqf" in by_name  # the stored estimate added by default
    assert by_name["estimate"] == pytest.approx(by_name["qimu-f32"], abs=1e-5)  # 9 digits


@pytest.mark.parametrize("args, message", [
    (["--set", "tau_accel_s"], "--set needs NAME=VALUE"),
    (["--set", "nothing=1"], "unknown config field in --set 'nothing=1'"),
    (["--set", "tau_accel_s=x"], "bad number in --set 'tau_accel_s=x'"),
    (["--set", "tau_accel_s=-1"], "the configuration is out of range"),
    (["--rate", "0"], "--rate must be positive"),
])
def test_replay_errors_are_one_line(tmp_path, args, message):
    r = qimu("replay", SMALL, "-o", tmp_path / "x.csv", *args)
    lines = r.stderr.strip().splitlines()
    assert r.returncode == 2 and len(lines) == 1 and message in lines[0], r.stderr
    assert lines[0].startswith("qimu replay: error: ")
    assert not (tmp_path / "x.csv").exists()


def test_replay_of_a_missing_or_bad_trace(tmp_path):
    r = qimu("replay", tmp_path / "none.csv", "-o", tmp_path / "x.csv")
    assert r.returncode == 2 and "No such file" in r.stderr
    bad = tmp_path / "bad.csv"
    bad.write_text("hello\n")
    r = qimu("replay", bad, "-o", tmp_path / "x.csv")
    assert r.returncode == 2 and "not a qimu trace" in r.stderr
    r = qimu("replay", SMALL, "-o", tmp_path / "x.png")
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1
