"""The router's Zenoh config: loopback, the stack's transport, and with auth the rules."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from services.router.router import router_config
from shared.config import load_stack
from shared.config.zenoh import private_dictionary
from shared.config.zenoh_auth import generate_credentials, write_credentials


def test_with_auth_the_router_checks_every_link_and_denies_by_default(tmp_path: Path) -> None:
    path = tmp_path / "c.yml"
    creds = generate_credentials()
    write_credentials(path, creds)
    cfg = load_stack([f"zenoh.credentials={path}"])
    with pytest.raises(ValueError, match="dictionary"):
        router_config(cfg)
    with private_dictionary(creds) as dictionary:
        conf = router_config(cfg, dictionary)
    assert json.loads(conf.get_json("listen/endpoints")) == ["tcp/127.0.0.1:7447"]
    assert json.loads(conf.get_json("transport/auth/usrpwd/dictionary_file")) == dictionary
    assert json.loads(conf.get_json("access_control/enabled")) is True
    assert json.loads(conf.get_json("access_control/default_permission")) == "deny"


def test_without_auth_the_router_is_open(tmp_path: Path) -> None:
    conf = router_config(load_stack(["zenoh.auth=false"]))
    assert json.loads(conf.get_json("access_control/enabled")) is False
    assert json.loads(conf.get_json("transport/auth/usrpwd/dictionary_file")) is None
