# SPDX-License-Identifier: MIT
"""The command line as a newcomer meets it: one error style, help with examples, --version
everywhere, output paths checked before any work, and no tracebacks on bad arguments."""
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from qimu import cli, plot, trace, wire

REPO = Path(__file__).resolve().parents[2]
TRACE = REPO / "tests" / "data" / "vehicle.csv.gz"
SUBCOMMANDS = ["demo", "sim", "import-broad", "eval", "bank", "monitor", "view", "record",
               "capture", "plot", "config"]


def qimu(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "qimu", *map(str, args)], capture_output=True,
                          text=True, timeout=120, cwd=cwd)


def one_line_error(r, command):
    assert r.returncode == 2, (r.stdout, r.stderr)
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in r.stderr, r.stderr
    assert lines[0].startswith(f"qimu {command}: error: "), lines[0]
    return lines[0]


def small_trace(tmp_path, name="t.csv"):
    n = 200
    tr = trace.Trace(t=np.arange(n) * 0.01, gyr=np.zeros((n, 3)), acc=np.tile([0, 0, 9.8], (n, 1)),
                     mag=np.full((n, 3), np.nan), quat=np.tile([1.0, 0, 0, 0], (n, 1)),
                     truth_valid=np.ones(n, bool), evaluate=np.ones(n, bool),
                     at_rest=np.zeros(n, bool),
                     meta={"earth_frame": "ENU", "rate_hz": "100", "source": "sim"})
    trace.write(tr, tmp_path / name)
    return tmp_path / name


def test_the_subcommand_list_is_complete():
    assert sorted(cli.build_parser()._subparsers._group_actions[0].choices) == sorted(SUBCOMMANDS)


@pytest.mark.parametrize("cmd", SUBCOMMANDS)
def test_every_subcommand_has_help_with_an_example_and_a_version(cmd):
    r = qimu(cmd, "--help")
    assert r.returncode == 0
    assert "example" in r.stdout and f"\n  qimu {cmd} " in r.stdout, r.stdout
    r = qimu(cmd, "--version")
    assert r.returncode == 0 and r.stdout == cli.VERSION + "\n"


def test_a_command_error_names_the_command():
    line = one_line_error(qimu("sim"), "sim")
    assert line == "qimu sim: error: give a SCENARIO (see qimu sim --list)"


def test_sim_output_name_is_checked_first(tmp_path):
    line = one_line_error(qimu("sim", "vehicle", "-o", tmp_path / "x.txt"), "sim")
    assert "must end in .csv or .csv.gz" in line
    assert not (tmp_path / "x.txt").exists()


@pytest.mark.parametrize("args,message", [
    (["-o", "{tmp}/out.txt"], "the name must end in .png, .svg or .pdf"),
    (["-o", "{tmp}/adir"], "it is a folder"),
    (["-o", "{tmp}/no/such/x.png"], "does not exist"),
    (["-o", "{tmp}/x.png", "--dpi", "0"], "--dpi: expected a whole number from 20 to 600"),
    (["-o", "{tmp}/x.png", "--dpi", "-5"], "--dpi"),
    (["-o", "{tmp}/x.png", "--dpi", "100000"], "--dpi"),
    (["-o", "{tmp}/x.png", "--dpi", "1.5"], "--dpi"),
])
def test_plot_bad_output_is_one_line(tmp_path, args, message):
    (tmp_path / "adir").mkdir()
    good = small_trace(tmp_path)
    args = [a.replace("{tmp}", str(tmp_path)) for a in args]
    assert message in one_line_error(qimu("plot", good, *args), "plot")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["adir", "t.csv"]


def test_plot_writes_svg(tmp_path):
    r = qimu("plot", small_trace(tmp_path), "-o", tmp_path / "t.svg", "--dpi", "20")
    assert r.returncode == 0, r.stderr
    assert b"<svg" in (tmp_path / "t.svg").read_bytes()[:1000]


def test_the_mag_flag_of_the_stream_is_plotted_and_shown(tmp_path):
    """The plot's flag rows come from the orientation flags bit by bit: MAG_USED is 'mag'."""
    enc = wire.Encoder()
    data = b"".join(enc.encode(wire.Orientation.from_float(
        (1, 0, 0, 0), wire.OFLAG_MAG_USED if k >= 50 else wire.OFLAG_INITIALISING), 1000 * k)
        for k in range(100))
    (tmp_path / "s.qwire").write_bytes(data)
    t, q, flags, restarts = plot.load_capture(tmp_path / "s.qwire")
    assert list(flags["mag"]) == [False] * 50 + [True] * 50
    assert list(flags["init"]) == [True] * 50 + [False] * 50
    assert wire.flag_names(wire.OFLAG_MAG_USED | wire.OFLAG_REST) == "mag rest"
    r = qimu("plot", tmp_path / "s.qwire", "-o", tmp_path / "s.png")
    assert r.returncode == 0, r.stderr


@pytest.mark.parametrize("option,value,message", [
    ("--json", "{tmp}/no/such/r.json", "the folder {tmp}/no/such does not exist"),
    ("--json", "{tmp}/r.txt", "must end in .json"),
    ("--json", "{tmp}", "it is a folder"),
    ("--markdown", "{tmp}/no/such/r.md", "does not exist"),
    ("--markdown", "{tmp}/r.json", "must end in .md"),
    ("--plot", "{tmp}/t.csv", "it exists and is not a folder"),
    ("--plot", "{tmp}/no/such", "the folder {tmp}/no does not exist"),
])
def test_eval_outputs_are_checked_before_the_evaluation(tmp_path, option, value, message):
    good = small_trace(tmp_path)
    value, message = (s.replace("{tmp}", str(tmp_path)) for s in (value, message))
    r = qimu("eval", "-e", "vqf", "-q", option, value, good)
    assert message in one_line_error(r, "eval")
    assert r.stdout == ""  # no table: nothing was evaluated
    assert not (tmp_path / "no").exists()


def test_eval_plot_makes_its_folder_when_the_parent_exists(tmp_path):
    good = small_trace(tmp_path)
    r = qimu("eval", "-e", "vqf", "-q", "--mode", "6d", "--plot", tmp_path / "plots", good)
    assert r.returncode == 0, r.stderr
    assert sorted(p.suffix for p in (tmp_path / "plots").iterdir()) == [".png", ".png"]


@pytest.mark.parametrize("crop,words", [
    ("1000:", "from 1000 s to the end"),
    (":0.001", "from the start to 0.001 s"),
    ("100:200", "from 100 s to 200 s"),
])
def test_crop_leaving_too_few_samples_says_which_range(tmp_path, crop, words):
    line = one_line_error(qimu("eval", "-q", "-e", "vqf", "--crop", crop, small_trace(tmp_path)),
                          "eval")
    assert f"fewer than 2 samples {words} (the recording lasts 1.99 s)" in line, line


def test_random_bytes_named_npz(tmp_path):
    p = tmp_path / "x.npz"
    p.write_bytes(np.random.default_rng(0).bytes(2000))
    line = one_line_error(qimu("eval", p), "eval")
    assert "not a valid .npz file" in line and "pickle" not in line


def test_import_broad_does_not_make_missing_parent_folders(tmp_path):
    p = tmp_path / "x.npz"
    np.savez(p, gyr=np.zeros((3, 3)))
    line = one_line_error(qimu("import-broad", p, "-o", tmp_path / "no" / "out"), "import-broad")
    assert f"the folder {tmp_path / 'no'} does not exist" in line
    assert not (tmp_path / "no").exists()


def test_demo_outside_the_repository_says_what_is_missing(tmp_path):
    line = one_line_error(qimu("demo", cwd=tmp_path), "demo")
    assert "default trace tests/data/rotations-rests.csv.gz" in line
    assert "top folder of the qimu repository" in line and "TRACE" in line
    line = one_line_error(qimu("demo", TRACE, "--source", "replay", cwd=tmp_path), "demo")
    assert "build/host/bin/qimu-replay not found" in line and "--replay PATH" in line


def test_plot_of_an_endless_input_stops(tmp_path):
    """/dev/zero is neither a trace nor a capture: said within the first MB, not read forever."""
    r = subprocess.run([sys.executable, "-m", "qimu", "plot", "/dev/zero", "-o",
                        tmp_path / "z.png"], capture_output=True, text=True, timeout=30)
    assert "neither a trace nor a stream capture" in one_line_error(r, "plot")


def test_eval_of_a_device_file_says_what_it_is():
    assert "/dev/zero: not a regular file or a folder" in one_line_error(qimu("eval", "/dev/zero"),
                                                                         "eval")
