"""Who may join the Zenoh network: credentials (users, passwords, roles) and their file.

Every process authenticates with a user name and password (Zenoh's ``usrpwd``); each user has
one role, and Zenoh's access control gives each role its rights (``shared.config.zenoh_acl``):
one role per process of the stack (``plant``, ``gait``, ``crd``, ``mpc``, ``recorder``,
``dashboard``), ``service`` for the tools that drive whole runs, ``operator`` to command the
robot, ``viewer`` to observe.

The credentials live in a YAML file outside the repository (``credentials_path``), never in
``configs/``; ``./dev setup`` generates a private one with one user per role, named after it
(``python -m services.router.credentials``). docs/security.md has the threat model.
"""

from __future__ import annotations

import os
import re
import secrets
import stat
import tempfile
from pathlib import Path
from typing import Literal, get_args

import msgspec
import yaml

Role = Literal[
    "plant", "gait", "crd", "mpc", "recorder", "dashboard", "service", "operator", "viewer"
]
ROLES: tuple[Role, ...] = get_args(Role)
#: The environment variable naming the credentials file (it wins over the default path).
CREDENTIALS_ENV = "THRUSTWALK_ZENOH_CREDENTIALS"
#: Where a container finds the file (docker-compose.yml's secret), used when it exists.
CONTAINER_SECRET = Path("/run/secrets/thrustwalk_zenoh_credentials")
#: The users a fresh credentials file holds: one per role, named after it.
DEFAULT_USERS: dict[str, Role] = {r: r for r in ROLES}

_NAME = re.compile(r"^[A-Za-z0-9_.-]{1,64}$")
_PASSWORD = re.compile(r"^[!-~]{16,256}$")  # printable ASCII, no space, no colon (checked apart)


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
            hint = " (`./dev setup` adds the stack's own)" if name in DEFAULT_USERS else ""
            raise CredentialsError(
                f"no user {name!r} in the credentials{hint} (users: "
                f"{', '.join(sorted(self.users))})"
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
        "# its password and its role (docs/security.md: Roles).\n"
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
