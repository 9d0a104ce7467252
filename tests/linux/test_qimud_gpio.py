# SPDX-License-Identifier: MIT
"""qimud's data-ready path through the real libgpiod of each build (1.6: the v1 uAPI; 2.x: the
v2 uAPI): an emulated GPIO chip (tests/linux/gpioemu_preload.c, preloaded after the i2c-dev
emulator) sends rising edges with CLOCK_MONOTONIC timestamps, like the kernel. Every sample
must carry the timestamp of an edge, and a line that stops toggling must be reported, polled
through, and given up once it toggles again."""
import os
import signal
import subprocess
import time
from pathlib import Path

import numpy as np

from qimu import trace
from qimud_util import REPO, need, status_lines

I2CEMU = REPO / "build" / "host" / "lib" / "libqimu_i2cemu.so"
GPIOEMU = REPO / "build" / "host" / "lib" / "libqimu_gpioemu.so"


def run(daemon, tmp_path, samples, drdy_timeout, **gpio_env):
    edges = tmp_path / "edges.txt"
    raw = tmp_path / "raw.csv"
    env = dict(os.environ, LD_PRELOAD=f"{need(I2CEMU)} {need(GPIOEMU)}", QIMU_I2CEMU_BUS="7",
               QIMU_I2CEMU_TIME="real", QIMU_GPIOEMU_CHIP="9", QIMU_GPIOEMU_RATE_HZ="100",
               QIMU_GPIOEMU_EDGES=str(edges), **gpio_env)
    r = subprocess.run([daemon, "--bus", "7", "--rate", "100", "--gpio-chip", "gpiochip9",
                        "--gpio-line", "17", "--drdy-timeout", str(drdy_timeout),
                        "--samples", str(samples), "--raw-trace", str(raw),
                        "--status-interval", "0.25", "-o", str(tmp_path / "out.qwire")],
                       env=env, capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    edge_ns = np.loadtxt(edges, dtype=np.int64, ndmin=1)
    # qimud writes t = (edge - first edge) with 9 decimals: the edge times to the nanosecond.
    t_ns = np.rint(trace.read(raw).t * 1e9).astype(np.int64)
    return r, status_lines(r.stderr)[-1], edge_ns, t_ns


def on_edges(edge_ns, t_ns):
    """Which sample times are edge timestamps, with the first sample on the edge that fits
    best: edges queue up while qimud starts, and it takes the newest."""
    best = max(range(min(60, len(edge_ns))),
               key=lambda k: np.isin(t_ns + edge_ns[k], edge_ns).sum())
    return t_ns + edge_ns[best], np.isin(t_ns + edge_ns[best], edge_ns)


def test_each_sample_has_its_edge_timestamp(daemon, tmp_path):
    # A stuck line needs 20 quiet periods here: a loaded machine may delay a few edges.
    r, st, edge_ns, t_ns = run(daemon, tmp_path, 150, drdy_timeout=20)
    assert "data ready: edges on /dev/gpiochip9" in r.stderr
    assert st["drdy"] == "line" and st["drdy.stuck"] == 0 and st["samples"] == 150
    used, edge = on_edges(edge_ns, t_ns)
    # Every sample time is an edge's kernel timestamp (edges that queued up while qimud was
    # late are skipped to the newest, so the samples are a subset of the edges), in order.
    assert np.all(edge), "a sample time that is no edge's timestamp"
    assert np.all(np.diff(used) > 0)
    assert st["drdy.edges"] >= 150


def test_line_that_stops_toggling_is_reported_and_polled_through(daemon, tmp_path):
    # After 50 edges the line is quiet for 0.5 s (50 sample periods; stuck after 10).
    r, st, edge_ns, t_ns = run(daemon, tmp_path, 150, drdy_timeout=10,
                               QIMU_GPIOEMU_STALL="50:500")
    assert "no edge for 10 sample periods; polling the sensor" in r.stderr
    assert "toggles again: edge timing" in r.stderr
    # At least the stall (a loaded machine may delay edges past 10 periods once more).
    assert st["drdy.stuck"] >= 1 and st["drdy"] == "line" and st["samples"] == 150
    # Samples kept coming during the stall, from polling the sensor's status register: their
    # times are not edge times (about 40 of them; fewer when the machine is loaded), and no gap
    # between samples comes near the 0.5 s the line was quiet.
    used, edge = on_edges(edge_ns, t_ns)
    assert 5 <= (~edge).sum() <= 50
    assert np.max(np.diff(used)) < 0.35e9


def test_part_that_stops_sampling_is_not_read_twice(daemon, tmp_path):
    """The line is the emulated part's INT pin (QIMU_GPIOEMU_RATE_HZ=part). The trace ends after
    ROWS rows and the part keeps its last sample without a new data-ready, so the line stops:
    qimud reports it stuck and polls the status. Reading a sample on its edge cleared the
    part's data-ready status, so the polls find nothing new: no sample comes after the last
    edge (with INT_STATUS left set by the edge reads, the first poll gave the last sample a
    second time, at a time that is no edge's)."""
    rows = 80
    src = trace.read(REPO / "tests" / "data" / "rotations-rests.csv.gz")
    short = tmp_path / "short.csv"
    trace.write(trace.Trace(t=src.t[:rows], gyr=src.gyr[:rows], acc=src.acc[:rows],
                            mag=src.mag[:rows], quat=src.quat[:rows],
                            truth_valid=src.truth_valid[:rows], evaluate=src.evaluate[:rows],
                            at_rest=src.at_rest[:rows], meta=src.meta), short)
    counters, edges, raw = tmp_path / "emu-counters.txt", tmp_path / "edges.txt", tmp_path / "raw.csv"
    env = dict(os.environ, LD_PRELOAD=f"{need(I2CEMU)} {need(GPIOEMU)}", QIMU_I2CEMU_BUS="7",
               QIMU_I2CEMU_TIME="real", QIMU_I2CEMU_TRACE=str(short), QIMU_I2CEMU_END="hold",
               QIMU_I2CEMU_COUNTERS=str(counters), QIMU_GPIOEMU_CHIP="9",
               QIMU_GPIOEMU_RATE_HZ="part", QIMU_GPIOEMU_EDGES=str(edges))
    p = subprocess.Popen([daemon, "--bus", "7", "--rate", "100", "--gpio-chip", "gpiochip9",
                          "--gpio-line", "17", "--drdy-timeout", "20", "--status-interval", "0.1",
                          "--raw-trace", str(raw), "-o", str(tmp_path / "out.qwire")],
                         env=env, stderr=subprocess.PIPE, text=True)
    lines = []
    deadline = time.monotonic() + 30
    # The line stuck, then the status stuck too (polls without data), then three more status
    # lines (0.3 s) of polling a part that has nothing new.
    while time.monotonic() < deadline:
        lines.append(p.stderr.readline())
        stuck = [i for i, line in enumerate(lines) if "data-ready status is stuck" in line]
        if stuck and len(status_lines("".join(lines[stuck[0]:]))) >= 3:
            break
    p.send_signal(signal.SIGTERM)
    _, rest = p.communicate(timeout=10)
    stderr = "".join(lines) + rest
    assert p.returncode == 0, stderr
    st = status_lines(stderr)[-1]
    emu = dict(line.split("=", 1) for line in counters.read_text().split())
    edge_ns = np.loadtxt(edges, dtype=np.int64, ndmin=1)
    t_ns = np.rint(trace.read(raw).t * 1e9).astype(np.int64)
    used, on_edge = on_edges(edge_ns, t_ns)
    # Polled after the part's last sample (a loaded machine may delay edges past the timeout
    # earlier too: those polls find the part's newer samples).
    after = ~on_edge & (used > edge_ns.max())
    print(f"{Path(daemon).name}: samples {st['samples']} ({(~on_edge).sum()} polled, "
          f"{after.sum()} after the last edge), part "
          f"served {emu['samples_consumed']} of {rows} rows, edges {len(edge_ns)}, polls "
          f"without data {st['drdy.not-ready']}")
    assert "no edge for 20 sample periods; polling the sensor" in stderr
    assert st["drdy"] == "no-data" and st["drdy.stuck"] >= 2 and st["drdy.not-ready"] > 0
    assert emu["source_ended"] == "1" and len(edge_ns) == rows
    assert len(t_ns) == st["samples"] > 0 and on_edge.sum() >= rows // 2
    assert after.sum() == 0
