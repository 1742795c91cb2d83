"""pkg_common.domains: a private domain has no Fast DDS shared-memory port; the ports a
SIGKILLed node leaves are found as stale (a running node's are not), named where a node is
not found, and removed on request."""

import os
import subprocess
import sys
import threading

import pytest
from rostest_util import start_module, wait_until

from pkg_common import domains

LINUX_EPHEMERAL_START = 32768  # net.ipv4.ip_local_port_range's default lower bound


def test_safe_domains_keep_their_ports_below_the_ephemeral_range():
    """RTPS 9.6.1.1: participant p of domain d listens on 7400 + 250 d + 10 + 2 p (discovery)
    and + 11 + 2 p (data); for 50 participants these must not be ports the kernel may have
    handed to any socket."""
    for d in domains.SAFE_DOMAINS:
        highest = 7400 + 250 * d + 11 + 2 * 49
        assert highest < LINUX_EPHEMERAL_START and highest in domains.domain_ports(d)
    assert 0 not in domains.SAFE_DOMAINS  # everyone's default domain is nobody's private one


def test_a_domain_with_any_port_file_is_never_drawn(tmp_path):
    (tmp_path / f"fastrtps_port{7400 + 250 * 5 + 11}").touch()
    (tmp_path / f"fastrtps_port{7400 + 250 * 7 + 13}_el").touch()  # a lock file alone: no port
    (tmp_path / "fastrtps_port7000").touch()  # in no domain
    draws = {domains.private_domain(candidates=[5, 6, 7], shm_dir=tmp_path) for _ in range(50)}
    assert draws == {6, 7}
    with pytest.raises(RuntimeError, match="every ROS domain in 5-5"):
        domains.private_domain(candidates=[5], shm_dir=tmp_path)


def started(module: str, pattern: str):
    """``module`` running, once it logged ``pattern`` (its participant exists by then)."""
    node = start_module(module)
    lines = []
    threading.Thread(target=lambda: lines.extend(node.stderr), daemon=True).start()
    wait_until(lambda: any(pattern in line for line in lines) or node.poll() is not None, 30,
               f"{module} to log {pattern!r}")
    assert node.poll() is None, "".join(lines)
    return node


def test_killed_nodes_ports_are_stale_named_and_removed(ros_domain):
    assert domains.shm_ports(ros_domain) == []  # conftest drew a domain without any
    nodes = []
    try:
        nodes.append(started("pkg_controllers.controller_node", "controller: law="))
        nodes.append(started("pkg_disturbance.disturbance_node", "disturbance: profile="))
        live = domains.shm_ports(ros_domain)
        assert len(live) >= 2, "each running node has a shared-memory port in its domain"
        assert domains.stale_shm_ports(ros_domain) == []  # each mapped by a running node
        other = domains.private_domain(candidates=[d for d in domains.SAFE_DOMAINS
                                                   if d != ros_domain])
        assert domains.private_domain(candidates=[ros_domain, other]) == other
    finally:
        for node in nodes:
            node.kill()
            node.wait(timeout=30)
    assert set(domains.stale_shm_ports(ros_domain)) == set(live)
    # param_client takes the first participant's port again (Fast DDS reuses a port whose
    # owner is gone when its lock file says so) and names the others
    missing = subprocess.run([sys.executable, "-m", "pkg_common.param_client", "nobody",
                              "x:=1", "--timeout", "1"], capture_output=True, text=True,
                             timeout=60)
    assert missing.returncode == 3
    stale = domains.stale_shm_ports(ros_domain)
    assert stale and "left by a process that was killed" in missing.stderr
    assert all(str(port) in missing.stderr for port in stale)
    cleaned = subprocess.run([sys.executable, "-m", "pkg_common.domains", "--clean",
                              str(ros_domain)], capture_output=True, text=True, timeout=60)
    assert cleaned.returncode == 0 and f"removed {len(stale)} stale" in cleaned.stdout
    assert domains.shm_ports(ros_domain) == []
    assert not any(p.exists() for port in stale
                   for p in (port.with_name(port.name + "_el"),
                             port.with_name(f"sem.{port.name}_mutex")))


def test_an_experiment_in_a_domain_with_stale_ports_names_them(ros_domain, tmp_path):
    node = started("pkg_controllers.controller_node", "controller: law=")
    node.kill()
    node.wait(timeout=30)
    stale = domains.stale_shm_ports(ros_domain)
    assert stale
    run = subprocess.run([sys.executable, "-m", "pkg_bringup.experiment", "--scenario", "exact",
                          "--law", "slotine_li", "--duration", "0.2", "--domain",
                          str(ros_domain), "--out", str(tmp_path / "run")],
                         capture_output=True, text=True, timeout=180)
    assert run.returncode == 0, run.stderr
    warning = next(line for line in run.stderr.splitlines() if "experiment: warning:" in line)
    assert "left by a process that was killed" in warning
    assert all(str(port) in warning for port in stale)
    assert f"--clean {ros_domain}" in warning


def test_a_locked_domain_is_never_drawn_and_the_lock_dies_with_its_holder(tmp_path):
    """Two runs drawn at once: the draw and the lock are one step, so the second cannot get
    the first's domain; a holder killed with SIGKILL releases it (flock)."""
    from pkg_common.domains import DomainBusy, DomainLock, locked_private_domain

    shm = tmp_path / "shm"
    shm.mkdir()
    first = locked_private_domain(candidates=[11, 12], shm_dir=shm, lock_dir=tmp_path)
    second = locked_private_domain(candidates=[11, 12], shm_dir=shm, lock_dir=tmp_path)
    assert {first.domain, second.domain} == {11, 12}
    with pytest.raises(RuntimeError):
        locked_private_domain(candidates=[11, 12], shm_dir=shm, lock_dir=tmp_path)
    with pytest.raises(DomainBusy, match=f"in use by another run \\(pid {os.getpid()}\\)"):
        DomainLock(first.domain, tmp_path)
    first.release()
    second.release()
    holder = subprocess.Popen([sys.executable, "-c", (
        "import sys, time; from pathlib import Path; from pkg_common.domains import DomainLock;"
        f"lock = DomainLock(13, Path({str(tmp_path)!r})); print('held', flush=True); "
        "time.sleep(60)")], stdout=subprocess.PIPE, text=True)
    assert holder.stdout.readline().strip() == "held"
    with pytest.raises(DomainBusy):
        DomainLock(13, tmp_path)
    holder.kill()
    holder.wait(timeout=10)
    DomainLock(13, tmp_path).release()  # the kernel released it with its holder
