"""docker-compose.yml and the Dockerfile read as a container engine reads them (pure, no I/O
beyond reading the files): services with their commands, environments, volumes, healthchecks
and start order, and the image's working directory and environment.
"""

from __future__ import annotations

import re
import shlex
from dataclasses import dataclass
from pathlib import Path
from typing import Any


class TopologyError(AssertionError):
    """The compose file does not run as a topology; the message says where and shows the logs."""


# -- the compose file ------------------------------------------------------------------------


@dataclass(frozen=True)
class Volume:
    """``HOST:CONTAINER[:ro]``, the host side relative to the compose file's directory."""

    host: str
    container: str
    read_only: bool


@dataclass(frozen=True)
class Service:
    """One service of the compose file, as its container would run it."""

    name: str
    argv: tuple[str, ...]  # entrypoint + command
    environment: dict[str, str]
    depends_on: dict[str, str]  # name -> condition
    volumes: tuple[Volume, ...]
    health_argv: tuple[str, ...] | None
    health_interval_s: float = 30.0
    health_timeout_s: float = 30.0
    health_retries: int = 3
    health_start_period_s: float = 0.0
    stop_grace_s: float = 10.0

    @property
    def health_deadline_s(self) -> float:
        """How long after its start the engine would still wait before calling it unhealthy."""
        return self.health_start_period_s + self.health_retries * self.health_interval_s


def parse_duration(value: object) -> float:
    """Compose durations: ``10s``, ``1m30s``, ``500ms``, ``1h`` (a bare number is seconds)."""
    if isinstance(value, int | float):
        return float(value)
    text = str(value).strip()
    parts = re.findall(r"(\d+(?:\.\d+)?)(us|ms|s|m|h)", text)
    if not parts or "".join(n + u for n, u in parts) != text:
        raise ValueError(f"not a compose duration: {value!r}")
    scale = {"us": 1e-6, "ms": 1e-3, "s": 1.0, "m": 60.0, "h": 3600.0}
    return sum(float(n) * scale[u] for n, u in parts)


def _items(value: object, what: str) -> list[str]:
    if not isinstance(value, list):
        raise ValueError(f"{what} must be a string or a list: {value!r}")
    return [str(v) for v in value]


def _argv(value: object) -> tuple[str, ...]:
    if value is None:
        return ()
    if isinstance(value, str):
        return tuple(shlex.split(value))
    return tuple(_items(value, "entrypoint/command"))


def _environment(value: object) -> dict[str, str]:
    if value is None:
        return {}
    if isinstance(value, dict):
        return {str(k): "" if v is None else str(v) for k, v in value.items()}
    out: dict[str, str] = {}
    for item in _items(value, "environment"):
        key, _, val = item.partition("=")
        out[key] = val
    return out


def _health_argv(test: object) -> tuple[str, ...] | None:
    if test is None:
        return None
    if isinstance(test, str):
        return ("sh", "-c", test)
    items = _items(test, "healthcheck test")
    if items[0] == "NONE":
        return None
    if items[0] == "CMD":
        return tuple(items[1:])
    if items[0] == "CMD-SHELL":
        return ("sh", "-c", " ".join(items[1:]))
    raise ValueError(f"healthcheck test must start with CMD, CMD-SHELL or NONE: {items}")


def _volume(text: str) -> Volume:
    parts = text.split(":")
    if len(parts) not in (2, 3) or (len(parts) == 3 and parts[2] not in ("ro", "rw")):
        raise ValueError(f"volume not HOST:CONTAINER[:ro|rw]: {text!r}")
    return Volume(parts[0], parts[1], len(parts) == 3 and parts[2] == "ro")


def load_services(compose: dict[str, Any]) -> list[Service]:
    """The file's services (merge keys already resolved by the YAML loader), in file order."""
    out = []
    for name, svc in compose["services"].items():
        deps = svc.get("depends_on") or {}
        depends = (
            {str(d): "service_started" for d in deps}
            if isinstance(deps, list)
            else {
                str(d): str((c or {}).get("condition", "service_started")) for d, c in deps.items()
            }
        )
        health = svc.get("healthcheck") or {}
        out.append(
            Service(
                name=str(name),
                argv=_argv(svc.get("entrypoint")) + _argv(svc.get("command")),
                environment=_environment(svc.get("environment")),
                depends_on=depends,
                volumes=tuple(_volume(str(v)) for v in svc.get("volumes") or ()),
                health_argv=None if health.get("disable") else _health_argv(health.get("test")),
                health_interval_s=parse_duration(health.get("interval", "30s")),
                health_timeout_s=parse_duration(health.get("timeout", "30s")),
                health_retries=int(health.get("retries", 3)),
                health_start_period_s=parse_duration(health.get("start_period", "0s")),
                stop_grace_s=parse_duration(svc.get("stop_grace_period", "10s")),
            )
        )
    return out


def start_order(services: list[Service]) -> list[Service]:
    """Dependencies first (file order otherwise), as the engine starts them."""
    by_name = {s.name: s for s in services}
    done: list[Service] = []
    seen: set[str] = set()

    def visit(svc: Service, path: tuple[str, ...]) -> None:
        if svc.name in seen:
            return
        if svc.name in path:
            raise TopologyError(f"depends_on cycle: {' -> '.join((*path, svc.name))}")
        for dep in svc.depends_on:
            if dep not in by_name:
                raise TopologyError(f"{svc.name} depends on {dep!r}, which is not a service")
            visit(by_name[dep], (*path, svc.name))
        seen.add(svc.name)
        done.append(svc)

    for svc in services:
        visit(svc, ())
    return done


@dataclass(frozen=True)
class Image:
    """What the Dockerfile gives every container: its working directory and ``ENV``."""

    workdir: str
    env: dict[str, str]
    editable: bool  # the project is installed editable, so its code runs from the WORKDIR


def load_image(dockerfile: Path) -> Image:
    """``WORKDIR``, ``ENV`` and the kind of install of a one-stage Dockerfile."""
    workdir = "/"
    env: dict[str, str] = {}
    editable = False
    for line in dockerfile.read_text().splitlines():
        words = line.strip().split(None, 1)
        if len(words) < 2 or words[0].startswith("#"):
            continue
        if words[0].upper() == "RUN" and "pip install" in words[1]:
            editable = bool(re.search(r"\s(-e|--editable)\s+\.(\s|$)", words[1]))
        if words[0].upper() == "WORKDIR":
            workdir = words[1].strip()
        elif words[0].upper() == "ENV":
            for item in shlex.split(words[1]):
                key, sep, val = item.partition("=")
                if not sep:
                    raise ValueError(f"use ENV KEY=VALUE: {line!r}")
                env[key] = val
    return Image(workdir, env, editable)


def overrides(environment: dict[str, str]) -> dict[str, str]:
    """``THRUSTWALK_SET``'s ``key=value;...`` as a dict."""
    out = {}
    for item in environment.get("THRUSTWALK_SET", "").split(";"):
        key, sep, val = item.strip().partition("=")
        if sep:
            out[key] = val
    return out


# -- namespaces ------------------------------------------------------------------------------
