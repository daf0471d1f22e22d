"""``python -m services.router.credentials``: the file's users, created and edited."""

from __future__ import annotations

from pathlib import Path

import pytest

from services.router.credentials import main as credentials_main
from shared.config.zenoh_auth import User, load_credentials


def test_the_credentials_tool_adds_lists_exports_and_removes(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "c.yaml"
    args = ["--file", str(path)]
    assert credentials_main([*args, "init"]) == 0
    first = load_credentials(path)
    assert credentials_main([*args, "init"]) == 0 and load_credentials(path) == first  # kept
    assert credentials_main([*args, "add", "alice", "--role", "operator"]) == 0
    password = capsys.readouterr().out.strip().rsplit(" ", 1)[-1]
    assert load_credentials(path).users["alice"] == User(password=password, role="operator")
    assert credentials_main([*args, "list"]) == 0
    listing = capsys.readouterr().out
    assert "alice" in listing and password not in listing
    out = tmp_path / "alice.yaml"
    assert credentials_main([*args, "export", "alice", "--out", str(out)]) == 0
    assert list(load_credentials(out).users) == ["alice"]
    assert credentials_main([*args, "remove", "alice"]) == 0
    assert "alice" not in load_credentials(path).users
    assert credentials_main([*args, "remove", "alice"]) == 2
