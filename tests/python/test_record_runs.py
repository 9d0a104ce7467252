# SPDX-License-Identifier: MIT
"""`qimu record` when the device restarts: each run is a trace of its own, never mixed."""
import socket
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

from qimu import stream_record, trace, wire

QIMU = [sys.executable, "-m", "qimu"]
SCALES = (0.001, 0.01, 0.1)
N = 100  # samples per run: an orientation and a raw frame each
SEND_AFTER_S = 1.0


def run_bytes(gyro_x, n=N, t0_us=0, dt_us=1000, yaw_sign=1.0, info=None):
    """What a device sends from its start: device info, then n samples, sensor time from t0."""
    enc = wire.Encoder()
    out = wire.DELIMITER.to_bytes(1, "little")
    out += enc.encode(info or wire.DeviceInfo(0x000100, 1000000, 0, wire.CORE_F32, "emu"), 0)
    for k in range(n):
        t = (t0_us + k * dt_us) & 0xFFFFFFFF
        a = yaw_sign * 0.001 * k
        out += enc.encode(wire.Orientation.from_float((np.cos(a), 0, 0, np.sin(a))), t)
        out += enc.encode(wire.Raw((gyro_x, 0, 0), (0, 0, 981), (0, 0, 0), *SCALES), t)
    return out


def frames_of(data):
    return wire.Decoder().feed(data)


def test_two_runs_are_two_runs_not_mixed_rows():
    rec = stream_record.StreamRecorder()
    why = rec.add(frames_of(run_bytes(1) + run_bytes(2, yaw_sign=-1.0)))
    assert len(why) == 1 and "went back from 0.099000 s to 0.000000 s" in why[0]
    traces = rec.to_traces("test", None)
    assert [len(tr) for tr in traces] == [N, N]
    for tr, gx, sign in zip(traces, (1, 2), (1.0, -1.0)):
        assert np.allclose(tr.gyr[:, 0], gx * SCALES[0])
        half = np.arctan2(tr.quat[:, 3], tr.quat[:, 0])  # q = (cos a, 0, 0, sin a)
        assert np.allclose(half, sign * 0.001 * np.arange(N), atol=1e-6)  # its own estimate
        assert tr.meta["rate_hz"] == "1000"
    assert traces[1].meta["run"].startswith("2 of 2")


def test_the_wrap_is_not_a_restart_but_a_long_run_ending_is():
    near_end = (1 << 32) - 50_000  # 50 ms before the wrap
    rec = stream_record.StreamRecorder()
    assert rec.add(frames_of(run_bytes(1, t0_us=near_end))) == []
    tr, = rec.to_traces("test", None)
    assert len(tr) == N and np.allclose(np.diff(tr.t), 1e-3)
    # A device that ran 40 min (more than 2^31 us) and restarts: a step back of more than 2^31
    # us that is not the wrap, since the time across it would be 31.6 min.
    rec = stream_record.StreamRecorder()
    assert len(rec.add(frames_of(run_bytes(1, t0_us=2_400_000_000) + run_bytes(2)))) == 1
    assert [len(tr) for tr in rec.to_traces("test", None)] == [N, N]


def test_a_changed_device_info_starts_a_run_and_the_periodic_one_does_not():
    info = wire.DeviceInfo(0x000100, 1000000, 0, wire.CORE_F32, "emu")
    enc = wire.Encoder()
    data = b""
    for k in range(2 * N):
        if k == N // 2:
            data += enc.encode(info, 0)  # sent again, stamped 0: not a restart
        if k == N:
            data += enc.encode(wire.DeviceInfo(0x000100, 500000, 1, wire.CORE_F32, "emu"), 0)
        data += enc.encode(wire.Raw((k, 0, 0), (0, 0, 981), (0, 0, 0), *SCALES), 1000 * k)
    rec = stream_record.StreamRecorder()
    rec.add(frames_of(enc.encode(info, 0) + data))
    assert len(rec.restarts) == 1 and "device info changed" in rec.restarts[0]
    first, second = rec.to_traces("test", None)
    assert (len(first), len(second)) == (N, N)
    assert second.meta["earth_frame"] == "NED" and second.meta["rate_hz"] == "500"


def test_run_paths():
    assert stream_record.run_path("a/walk.csv.gz", 1) == "a/walk.csv.gz"
    assert stream_record.run_path("a/walk.csv.gz", 2) == "a/walk.2.csv.gz"
    assert stream_record.run_path("walk.csv", 3) == "walk.3.csv"


def serve_once(data):
    """A TCP server on localhost that sends data to its first client and closes. It waits a
    moment first: pyserial's socket:// discards what has arrived when it opens."""
    srv = socket.socket()
    srv.bind(("127.0.0.1", 0))
    srv.listen(1)

    def serve():
        conn, _ = srv.accept()
        time.sleep(SEND_AFTER_S)
        conn.sendall(data)
        conn.close()
        srv.close()

    threading.Thread(target=serve, daemon=True).start()
    return f"socket://127.0.0.1:{srv.getsockname()[1]}"


def test_record_across_a_restart_writes_one_file_per_run(tmp_path):
    url = serve_once(run_bytes(1) + run_bytes(2, n=N + 20, yaw_sign=-1.0))
    out = tmp_path / "r.csv.gz"
    r = subprocess.run([*QIMU, "record", url, "-o", str(out), "--no-reopen", "--quiet"],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    assert "warning: the device restarted at frame 203: the sensor time went back" in r.stderr
    assert f"wrote {N} rows to {out} (run 1 of 2)" in r.stdout
    second = tmp_path / "r.2.csv.gz"
    assert f"wrote {N + 20} rows to {second} (run 2 of 2)" in r.stdout
    assert "2 runs of the device (it restarted), each in a file of its own" in r.stderr
    a, b = trace.read(out), trace.read(second)
    assert np.allclose(a.gyr[:, 0], SCALES[0]) and np.allclose(b.gyr[:, 0], 2 * SCALES[0])
    assert a.quat[5, 3] > 0 > b.quat[5, 3]


@pytest.mark.parametrize("args,message", [
    (["-o", "/nonexistent/dir/r.csv.gz"], "the folder /nonexistent/dir does not exist"),
    (["-o", "{tmp}/r.txt"], "the name must end in .csv or .csv.gz"),
    (["-o", "{tmp}"], "it is a folder"),
    (["-o", "{tmp}/r.csv", "--wire", "/nonexistent/dir/r.qwire"], "--wire /nonexistent/dir"),
])
def test_output_is_checked_before_recording(tmp_path, args, message):
    """The port would deliver a whole recording: the error comes before it is read."""
    url = serve_once(run_bytes(1))
    args = [a.replace("{tmp}", str(tmp_path)) for a in args]
    r = subprocess.run([*QIMU, "record", url, *args, "--no-reopen", "--quiet"],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 2
    assert r.stderr.startswith("qimu record: error: cannot write") and message in r.stderr
    assert r.stderr.count("\n") == 1 and "frames" not in r.stdout


def test_line_mode_is_refused_before_recording(tmp_path):
    r = subprocess.run([*QIMU, "record", "loop://", "--line", "-o", str(tmp_path / "r.csv"),
                        "--duration", "0.5"], capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and r.stdout == ""
    assert r.stderr.startswith("qimu record: error: --line: line mode has no raw samples")


def test_plot_draws_the_runs_of_a_capture_one_after_another(tmp_path):
    from qimu import plot

    capture = tmp_path / "two.qwire"
    capture.write_bytes(run_bytes(1, t0_us=(1 << 32) - 20_000) + run_bytes(2))  # run 1 wraps
    t, q, flags, restarts = plot.load_capture(capture)
    assert len(t) == 2 * N and np.all(np.diff(t) > 0)
    assert np.allclose(np.diff(t), 1e-3)  # run 2 starts a sample period after run 1 ends
    assert restarts == [pytest.approx(N * 1e-3)]
    r = subprocess.run([*QIMU, "plot", str(capture), "-o", str(tmp_path / "two.png")],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 0 and "holds 2 runs of the device" in r.stderr
