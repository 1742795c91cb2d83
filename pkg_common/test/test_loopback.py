"""LOCALHOST is loopback for every socket: a participant that may use only an outside
address of this machine neither discovers the graph nor receives a message. The control, a
node under rmw_fastrtps's own LOCALHOST (the lab's profile file named by hand), is heard by
the same probe: so the probe can hear, and the difference is the lab's profile."""

import os
import socket
import subprocess
import sys
from pathlib import Path

import pytest
from pkg_common.discovery import FASTDDS_PROFILE
from pkg_common.domains import domain_ports
from rostest_util import start_module, wait_until

PROBE = Path(__file__).with_name("outside_probe.py")


def outside_address() -> str:
    """A non-loopback IPv4 address of this machine (the one a default route would use)."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.connect(("192.0.2.1", 9))  # no packet is sent: this only picks the interface
        address = s.getsockname()[0]
    assert not address.startswith("127."), "this machine has no outside address"
    return address


def bound_addresses(domain: int) -> set[str]:
    """The local addresses of the UDP sockets on ``domain``'s RTPS ports (/proc/net/udp)."""
    ports = domain_ports(domain)
    found = set()
    for line in Path("/proc/net/udp").read_text().splitlines()[1:]:
        address, port = line.split()[1].split(":")
        if int(port, 16) in ports:
            found.add(socket.inet_ntoa(bytes.fromhex(address)[::-1]))
    return found


def probe(domain: int, address: str, seconds: float = 4.0) -> tuple[int, str]:
    out = subprocess.run([sys.executable, str(PROBE), address, str(seconds)],
                         capture_output=True, text=True, timeout=60,
                         env={**os.environ, "ROS_DOMAIN_ID": str(domain)})
    assert out.returncode == 0, out.stderr
    heard, nodes = out.stdout.split(";")
    return int(heard), nodes.strip()


@pytest.mark.parametrize("lab", [True, False], ids=["lab_localhost", "rmw_localhost"])
def test_an_outside_participant_hears_the_graph_only_without_the_lab_profile(ros_domain, lab,
                                                                            tmp_path):
    # The control: the lab's file as a file of the user's own, so rmw's LOCALHOST applies.
    own = tmp_path / "own_profile.xml"
    own.write_text(FASTDDS_PROFILE.read_text())
    env = {} if lab else {"FASTRTPS_DEFAULT_PROFILES_FILE": str(own),
                          "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"}
    plant = start_module("pkg_plant.plant_node", "-p", "sync:=realtime", "-p",
                         "min_subscribers:=0", "-p", "duration:=8.0", env=env)
    try:
        wait_until(lambda: bound_addresses(ros_domain), 10, "the plant's sockets")
        heard, nodes = probe(ros_domain, outside_address())
    finally:
        plant.terminate()
        plant.wait(timeout=20)
    if lab:
        assert heard == 0 and nodes == "[]", (heard, nodes)
    else:
        assert heard > 100 and "plant" in nodes, (heard, nodes)


def test_the_lab_binds_its_sockets_to_loopback(ros_domain):
    plant = start_module("pkg_plant.plant_node", "-p", "sync:=realtime", "-p",
                         "min_subscribers:=0", "-p", "duration:=5.0")
    try:
        wait_until(lambda: len(bound_addresses(ros_domain)) > 0, 10, "the plant's sockets")
        assert bound_addresses(ros_domain) == {"127.0.0.1"}
    finally:
        plant.terminate()
        plant.wait(timeout=20)
