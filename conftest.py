"""Shared fixtures: every ROS test gets its own ROS_DOMAIN_ID and its own rclpy Context."""

from __future__ import annotations

import os
import random
import signal
import sys
from pathlib import Path

import pytest
from pkg_common.domains import SAFE_DOMAINS, domains_with_ports, private_domain, remove_stale_ports
from pkg_common.runner import set_default_environment

ROOT = Path(__file__).resolve().parent
set_default_environment()  # localhost discovery and the lab's Fast DDS profile, as every node
os.environ.setdefault("MPLBACKEND", "Agg")
# The tests stop nodes, runs and sweeps with SIGINT, as a user's Ctrl-C would. A test run
# started as a background job of a script (`bash .ci/run &`) has SIGINT ignored, and every
# child inherits that and runs to its end (test_sigint_mid_run_... and the interrupted sweep
# failed so, 3 of 3): the tests' children get the default handling, as in a terminal.
if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
    signal.signal(signal.SIGINT, signal.default_int_handler)
_rng = random.Random(int.from_bytes(os.urandom(8), "little"))
sys.path.insert(0, str(ROOT / "tests"))


@pytest.fixture(scope="session", autouse=True)
def _no_ports_left_behind():
    """Some tests SIGKILL nodes, and their shared-memory ports stay in /dev/shm: at the end,
    remove those no running process has open, in the domains that had none when the session
    began (so only this session's). Otherwise every run would leave some, until no domain
    was free to draw."""
    clean_before = set(SAFE_DOMAINS) - domains_with_ports()
    yield
    for domain in clean_before:
        remove_stale_ports(domain)


@pytest.fixture
def ros_domain(monkeypatch) -> int:
    """A domain of its own for this test (pkg_common.domains: 1-101, and none where a
    shared-memory port of an earlier graph is left); subprocesses inherit it through the env."""
    domain = private_domain(_rng)
    monkeypatch.setenv("ROS_DOMAIN_ID", str(domain))
    # LOCALHOST as the lab carries it out (loopback-only sockets: pkg_common.discovery)
    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    monkeypatch.delenv("ROS_STATIC_PEERS", raising=False)
    set_default_environment()
    return domain


@pytest.fixture
def ros_context(ros_domain):
    """An initialised rclpy Context in the test's domain, shut down afterwards."""
    import rclpy

    context = rclpy.Context()
    rclpy.init(context=context, domain_id=ros_domain)
    try:
        yield context
    finally:
        rclpy.try_shutdown(context=context)
