"""The code version names the commit and says when tracked files were edited."""

from __future__ import annotations

import subprocess
from pathlib import Path

from shared.provenance import code_version


def _git(root: Path, *args: str) -> str:
    return subprocess.run(
        ["git", "-C", str(root), *args], capture_output=True, text=True, check=True
    ).stdout.strip()


def test_commit_then_dirty_then_unknown(tmp_path: Path) -> None:
    repo = tmp_path / "repo"
    repo.mkdir()
    _git(repo, "init", "-q")
    (repo / "a.py").write_text("x = 1\n")
    _git(repo, "add", "a.py")
    _git(repo, "-c", "user.name=t", "-c", "user.email=t@t", "commit", "-qm", "a")
    head = _git(repo, "rev-parse", "--short", "HEAD")
    assert code_version(repo) == head
    (repo / "new.py").write_text("")  # untracked files do not run as services: still clean
    assert code_version(repo) == head
    (repo / "a.py").write_text("x = 2\n")
    assert code_version(repo) == f"{head}+dirty"
    assert code_version(tmp_path / "not_a_repo") == "unknown"
