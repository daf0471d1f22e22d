"""Credentials and access rules: validation, the file, and the rules each node gets."""

from __future__ import annotations

import json
import stat
from pathlib import Path

import msgspec
import pytest

from shared.config.zenoh import ZenohConfig, private_dictionary
from shared.config.zenoh_auth import (
    CREDENTIALS_ENV,
    ROLES,
    Credentials,
    CredentialsError,
    User,
    credentials_path,
    generate_credentials,
    load_credentials,
    write_credentials,
)


@pytest.mark.parametrize(
    ("name", "password"),
    [("a b", "p" * 16), ("", "p" * 16), ("ok", "short"), ("ok", "has:colon" + "p" * 10),
     ("ok", "has space" + "p" * 10)],
)  # fmt: skip
def test_invalid_users_are_refused(name: str, password: str) -> None:
    with pytest.raises(CredentialsError):
        Credentials(users={name: User(password=password, role="viewer")})


def test_a_role_outside_the_three_is_refused(tmp_path: Path) -> None:
    path = tmp_path / "c.yaml"
    path.write_text("users: {a: {password: aaaaaaaaaaaaaaaa, role: admin}}\n")
    with pytest.raises(CredentialsError, match="admin"):
        load_credentials(path)


def test_a_missing_file_says_how_to_create_one(tmp_path: Path) -> None:
    with pytest.raises(CredentialsError, match=r"\./dev setup"):
        load_credentials(tmp_path / "none.yaml")


def test_the_file_is_written_private_and_reads_back(tmp_path: Path) -> None:
    path = tmp_path / "sub" / "c.yaml"
    creds = generate_credentials()
    write_credentials(path, creds)
    assert stat.S_IMODE(path.stat().st_mode) == 0o600
    assert load_credentials(path) == creds
    assert sorted(creds.users) == sorted(ROLES)
    assert all(u.role == n for n, u in creds.users.items())
    assert len({u.password for u in creds.users.values()}) == len(ROLES)


def test_the_path_comes_from_the_config_then_the_environment(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    monkeypatch.setenv(CREDENTIALS_ENV, str(tmp_path / "env.yaml"))
    assert credentials_path("") == tmp_path / "env.yaml"
    assert credentials_path(str(tmp_path / "cfg.yaml")) == tmp_path / "cfg.yaml"
    monkeypatch.delenv(CREDENTIALS_ENV)
    monkeypatch.setenv("XDG_CONFIG_HOME", str(tmp_path))
    assert credentials_path("") == tmp_path / "thrustwalk" / "zenoh_credentials.yml"


def test_every_node_logs_in_and_a_peer_checks_its_links(tmp_path: Path) -> None:
    path = tmp_path / "c.yaml"
    creds = generate_credentials()
    write_credentials(path, creds)
    client = ZenohConfig(mode="client", user="operator", credentials=str(path)).to_zenoh()
    usrpwd = json.loads(client.get_json("transport/auth/usrpwd"))
    assert usrpwd["user"] == "operator" and usrpwd["password"] == creds.users["operator"].password
    assert not json.loads(client.get_json("access_control/enabled"))
    peer = ZenohConfig(credentials=str(path))
    with pytest.raises(ValueError, match="dictionary"):
        peer.to_zenoh()
    with private_dictionary(creds) as dictionary:
        assert Path(dictionary).read_text() == creds.dictionary()
        assert stat.S_IMODE(Path(dictionary).stat().st_mode) == 0o600
        conf = peer.to_zenoh(dictionary)
    assert not Path(dictionary).exists()
    assert json.loads(conf.get_json("transport/auth/usrpwd"))["dictionary_file"] == dictionary
    assert json.loads(conf.get_json("access_control/default_permission")) == "allow"
    with pytest.raises(CredentialsError, match="no user 'nobody'"):
        ZenohConfig(mode="client", user="nobody", credentials=str(path)).to_zenoh()


def test_command_line_tools_log_in_as_the_operator() -> None:
    cfg = msgspec.convert({"operator_user": "alice"}, ZenohConfig).as_operator()
    assert cfg.mode == "client" and cfg.user == "alice"


def test_the_check_before_a_session_names_a_user_the_file_lacks(tmp_path: Path) -> None:
    path = tmp_path / "c.yml"
    write_credentials(path, generate_credentials({"operator": "operator"}))
    ZenohConfig(credentials=str(path), user="operator").check_credentials()
    with pytest.raises(CredentialsError, match="no user 'service'"):
        ZenohConfig(credentials=str(path)).check_credentials()
    ZenohConfig(credentials=str(tmp_path / "none.yml"), auth=False).check_credentials()
