# SPDX-License-Identifier: MIT
"""The package as PyPI would get it: an sdist that carries the C library's sources, a wheel built
from that sdist (away from the repository) whose extension gives the same floats as the one of
this tree, the extras and dependency ranges of pyproject.toml, `qimu --version`, and the
one-line message of a command whose extra is missing."""
import os
import shutil
import subprocess
import sys
import tarfile
import tomllib
import zipfile
from pathlib import Path

import numpy as np
import pytest

import qimu
from qimu import extras

REPO = Path(__file__).resolve().parents[2]
HOST_TOOLS = REPO / "host_tools"
PYPROJECT = tomllib.loads((HOST_TOOLS / "pyproject.toml").read_text())

# A short run whose floats the wheel's extension must reproduce.
PROBE = ("import numpy as np, qimu; t = np.arange(300) / 100.0; "
         "g = np.stack([np.sin(t), np.cos(t), 0.3 * t], 1); a = np.tile([0.1, 0.2, 9.8], (300, 1)); "
         "m = np.tile([20.0, 1.0, -40.0], (300, 1)); "
         "out = [qimu.Filter(arithmetic=x).update_batch(g, a, m, dt=0.01).quat for x in ('f32', 'q30')]; "
         "np.save({path!r}, np.stack(out)); print(qimu.__file__)")


def test_dependencies_are_ranges_and_the_extras_are_the_documented_ones():
    deps = PYPROJECT["project"]["dependencies"]
    assert {d.split(">")[0].split("=")[0].split("<")[0] for d in deps} == {"numpy", "pyserial", "rich"}
    extras_ = PYPROJECT["project"]["optional-dependencies"]
    assert set(extras_) >= {"peers", "plot", "capture", "all", "test"}
    for name in ("peers", "plot", "capture", "test"):
        for d in deps + extras_[name]:
            assert "==" not in d, f"{d}: a range, not a pin"
    # every extra the commands name exists, and holds the module's distribution
    for module, (extra, dist) in extras.EXTRAS.items():
        assert any(d.startswith(dist) for d in extras_[extra]), (module, extra)


def test_version_is_the_package_and_the_librarys():
    r = subprocess.run([sys.executable, "-m", "qimu", "--version"], capture_output=True, text=True)
    assert r.returncode == 0 and r.stdout == f"qimu {qimu.__version__}\n"
    assert PYPROJECT["project"]["version"] == qimu.__version__ == qimu.core.LIB_VERSION


def test_a_missing_extra_is_one_line_naming_it(tmp_path):
    """With matplotlib hidden (a module that fails to import), qimu plot names the extra."""
    blocker = tmp_path / "matplotlib"
    blocker.mkdir()
    (blocker / "__init__.py").write_text("raise ImportError('hidden by the test')\n")
    env = dict(os.environ, PYTHONPATH=str(tmp_path))
    r = subprocess.run([sys.executable, "-m", "qimu", "plot", str(REPO / "tests/data/vehicle.csv.gz"),
                        "-o", str(tmp_path / "x.png")], capture_output=True, text=True, env=env)
    assert r.returncode == 2
    assert r.stderr.splitlines() == [
        "qimu plot: error: qimu plot needs matplotlib, which is not installed: "
        "pip install 'qimu[plot]'"]


@pytest.fixture(scope="module")
def dist(tmp_path_factory):
    if shutil.which("cc") is None and shutil.which("gcc") is None:
        pytest.fail("no C compiler (Debian: gcc)")
    out = tmp_path_factory.mktemp("dist")
    # sdist first, then the wheel from the unpacked sdist (what `python -m build` does), with
    # the build tools of this environment (no download)
    r = subprocess.run([sys.executable, "-m", "build", "--no-isolation", "--outdir", str(out),
                        str(HOST_TOOLS)], capture_output=True, text=True, timeout=900)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    return out


def test_the_sdist_carries_the_c_sources(dist):
    (sdist,) = dist.glob("qimu-*.tar.gz")
    names = tarfile.open(sdist).getnames()
    root = names[0].split("/")[0]
    assert all(n == root or n.startswith(root + "/") for n in names)
    # the build wrote nothing beside the package (the C sources only went into the sdist)
    assert not (HOST_TOOLS / "lib").exists() and not (HOST_TOOLS / "ports").exists()
    for want in ("ext/qimu_core.c", "ext/vendor/lib/src/cf_f32.c", "ext/vendor/lib/src/cf_q30.c",
                 "ext/vendor/lib/include/qimu/cf_f32.h", "ext/vendor/ports/host/filter_run.c",
                 "ext/vendor/lib/sources.txt",
                 "ext/vendor/LICENSE", "setup.py", "src/qimu/_core.pyi", "src/qimu/py.typed"):
        assert f"{root}/{want}" in names, want


def test_the_wheel_from_the_sdist_gives_this_trees_floats(dist, tmp_path):
    (wheel,) = dist.glob("qimu-*.whl")
    files = zipfile.ZipFile(wheel).namelist()
    assert any(f.startswith("qimu/_core") and f.endswith(".so") for f in files)
    assert "qimu/py.typed" in files and "qimu/_core.pyi" in files
    target = tmp_path / "site"
    subprocess.run([sys.executable, "-m", "pip", "install", "--quiet", "--no-deps", "--target",
                    str(target), str(wheel)], check=True, timeout=300)
    here, there = tmp_path / "here.npy", tmp_path / "there.npy"
    subprocess.run([sys.executable, "-c", PROBE.format(path=str(here))], check=True)
    r = subprocess.run([sys.executable, "-c", PROBE.format(path=str(there))], check=True,
                       capture_output=True, text=True, cwd=tmp_path,
                       env=dict(os.environ, PYTHONPATH=str(target)))
    assert r.stdout.strip().startswith(str(target)), r.stdout  # the wheel's package ran
    np.testing.assert_array_equal(np.load(there), np.load(here))
