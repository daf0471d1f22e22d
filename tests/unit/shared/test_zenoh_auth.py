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
    Credentials,
    CredentialsError,
    User,
    credentials_path,
    generate_credentials,
    load_credentials,
    peer_acl,
    router_acl,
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
    assert sorted(creds.users) == ["operator", "service", "viewer"]
    assert len({u.password for u in creds.users.values()}) == 3


def test_the_path_comes_from_the_config_then_the_environment(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    monkeypatch.setenv(CREDENTIALS_ENV, str(tmp_path / "env.yaml"))
    assert credentials_path("") == tmp_path / "env.yaml"
    assert credentials_path(str(tmp_path / "cfg.yaml")) == tmp_path / "cfg.yaml"
    monkeypatch.delenv(CREDENTIALS_ENV)
    monkeypatch.setenv("XDG_CONFIG_HOME", str(tmp_path))
    assert credentials_path("") == tmp_path / "thrustwalk" / "zenoh_credentials.yml"


def test_the_router_denies_by_default_and_gives_each_role_its_rules() -> None:
    creds = generate_credentials({"svc": "service", "op": "operator", "v1": "viewer"})
    acl = router_acl(creds)
    assert acl["enabled"] and acl["default_permission"] == "deny"
    subjects = {s["id"]: s["usernames"] for s in acl["subjects"]}
    assert subjects == {"service": ["svc"], "operator": ["op"], "viewer": ["v1"]}
    rules = {r["id"]: r for r in acl["rules"]}
    policies = {p["id"]: p["rules"] for p in acl["policies"]}
    sent = {role: {m for r in ids if rules[r]["flows"] == ["ingress"] for m in rules[r]["messages"]}
            for role, ids in policies.items()}  # fmt: skip
    assert "put" in sent["service"] and "reply" in sent["service"]
    assert {"put", "query"} <= sent["operator"] and "reply" not in sent["operator"]
    assert "liveliness_token" not in sent["operator"] | sent["viewer"]
    assert not {"put", "delete", "query", "reply", "declare_queryable"} & sent["viewer"]
    command = rules["operator-command"]["key_exprs"]
    assert command == ["thrustwalk/*/control/**", "thrustwalk/*/disturbance/**"]


def test_a_peer_refuses_identified_non_service_users_both_ways() -> None:
    acl = peer_acl(generate_credentials())
    assert acl is not None and acl["default_permission"] == "allow"
    (rule,) = acl["rules"]
    assert rule["permission"] == "deny" and rule["key_exprs"] == ["**"]
    assert rule["flows"] == ["ingress", "egress"]
    assert {s["id"] for s in acl["subjects"]} == {"operator", "viewer"}
    assert peer_acl(generate_credentials({"only": "service"})) is None


def test_a_role_without_users_gets_no_subject() -> None:
    acl = router_acl(generate_credentials({"svc": "service"}))
    assert [s["id"] for s in acl["subjects"]] == ["service"]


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
