"""``thrustwalk echo`` against a real router: typed messages decoded, other keys raw, bounded."""

from __future__ import annotations

import json
import subprocess
import sys
import time

import msgspec
import pytest

from shared.bus import Bus
from shared.config.zenoh import ZenohConfig
from shared.messages import RobotState
from shared.topics import STATE
from tests.samples import samples

pytestmark = pytest.mark.integration
ROBOT = "echotest"


def _echo(endpoint: str, key: str, *extra: str) -> subprocess.Popen[str]:
    argv = ["echo", key, "--set", f"zenoh.router_endpoint={endpoint}", "--set", f"robot={ROBOT}"]
    return subprocess.Popen(
        [sys.executable, "-m", "thrustwalk.cli.main", *argv, *extra, "--log-level", "WARNING"],
        stdout=subprocess.PIPE,
        text=True,
    )


def _publish_until_done(
    proc: subprocess.Popen[str], zenoh_cfg: ZenohConfig, put: dict[str, bytes]
) -> str:
    with Bus.open(zenoh_cfg, ROBOT) as bus:
        deadline = time.monotonic() + 60.0
        while proc.poll() is None and time.monotonic() < deadline:
            for key, payload in put.items():
                bus.put_raw(key, payload)
            time.sleep(0.02)
    if proc.poll() is None:
        proc.kill()
    out, _ = proc.communicate(timeout=30)
    assert proc.returncode == 0
    return out


def test_echo_decodes_typed_keys_and_prints_others_raw(
    router_endpoint: str, zenoh_cfg: ZenohConfig
) -> None:
    state = samples()[RobotState]
    assert isinstance(state, RobotState)
    proc = _echo(router_endpoint, "**", "--json", "--count", "6")
    out = _publish_until_done(
        proc,
        zenoh_cfg,
        {
            STATE.key(ROBOT): msgspec.json.encode(state),
            f"thrustwalk/{ROBOT}/custom/note": b"hello",
            f"thrustwalk/{ROBOT}/cmd/joints": b"{not json",
        },
    )
    lines = [json.loads(line) for line in out.splitlines()]
    assert len(lines) == 6
    by_key = {line["key"]: line for line in lines}
    assert by_key[STATE.key(ROBOT)]["type"] == "RobotState"
    assert by_key[STATE.key(ROBOT)]["msg"]["tick"] == state.tick
    assert by_key[f"thrustwalk/{ROBOT}/custom/note"] == {
        "key": f"thrustwalk/{ROBOT}/custom/note",
        "type": "raw",
        "msg": "hello",
    }
    assert by_key[f"thrustwalk/{ROBOT}/cmd/joints"]["type"].startswith("raw (JointCommand refused")


def test_echo_rate_limits_each_key(router_endpoint: str, zenoh_cfg: ZenohConfig) -> None:
    state = msgspec.json.encode(samples()[RobotState])
    proc = _echo(router_endpoint, "state", "--rate", "2", "--duration", "2.5")
    out = _publish_until_done(proc, zenoh_cfg, {STATE.key(ROBOT): state})
    # ~125 states published in 2.5 s; at most 2 per second (plus the first) are printed
    assert 1 <= len(out.splitlines()) <= 7
