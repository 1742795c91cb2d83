"""A ROS domain for a private graph, and the Fast DDS shared-memory ports that killed
processes leave behind in a domain.

Why it matters: a process SIGKILLed (or killed by a timeout, or by the OOM killer) leaves its
shared-memory ports in /dev/shm, and so does the last process to have written into another
participant's port. A participant that later gets the same port finds the old file and, with
Fast DDS 2.14, can then be deaf on it: with one such file in domain 159, a param_client call
saw no node within 5 s in 6 of 11 tries; with the file removed, in 0 of 5. The last CI run
failed so, in domain 159 (the tests drew domains at random, and some kill nodes). Not every
file left behind does this (those of nodes SIGKILLed on purpose did not, 16 of 16 tries), and
``fastdds shm clean`` removes only ports whose lock file (``_el``) is there, which most such
files lack. So a private domain is one whose ports have no file at all.

    python -m pkg_common.domains              # prints a private domain (for shell scripts)
    python -m pkg_common.domains --clean N    # removes the ports killed processes left in N
"""

from __future__ import annotations

import argparse
import errno
import fcntl
import os
import random
import re
import sys
import tempfile
from pathlib import Path

from .safe_files import LinkRefused, private_dir

# docs.ros.org, "About Domain ID": 0-101 are safe on Linux; above, the ports fall into the
# ephemeral range (32768-60999) that the kernel hands to any socket. 0 is everyone's default.
SAFE_DOMAINS = range(1, 102)
SHM_DIR = Path("/dev/shm")
_PORT_FILE = re.compile(r"fastrtps_port(\d+)$")
_PORT_BASE, _DOMAIN_GAIN = 7400, 250  # RTPS 2.x, 9.6.1.1: ports of domain d from 7400 + 250 d


def domain_ports(domain: int) -> range:
    """The UDP (and shared-memory) ports of ``domain``'s participants."""
    start = _PORT_BASE + _DOMAIN_GAIN * domain
    return range(start, start + _DOMAIN_GAIN)


def _port_files(shm_dir: Path) -> dict[Path, int]:
    """Every Fast DDS shared-memory port file in ``shm_dir``, with its port."""
    try:
        return {p: int(m.group(1)) for p in shm_dir.iterdir()
                if (m := _PORT_FILE.match(p.name))}
    except FileNotFoundError:  # no /dev/shm (not Linux): no ports either
        return {}


def shm_ports(domain: int, shm_dir: Path = SHM_DIR) -> list[Path]:
    """The Fast DDS shared-memory port files of ``domain``, in use or left behind."""
    ports = domain_ports(domain)
    return sorted(p for p, port in _port_files(shm_dir).items() if port in ports)


def domains_with_ports(shm_dir: Path = SHM_DIR) -> set[int]:
    """The domains that hold any shared-memory port file (one listing of ``shm_dir``)."""
    return {(port - _PORT_BASE) // _DOMAIN_GAIN for port in _port_files(shm_dir).values()
            if port >= _PORT_BASE}


def mapped_files() -> set[str]:
    """The shared-memory port files that some process we can see has mapped (/proc/*/maps)."""
    mapped = set()
    for maps in Path("/proc").glob("[0-9]*/maps"):
        try:
            text = maps.read_text()
        except OSError:  # the process ended, or is not ours to read
            continue
        mapped.update(line.split(maxsplit=5)[5] for line in text.splitlines()
                      if line.count(" ") >= 5 and "/fastrtps_port" in line)
    return mapped


def stale_shm_ports(domain: int, shm_dir: Path = SHM_DIR) -> list[Path]:
    """``domain``'s shared-memory port files that no running process has mapped: left by a
    process that was killed. Empty where there is no /proc (not Linux)."""
    files = shm_ports(domain, shm_dir)
    if not files or not Path("/proc/self/maps").exists():
        return []
    mapped = mapped_files()
    return [f for f in files if str(f) not in mapped]


def stale_ports_warning(domain: int) -> str | None:
    """A line for the user when ``domain`` holds ports left by a killed process, else None."""
    stale = stale_shm_ports(domain)
    if not stale:
        return None
    names = " ".join(str(f) for f in stale)
    return (f"ROS_DOMAIN_ID={domain} holds Fast DDS shared-memory ports that no running "
            f"process has open, left by a process that was killed: {names}. A node that gets "
            "one of these ports may hear nothing: remove them (python -m pkg_common.domains "
            f"--clean {domain}) or choose another domain")


# one per user: private (0700), so no other user can plant a link in it
LOCK_DIR = Path(tempfile.gettempdir()) / f"adaptive_control_lab_domains-{os.geteuid()}"


class DomainBusy(RuntimeError):
    """The domain is held by another run (its lock), or has participants of others."""


class LockDirRefused(RuntimeError):
    """The lock folder, or a lock file in it, is not safe to use (a link, someone else's)."""


def private_lock_dir(lock_dir: Path) -> Path:
    """``lock_dir`` made private (:func:`pkg_common.safe_files.private_dir`), or
    LockDirRefused."""
    try:
        return private_dir(lock_dir, "the domain locks")
    except LinkRefused as err:
        raise LockDirRefused(str(err)) from None


class DomainLock:
    """An exclusive lock on one domain for the life of a run (flock: the kernel releases it
    when the holder dies, even by SIGKILL). Two runs drawn or given the same domain at the
    same instant cannot both hold it; a random draw alone could not tell them apart. The
    lock file is opened without following a link, in a private folder, and written only once
    it is held."""

    def __init__(self, domain: int, lock_dir: Path = LOCK_DIR):
        self.domain = domain
        self.path = private_lock_dir(lock_dir) / f"{domain}.lock"
        try:
            self._fd = os.open(self.path, os.O_RDWR | os.O_CREAT | os.O_NOFOLLOW | os.O_CLOEXEC,
                               0o600)
        except OSError as err:
            if err.errno == errno.ELOOP:
                raise LockDirRefused(f"{self.path} is a symbolic link; refusing to use it as "
                                     "a lock: remove it") from None
            raise
        try:
            fcntl.flock(self._fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = os.pread(self._fd, 64, 0).decode(errors="replace").strip() or "?"
            os.close(self._fd)
            raise DomainBusy(f"ROS_DOMAIN_ID={domain} is in use by another run (pid "
                             f"{holder})") from None
        os.ftruncate(self._fd, 0)
        os.pwrite(self._fd, f"{os.getpid()}\n".encode(), 0)

    def release(self) -> None:
        if self._fd >= 0:
            os.close(self._fd)  # closing the descriptor releases the flock
            self._fd = -1


def is_locked(domain: int, lock_dir: Path = LOCK_DIR) -> bool:
    try:
        DomainLock(domain, lock_dir).release()
    except DomainBusy:
        return True
    except OSError:  # a lock folder we cannot use: no run could lock it either
        return False
    return False


def private_domain(rng: random.Random | None = None, candidates=SAFE_DOMAINS,
                   shm_dir: Path = SHM_DIR, lock_dir: Path = LOCK_DIR) -> int:
    """A domain from ``candidates``, drawn at random among those without any shared-memory
    port file (no graph runs there, and none was killed there) and not locked by a run."""
    taken = domains_with_ports(shm_dir)
    free = [d for d in candidates if d not in taken and not is_locked(d, lock_dir)]
    if not free:
        raise RuntimeError(f"every ROS domain in {min(candidates)}-{max(candidates)} "
                           f"holds Fast DDS shared-memory ports in {shm_dir} or is locked by "
                           "a run: stop the graphs there or remove the ports that killed "
                           "processes left")
    return (rng or random.Random()).choice(free)


def locked_private_domain(rng: random.Random | None = None, candidates=SAFE_DOMAINS,
                          shm_dir: Path = SHM_DIR, lock_dir: Path = LOCK_DIR) -> DomainLock:
    """:func:`private_domain`, locked: the draw and the lock are one step."""
    taken = domains_with_ports(shm_dir)
    free = [d for d in candidates if d not in taken]
    (rng or random.Random()).shuffle(free)
    for domain in free:
        try:
            return DomainLock(domain, lock_dir)
        except DomainBusy:
            continue
    raise RuntimeError(f"every ROS domain in {min(candidates)}-{max(candidates)} holds Fast "
                       f"DDS shared-memory ports in {shm_dir} or is locked by a run")


def _socket_inodes(ports: range) -> set[str]:
    """The inodes of this machine's UDP sockets bound to one of ``ports`` (/proc/net/udp*):
    every RTPS participant of a domain binds its discovery and data ports there, whatever
    its vendor."""
    inodes = set()
    for table in ("/proc/net/udp", "/proc/net/udp6"):
        try:
            lines = Path(table).read_text().splitlines()[1:]
        except OSError:
            continue
        for line in lines:
            fields = line.split()
            if len(fields) > 9 and int(fields[1].rsplit(":", 1)[1], 16) in ports:
                inodes.add(fields[9])
    return inodes


def participants(domain: int, exclude=()) -> dict[int, str]:
    """pid -> command line of the processes on this machine (in this network namespace) with
    a socket on ``domain``'s RTPS ports: its ROS participants. Processes in ``exclude`` (and
    this one) are left out."""
    inodes = _socket_inodes(domain_ports(domain))
    found = {}
    if not inodes:
        return found
    skip = {os.getpid(), *exclude}
    for fd_dir in Path("/proc").glob("[0-9]*/fd"):
        pid = int(fd_dir.parent.name)
        if pid in skip:
            continue
        try:
            links = {os.readlink(fd) for fd in fd_dir.iterdir()}
        except OSError:  # the process ended, or is not ours to read
            continue
        if any(f"socket:[{inode}]" in links for inode in inodes):
            try:
                cmd = (fd_dir.parent / "cmdline").read_bytes().replace(b"\0", b" ")
            except OSError:
                cmd = b"?"
            found[pid] = cmd.decode(errors="replace").strip()
    return found


def participant_name(command: str) -> str:
    """What a participant is, from its command line: the ROS node it names (``-r
    __node:=NAME``), else the module it runs (``-m MODULE``), else its program; whatever the
    length of the interpreter's path."""
    args = command.split()
    for arg in args:
        if arg.startswith("__node:="):
            return f"node {arg.split(':=', 1)[1]}"
    if "-m" in args[:-1]:
        return args[args.index("-m") + 1]
    return Path(args[0]).name if args else "?"


def describe_participants(found: dict[int, str]) -> str:
    """'pid 12 (pkg_controllers.controller_node: python3.11 -m ...)'; each command cut at 80
    characters after its name."""
    return "; ".join(f"pid {pid} ({participant_name(cmd)}: "
                     f"{Path(cmd.split(' ', 1)[0]).name} {cmd.partition(' ')[2][:80]})"
                     for pid, cmd in sorted(found.items()))


def remove_stale_ports(domain: int, shm_dir: Path = SHM_DIR) -> list[Path]:
    """Remove :func:`stale_shm_ports` with their lock and mutex files; returns the ports."""
    stale = stale_shm_ports(domain, shm_dir)
    for port in stale:
        for path in (port, port.with_name(port.name + "_el"),
                     port.with_name(f"sem.{port.name}_mutex")):
            path.unlink(missing_ok=True)
    return stale


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description="Print a private ROS domain, or remove the "
                                     "shared-memory ports that killed processes left in one.")
    parser.add_argument("--clean", type=int, metavar="DOMAIN",
                        help="remove DOMAIN's ports that no running process has open")
    args = parser.parse_args(argv)
    if args.clean is not None:
        removed = remove_stale_ports(args.clean)
        print(f"ROS_DOMAIN_ID={args.clean}: removed {len(removed)} stale shared-memory "
              f"port(s){': ' if removed else ''}{' '.join(map(str, removed))}")
        return 0
    try:
        print(private_domain())
    except RuntimeError as err:
        print(f"error: {err}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
