"""Where the graph can be reached: loopback only by default, for every socket. No rclpy.

``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` limits only the announcements under rmw_fastrtps
8.4.3: it replaces the profile's transports with its own shared-memory and UDP transports,
whose sockets are bound to every address (``0.0.0.0``), so a participant that may use only
the machine's outside address found the graph and received its messages. The lab therefore
carries LOCALHOST out itself: the middleware is told ``SYSTEM_DEFAULT`` (it then leaves the
transports to the profile) and the lab's profile gains a UDP transport restricted to the
loopback interface (an interface allowlist), unicast discovery on 127.0.0.1 and no multicast,
beside shared memory. Any other range (``SUBNET``), ``ROS_STATIC_PEERS`` or a profiles file
of the user's own opens the graph explicitly, with the middleware's own settings.

An observer in a realtime run (the recorder, the live view) gets ``ADAPTIVE_LAB_TRANSPORT=udp``:
its profile has no shared memory, so the graph's writers reach it by UDP on loopback. A
shared-memory port that a stopped reader no longer empties made the writers wait (a recorder
SIGSTOPped for 3 s held the controller's commands for 2 s, and the plant's own loop was late
in 28 % of its periods); a UDP datagram a stalled reader does not take is dropped and, being
reliable, sent again from the writer's history.

The generated profiles live in a private folder (0700, one per user): a file in /tmp that
another user could replace would choose this process's middleware settings.
"""

from __future__ import annotations

import hashlib
import os
import tempfile
from pathlib import Path

from .safe_files import private_dir, replace_text

PROFILES_VARIABLE = "FASTRTPS_DEFAULT_PROFILES_FILE"
RANGE_VARIABLE = "ROS_AUTOMATIC_DISCOVERY_RANGE"
FASTDDS_PROFILE = Path(__file__).with_name("fastdds_profile.xml")
LOOPBACK = "127.0.0.1"
_LOOPBACK_PREFIX = "adaptive_control_lab_fastdds_loopback_"
_UDP_PREFIX = "adaptive_control_lab_fastdds_udp_"
TRANSPORT_VARIABLE = "ADAPTIVE_LAB_TRANSPORT"  # "udp": no shared memory (an observer)
PROFILE_DIR = Path(tempfile.gettempdir()) / f"adaptive_control_lab_fastdds-{os.geteuid()}"

_LOCATOR = f"<locator><udpv4><address>{LOOPBACK}</address></udpv4></locator>"
# Shared memory stays (same-host data goes there); UDP only on loopback. 32 initial peers per
# host, as rmw's own LOCALHOST mode asks for (maxInitialPeersRange).
_SHM_TRANSPORT = """
    <transport_descriptor>
      <transport_id>lab_shm</transport_id>
      <type>SHM</type>
    </transport_descriptor>"""
_TRANSPORTS = f"""
  <transport_descriptors>{_SHM_TRANSPORT}
    <transport_descriptor>
      <transport_id>lab_loopback_udp</transport_id>
      <type>UDPv4</type>
      <maxInitialPeersRange>32</maxInitialPeersRange>
      <interfaceWhiteList><address>{LOOPBACK}</address></interfaceWhiteList>
    </transport_descriptor>
  </transport_descriptors>"""
# No defaultUnicastLocatorList: the transports give their own (a shared-memory port and, by
# the allowlist, UDP on 127.0.0.1); a UDP one alone would take user data off shared memory.
_PARTICIPANT_RTPS = """
      <userTransports>
        <transport_id>lab_shm</transport_id>
        <transport_id>lab_loopback_udp</transport_id>
      </userTransports>
      <useBuiltinTransports>false</useBuiltinTransports>"""
# A unicast metatraffic locator and no multicast one: Fast DDS adds the default multicast
# locator only when both lists are empty.
_BUILTIN = f"""
        <metatrafficUnicastLocatorList>{_LOCATOR}</metatrafficUnicastLocatorList>
        <initialPeersList>{_LOCATOR}</initialPeersList>"""


def loopback_profile_text(base: str, shared_memory: bool = True, loopback: bool = True) -> str:
    """The lab's profile ``base`` with the loopback-only transports and locators added;
    without ``shared_memory``, UDP alone; without ``loopback``, UDP on every interface alone
    (an observer under another discovery range)."""
    for anchor in ("<profiles", "<rtps>", "<builtin>"):
        if base.count(anchor) != 1:
            raise ValueError(f"the lab's Fast DDS profile must hold one {anchor}")
    transports, rtps = _TRANSPORTS, _PARTICIPANT_RTPS
    if not shared_memory:
        transports = transports.replace(_SHM_TRANSPORT, "")
        rtps = rtps.replace("<transport_id>lab_shm</transport_id>", "")
    if not loopback:
        transports = transports.replace(
            f"<interfaceWhiteList><address>{LOOPBACK}</address></interfaceWhiteList>", "")
    head, rest = base.split("<profiles", 1)
    opening, body = rest.split(">", 1)
    text = f"{head}<profiles{opening}>{transports}{body}"
    text = text.replace("<rtps>", "<rtps>" + rtps, 1)
    return text.replace("<builtin>", "<builtin>" + _BUILTIN, 1) if loopback else text


def loopback_profile(base: Path = FASTDDS_PROFILE, shared_memory: bool = True,
                     loopback: bool = True) -> Path:
    """The variant of ``base`` (:func:`loopback_profile_text`), written once into a private
    folder (the package folder may be read-only), named by its content."""
    text = loopback_profile_text(base.read_text(), shared_memory, loopback)
    digest = hashlib.sha256(text.encode()).hexdigest()[:12]
    folder = private_dir(PROFILE_DIR, "the Fast DDS profiles")
    path = folder / f"{_LOOPBACK_PREFIX if loopback else _UDP_PREFIX}{digest}.xml"
    try:
        current = None if path.is_symlink() else path.read_text()
    except OSError:
        current = None
    if current != text:
        replace_text(folder, path, text)
    return path


def _is_loopback_file(path: str) -> bool:
    return Path(path).name.startswith((_LOOPBACK_PREFIX, _UDP_PREFIX))


def configure_environment(environ=os.environ) -> str:
    """Set the discovery range and the profiles file for a lab process (idempotent: a child
    of a configured process keeps its parent's choice); returns what the graph is open to:
    'loopback', or the range the user chose."""
    profiles = environ.get(PROFILES_VARIABLE, "")
    ours = profiles and (Path(profiles) == FASTDDS_PROFILE or _is_loopback_file(profiles))
    if profiles and not ours:  # a file of the user's own: the middleware's own LOCALHOST
        environ.setdefault(RANGE_VARIABLE, "LOCALHOST")
        return environ[RANGE_VARIABLE]
    chosen = environ.get(RANGE_VARIABLE) or "LOCALHOST"
    shared_memory = environ.get(TRANSPORT_VARIABLE, "") != "udp"
    configured = chosen == "SYSTEM_DEFAULT" and Path(profiles).name.startswith(
        _LOOPBACK_PREFIX)
    if (chosen == "LOCALHOST" or configured) and not environ.get("ROS_STATIC_PEERS"):
        environ[PROFILES_VARIABLE] = str(loopback_profile(shared_memory=shared_memory))
        environ[RANGE_VARIABLE] = "SYSTEM_DEFAULT"  # the profile does what LOCALHOST means
        return "loopback"
    environ[RANGE_VARIABLE] = chosen
    environ[PROFILES_VARIABLE] = str(FASTDDS_PROFILE if shared_memory else
                                     loopback_profile(shared_memory=False, loopback=False))
    return chosen
