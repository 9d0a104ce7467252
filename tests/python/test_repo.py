# SPDX-License-Identifier: MIT
"""Finding the qimu source tree (qimu.repo), inside it and from a package installed elsewhere."""
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

import qimu
from qimu import estimators, repo
from conftest import REPO


def fake_tree(path):
    for m in repo.MARKERS:
        (path / m).parent.mkdir(parents=True, exist_ok=True)
    (path / "lib" / "include" / "qimu").mkdir(exist_ok=True)
    (path / "host_tools" / "pyproject.toml").write_text("")
    return path


def test_inside_the_tree_it_is_the_tree(monkeypatch):
    monkeypatch.delenv(repo.ENV, raising=False)
    assert repo.package_tree() == REPO
    assert repo.find() == REPO
    assert repo.find(cwd="/") == REPO  # the package's own tree comes before the folder


def test_the_environment_names_the_tree(monkeypatch, tmp_path):
    monkeypatch.setenv(repo.ENV, str(fake_tree(tmp_path / "other")))
    assert repo.find() == (tmp_path / "other").resolve()
    monkeypatch.setenv(repo.ENV, str(tmp_path))
    with pytest.raises(repo.RepoNotFound, match=f"{repo.ENV}={tmp_path} is not a qimu source tree"):
        repo.find()


def test_installed_elsewhere_it_is_the_folder_or_a_parent(monkeypatch, tmp_path):
    monkeypatch.delenv(repo.ENV, raising=False)
    monkeypatch.setattr(repo, "package_tree", lambda: None)
    assert repo.find(cwd=REPO / "docs") == REPO
    tree = fake_tree(tmp_path / "t")
    (tree / "a" / "b").mkdir(parents=True)
    assert repo.find(cwd=tree / "a" / "b") == tree.resolve()
    with pytest.raises(repo.RepoNotFound, match=f"not inside one .*set {repo.ENV}"):
        repo.find(cwd=tmp_path)


def test_replay_path_outside_any_tree_is_an_estimator_error(monkeypatch, tmp_path):
    monkeypatch.delenv(repo.ENV, raising=False)
    monkeypatch.delenv(estimators.REPLAY_ENV, raising=False)
    monkeypatch.setattr(repo, "package_tree", lambda: None)
    monkeypatch.chdir(tmp_path)
    with pytest.raises(estimators.EstimatorError,
                       match=f"no qimu source tree.*{estimators.REPLAY_ENV}"):
        estimators.replay_path()
    monkeypatch.setenv(repo.ENV, str(fake_tree(tmp_path / "t")))
    assert estimators.replay_path() == str((tmp_path / "t").resolve() / estimators.REPLAY_REL)


def test_a_copy_of_the_package_outside_the_tree(tmp_path):
    """The package as an installation elsewhere has it: found from a folder inside the tree,
    a one-line error outside it."""
    site = tmp_path / "site"
    shutil.copytree(Path(qimu.__file__).parent, site / "qimu",
                    ignore=shutil.ignore_patterns("__pycache__"))
    code = ("from qimu import repo\nprint(repo.__file__)\ntry:\n print(repo.find())\n"
            "except repo.RepoNotFound as e:\n print('error:', e)")
    env = {k: v for k, v in os.environ.items() if k != repo.ENV}
    env["PYTHONPATH"] = str(site)

    def where(cwd):
        r = subprocess.run([sys.executable, "-c", code], cwd=cwd, env=env, capture_output=True,
                           text=True, check=True)
        imported, found = r.stdout.strip().split("\n", 1)
        assert Path(imported).parent == site / "qimu"  # the copy, not the tree's package
        return found

    assert where(REPO / "tests") == str(REPO)
    out = where(tmp_path)
    assert out.startswith("error: no qimu source tree") and repo.ENV in out
