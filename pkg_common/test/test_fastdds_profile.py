"""The lab's Fast DDS profile: what it sets, that every node loads it unless the user names a
file of their own, and that Fast DDS applies it (a behaviour, not a speed: the event-thread
wake-ups of a writer process, counted by the kernel)."""

import os
import re
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest
import rclpy
from pkg_common.messages import graph_qos
from pkg_common.runner import FASTDDS_PROFILE, PROFILES_VARIABLE, set_default_environment
from rostest_util import spinning
from std_msgs.msg import Int32

ROOT = Path(__file__).resolve().parents[2]
NS = "{http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles}"
SAMPLES = 2000
CONTROL = """<?xml version="1.0" encoding="UTF-8" ?>
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <data_writer profile_name="fast_dds_default" is_default_profile="true">
    <times><nackSupressionDuration><sec>0</sec><nanosec>0</nanosec></nackSupressionDuration>
    </times>
  </data_writer>
</profiles>
"""


def test_the_profile_sets_writer_times_reader_limits_and_the_shm_health_check_only():
    profiles = {e.tag[len(NS):]: e for e in ET.parse(FASTDDS_PROFILE).getroot()}
    assert set(profiles) == {"transport_descriptors", "participant", "data_writer",
                             "data_reader"}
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
    transports = {d.findtext(NS + "transport_id"): {e.tag[len(NS):]: e.text for e in d}
                  for d in profiles["transport_descriptors"]}
    assert transports == {  # Fast DDS's builtin pair, the health check 30 s instead of 1 s
        "lab_shm": {"transport_id": "lab_shm", "type": "SHM",
                    "healthy_check_timeout_ms": "30000"},
        "lab_udp": {"transport_id": "lab_udp", "type": "UDPv4"}}
    rtps = profiles["participant"].find(NS + "rtps")
    assert [e.text for e in rtps.find(NS + "userTransports")] == ["lab_shm", "lab_udp"]
    assert rtps.findtext(NS + "useBuiltinTransports") == "false"


def test_every_node_loads_it_unless_the_user_names_a_file(monkeypatch, tmp_path):
    monkeypatch.delenv(PROFILES_VARIABLE, raising=False)
    set_default_environment()
    assert os.environ[PROFILES_VARIABLE] == str(FASTDDS_PROFILE) and FASTDDS_PROFILE.is_file()
    own = tmp_path / "mine.xml"
    monkeypatch.setenv(PROFILES_VARIABLE, str(own))
    set_default_environment()
    assert os.environ[PROFILES_VARIABLE] == str(own)


def wakeups(ros_context, env: dict) -> int:
    """The writer process's event-thread wake-ups while it sends SAMPLES to our reader."""
    node = rclpy.create_node("sink", context=ros_context)
    node.create_subscription(Int32, "/wake_test", lambda msg: None, graph_qos(SAMPLES))
    with spinning(ros_context, node):
        proc = subprocess.run([sys.executable, str(ROOT / "tests" / "fastdds_wakeups.py"),
                               str(SAMPLES)], capture_output=True, text=True, timeout=60,
                              env=env)
    assert proc.returncode == 0, proc.stderr
    assert "XMLPARSER" not in proc.stderr, proc.stderr  # Fast DDS read the file without error
    return int(re.search(r"wakeups (\d+)", proc.stdout).group(1))


@pytest.mark.parametrize("profile", ["lab", "control"])
def test_fast_dds_applies_it(ros_context, tmp_path, profile):
    """Fast DDS's own default (the control, the same file with 0 s): about one event-thread
    wake-up per sample sent to a reader in another process (2,444 for 2,000 when measured);
    the lab's 5 ms: a few in all (14)."""
    env = {k: v for k, v in os.environ.items() if k != PROFILES_VARIABLE}
    if profile == "control":
        (tmp_path / "control.xml").write_text(CONTROL)
        env[PROFILES_VARIABLE] = str(tmp_path / "control.xml")
    count = wakeups(ros_context, env)
    if profile == "lab":
        assert count < SAMPLES / 10
    else:
        assert count > SAMPLES / 2
