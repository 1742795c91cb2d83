"""The bag format, round-tripped in memory and read by independent readers."""

import io
import math
import re
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml
from builtin_interfaces.msg import Time
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from pkg_mcap.bag_writer import BagWriter
from pkg_mcap.cdr import decode_joint_state, stamp_ns
from pkg_mcap.msgdefs import definition_text
from pkg_mcap.reader import BagError, read_bag
from rclpy.serialization import serialize_message
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

SHARE_JOINT_STATE = "sensor_msgs/msg/JointState"


def joint_state(i, names=("pendulum_1", "pendulum_2", "cart"), frame=""):
    msg = JointState()
    msg.header.stamp = Time(sec=i // 1000, nanosec=(i % 1000) * 1_000_000)
    msg.header.frame_id = frame
    msg.name = list(names)
    msg.position = [0.1 * i, -0.2 * i, math.pi]
    msg.velocity = [1.0, 2.0, 3.0] if i % 2 else []
    msg.effort = [float(i), -1e300, 5e-324]
    return msg


GRAPH_TYPES = ("sensor_msgs/msg/JointState", "rosgraph_msgs/msg/Clock")


def rosbag2_full_text(root: str) -> str:
    """rosbag2_cpp LocalMessageDefinitionSource::get_full_text, ported line by line from its
    C++ as the test's oracle: .msg text, then per dependency (std::set order, each once, depth
    first) "\n" + 80 '=' + "\nMSG: " + the dependency as written + "\n" + its full text."""
    regex = re.compile(r"(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+")
    primitive = {"bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16",
                 "uint16", "int32", "uint32", "int64", "uint64", "string"}
    share = Path(sys.prefix) / "share"
    seen = set()

    def recurse(topic_type: str) -> str:
        parts = topic_type.split("/")
        package, name = parts[0], parts[-1]
        text = (share / package / "msg" / f"{name}.msg").read_text()
        deps = set()
        for match in regex.finditer(text):
            kind = match.group(1)
            if kind not in primitive:
                deps.add(kind if "/" in kind else f"{package}/{kind}")
        result = text
        for dep in sorted(deps):
            if dep not in seen:
                seen.add(dep)
                result += "\n" + "=" * 80 + "\n" + "MSG: " + dep + "\n" + recurse(dep)
        return result

    return recurse(root)


@pytest.mark.parametrize("type_name", GRAPH_TYPES)
def test_schema_text_is_rosbag2s_byte_for_byte(type_name):
    assert definition_text(type_name) == rosbag2_full_text(type_name)


def _without_comments(text: str) -> list[str]:
    lines = (line.split("#", 1)[0].rstrip() for line in text.splitlines())
    return [line for line in lines if line]


@pytest.mark.parametrize("type_name", GRAPH_TYPES)
def test_schema_text_agrees_with_rosbags_generator(type_name):
    """rosbags writes the same definitions without comments: equal once those are dropped."""
    from rosbags.typesys import Stores, get_typestore

    theirs, _ = get_typestore(Stores.ROS2_JAZZY).generate_msgdef(type_name, ros_version=2)
    assert _without_comments(definition_text(type_name)) == _without_comments(theirs)
    assert "MSG: std_msgs/msg/" not in definition_text(type_name)  # the field's own spelling


def roundtrip(messages):
    stream = io.BytesIO()
    writer = BagWriter(None, stream=stream, chunk_size=2000)
    for topic, type_name, _ in messages:
        writer.add_topic(topic, type_name)
    raw = []
    for k, (topic, _, msg) in enumerate(messages):
        data = serialize_message(msg)
        raw.append(data)
        writer.write(topic, data, log_time=1000 + k, publish_time=2000 + k)
    writer.close()
    stream.seek(0)
    return raw, make_reader(stream, decoder_factories=[DecoderFactory()])


def test_every_graph_type_round_trips_byte_for_byte():
    messages = [("/joint_states", SHARE_JOINT_STATE, joint_state(i)) for i in range(50)]
    messages += [("/controller/internals", SHARE_JOINT_STATE,
                  joint_state(7, names=("law_fpt_svd", "alpha", "lambda"), frame="x"))]
    messages += [("/clock", "rosgraph_msgs/msg/Clock", Clock(clock=Time(sec=3, nanosec=9)))]
    raw, reader = roundtrip(messages)
    assert reader.get_header().profile == "ros2"
    summary = reader.get_summary()
    assert summary.statistics.message_count == len(messages)
    assert len(summary.chunk_indexes) > 1  # chunked, with indexes
    for schema in summary.schemas.values():
        assert schema.encoding == "ros2msg"
        assert schema.data.decode() == definition_text(schema.name)
    for channel in summary.channels.values():
        assert channel.message_encoding == "cdr"
        qos = yaml.safe_load(channel.metadata["offered_qos_profiles"])
        assert qos[0]["reliability"] == "reliable"
    meta = {m.name: m.metadata for m in reader.iter_metadata()}
    assert yaml.safe_load(meta["rosbag2"]["serialized_metadata"])[
        "rosbag2_bagfile_information"]["message_count"] == len(messages)
    seen = list(reader.iter_decoded_messages(log_time_order=False))
    assert [m.data for _, _, m, _ in seen] == raw
    _, _, first, decoded = seen[0]
    assert first.publish_time == 2000 and list(decoded.position) == [0.0, -0.0, math.pi]


def test_cdr_decoder_agrees_with_rclpy_serialization():
    for i in range(10):
        msg = joint_state(i, frame="odd" * i)
        stamp, names, pos, vel, eff = decode_joint_state(serialize_message(msg))
        assert stamp == i * 1_000_000 and names == list(msg.name)
        assert list(pos) == list(msg.position) and list(vel) == list(msg.velocity)
        assert list(eff) == list(msg.effort)
    assert stamp_ns(serialize_message(Clock(clock=Time(sec=2, nanosec=5)))) == 2_000_000_005


def write_bag(folder, n=300):
    writer = BagWriter(folder, chunk_size=4000)
    writer.add_topic("/joint_states", SHARE_JOINT_STATE)
    for i in range(n):
        writer.write("/joint_states", serialize_message(joint_state(i)), i * 1_000_000)
    writer.close()
    return folder


def test_reader_loads_arrays_by_joint_name(tmp_path):
    bag = read_bag(write_bag(tmp_path / "b"))
    js = bag["/joint_states"]
    assert not bag.truncated and len(js) == 300
    np.testing.assert_array_equal(js.signal("position", "pendulum_2"), -0.2 * np.arange(300))
    assert np.isnan(js.field("velocity")[0]).all() and js.field("velocity")[1, 2] == 3.0
    with pytest.raises(KeyError, match="trolley"):
        js.signal("position", "trolley")


def test_truncated_file_is_read_up_to_the_cut(tmp_path):
    folder = write_bag(tmp_path / "b", n=2000)
    mcap = next(folder.glob("*.mcap"))
    data = mcap.read_bytes()
    mcap.write_bytes(data[: len(data) // 2])
    bag = read_bag(folder)
    assert bag.truncated and bag.problem
    n = len(bag["/joint_states"])
    assert 0 < n < 2000
    np.testing.assert_array_equal(bag["/joint_states"].signal("position", "pendulum_1"),
                                  0.1 * np.arange(n))


def test_missing_and_non_mcap_files_are_clear_errors(tmp_path):
    with pytest.raises(BagError, match="no such file"):
        read_bag(tmp_path / "nothing")
    (tmp_path / "x.mcap").write_text("hello")
    with pytest.raises(BagError, match="not an MCAP"):
        read_bag(tmp_path / "x.mcap")
    (tmp_path / "empty").mkdir()
    with pytest.raises(BagError, match="no .mcap"):
        read_bag(tmp_path / "empty")


@pytest.mark.parametrize("count", [0, 1, 4000])
def test_packed_message_index_writes_the_librarys_bytes(count):
    from mcap.data_stream import RecordBuilder
    from mcap.records import MessageIndex
    from pkg_mcap.bag_writer import PackedMessageIndex

    records = [(1_000_000 * i + 7, 150 * i + 3) for i in range(count)]
    ours, theirs = RecordBuilder(), RecordBuilder()
    PackedMessageIndex(5, records).write(ours)
    MessageIndex(5, records).write(theirs)
    assert ours.end() == theirs.end()
