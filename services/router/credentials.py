"""``python -m services.router.credentials``: create and edit the Zenoh credentials file.

    init [--force]             a file with one user per role, named after it, and random
                               passwords, unless a valid one exists (``./dev setup``); an
                               existing file gains the default users it lacks
    add NAME --role ROLE       add (or replace) a user with a random password, printed once
    remove NAME                remove a user
    list                       every user and its role (never a password)
    export NAME --out PATH     a file holding only that user, for another machine

The file is the one every process reads (``--file``, else ``$THRUSTWALK_ZENOH_CREDENTIALS``,
else ``~/.config/thrustwalk/zenoh_credentials.yml``); it is written atomically, mode 0600.
Restart the router and the stack after a change: Zenoh reads users and rules when a session
opens. docs/security.md explains the roles.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from shared.config.zenoh_auth import (
    DEFAULT_USERS,
    ROLES,
    Credentials,
    CredentialsError,
    User,
    credentials_path,
    generate_credentials,
    load_credentials,
    new_password,
    write_credentials,
)


def init(path: Path, force: bool) -> int:
    """Create the file unless a valid one exists (or ``force``); a kept file gains the default
    users it lacks (one per role), with fresh passwords, its own users unchanged."""
    if path.exists() and not force:
        creds = load_credentials(path)  # raises if it is invalid: never overwrite silently
        missing = {n: r for n, r in DEFAULT_USERS.items() if n not in creds.users}
        if not missing:
            print(f"zenoh credentials: {path} (kept)")
            return 0
        users = {**creds.users, **generate_credentials(missing).users}
        write_credentials(path, Credentials(users=users))
        print(f"zenoh credentials: {path} (kept; added users {', '.join(sorted(missing))})")
        return 0
    write_credentials(path, generate_credentials())
    print(f"zenoh credentials: {path} (new: users {', '.join(sorted(DEFAULT_USERS))})")
    return 0


def add(path: Path, name: str, role: str) -> int:
    """Add or replace ``name`` with a fresh password; print it."""
    users = dict(load_credentials(path).users) if path.exists() else {}
    password = new_password()
    users[name] = User(password=password, role=role)  # type: ignore[arg-type]
    write_credentials(path, Credentials(users=users))
    print(f"{name} ({role}): password {password}")
    return 0


def remove(path: Path, name: str) -> int:
    """Remove ``name`` (the last user cannot be removed)."""
    creds = load_credentials(path)
    creds.user(name)
    users = {n: u for n, u in creds.users.items() if n != name}
    write_credentials(path, Credentials(users=users))
    print(f"removed {name}")
    return 0


def list_users(path: Path) -> int:
    """Print each user and its role."""
    for name, user in sorted(load_credentials(path).users.items()):
        print(f"{name:<24} {user.role}")
    return 0


def export(path: Path, name: str, out: Path) -> int:
    """Write a file holding only ``name`` to ``out``."""
    user = load_credentials(path).user(name)
    write_credentials(out, Credentials(users={name: user}))
    print(f"{out}: {name} ({user.role}); on that machine set THRUSTWALK_ZENOH_CREDENTIALS={out}")
    return 0


def main(argv: list[str] | None = None) -> int:
    """Parse the subcommand and run it; exit 2 on an invalid file or argument."""
    parser = argparse.ArgumentParser(prog="python -m services.router.credentials")
    parser.add_argument("--file", default="", help="the credentials file (default: see above)")
    sub = parser.add_subparsers(dest="command", required=True)
    p_init = sub.add_parser("init", help="create the file with one user per role")
    p_init.add_argument("--force", action="store_true", help="replace an existing file")
    p_add = sub.add_parser("add", help="add or replace a user")
    p_add.add_argument("name")
    p_add.add_argument("--role", choices=ROLES, required=True)
    p_remove = sub.add_parser("remove", help="remove a user")
    p_remove.add_argument("name")
    sub.add_parser("list", help="users and roles")
    p_export = sub.add_parser("export", help="a file with one user, for another machine")
    p_export.add_argument("name")
    p_export.add_argument("--out", type=Path, required=True)
    args = parser.parse_args(argv)
    path = credentials_path(args.file)
    try:
        if args.command == "init":
            return init(path, args.force)
        if args.command == "add":
            return add(path, args.name, args.role)
        if args.command == "remove":
            return remove(path, args.name)
        if args.command == "list":
            return list_users(path)
        return export(path, args.name, args.out)
    except CredentialsError as err:
        print(f"credentials: {err}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    raise SystemExit(main())
