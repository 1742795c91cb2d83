"""Hosts on one machine: Linux network namespaces joined by veth links to one switch (a bridge
in a namespace of its own), so that the graph can be spread over "machines" whose only
connection is a network. No rclpy.

Each host gets ``lo`` and ``eth0`` (198.18.0.<i>/24, the benchmarking range of RFC 2544), a
route for multicast (Fast DDS discovers its peers on 239.255.0.1 under SUBNET) and nothing
else. Processes are started in a host with ``ip netns exec``, which execs the command (same
pid, so signals and PR_SET_PDEATHSIG behave as for a local child). Needs root and iproute2.

    python -m pkg_common.hosts --clean     # removes the namespaces a killed run left behind
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
from dataclasses import dataclass
from pathlib import Path

PREFIX = "aclab"  # every namespace of ours: aclab-<owner pid>-<label>-<role>
SUBNET = "198.18.0"
NETNS_DIR = Path("/run/netns")


class HostsError(RuntimeError):
    """The hosts cannot be made here (no root, no ``ip netns``) or a step of making them
    failed; the message says which and what is needed."""


def _ip(*args: str) -> str:
    try:
        done = subprocess.run(["ip", *args], capture_output=True, text=True, timeout=20)
    except FileNotFoundError:
        raise HostsError("hosts need iproute2's `ip` (Debian: apt install iproute2)") from None
    if done.returncode != 0:
        raise HostsError(f"`ip {' '.join(args)}` failed: {done.stderr.strip()}")
    return done.stdout


def require_netns() -> None:
    """Raise HostsError naming what is missing: root (CAP_SYS_ADMIN) and ``ip netns``."""
    if shutil.which("ip") is None:
        raise HostsError("hosts need iproute2's `ip` with `ip netns` (Debian: apt install "
                         "iproute2); it is not on PATH")
    if os.geteuid() != 0:
        raise HostsError("hosts are network namespaces, which need root (`ip netns add` "
                         f"needs CAP_SYS_ADMIN); this is uid {os.geteuid()}")
    _ip("netns", "list")


@dataclass(frozen=True)
class Host:
    netns: str     # the namespace's name (/run/netns/<netns>)
    address: str   # its IPv4 address on the switch

    def command(self, argv: list[str]) -> list[str]:
        """``argv`` run inside this host."""
        return ["ip", "netns", "exec", self.netns, *argv]

    def traffic(self) -> dict:
        """eth0's counters: {'rx': {'bytes', 'packets', ...}, 'tx': {...}}."""
        return json.loads(_ip("-j", "-s", "-n", self.netns, "link", "show", "eth0"))[0][
            "stats64"]


    def udp(self) -> dict:
        """This host's UDP counters (/proc/net/snmp, per namespace): InDatagrams, RcvbufErrors
        (datagrams dropped because a socket's buffer was full), ..."""
        text = subprocess.run(self.command(["cat", "/proc/net/snmp"]), capture_output=True,
                              text=True, timeout=20).stdout
        names, values = [line.split()[1:] for line in text.splitlines()
                         if line.startswith("Udp:")][:2]
        return dict(zip(names, map(int, values)))


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def ours() -> list[str]:
    """Every namespace of this module's, by name."""
    if not NETNS_DIR.is_dir():
        return []
    return sorted(p.name for p in NETNS_DIR.iterdir() if p.name.startswith(PREFIX + "-"))


def clean_stale() -> list[str]:
    """Delete the namespaces whose owner process is gone (a run killed by SIGKILL); returns
    their names."""
    removed = []
    for name in ours():
        owner = name.split("-")[1]
        if owner.isdigit() and not _alive(int(owner)):
            subprocess.run(["ip", "netns", "delete", name], capture_output=True, timeout=20)
            removed.append(name)
    return removed


class HostNetwork:
    """``count`` hosts, joined to one switch when ``joined`` (else each on a switch of its
    own, with its address and route but no one at the other end). A context manager: the
    namespaces (and with them the veth links) exist inside the ``with`` and are deleted after
    it, also on an error."""

    def __init__(self, count: int, joined: bool = True, label: str = "net"):
        if not 1 <= count <= 200:
            raise ValueError(f"hosts: count must be 1..200, got {count}")
        if not label.isalnum():
            raise ValueError(f"hosts: label must be letters and digits, got {label!r}")
        self.count, self.joined = count, joined
        tag = f"{PREFIX}-{os.getpid()}-{label}"
        self.switch = f"{tag}-sw"
        self.hosts = [Host(f"{tag}-h{i}", f"{SUBNET}.{i}") for i in range(1, count + 1)]
        self._made: list[str] = []

    def __enter__(self) -> HostNetwork:
        require_netns()
        clean_stale()
        try:
            self._make()
        except BaseException:
            self.close()
            raise
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def _add(self, name: str) -> None:
        _ip("netns", "add", name)
        self._made.append(name)

    def _make(self) -> None:
        if self.joined:
            self._add(self.switch)
            _ip("-n", self.switch, "link", "add", "br0", "type", "bridge")
            _ip("-n", self.switch, "link", "set", "br0", "up")
        for i, host in enumerate(self.hosts, 1):
            self._add(host.netns)
            _ip("-n", host.netns, "link", "set", "lo", "up")
            if self.joined:
                port = f"port{i}"
                _ip("link", "add", "eth0", "netns", host.netns, "type", "veth", "peer",
                    "name", port, "netns", self.switch)
                _ip("-n", self.switch, "link", "set", port, "master", "br0")
                _ip("-n", self.switch, "link", "set", port, "up")
            else:  # a cable to a switch of its own, where no one else is
                alone = f"{host.netns}-sw"
                self._add(alone)
                _ip("link", "add", "eth0", "netns", host.netns, "type", "veth", "peer",
                    "name", "port1", "netns", alone)
                _ip("-n", alone, "link", "set", "port1", "up")
            _ip("-n", host.netns, "addr", "add", f"{host.address}/24", "dev", "eth0")
            _ip("-n", host.netns, "link", "set", "eth0", "up")
            _ip("-n", host.netns, "route", "add", "224.0.0.0/4", "dev", "eth0")

    def close(self) -> None:
        for name in reversed(self._made):
            subprocess.run(["ip", "netns", "delete", name], capture_output=True, timeout=20)
        self._made.clear()


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m pkg_common.hosts",
                                     description=__doc__.split("\n\n")[0])
    parser.add_argument("--clean", action="store_true",
                        help="delete the namespaces of runs that are gone")
    args = parser.parse_args(argv)
    if args.clean:
        for name in clean_stale():
            print(f"removed {name}")
    else:
        print("\n".join(ours()))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
