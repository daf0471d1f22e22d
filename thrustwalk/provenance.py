"""Which code produced a result: the checkout's git commit, marked when it has local edits.

Recorded with eval results and with each collected episode. ``collect`` and ``eval`` start
their services from this checkout, so an episode that ran while the tree was being edited ran
whatever the files held when its processes started; ``+dirty`` says that was possible.
Edits to documentation (``docs/``, ``*.md``) do not count: they run nothing, and ``eval all
--out docs/results`` rewrites tracked files there while it runs.
"""

from __future__ import annotations

import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
#: git pathspecs of the files that cannot change what runs
NOT_CODE = (":(exclude)docs", ":(exclude,glob)**/*.md")


def code_version(root: Path = ROOT) -> str:
    """``<short commit>`` or ``<short commit>+dirty`` (tracked files other than
    :data:`NOT_CODE` changed); ``unknown`` outside a git checkout (e.g. an installed wheel or
    a container without .git)."""
    try:
        head = _git(root, "rev-parse", "--short", "HEAD")
        dirty = _git(root, "status", "--porcelain", "--untracked-files=no", "--", ".", *NOT_CODE)
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    return f"{head}{'+dirty' if dirty else ''}"


def _git(root: Path, *args: str) -> str:
    return subprocess.run(
        ["git", "-C", str(root), *args], capture_output=True, text=True, timeout=10, check=True
    ).stdout.strip()


def cwd_relative(path: Path) -> Path:
    """``path`` relative to the working directory when it lies under it, else unchanged.

    Result documents name their inputs this way, so the commands in a report rerun from any
    checkout (an absolute path names the working copy the eval happened to run in).
    """
    cwd = Path.cwd()
    return path.relative_to(cwd) if path.is_absolute() and path.is_relative_to(cwd) else path
