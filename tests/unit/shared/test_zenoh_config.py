"""The transport settings: the defaults, and low-latency peers need the greater-zid autoconnect."""

from __future__ import annotations

import json

import pytest

from shared.config.zenoh import ZenohConfig
from shared.config.zenoh_acl import stack_zid


def test_lowlatency_peers_that_may_dial_each_other_at_once_are_refused() -> None:
    with pytest.raises(ValueError, match=r"needs zenoh\.peer_autoconnect=greater-zid"):
        ZenohConfig(mode="peer", lowlatency=True, peer_autoconnect="always")


def test_the_default_is_the_batching_transport_with_one_dialer_per_pair_of_peers() -> None:
    conf = ZenohConfig(auth=False).to_zenoh()
    assert json.loads(conf.get_json("scouting/multicast/enabled")) is False
    assert json.loads(conf.get_json("transport/unicast/lowlatency")) is False
    strategy = json.loads(conf.get_json("scouting/gossip/autoconnect_strategy"))
    assert strategy == {"peer": {"to_router": "always", "to_peer": "greater-zid"}}


def test_lowlatency_turns_qos_off() -> None:
    conf = ZenohConfig(lowlatency=True, auth=False).to_zenoh()
    assert json.loads(conf.get_json("transport/unicast/lowlatency")) is True
    assert json.loads(conf.get_json("transport/unicast/qos/enabled")) is False
    assert ZenohConfig(mode="client", lowlatency=True, peer_autoconnect="always").lowlatency


def test_zenohs_own_defaults_set_nothing_but_multicast_off() -> None:
    conf = ZenohConfig(lowlatency=False, peer_autoconnect="always", auth=False).to_zenoh()
    assert json.loads(conf.get_json("scouting/multicast/enabled")) is False
    assert json.loads(conf.get_json("transport/unicast/lowlatency")) is False
    assert json.loads(conf.get_json("transport/unicast/qos/enabled")) is True


def test_a_peer_with_credentials_that_would_dial_any_node_is_refused() -> None:
    with pytest.raises(ValueError, match=r"zenoh\.auth with zenoh\.mode=peer needs"):
        ZenohConfig(peer_autoconnect="always")
    assert ZenohConfig(mode="client", peer_autoconnect="always").auth


def test_the_stacks_peers_take_their_own_ids_and_everyone_else_a_random_one() -> None:
    gait = ZenohConfig(auth=False).for_process("gait")
    assert gait.zid == stack_zid("gait")
    assert json.loads(gait.to_zenoh().get_json("id")) == stack_zid("gait")
    assert ZenohConfig(mode="client").for_process("gait").zid == ""  # a client dials only
    assert ZenohConfig().for_process("up").zid == ""
    assert ZenohConfig(zid="abc").for_process("gait").zid == "abc"


@pytest.mark.parametrize("zid", ["0", "0a", "XYZ", "A1", "1" * 33])
def test_an_id_zenoh_would_refuse_is_refused_at_load(zid: str) -> None:
    with pytest.raises(ValueError, match="a Zenoh id is 1 to 32 lowercase hex digits"):
        ZenohConfig(zid=zid)
