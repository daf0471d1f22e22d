"""Linux network namespaces on one bridge, as a container engine gives each container: held by
processes of the run (``unshare``), entered with ``nsenter``, gone when their holders go.

Each host gets its own loopback, an address on the bridge and, in its own mount namespace, a
private hosts file bind-mounted over ``/etc/hosts``. Nothing here touches a system file. Needs
root. :mod:`tests.integration.compose_topology` runs a compose file's services on such hosts.
"""

from __future__ import annotations

import shlex
import signal
import subprocess
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from shared.launcher import signal_group
from tests.integration.compose_file import TopologyError

ROOT = Path(__file__).resolve().parents[2]
SUBNET = "10.77.0"  # the compose network, inside the run's own namespaces only


def run(argv: list[str], stdin: str | None = None) -> None:
    out = subprocess.run(argv, input=stdin, capture_output=True, text=True, check=False)
    if out.returncode != 0:
        raise TopologyError(f"{shlex.join(argv)} failed ({out.returncode}): {out.stderr.strip()}")


@dataclass
class Host:
    """A process that holds a network namespace (and a mount namespace) for one container."""

    name: str
    address: str
    proc: subprocess.Popen[str]

    def enter(self, argv: list[str] | tuple[str, ...], *, mount: bool = True) -> list[str]:
        """``argv`` run inside this host's namespaces, in the image's working directory."""
        if not mount:
            return ["nsenter", "-t", str(self.proc.pid), "--net", "--", *argv]
        # env --chdir, not nsenter --wd: nsenter opens that directory before it enters the mount
        # namespace, so the working directory would be the checkout under the container's overlay
        ns = ["nsenter", "-t", str(self.proc.pid), "--net", "--mount", "--"]
        return [*ns, "env", f"--chdir={ROOT}", *argv]


def release(holder: subprocess.Popen[str]) -> None:
    """Let a holder go: its namespaces end with the last process in them."""
    if holder.stdin is not None and not holder.stdin.closed:
        holder.stdin.close()  # its `read` ends
    try:
        holder.wait(5.0)
    except subprocess.TimeoutExpired:
        holder.kill()
        holder.wait(5.0)


def hold(name: str, script: str, *, mount: bool = True) -> subprocess.Popen[str]:
    """Start a namespace holder running ``script``; returns once it printed ``ready``.

    The holder then waits on its stdin, so it also goes when the test process dies.
    """
    unshare = ["unshare", "--net", *(["--mount", "--propagation", "private"] if mount else [])]
    proc = subprocess.Popen(
        [*unshare, "sh", "-ec", script],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )
    assert proc.stdout is not None
    line = proc.stdout.readline()
    if line.strip() != "ready":
        proc.kill()
        _, err = proc.communicate(timeout=5.0)
        raise TopologyError(f"namespace for {name} failed: {line}{err}")
    return proc


HOLD = "ip link set lo up\n{setup}echo ready\nread _ || true\n"


class Network:
    """The compose network: a bridge in a namespace of its own, and the hosts on it."""

    def __init__(self, workdir: Path, names: list[str]) -> None:
        self.workdir = workdir
        self.addresses = {n: f"{SUBNET}.{i + 2}" for i, n in enumerate(names)}
        self.hosts_file = workdir / "hosts"
        self.hosts_file.write_text(
            "127.0.0.1\tlocalhost\n::1\tlocalhost\n"
            + "".join(f"{a}\t{n}\n" for n, a in self.addresses.items())
        )
        self.bridge = hold(
            "network", HOLD.format(setup="ip link add br0 type bridge\n"), mount=False
        )
        self.hosts: dict[str, Host] = {}
        try:
            run(self._in_bridge(["ip", "link", "set", "br0", "up"]))
        except BaseException:
            self.close()
            raise

    def _in_bridge(self, argv: list[str]) -> list[str]:
        return ["nsenter", "-t", str(self.bridge.pid), "--net", "--", *argv]

    def add(self, name: str, setup: list[str]) -> Host:
        """A host ``name`` on the bridge, with the hosts file, after the shell lines ``setup``."""
        lines = [*setup, f"mount --bind {shlex.quote(str(self.hosts_file))} /etc/hosts"]
        host = Host(
            name, self.addresses[name], hold(name, HOLD.format(setup="\n".join(lines) + "\n"))
        )
        self.hosts[name] = host
        link = f"v{len(self.hosts)}"
        run(self._in_bridge(["ip", "link", "add", link, "type", "veth", "peer", "name", "eth0",
                              "netns", str(host.proc.pid)]))  # fmt: skip
        run(self._in_bridge(["ip", "link", "set", link, "master", "br0", "up"]))
        run(
            host.enter(["ip", "-batch", "-"], mount=False),
            stdin=f"addr add {host.address}/24 dev eth0\nlink set eth0 up\n",
        )
        return host

    def close(self) -> None:
        """Let every holder go."""
        for host in self.hosts.values():
            release(host.proc)
        self.hosts.clear()
        release(self.bridge)


def kill_group(proc: subprocess.Popen[Any], sig: int) -> None:
    signal_group(proc.pid, sig)


def run_in(
    host: Host, argv: tuple[str, ...] | list[str], env: dict[str, str], timeout_s: float
) -> tuple[int | None, str]:
    """Run ``argv`` on ``host`` to completion; (exit code or None on timeout, output)."""
    with subprocess.Popen(
        host.enter(argv),
        env=env,
        stdin=subprocess.DEVNULL,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        start_new_session=True,
    ) as proc:
        try:
            out, _ = proc.communicate(timeout=timeout_s)
            return proc.returncode, out
        except subprocess.TimeoutExpired:
            kill_group(proc, signal.SIGKILL)
            out, _ = proc.communicate()
            return None, out
