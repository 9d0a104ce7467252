# SPDX-License-Identifier: MIT
"""`qimu view` end to end: qimu-replay --stream pty:LINK -> qimu view -> headless Chromium.

The page is read back through the DevTools protocol (chromium.py): the quaternion it drew (from
the board's world matrix after rendering, with the frame's timestamp) must be the stream's
orientation at that timestamp within VIEW_TOL_DEG, the yaw/pitch/roll it prints must be those
of that quaternion (qimu.wire.euler_zyx_deg), and its counters qimu view's. The reference
stream is the same replay sent to stdout (qimu-replay --stream -), decoded by qimu.wire. Midway
the pty is closed (the replay ends) and a second replay opens it again: the page must show the
wait, then the new stream. A screenshot of the paused page must show the board; it is written
to QIMU_VIEW_SHOT when that is set (`make view-screenshot` copies it to docs/).
"""
import json
import math
import os
import shutil
import subprocess
import sys
import time
import urllib.error
import urllib.request
from pathlib import Path

import numpy as np
import pytest

import chromium
from qimu import wire
from wire_model import has_open, wait_for  # tests/python (conftest.py)

REPO = Path(__file__).resolve().parents[2]
REPLAY = REPO / "build" / "host" / "bin" / "qimu-replay"
QIMU = [sys.executable, "-m", "qimu"]
# Two streams through the same port: a short fast one, then a longer one with rests.
FIRST = ("fast-rotations", 4)  # trace in tests/data, pace (times real time)
SECOND = ("rotations-rests", 10)
VIEW_TOL_DEG = 0.5  # the target, drawn vs streamed orientation
YPR_TOL_DEG = 0.0051  # printed with 2 decimals: half the last digit, and double rounding
SAMPLES = 4  # readings of the page during each stream
TAIL_FRAMES_MAX = 200  # frames an unplug may cut off the end of a stream (check_counters)
WAIT_S = 60  # the longest wait for a process or the page, on a loaded machine
BOARD_GREEN_MIN = 0.01  # fraction of the 3D view's pixels that are the board's green


def angle_deg(a, b):
    """The angle of the rotation between two quaternions (w, x, y, z), sign-blind."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    d = abs(np.dot(a / np.linalg.norm(a), b / np.linalg.norm(b)))
    return math.degrees(2.0 * math.acos(min(1.0, d)))


def reference(trace):
    """{timestamp_us: (q, flags)} of the orientation frames the replay sends, and their count."""
    r = subprocess.run([str(REPLAY), "--stream", "-", "--pace", "0", str(trace)],
                       capture_output=True, check=True, timeout=120)
    dec = wire.Decoder()
    frames = dec.feed(r.stdout)
    assert dec.counters.rejected == 0
    out = {}
    for f in frames:
        if f.type == wire.TYPE_ORIENTATION:
            o = wire.Orientation.unpack(f.body)
            out[f.timestamp_us] = (o.q, o.flags)
    return out, len(frames)


def start_replay(link, trace, pace):
    p = subprocess.Popen([str(REPLAY), "--stream", f"pty:{link}", "--pace", str(pace),
                          "--wait-stdin", str(trace)], stdin=subprocess.PIPE,
                         stderr=subprocess.PIPE)
    wait_for(lambda: os.path.islink(link), WAIT_S, f"qimu-replay to make {link}")
    return p


def go(p):
    p.stdin.write(b"go\n")
    p.stdin.flush()


def finish(p, timeout_s):
    _, err = p.communicate(timeout=timeout_s)
    assert p.returncode == 0, err.decode()


def state_of(url):
    with urllib.request.urlopen(url + "state", timeout=5) as r:
        return json.load(r)


def page(browser):
    return browser.evaluate("window.qimuView && {drawn: window.qimuView.drawn, "
                            "state: window.qimuView.state, "
                            "ypr: ['yaw', 'pitch', 'roll'].map("
                            "id => document.getElementById(id).textContent)}")


def wait_page(browser, condition, what):
    """The page's view once condition(view) holds; on a timeout, what it showed last."""
    last = {}

    def ready():
        last["view"] = page(browser)
        return last["view"] if last["view"] and condition(last["view"]) else None

    try:
        return wait_for(ready, WAIT_S, what)
    except AssertionError:
        v = last.get("view") or {}
        st = v.get("state") or {}
        raise AssertionError(f"timed out waiting for {what}: the page shows port "
                             f"{st.get('state')}, drawn {v.get('drawn')}, counters "
                             f"{st.get('counters')}") from None


def check_drawn(view, ref, what):
    """The page drew the stream's orientation at the timestamp it names, and prints its angles."""
    d = view["drawn"]
    assert d["t_us"] in ref, f"{what}: the page drew t {d['t_us']} us, not in the stream"
    q, _ = ref[d["t_us"]]
    err = angle_deg(d["q"], q)
    assert err < VIEW_TOL_DEG, f"{what}: drawn {d['q']} vs streamed {q}: {err:.4f} deg"
    # The angles printed are those of the quaternion drawn (near pitch +-90 deg roll and yaw
    # swing by far more than the quaternion's float32 rounding in the world matrix).
    printed = [float(v) for v in view["ypr"]]
    want = wire.euler_zyx_deg(d["q"])
    for name, got, exp in zip(("yaw", "pitch", "roll"), printed, want):
        diff = (got - exp + 180.0) % 360.0 - 180.0
        assert abs(diff) < YPR_TOL_DEG, f"{what}: {name} printed {got} vs {exp:.4f}"
    return err


def shows_the_last_frame_and_waits(view):
    """The port is gone and the page drew the last orientation that arrived."""
    st = view["state"]
    return st["state"] == "waiting" and view["drawn"]["t_us"] == st["orientation"]["t_us"]


def check_counters(view, sent, reopened):
    """Nothing lost or damaged on the way. The sender (qimu-replay) drains the pty for at most
    5 s before it closes it, and on a loaded machine a reader can be later than that: the last
    few frames may then be cut off (counted as truncated), never frames within the stream."""
    c = view["state"]["counters"]
    assert (c["lost"], c["crc_errors"], c["framing_errors"], c["reopened"]) == (0, 0, 0, reopened)
    assert sent - TAIL_FRAMES_MAX <= c["frames"] <= sent, (c["frames"], sent)
    return c


def sample_while(browser, replay, ref, what):
    """Reads the page SAMPLES times while the replay runs; the largest error."""
    worst, seen = 0.0, set()
    while replay.poll() is None:
        view = page(browser)
        if view and view["drawn"] and view["state"]["state"] == "open" \
                and view["drawn"]["t_us"] in ref and view["drawn"]["t_us"] not in seen:
            seen.add(view["drawn"]["t_us"])
            worst = max(worst, check_drawn(view, ref, what))
        time.sleep(0.4)
    assert len(seen) >= SAMPLES, f"{what}: only {len(seen)} distinct orientations drawn"
    return worst


def green_fraction(png, width):
    from PIL import Image

    px = np.asarray(Image.open(png).convert("RGB"), dtype=int)[:, :width]
    r, g, b = px[..., 0], px[..., 1], px[..., 2]
    return float(np.mean((g > 40) & (g > 1.5 * r) & (g > 1.5 * b)))  # background: 21 24 29


@pytest.fixture
def tools():
    if chromium.find() is None:
        pytest.skip("chromium is missing: apt-get install chromium")
    if not REPLAY.exists():
        pytest.skip("build/host/bin/qimu-replay is missing: run make")


def test_page_draws_the_stream_across_a_reopened_port(tools, tmp_path):
    first, second = (REPO / "tests" / "data" / f"{name}.csv.gz" for name, _ in (FIRST, SECOND))
    ref1, n1 = reference(first)
    ref2, n2 = reference(second)
    link = tmp_path / "ttyQIMU"
    replay = start_replay(link, first, FIRST[1])
    # The port by its name in the working directory, as the page (and the screenshot) shows it.
    view = subprocess.Popen([*QIMU, "view", link.name], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, cwd=tmp_path)
    browser = None
    try:
        line = view.stdout.readline()
        assert line.startswith(f"qimu view: {link.name} on http://127.0.0.1:"), line
        url = line.split(" on ", 1)[1].split()[0]
        wait_for(lambda: has_open(view.pid, os.readlink(link)), WAIT_S,
                 "qimu view to open the port")
        browser = chromium.Chromium(tmp_path / "profile", tmp_path / "chromium.log")
        browser.goto(url)
        wait_page(browser, lambda v: v["state"], "the page's first state")

        draws0, t0 = browser.evaluate("window.qimuView.draws"), time.monotonic()
        go(replay)
        worst = sample_while(browser, replay, ref1, "first stream")
        finish(replay, 120)
        view1 = wait_page(browser, shows_the_last_frame_and_waits,
                          "the page to show the last frame and the wait for the port")
        check_drawn(view1, ref1, "after the first stream")
        check_counters(view1, n1, 0)
        last_t = view1["drawn"]["t_us"]

        replay = start_replay(link, second, SECOND[1])
        wait_for(lambda: has_open(view.pid, os.readlink(link)), WAIT_S,
                 "qimu view to reopen the port")
        go(replay)
        wait_page(browser, lambda v: v["state"]["counters"]["reopened"] == 1 and
                  v["drawn"]["t_us"] != last_t, "the second stream")
        # Midway through the second stream: pause, screenshot, check what was drawn.
        time.sleep(0.2 * max(ref2) * 1e-6 / SECOND[1])
        held = browser.evaluate("window.qimuView.pause(true)")
        shot = tmp_path / "qimu-view.png"
        time.sleep(0.5)  # the stream goes on meanwhile
        browser.screenshot(shot)
        paused = page(browser)
        assert paused["drawn"] == held, "the page drew while paused"
        worst = max(worst, check_drawn(paused, ref2, "paused"))
        browser.evaluate("window.qimuView.pause(false)")
        worst = max(worst, sample_while(browser, replay, ref2, "second stream"))
        finish(replay, 120)
        view2 = wait_page(browser, shows_the_last_frame_and_waits,
                          "the end of the second stream")
        check_drawn(view2, ref2, "after the second stream")
        c = check_counters(view2, n1 + n2, 1)
        assert state_of(url)["counters"] == c  # the page shows qimu view's own counters
        canvas_w = browser.evaluate("document.getElementById('board').clientWidth")
        green = green_fraction(shot, canvas_w)
        assert green > BOARD_GREEN_MIN, f"the screenshot shows no board ({green:.4f} green)"
        draw_hz = (browser.evaluate("window.qimuView.draws") - draws0) / (time.monotonic() - t0)
        print(f"qimu view: worst drawn vs streamed {worst:.2e} deg over {len(ref1) + len(ref2)} "
              f"orientations streamed; the page drew {draw_hz:.1f} times/s; board "
              f"{100 * green:.1f} % of the view")
        if os.environ.get("QIMU_VIEW_SHOT"):
            shutil.copyfile(shot, os.environ["QIMU_VIEW_SHOT"])
    finally:
        if browser is not None:
            browser.close()
        if replay.poll() is None:
            replay.kill()
        view.terminate()  # SIGTERM: it stops as on Ctrl-C, with the summary
        out, err = view.communicate(timeout=20)
    assert view.returncode == 0, err
    assert out.strip().splitlines()[-1].startswith(f"frames {c['frames']} ("), out


def test_view_serves_only_its_own_files_and_hosts(tmp_path):
    view = subprocess.Popen([*QIMU, "view", "loop://"], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    try:
        url = view.stdout.readline().split(" on ", 1)[1].split()[0]
        port = int(url.rsplit(":", 1)[1].strip("/"))
        for path, kind in (("", "text/html"), ("view.js", "text/javascript"),
                           ("vendor/three/three.module.min.js", "text/javascript"),
                           ("vendor/three/LICENSE", "text/plain"), ("state", "application/json")):
            with urllib.request.urlopen(url + path, timeout=5) as r:
                assert r.headers["Content-Type"].startswith(kind) and r.read()
        for path, code in (("../pyproject.toml", 404), ("view.py", 404), ("vendor/", 404)):
            with pytest.raises(urllib.error.HTTPError) as e:
                urllib.request.urlopen(url + path, timeout=5)
            assert e.value.code == code
        req = urllib.request.Request(url, headers={"Host": f"attacker.example:{port}"})
        with pytest.raises(urllib.error.HTTPError) as e:
            urllib.request.urlopen(req, timeout=5)
        assert e.value.code == 403
        state = state_of(url)
        assert state["port"] == "loop://" and state["state"] == "open"
    finally:
        view.terminate()
        view.communicate(timeout=20)


def test_help_has_examples():
    r = subprocess.run([*QIMU, "view", "--help"], capture_output=True, text=True, timeout=30)
    assert r.returncode == 0
    assert "examples:" in r.stdout and "qimu view /dev/ttyACM0 --open" in r.stdout
    assert "--http-port" in r.stdout and "127.0.0.1" in r.stdout


@pytest.mark.parametrize("args,message", [
    (["/dev/no-such-tty"], "cannot open /dev/no-such-tty"),
    (["loop://", "--http-port", "70000"], "--http-port must be 0 to 65535"),
    (["loop://", "--rate", "0"], "--rate must be above 0"),
    (["loop://", "--count", "0"], "--count must be positive"),
    (["loop://", "--http-port", "x"], "invalid int value"),
    ([], "the following arguments are required: PORT"),
])
def test_bad_arguments_are_one_line_errors(args, message):
    r = subprocess.run([*QIMU, "view", *args], capture_output=True, text=True, timeout=30)
    assert r.returncode == 2
    assert r.stderr.count("\n") == 1 and r.stderr.startswith("qimu view: error: "), r.stderr
    assert message in r.stderr


def test_busy_http_port_is_a_one_line_error():
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen(1)
        busy = s.getsockname()[1]
        r = subprocess.run([*QIMU, "view", "loop://", "--http-port", str(busy)],
                           capture_output=True, text=True, timeout=30)
    assert r.returncode == 2 and r.stderr.count("\n") == 1
    assert f"cannot serve on 127.0.0.1:{busy}" in r.stderr


def test_the_page_is_package_data_of_the_wheel(tmp_path):
    """A wheel built from host_tools holds every file the server serves (pyproject.toml's
    package-data), built from a copy so that the tree gets no build output."""
    import zipfile

    from qimu import view

    src = tmp_path / "host_tools"
    shutil.copytree(REPO / "host_tools", src,
                    ignore=shutil.ignore_patterns("build", "__pycache__", "*.egg-info", "*.so"))
    # the C sources the extension is built from, beside it as in the repository
    shutil.copytree(REPO / "lib", tmp_path / "lib")
    (tmp_path / "ports" / "host").mkdir(parents=True)
    for name in ("filter_run.c", "filter_run.h"):
        shutil.copy(REPO / "ports" / "host" / name, tmp_path / "ports" / "host" / name)
    shutil.copy(REPO / "LICENSE", tmp_path / "LICENSE")
    subprocess.run([sys.executable, "-m", "pip", "wheel", "--quiet", "--no-deps", str(src),
                    "-w", str(tmp_path / "dist")], check=True, timeout=300)
    (wheel,) = (tmp_path / "dist").glob("qimu-*.whl")
    names = set(zipfile.ZipFile(wheel).namelist())
    for name, _ in view.FILES.values():
        assert f"qimu/view_web/{name}" in names, name
    assert "qimu/view_web/vendor/three/VERSION.md" in names


def test_open_starts_the_browser_on_the_url(tmp_path):
    """--open hands the printed URL to the browser (Python's webbrowser, which takes $BROWSER)."""
    opened = tmp_path / "opened"
    browser = tmp_path / "browser"
    browser.write_text(f'#!/bin/sh\necho "$1" > {opened}\n')
    browser.chmod(0o755)
    view = subprocess.Popen([*QIMU, "view", "loop://", "--open"], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True,
                            env=dict(os.environ, BROWSER=str(browser)))
    try:
        url = view.stdout.readline().split(" on ", 1)[1].split()[0]
        wait_for(opened.exists, WAIT_S, "the browser to be started")
        wait_for(lambda: opened.read_text().strip(), WAIT_S, "the browser's URL")
        assert opened.read_text().strip() == url
    finally:
        view.terminate()
        view.communicate(timeout=20)
    assert view.returncode == 0


def test_page_shows_device_status_flags_and_a_ned_earth(tools, tmp_path):
    """A device on a socket:// URL that reports NED, its status and a fixed orientation with
    two flags: the page names the frame and draws the quaternion, lights exactly those flags
    and prints the device and status lines as qimu monitor does."""
    import socket
    import threading

    from qimu import monitor

    q = (0.8660254, 0.2886751, -0.2886751, 0.2886751)  # 60 deg about (1, -1, 1)
    flags = wire.OFLAG_REST | wire.OFLAG_MAG_REJECTED
    device = wire.DeviceInfo(0x000100, 200000, 1, wire.CORE_Q30, "ICM-42688-P")
    status = wire.Status(199900, (-120, 40, 3), 5, 7, 1, 2, 0)
    server = socket.socket()
    server.bind(("127.0.0.1", 0))
    server.listen(1)
    stop = threading.Event()

    def serve():
        conn, _ = server.accept()
        enc = wire.Encoder()
        k = 0
        with conn:
            while not stop.is_set():
                data = enc.encode(wire.Orientation.from_float(q, flags), k * 5000)
                if k % 20 == 0:
                    data += enc.encode(device, k * 5000) + enc.encode(status, k * 5000)
                try:
                    conn.sendall(data)
                except OSError:
                    return
                k += 1
                time.sleep(0.005)

    thread = threading.Thread(target=serve, daemon=True)
    thread.start()
    view = subprocess.Popen([*QIMU, "view", f"socket://127.0.0.1:{server.getsockname()[1]}"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    browser = None
    try:
        url = view.stdout.readline().split(" on ", 1)[1].split()[0]
        browser = chromium.Chromium(tmp_path / "profile", tmp_path / "chromium.log")
        browser.goto(url)
        shown = wait_for(lambda: browser.evaluate(
            "window.qimuView && window.qimuView.drawn && window.qimuView.state.status && {"
            "q: window.qimuView.drawn.q, "
            "earth: document.getElementById('earth-name').textContent, "
            "on: [...document.querySelectorAll('#flags span.on')].map(e => e.textContent), "
            "device: document.getElementById('device').textContent, "
            "status: document.getElementById('status').textContent}"), WAIT_S, "the page")
    finally:
        stop.set()
        if browser is not None:
            browser.close()
        view.terminate()
        view.communicate(timeout=20)
        server.close()
    assert angle_deg(shown["q"], wire.Orientation.from_float(q, flags).q) < VIEW_TOL_DEG
    assert shown["earth"] == "NED"
    assert shown["on"] == ["mag-rej", "rest"]
    assert shown["device"] == monitor.device_text(device)
    assert shown["status"] == monitor.status_text(status)
