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
"""

from __future__ import annotations

import hashlib
import os
import tempfile
from pathlib import Path

PROFILES_VARIABLE = "FASTRTPS_DEFAULT_PROFILES_FILE"
RANGE_VARIABLE = "ROS_AUTOMATIC_DISCOVERY_RANGE"
FASTDDS_PROFILE = Path(__file__).with_name("fastdds_profile.xml")
LOOPBACK = "127.0.0.1"
_LOOPBACK_PREFIX = "adaptive_control_lab_fastdds_loopback_"

_LOCATOR = f"<locator><udpv4><address>{LOOPBACK}</address></udpv4></locator>"
# Shared memory stays (same-host data goes there); UDP only on loopback. 32 initial peers per
# host, as rmw's own LOCALHOST mode asks for (maxInitialPeersRange).
_TRANSPORTS = f"""
  <transport_descriptors>
    <transport_descriptor>
      <transport_id>lab_shm</transport_id>
      <type>SHM</type>
    </transport_descriptor>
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


def loopback_profile_text(base: str) -> str:
    """The lab's profile ``base`` with the loopback-only transports and locators added."""
    for anchor in ("<profiles", "<rtps>", "<builtin>"):
        if base.count(anchor) != 1:
            raise ValueError(f"the lab's Fast DDS profile must hold one {anchor}")
    head, rest = base.split("<profiles", 1)
    opening, body = rest.split(">", 1)
    text = f"{head}<profiles{opening}>{_TRANSPORTS}{body}"
    text = text.replace("<rtps>", "<rtps>" + _PARTICIPANT_RTPS, 1)
    return text.replace("<builtin>", "<builtin>" + _BUILTIN, 1)


def loopback_profile(base: Path = FASTDDS_PROFILE) -> Path:
    """The loopback variant of ``base``, written once to the temporary folder (the package
    folder may be read-only), named by its content."""
    text = loopback_profile_text(base.read_text())
    digest = hashlib.sha256(text.encode()).hexdigest()[:12]
    path = Path(tempfile.gettempdir()) / f"{_LOOPBACK_PREFIX}{digest}.xml"
    if not path.is_file() or path.read_text() != text:
        tmp = path.with_suffix(f".{os.getpid()}.tmp")
        tmp.write_text(text)
        tmp.replace(path)
    return path


def _is_loopback_file(path: str) -> bool:
    return Path(path).name.startswith(_LOOPBACK_PREFIX)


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
    configured = chosen == "SYSTEM_DEFAULT" and _is_loopback_file(profiles)
    if (chosen == "LOCALHOST" or configured) and not environ.get("ROS_STATIC_PEERS"):
        environ[PROFILES_VARIABLE] = str(loopback_profile())
        environ[RANGE_VARIABLE] = "SYSTEM_DEFAULT"  # the profile does what LOCALHOST means
        return "loopback"
    environ[RANGE_VARIABLE] = chosen
    environ[PROFILES_VARIABLE] = str(FASTDDS_PROFILE)
    return chosen
