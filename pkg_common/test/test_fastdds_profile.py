"""The lab's Fast DDS profile: what it sets, that every node loads it unless the user names a
file of their own, and that Fast DDS applies it (a behaviour, not a speed: the event-thread
wake-ups of a writer process, counted by the kernel)."""

import os
import re
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import rclpy
from pkg_common.messages import graph_qos
from pkg_common.runner import FASTDDS_PROFILE, PROFILES_VARIABLE, set_default_environment
from rostest_util import spinning
from std_msgs.msg import Int32

ROOT = Path(__file__).resolve().parents[2]
NS = "{http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles}"
SAMPLES = 2000


def test_the_profile_sets_writer_times_and_reader_limits_only():
    profiles = {e.tag[len(NS):]: e for e in ET.parse(FASTDDS_PROFILE).getroot()}
    assert set(profiles) == {"data_writer", "data_reader"}  # the transports stay Fast DDS's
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
