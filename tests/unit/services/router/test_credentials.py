"""``python -m services.router.credentials``: the file's users, created and edited."""

from __future__ import annotations

from pathlib import Path

import pytest

from services.router.credentials import main as credentials_main
from shared.config.zenoh_auth import (
    DEFAULT_USERS,
    User,
    generate_credentials,
    load_credentials,
    write_credentials,
)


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


def test_init_gives_an_older_file_the_default_users_it_lacks(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "c.yml"
    old = generate_credentials({"service": "service", "operator": "operator", "alice": "viewer"})
    write_credentials(path, old)
    assert credentials_main(["--file", str(path), "init"]) == 0
    assert (
        "added users crd, dashboard, gait, mpc, plant, recorder, viewer" in capsys.readouterr().out
    )
    now = load_credentials(path).users
    assert {n: now[n] for n in old.users} == old.users  # kept as they were
    assert set(now) == {*DEFAULT_USERS, "alice"} and now["plant"].role == "plant"
