"""docker-compose.yml is valid for a real compose implementation and matches the stack."""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import pytest
import yaml

from shared.config import load_stack

ROOT = Path(__file__).resolve().parents[3]
COMPOSE = ROOT / "docker-compose.yml"


def test_compose_config_is_valid() -> None:
    exe = shutil.which("docker-compose")
    if exe is None:
        pytest.fail("docker-compose is missing: ./dev test installs Debian's docker-compose")
    out = subprocess.run(
        [exe, "-f", str(COMPOSE), "config", "-q"],
        capture_output=True,
        text=True,
        cwd=ROOT,
        check=False,
    )
    assert out.returncode == 0, out.stderr


def test_compose_services_are_the_stack() -> None:
    compose = yaml.safe_load(COMPOSE.read_text())
    stack = load_stack()
    assert list(compose["services"]) == ["router", *stack.processes]
    for name, svc in compose["services"].items():
        assert svc["command"] == [name]
        assert name in svc["healthcheck"]["test"]
    published = [p for s in compose["services"].values() for p in s.get("ports", [])]
    assert all(str(p).startswith("127.0.0.1:") for p in published)


def test_clients_start_after_the_router_listens() -> None:
    # a Zenoh client's session fails at open when its router does not listen yet
    compose = yaml.safe_load(COMPOSE.read_text())
    for name, svc in compose["services"].items():
        if "zenoh.mode=client" in svc["environment"]["THRUSTWALK_SET"]:
            assert svc["depends_on"] == {"router": {"condition": "service_healthy"}}, name


def test_the_image_runs_the_code_from_its_workdir() -> None:
    # the code finds configs/ and models/ beside its packages (shared/config/stack.py); a
    # site-packages install would look for them beside site-packages
    lines = [line.split() for line in (ROOT / "Dockerfile").read_text().splitlines()]
    workdir = next(words[1] for words in lines if words[:1] == ["WORKDIR"])
    installs = [words for words in lines if words[:1] == ["RUN"] and "install" in words]
    assert installs and all("-e" in words or "--editable" in words for words in installs)
    compose = yaml.safe_load(COMPOSE.read_text())
    for svc in compose["services"].values():
        for volume in svc.get("volumes", []):
            assert volume.split(":")[1].startswith(f"{workdir}/"), volume
