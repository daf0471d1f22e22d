"""The code version names the commit and says when tracked files were edited; paths in results."""

from __future__ import annotations

import subprocess
from pathlib import Path

import pytest

from thrustwalk.provenance import code_version, cwd_relative


def _git(root: Path, *args: str) -> str:
    return subprocess.run(
        ["git", "-C", str(root), *args], capture_output=True, text=True, check=True
    ).stdout.strip()


def test_commit_then_dirty_then_unknown(tmp_path: Path) -> None:
    repo = tmp_path / "repo"
    repo.mkdir()
    _git(repo, "init", "-q")
    (repo / "a.py").write_text("x = 1\n")
    (repo / "docs" / "results").mkdir(parents=True)
    (repo / "docs" / "results" / "sweep.json").write_text("{}")
    (repo / "sub").mkdir()
    (repo / "sub" / "README.md").write_text("#")
    _git(repo, "add", ".")
    _git(repo, "-c", "user.name=t", "-c", "user.email=t@t", "commit", "-qm", "a")
    head = _git(repo, "rev-parse", "--short", "HEAD")
    assert code_version(repo) == head
    (repo / "new.py").write_text("")  # untracked files do not run as services: still clean
    assert code_version(repo) == head
    # an eval writing its results, or an edited README, runs nothing: still clean
    (repo / "docs" / "results" / "sweep.json").write_text('{"new": 1}')
    (repo / "sub" / "README.md").write_text("# edited")
    assert code_version(repo) == head
    (repo / "a.py").write_text("x = 2\n")
    assert code_version(repo) == f"{head}+dirty"
    assert code_version(tmp_path / "not_a_repo") == "unknown"


def test_cwd_relative_only_under_the_working_directory(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.chdir(tmp_path)
    assert cwd_relative(tmp_path / "models" / "m.npz") == Path("models/m.npz")
    assert cwd_relative(Path("/elsewhere/m.npz")) == Path("/elsewhere/m.npz")
    assert cwd_relative(Path("data/x")) == Path("data/x")
