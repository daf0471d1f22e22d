"""docker-compose.yml runs as a topology: each service as its container would run it, healthy by
its own healthcheck, and a push from a second machine reaches the plant and shows in the states.

No container engine: tests/integration/compose_topology.py says how the containers are made of
namespaces. The drift cases run the same function on an edited copy of the file and see it fail.
"""

from __future__ import annotations

import shutil
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path

import pytest
import yaml

from tests.integration.compose_file import TopologyError, load_services
from tests.integration.compose_topology import PUSH_FORCE_N, require_tools, run_compose
from tests.integration.netns import ROOT

pytestmark = pytest.mark.integration
COMPOSE = ROOT / "docker-compose.yml"


def test_the_harness_reads_the_file_as_compose_does() -> None:
    exe = shutil.which("docker-compose")
    assert exe is not None, "./dev test installs Debian's docker-compose"
    out = subprocess.run(
        [exe, "-f", str(COMPOSE), "config"], capture_output=True, text=True, check=True, cwd=ROOT
    )
    resolved = yaml.safe_load(out.stdout)["services"]
    services = load_services(yaml.safe_load(COMPOSE.read_text()))
    assert sorted(s.name for s in services) == sorted(resolved)
    for svc in services:
        want = resolved[svc.name]
        assert list(svc.argv) == [*want["entrypoint"], *want["command"]]
        assert svc.environment == want.get("environment", {})
        assert svc.health_argv == tuple(want["healthcheck"]["test"][1:])
        assert svc.depends_on == {n: c["condition"] for n, c in want.get("depends_on", {}).items()}
        assert [f"{(ROOT / v.host).resolve()}:{v.container}" + (":ro" if v.read_only else ":rw")
                for v in svc.volumes] == want.get("volumes", [])  # fmt: skip


@pytest.mark.slow
def test_compose_file_runs_as_a_topology(tmp_path: Path) -> None:
    require_tools()
    checkout = sorted(p.name for p in ROOT.iterdir())
    report = run_compose(COMPOSE, tmp_path, log=sys.stdout)
    assert sorted(p.name for p in ROOT.iterdir()) == checkout  # no recordings/ here
    services = load_services(yaml.safe_load(COMPOSE.read_text()))
    assert sorted(report.healthy) == sorted(s.name for s in services if s.health_argv)
    fx, fy, fz = PUSH_FORCE_N
    assert report.push_answer.startswith("accepted"), report.push_answer
    assert f"({fx:g}, {fy:g}, {fz:g}) N" in report.push_answer
    assert report.states_pushed > 0
    assert report.exit_codes == dict.fromkeys(report.exit_codes, 0)


def _replace(old: str, new: str) -> Callable[[str], str]:
    def edit(text: str) -> str:
        assert old in text, f"{old!r} is not in docker-compose.yml"
        return text.replace(old, new)

    return edit


DRIFTS = {
    # the code's default mode: peers listening on their own loopback, which no other container
    # reaches; every service is alive and passes its healthcheck, and gait, mpc, crd and the
    # dashboard receive nothing
    "peer mode": (_replace("zenoh.mode=client", "zenoh.mode=peer"), "alive but not working"),
    # the clients dial a name that is not the router's
    "router name": (
        _replace("tcp/router:7447", "tcp/zenoh-router:7447"),
        r"(?s)exited.*zenoh-router",
    ),
    # a command the image does not have
    "command": (_replace("command: [sim]", "command: [simx]"), r"(?s)service sim .* exited.*simx"),
}


@pytest.mark.slow
@pytest.mark.parametrize("drift", list(DRIFTS))
def test_compose_drift_fails_the_topology(drift: str, tmp_path: Path) -> None:
    require_tools()
    edit, expected = DRIFTS[drift]
    copy = tmp_path / "docker-compose.yml"
    copy.write_text(edit(COMPOSE.read_text()))
    with pytest.raises(TopologyError, match=expected):
        run_compose(copy, tmp_path / "run", project_dir=ROOT)
