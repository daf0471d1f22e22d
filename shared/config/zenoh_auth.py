"""Who may join the Zenoh network and what each may do: credentials, roles and access rules.

Every process authenticates with a user name and password (Zenoh's ``usrpwd``); each user has
one role, and Zenoh's access control gives each role its rights:

* ``service``: the stack's own processes (plant, controllers, recorder, the dashboard, which
  relays its page's controls): publish and subscribe everything under ``thrustwalk/**``, serve
  queries, hold liveliness tokens.
* ``operator``: command the robot (push, e-stop, mode, gait, reset, arm: ``control/**`` and
  ``disturbance/**``, published or queried) and observe everything.
* ``viewer``: observe only (subscribe, liveliness).

The credentials live in a YAML file outside the repository (``credentials_path``), never in
``configs/``; ``./dev setup`` generates a private one
(``python -m services.router.credentials``). The router enforces an allow list per role; every
peer, which accepts connections too, refuses identified non-service users outright (they go
through the router). docs/security.md has the threat model and what each rule stops.
"""

from __future__ import annotations

import os
import re
import secrets
import stat
import tempfile
from pathlib import Path
from typing import Any, Literal

import msgspec
import yaml

from shared.topics import ROOT

Role = Literal["service", "operator", "viewer"]
ROLES: tuple[Role, ...] = ("service", "operator", "viewer")
#: The environment variable naming the credentials file (it wins over the default path).
CREDENTIALS_ENV = "THRUSTWALK_ZENOH_CREDENTIALS"
#: Where a container finds the file (docker-compose.yml's secret), used when it exists.
CONTAINER_SECRET = Path("/run/secrets/thrustwalk_zenoh_credentials")
#: The users a fresh credentials file holds: one per role, named after it.
DEFAULT_USERS: dict[str, Role] = {"service": "service", "operator": "operator", "viewer": "viewer"}

_NAME = re.compile(r"^[A-Za-z0-9_.-]{1,64}$")
_PASSWORD = re.compile(r"^[!-~]{16,256}$")  # printable ASCII, no space, no colon (checked apart)

#: Every kind of message Zenoh's access control filters (zenoh 1.10).
ALL_MESSAGES = (
    "put",
    "delete",
    "declare_subscriber",
    "query",
    "declare_queryable",
    "reply",
    "liveliness_token",
    "declare_liveliness_subscriber",
    "liveliness_query",
)
OBSERVE_MESSAGES = ("declare_subscriber", "declare_liveliness_subscriber", "liveliness_query")
COMMAND_MESSAGES = ("put", "delete", "query")
STACK_KEYS = (f"{ROOT}/**",)
#: What an operator may publish or query: every command and disturbance of every robot.
COMMAND_KEYS = (f"{ROOT}/*/control/**", f"{ROOT}/*/disturbance/**")


class CredentialsError(ValueError):
    """The credentials file is missing or invalid; the message says which and how to fix it."""


class User(msgspec.Struct, frozen=True, kw_only=True, forbid_unknown_fields=True):
    """One user: its password and its role."""

    password: str
    role: Role


class Credentials(msgspec.Struct, frozen=True, kw_only=True, forbid_unknown_fields=True):
    """Every user allowed on the network (the file's content)."""

    users: dict[str, User]

    def __post_init__(self) -> None:
        if not self.users:
            raise CredentialsError("no users")
        for name, user in self.users.items():
            if not _NAME.match(name):
                raise CredentialsError(f"user {name!r}: 1-64 characters of A-Z a-z 0-9 _ . -")
            if ":" in user.password or not _PASSWORD.match(user.password):
                raise CredentialsError(
                    f"user {name!r}: the password must be 16-256 printable ASCII characters "
                    "without spaces or ':'"
                )

    def user(self, name: str) -> User:
        """The user ``name``; CredentialsError if the file has none of that name."""
        try:
            return self.users[name]
        except KeyError:
            raise CredentialsError(
                f"no user {name!r} in the credentials (users: {', '.join(sorted(self.users))})"
            ) from None

    def names(self, role: Role) -> list[str]:
        """The users holding ``role``, sorted."""
        return sorted(n for n, u in self.users.items() if u.role == role)

    def dictionary(self) -> str:
        """Zenoh's ``usrpwd`` dictionary: one ``user:password`` line per user."""
        return "".join(f"{n}:{u.password}\n" for n, u in sorted(self.users.items()))


def default_credentials_path() -> Path:
    """``$XDG_CONFIG_HOME/thrustwalk/zenoh_credentials.yml`` (``~/.config`` without it).

    ``.yml``, not ``.yaml``: a ``--set`` value ending in ``.yaml`` is read as a config include
    (shared.config.loader), so ``--set zenoh.credentials=PATH.yaml`` would not be a path."""
    base = os.environ.get("XDG_CONFIG_HOME") or str(Path.home() / ".config")
    return Path(base) / "thrustwalk" / "zenoh_credentials.yml"


def credentials_path(explicit: str = "") -> Path:
    """The credentials file: ``explicit``, else ``$THRUSTWALK_ZENOH_CREDENTIALS``, else the
    container's secret when it exists, else the default path."""
    chosen = explicit or os.environ.get(CREDENTIALS_ENV, "")
    if chosen:
        return Path(chosen).expanduser()
    return CONTAINER_SECRET if CONTAINER_SECRET.exists() else default_credentials_path()


def load_credentials(path: Path) -> Credentials:
    """Read and validate the credentials file; CredentialsError says what to do when it fails."""
    try:
        text = path.read_text()
    except FileNotFoundError:
        raise CredentialsError(
            f"no Zenoh credentials at {path}: run `./dev setup` (or `python -m "
            f"services.router.credentials init`), or point {CREDENTIALS_ENV} at the file"
        ) from None
    try:
        return msgspec.convert(yaml.safe_load(text), Credentials)
    except (yaml.YAMLError, msgspec.ValidationError, CredentialsError) as err:
        raise CredentialsError(f"{path}: {err}") from None


def readable_by_others(path: Path) -> bool:
    """Whether the file's group or other users may read it."""
    return bool(path.stat().st_mode & (stat.S_IRGRP | stat.S_IROTH))


def write_credentials(path: Path, creds: Credentials) -> None:
    """Write ``creds`` to ``path`` atomically, readable by its owner only."""
    path.parent.mkdir(parents=True, exist_ok=True, mode=0o700)
    data = {"users": {n: {"password": u.password, "role": u.role} for n, u in creds.users.items()}}
    text = (
        "# thrustwalk Zenoh credentials: keep private (docs/security.md). One entry per user:\n"
        "# its password and its role (service | operator | viewer).\n"
        + yaml.safe_dump(data, sort_keys=True)
    )
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=".credentials-")
    try:
        with os.fdopen(fd, "w") as f:
            f.write(text)
        os.chmod(tmp, 0o600)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def new_password() -> str:
    """A random password (32 hex digits, 128 bits)."""
    return secrets.token_hex(16)


def generate_credentials(users: dict[str, Role] | None = None) -> Credentials:
    """Fresh credentials: each user (default: one per role) with a random password."""
    chosen = DEFAULT_USERS if users is None else users
    return Credentials(
        users={n: User(password=new_password(), role=r) for n, r in sorted(chosen.items())}
    )


def _rule(rid: str, permission: str, flows: list[str], messages: Any, keys: Any) -> dict[str, Any]:
    return {
        "id": rid,
        "permission": permission,
        "flows": flows,
        "messages": list(messages),
        "key_exprs": list(keys),
    }


def _policies(creds: Credentials, rules_of: dict[Role, list[str]]) -> tuple[list[Any], list[Any]]:
    """Subjects (one per role that has users) and the policies giving each its rules."""
    subjects, policies = [], []
    for role, rules in rules_of.items():
        names = creds.names(role)
        if names and rules:
            subjects.append({"id": role, "usernames": names})
            policies.append({"id": role, "rules": rules, "subjects": [role]})
    return subjects, policies


def router_acl(creds: Credentials) -> dict[str, Any]:
    """The router's ``access_control``: deny by default, an allow list per role.

    Every node dials the router, so the router knows every link's user. What a role may send
    is checked on ingress; on egress the router delivers anything it admitted to any user
    with a role (a viewer receives what it subscribed to, an operator the replies to its
    queries).
    """
    rules = [
        _rule("service-send", "allow", ["ingress"], ALL_MESSAGES, STACK_KEYS),
        _rule("operator-command", "allow", ["ingress"], COMMAND_MESSAGES, COMMAND_KEYS),
        _rule("observe", "allow", ["ingress"], OBSERVE_MESSAGES, STACK_KEYS),
        _rule("deliver", "allow", ["egress"], ALL_MESSAGES, STACK_KEYS),
    ]
    subjects, policies = _policies(
        creds,
        {
            "service": ["service-send", "deliver"],
            "operator": ["operator-command", "observe", "deliver"],
            "viewer": ["observe", "deliver"],
        },
    )
    return {
        "enabled": True,
        "default_permission": "deny",
        "rules": rules,
        "subjects": subjects,
        "policies": policies,
    }


def peer_acl(creds: Credentials) -> dict[str, Any] | None:
    """A service peer's ``access_control``: nothing to or from an identified non-service user.

    A peer accepts links from the other services it learns of through the router and could
    accept one from any node that finds its port. Zenoh's ``usrpwd`` names the user on the
    side that accepts a link only, so a peer cannot name the far end of a link it dialed itself
    (the router, a service): those are allowed (the default), and every link it accepted from
    an operator or viewer is denied both ways; such users go through the router's rules.
    """
    rules = [_rule("not-a-service", "deny", ["ingress", "egress"], ALL_MESSAGES, ("**",))]
    subjects, policies = _policies(
        creds, {"operator": ["not-a-service"], "viewer": ["not-a-service"]}
    )
    if not subjects:  # only service users: nothing to deny
        return None
    return {
        "enabled": True,
        "default_permission": "allow",
        "rules": rules,
        "subjects": subjects,
        "policies": policies,
    }
