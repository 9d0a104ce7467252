# SPDX-License-Identifier: MIT
"""The stream end to end: the C encoder -> a real pty pair -> pyserial -> the Python decoder.

qimu-wire-emit creates the pty and writes to its master; the reader opens the slave through a
symlink, like a USB serial device. The emitter starts on a line on its stdin, sent once the
reader has the port open (opening a port discards what was queued), so every frame counts.
"""
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import serial

from qimu import trace, wire
from wire_model import emit, expected_messages, has_open, need, spin_at, wait_for, EMIT, RAW_SCALES

QIMU = [sys.executable, "-m", "qimu"]

N_FRAMES = 100_000
PACED_RATE_HZ = 1000
QUAT_TOL = 1e-7  # trace quaternion vs the double-precision spin(): Q2.30 and 8 decimals
GYR_TOL_RAD_S = 1e-6  # trace gyro vs LSB * scale: written with 6 decimals


def start_emitter(link, *args):
    """qimu-wire-emit --pty LINK ARGS, waiting for its go line; returns (process, slave path)."""
    p = subprocess.Popen([need(EMIT), "--pty", str(link), "--wait-stdin", *map(str, args)],
                         stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    slave = wait_for(lambda: os.path.islink(link) and os.readlink(link), 10, f"{link}")
    return p, slave


def go(p):
    p.stdin.write(b"\n")
    p.stdin.flush()


def finish(p, timeout=30):
    out, err = p.communicate(timeout=timeout)
    assert p.returncode == 0, err.decode()
    return out.decode(), err.decode()


def read_all(port, expect_bytes):
    """Read from an open port until expect_bytes arrived or the device vanished."""
    got = bytearray()
    while len(got) < expect_bytes:
        try:
            chunk = port.read(max(1, port.in_waiting))
        except serial.SerialException:
            break
        got += chunk
    return bytes(got)


@pytest.mark.parametrize("rate", [0], ids=["unpaced"])
def test_100k_frames_over_a_pty_unpaced_none_lost_none_corrupt(tmp_path, rate):
    link = tmp_path / "ttyQIMU"
    want = emit("-n", N_FRAMES, "-r", 0, "--mix", "-").stdout
    p, _ = start_emitter(link, "-n", N_FRAMES, "-r", rate, "--mix")
    port = serial.serial_for_url(str(link), baudrate=921600, timeout=0.5)
    go(p)
    got = read_all(port, len(want))
    port.close()
    finish(p)
    dec = wire.Decoder()
    frames = dec.feed(got)
    assert dec.counters.frames == N_FRAMES
    assert dec.counters.lost == 0 and dec.counters.rejected == 0 and dec.pending == 0
    assert got == want  # byte for byte what the encoder wrote
    for f, (t, t_us, body) in zip(frames, expected_messages(N_FRAMES, mix=True)):
        assert (f.type, f.timestamp_us, f.body) == (t, t_us, body)


@pytest.mark.parametrize("n,rate", [(5000, 0), (N_FRAMES, PACED_RATE_HZ)],
                         ids=["5k-unpaced", "100k-paced-1khz"])
def test_record_over_a_pty_loses_nothing(tmp_path, n, rate):
    """n samples (a raw and an orientation frame each) through `qimu record`; paced at 1 kHz
    the 1e5 samples take 100 s."""
    link = tmp_path / "ttyQIMU"
    out = tmp_path / "rec.csv.gz"
    capture = tmp_path / "rec.qwire"
    args = ("-n", n, "--raw", "--spin")
    want = emit(*args, "-r", 0, "-").stdout
    p, slave = start_emitter(link, *args, "-r", rate)
    rec = subprocess.Popen([*QIMU, "record", str(link), "-o", str(out), "--wire", str(capture),
                            "--count", str(2 * n), "--quiet"],
                           stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    wait_for(lambda: has_open(rec.pid, slave), 20, "qimu record to open the port")
    t0 = time.monotonic()
    go(p)
    finish(p, timeout=n / max(rate, 1000) + 60)
    stdout, _ = finish(rec, timeout=60)
    if rate:
        assert time.monotonic() - t0 > 0.95 * n / rate  # it really was paced
    assert f"frames {2 * n} (orientation {n}, raw {n}), lost 0, crc errors 0, rejected 0" \
        in stdout
    assert capture.read_bytes() == want  # byte for byte what the encoder wrote
    tr = trace.read(out)
    assert len(tr) == n
    assert np.allclose(tr.t, np.arange(n) * 1e-3, atol=1e-9, rtol=0)
    raws = [wire.Raw.unpack(b) for t, _, b in expected_messages(n, raw=True, spin=True)
            if t == wire.TYPE_RAW]
    gyr = np.array([r.gyro for r in raws]) * np.float32(RAW_SCALES[0])
    assert np.max(np.abs(tr.gyr - gyr)) < GYR_TOL_RAD_S
    q = np.array([spin_at(k * 1e-3)[0] for k in range(n)])
    q = q / np.linalg.norm(q, axis=1)[:, None]
    assert np.max(np.abs(tr.quat - q)) < QUAT_TOL
    assert not tr.truth_valid.any()
    assert tr.meta["source"] == "recorded" and tr.meta["rate_hz"] == "1000"  # measured: no device info


def monitor(*args):
    return subprocess.Popen([*QIMU, "monitor", *map(str, args)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE)


def test_monitor_survives_the_device_vanishing_and_returning(tmp_path):
    link = tmp_path / "ttyACM0"
    p1, slave1 = start_emitter(link, "-n", 500, "-r", 2000, "--mix")
    mon = monitor(link, "--count", 1500, "--plain")
    wait_for(lambda: has_open(mon.pid, slave1), 20, "the monitor to open the port")
    go(p1)
    finish(p1)  # every byte read, then the pty closed: the device is unplugged
    assert not link.exists()
    time.sleep(0.5)  # the monitor now waits for the port to return
    p2, slave2 = start_emitter(link, "-n", 1000, "-r", 2000, "--seed", 2)
    wait_for(lambda: has_open(mon.pid, slave2), 20, "the monitor to reopen the port")
    go(p2)
    finish(p2)
    out, _ = finish(mon)
    last = out.strip().splitlines()[-1]
    assert last.startswith("frames 1500 (orientation ")
    assert ", lost 0, crc errors 0, framing errors 0," in last
    assert "reopened 1," in last


def test_monitor_over_a_socket_url_reconnects(tmp_path):
    import socket
    import threading

    server = socket.socket()
    server.bind(("127.0.0.1", 0))
    server.listen(1)
    port = server.getsockname()[1]
    enc = wire.Encoder()
    rounds = []

    def serve():
        for _ in range(2):
            conn, _ = server.accept()
            # pyserial's socket:// open() discards what has arrived: let it finish connecting.
            time.sleep(0.5)
            data = b"".join(enc.encode(wire.Orientation((1 << 30, 0, 0, 0), 8), k * 1000)
                            for k in range(300))
            conn.sendall(b"\x00" + data)
            time.sleep(0.3)
            conn.close()
            rounds.append(len(data))

    thread = threading.Thread(target=serve, daemon=True)
    thread.start()
    mon = monitor(f"socket://127.0.0.1:{port}", "--count", 600)
    out, _ = finish(mon)
    thread.join(5)
    server.close()
    last = out.strip().splitlines()[-1]
    assert last.startswith("frames 600 (orientation 600)")
    assert "lost 0" in last and "reopened 1," in last


def test_monitor_wrong_port_is_a_one_line_error():
    r = subprocess.run([*QIMU, "monitor", "/dev/no-such-tty"], capture_output=True, text=True)
    assert r.returncode == 2
    assert r.stderr.count("\n") == 1 and r.stderr.startswith("qimu monitor: error: cannot open")


@pytest.mark.parametrize("args,message", [
    (["monitor", "loop://", "--count", "0"], "--count must be positive"),
    (["monitor", "loop://", "--baud", "-5"], "baud rate must be positive"),
    (["monitor", "loop://", "--xonxoff"], "--xonxoff"),
    (["record", "loop://", "-o", "/no/such/dir/x.csv", "--wire", "/no/such/dir/x"], "cannot write"),
])
def test_bad_arguments_are_one_line_errors(args, message):
    r = subprocess.run([*QIMU, *args], capture_output=True, text=True, timeout=30)
    assert r.returncode == 2
    assert r.stderr.count("\n") == 1 and message in r.stderr


def test_monitor_line_mode_reads_text_lines():
    lines = b"".join(wire.encode_line(wire.Orientation((759250125, 0, 0, 759250125), 1))
                     for _ in range(50))
    port = serial.serial_for_url("loop://", timeout=0.05)
    port.write(lines + b"garbage\r\n")
    from qimu import stream
    reader = stream.Reader("loop://", {}, line=True)
    reader._ser.close()
    reader._ser = port
    frames = []
    for _ in range(5):
        frames += reader.poll()
    assert len(frames) == 50
    assert reader.decoder.counters.framing_errors == 1
    assert wire.parse(frames[0]).q == pytest.approx((0.7071068, 0, 0, 0.7071068), abs=1e-6)


def test_live_view_renders_everything(tmp_path):
    from io import StringIO

    from rich.console import Console

    from qimu import monitor as mon, stream
    reader = stream.Reader("loop://", {})
    stats = mon.Stats()
    enc = wire.Encoder()
    data = enc.encode(wire.DeviceInfo(0x000100, 1000000, 0, wire.CORE_F32, "MPU-6500"), 0)
    data += enc.encode(wire.Status(999800, (-120, 40, 3), 5, 0, 1, 2, 0), 1000)
    data += enc.encode(wire.Orientation.from_float((0.9238795, 0, 0, 0.3826834),
                                                   wire.OFLAG_MAG_USED), 2000)
    data += wire.encode_frame(0x42, enc.seq, 0, b"new")
    stats.add(reader.decoder.feed(data), time.monotonic())
    console = Console(file=StringIO(), width=100, record=True, color_system=None)
    console.print(mon.render(reader, stats, time.monotonic()))
    text = console.export_text()
    for expected in ("MPU-6500", "qimu 0.1.0", "earth ENU", "+0.92388", "+45.00", "mag",
                     "lost 0", "CRC errors 0", "unknown types 1 (0x42:1)", "bias -120 40 3"):
        assert expected in text, (expected, text)
    reader.close()


def test_record_needs_raw_frames(tmp_path):
    link = tmp_path / "tty"
    p, slave = start_emitter(link, "-n", 100, "-r", 0)
    rec = subprocess.Popen([*QIMU, "record", str(link), "-o", str(tmp_path / "x.csv"),
                            "--count", "100", "--quiet"], stdout=subprocess.PIPE,
                           stderr=subprocess.PIPE, text=True)
    wait_for(lambda: has_open(rec.pid, slave), 20, "qimu record to open the port")
    go(p)
    finish(p)
    out, err = rec.communicate(timeout=30)
    assert rec.returncode == 2
    assert "no raw sample frames" in err and err.count("\n") == 1
    assert "frames 100 (orientation 100, raw 0), lost 0" in out


def test_plot_trace_and_capture(tmp_path):
    capture = tmp_path / "s.qwire"
    capture.write_bytes(emit("-n", 3000, "-r", 0, "--spin", "--raw", "-").stdout)
    for src in (capture, Path(__file__).parents[1] / "data" / "wire" / "vectors.txt"):
        png = tmp_path / (src.name + ".png")
        r = subprocess.run([*QIMU, "plot", str(src), "-o", str(png)], capture_output=True,
                           text=True)
        if src == capture:
            assert r.returncode == 0, r.stderr
            assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        else:  # a text file that is not a trace
            assert r.returncode == 2 and r.stderr.count("\n") == 1
    tr = trace.Trace(t=np.arange(200) * 0.01, gyr=np.zeros((200, 3)), acc=np.zeros((200, 3)),
                     mag=np.full((200, 3), np.nan),
                     quat=np.tile([1.0, 0.0, 0.0, 0.0], (200, 1)),
                     truth_valid=np.ones(200, bool), evaluate=np.ones(200, bool),
                     at_rest=np.arange(200) < 100,
                     meta={"earth_frame": "ENU", "rate_hz": "100", "source": "sim"})
    trace.write(tr, tmp_path / "t.csv")
    r = subprocess.run([*QIMU, "plot", str(tmp_path / "t.csv"), "-o", str(tmp_path / "t.png")],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "t.png").stat().st_size > 1000


def test_help_of_each_subcommand():
    for cmd in ("monitor", "record", "plot"):
        r = subprocess.run([*QIMU, cmd, "--help"], capture_output=True, text=True)
        assert r.returncode == 0 and "usage: qimu " + cmd in r.stdout
        if cmd != "plot":
            assert "default: 921600" in r.stdout and "serial port:" in r.stdout
