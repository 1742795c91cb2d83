"""The lab's Fast DDS profile: what it sets, that every node loads it unless the user names a
file of their own, and that Fast DDS applies it (a behaviour, not a speed: the event-thread
wake-ups of a writer process, counted by the kernel)."""

import os
import re
import socket
import subprocess
import sys
import time
import xml.etree.ElementTree as ET
from pathlib import Path

import rclpy
from pkg_common.messages import graph_qos
from pkg_common.runner import FASTDDS_PROFILE, PROFILES_VARIABLE, set_default_environment
from rostest_util import spinning, start_module
from std_msgs.msg import Int32

ROOT = Path(__file__).resolve().parents[2]
NS = "{http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles}"
SAMPLES = 2000


def tags(element) -> list[str]:
    return [e.tag[len(NS):] for e in element]


def test_the_profile_sets_announcements_writer_times_and_reader_limits_only():
    profiles = {e.tag[len(NS):]: e for e in ET.parse(FASTDDS_PROFILE).getroot()}
    assert set(profiles) == {"participant", "data_writer", "data_reader"}
    participant = profiles["participant"]
    assert participant.get("is_default_profile") == "true"
    (rtps,) = list(participant)
    assert tags(rtps) == ["builtin"]  # no <userTransports>: the transports stay Fast DDS's
    (discovery,) = list(rtps[0])
    assert tags(discovery) == ["leaseAnnouncement"]  # the lease (20 s) stays Fast DDS's
    assert {e.tag[len(NS):]: int(e.text) for e in discovery[0]} == {
        "sec": 0, "nanosec": 500_000_000}
    writer, reader = profiles["data_writer"], profiles["data_reader"]
    assert writer.get("is_default_profile") == "true"
    (times,) = list(writer)  # no <qos>: reliability, durability and history stay ROS's
    assert times.tag == NS + "times"
    assert {d.tag[len(NS):]: {e.tag[len(NS):]: int(e.text) for e in d} for d in times} == {
        "heartbeatPeriod": {"sec": 0, "nanosec": 100_000_000},
        "nackSupressionDuration": {"sec": 0, "nanosec": 5_000_000}}
    assert reader.get("is_default_profile") == "true"
    (topic,) = list(reader)
    (limits,) = list(topic)
    assert limits.tag == NS + "resourceLimitsQos"
    # the recorder's readers are 20,000 deep (its overwrite test fails under a lower limit)
    assert {e.tag[len(NS):]: int(e.text) for e in limits} == {
        "max_samples": 20000, "max_samples_per_instance": 20000}


def test_every_node_loads_it_unless_the_user_names_a_file(monkeypatch, tmp_path):
    monkeypatch.delenv(PROFILES_VARIABLE, raising=False)
    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "SUBNET")
    set_default_environment()
    assert os.environ[PROFILES_VARIABLE] == str(FASTDDS_PROFILE) and FASTDDS_PROFILE.is_file()
    own = tmp_path / "mine.xml"
    monkeypatch.setenv(PROFILES_VARIABLE, str(own))
    set_default_environment()
    assert os.environ[PROFILES_VARIABLE] == str(own)


def wakeups(ros_context, env: dict) -> tuple[int, float]:
    """(the writer process's event-thread wake-ups, seconds) while it sends SAMPLES to our
    reader, one every 0.5 ms."""
    node = rclpy.create_node("sink", context=ros_context)
    node.create_subscription(Int32, "/wake_test", lambda msg: None, graph_qos(SAMPLES))
    with spinning(ros_context, node):
        proc = subprocess.run(
            [sys.executable, str(ROOT / "tests" / "fastdds_wakeups.py"), str(SAMPLES)],
            capture_output=True, text=True, timeout=60, env=env)
    assert proc.returncode == 0, proc.stderr
    assert "XMLPARSER" not in proc.stderr, proc.stderr  # Fast DDS read the file without error
    found = re.search(r"wakeups (\d+) in ([\d.]+) s", proc.stdout)
    return int(found.group(1)), float(found.group(2))


def test_fast_dds_applies_it(ros_context, tmp_path):
    """The same 2,000 samples, one every 0.5 ms (about a lockstep step), sent once with Fast
    DDS's own NACK suppression (the control: the lab's file with 0 s there) and once with the lab's
    profile. The control re-arms the timer, and wakes the event thread, for every sample to a
    reader in another process: more wake-ups than samples (4,994-5,064 measured). The lab's
    5 ms timer is not re-armed while it runs: a few wake-ups per 5 ms, whatever the samples
    (799-833 in about 1.3 s, about 3 per 5 ms). Sent in a burst instead, the control's count
    depends on whether the event thread ran between two samples (145 to 2,444 measured)."""
    lab_text = FASTDDS_PROFILE.read_text()
    suppression = "<nanosec>5000000</nanosec>"  # nackSupressionDuration's, the only 5 ms
    assert lab_text.count(suppression) == 1
    control_file = tmp_path / "control.xml"
    control_file.write_text(lab_text.replace(suppression, "<nanosec>0</nanosec>"))
    lab_env = {k: v for k, v in os.environ.items() if k != PROFILES_VARIABLE}
    control, _ = wakeups(ros_context, {**lab_env, PROFILES_VARIABLE: str(control_file)})
    lab, seconds = wakeups(ros_context, lab_env)
    assert control > SAMPLES, control
    assert lab < 8 * seconds / 0.005, (lab, seconds)  # at most 8 per 5 ms window
    assert lab < control / 2, (lab, control)


SPDP_WRITER = bytes.fromhex("000100c2")  # ENTITYID_SPDP_BUILTIN_PARTICIPANT_WRITER (RTPS 2.x)


def spdp_datagrams(sock: socket.socket, seconds: float) -> int:
    """RTPS datagrams carrying a participant announcement (DATA(p)) received in ``seconds``."""
    count, deadline = 0, time.monotonic() + seconds
    while (left := deadline - time.monotonic()) > 0:
        sock.settimeout(left)
        try:
            datagram = sock.recv(65536)
        except TimeoutError:
            break
        count += datagram.startswith(b"RTPS") and SPDP_WRITER in datagram
    return count


def announcements(ros_domain: int, profile: Path, window_s: float = 3.0) -> int:
    """How many times a lab node (the controller) running with ``profile`` announced itself in
    window_s to the localhost discovery port of participant 7, which nobody takes: with
    LOCALHOST discovery a participant announces itself to those ports of the first participant
    ids. The first second (the quick initial announcements) is not counted."""
    port = 7400 + 250 * ros_domain + 10 + 2 * 7  # the RTPS spec's metatraffic unicast port
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        sock.bind(("127.0.0.1", port))
        node = start_module("pkg_controllers.controller_node",
                            env={PROFILES_VARIABLE: str(profile),
                                 "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"})
        try:
            sock.settimeout(30)
            assert sock.recv(65536).startswith(b"RTPS")  # the node is up
            spdp_datagrams(sock, 1.0)
            return spdp_datagrams(sock, window_s)
        finally:
            node.terminate()  # not SIGKILL: that would leave its shared-memory port behind
            node.wait(timeout=30)


def test_a_node_announces_itself_every_half_second(ros_domain, tmp_path):
    """A process that joins a running graph is often not answered at once: it finds the nodes
    at their next periodic announcement (param_client: 2.2-3.3 s after the first call with
    Fast DDS's 3 s, and once not within 10 s). The control is the lab's file with 3 s there."""
    lab_text = FASTDDS_PROFILE.read_text()
    period = "<sec>0</sec>\n            <nanosec>500000000</nanosec>"
    assert lab_text.count(period) == 1
    control_file = tmp_path / "control.xml"
    control_file.write_text(lab_text.replace(period, "<sec>3</sec><nanosec>0</nanosec>"))
    control = announcements(ros_domain, control_file)
    lab = announcements(ros_domain, FASTDDS_PROFILE)
    assert control <= 2, control  # one every 3 s
    assert lab >= 5, lab  # one every 0.5 s: 6 in 3 s
