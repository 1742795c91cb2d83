"""scripts/bag.sh info, reindex and export; Foxglove's parser on our bags; a replay that loses
nothing at its start. Checked with independent readers (mcap, rosbags, Foxglove from npm)."""

import csv
import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from mcap.reader import make_reader
from pkg_common.domains import private_domain
from pkg_common.messages import graph_qos, joint_state
from pkg_mcap.bag_writer import BagWriter
from pkg_mcap.reader import read_bag, read_raw
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.serialization import serialize_message
from rosbags.highlevel import AnyReader
from rostest_util import record_lockstep_run, spinning, start_module, wait_until
from sensor_msgs.msg import JointState

ROOT = Path(__file__).resolve().parents[2]
FOXGLOVE = ROOT / "tests" / "foxglove"


def bag_tool(*args):
    return subprocess.run([sys.executable, "-m", "pkg_mcap.bag_tools", *map(str, args)],
                          capture_output=True, text=True, timeout=120)


@pytest.fixture(scope="module")
def graph_bag(tmp_path_factory):
    """A 0.5 s lockstep run of the graph (FPT/SVD, disturbance) recorded by recorder_node."""
    import rclpy

    folder = tmp_path_factory.mktemp("graph") / "run"
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=private_domain())
    try:
        record_lockstep_run(context, folder, law="fpt_svd", duration=0.5, disturbance=True)
    finally:
        rclpy.try_shutdown(context=context)
    return folder


def killed_recording(ros_context, folder) -> Path:
    """A recorder_node SIGKILLed after its first flushed chunk: no summary, no footer."""
    proc = start_module("pkg_mcap.recorder_node", "-p", f"output:={folder}",
                        "-p", "topics:=[/joint_states]", "-p", "flush_period:=0.2")
    talker = Node("talker", context=ros_context)
    pub = talker.create_publisher(JointState, "/joint_states", graph_qos())
    try:
        with spinning(ros_context, talker):
            wait_until(lambda: pub.get_subscription_count() >= 1, 30, "the recorder")
            for i in range(400):
                pub.publish(joint_state(i * 1_000_000, ("a", "b", "c"), (i, 0.5 * i, -i),
                                        (1.0, 2.0, 3.0), (i / 3, 0.0, 1e-300)))
            assert pub.wait_for_all_acked(Duration(seconds=10))

            def flushed():
                try:
                    return len(read_bag(folder)["/joint_states"]) >= 400
                except Exception:  # noqa: BLE001 (nothing complete yet)
                    return False
            wait_until(flushed, 10, "a flushed chunk")
        proc.kill()
        proc.wait(timeout=10)
    finally:
        proc.kill()
    return folder


def test_info_of_a_complete_bag(graph_bag):
    proc = bag_tool("info", graph_bag)
    assert proc.returncode == 0, proc.stderr
    text = proc.stdout
    # 7 x 500, and the disturbance for t = 0.5 s, sent with the answer to the last state
    assert "State:             complete" in text and "Messages:          3501" in text
    line = next(x for x in text.splitlines() if "Topic: /joint_states " in x)
    assert "sensor_msgs/msg/JointState" in line and "Count: 500" in line
    assert "Rate: 1000.0 Hz" in line and "reliable, transient_local" in line
    assert "Count: 501" in next(x for x in text.splitlines() if "Topic: /disturbance " in x)
    assert "End (stamps):      0.500000000 s" in text


def test_killed_recording_info_reindex_and_independent_readers(ros_context, tmp_path):
    folder = killed_recording(ros_context, tmp_path / "bag")
    info = bag_tool("info", folder)
    assert info.returncode == 0 and "TRUNCATED" in info.stdout, info.stdout + info.stderr
    mcap_file = next(folder.glob("*.mcap"))
    before, truncated = read_raw(folder)
    assert truncated and len(before) >= 400
    with open(mcap_file, "rb") as f:  # no summary: what PlotJuggler's loader needs
        try:
            summary = make_reader(f).get_summary()
        except Exception:  # noqa: BLE001 (mcap reads garbage where the footer should be)
            summary = None
        assert summary is None
    proc = bag_tool("reindex", folder)
    assert proc.returncode == 0, proc.stderr
    assert (folder / (mcap_file.name + ".truncated")).is_file()
    with open(mcap_file, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        assert summary is not None and summary.statistics.message_count == len(before)
        assert len(summary.chunk_indexes) >= 1
        messages = [(c.topic, m.log_time, m.data) for _, c, m in reader.iter_messages()]
    assert messages == [(m.topic, m.log_time, m.data) for m in before]  # byte-identical
    with AnyReader([folder]) as reader:  # rosbags: metadata.yaml and the file agree
        assert reader.message_count == len(before)
        assert sum(1 for _ in reader.messages()) == len(before)
    again = bag_tool("reindex", folder)
    assert again.returncode == 0 and "left as it is" in again.stderr


@pytest.mark.parametrize("kind", ["missing", "empty", "not_mcap", "empty_folder"])
def test_bad_paths_are_one_line_and_exit_2(tmp_path, kind):
    path = tmp_path / kind
    if kind == "empty":
        path.write_bytes(b"")
    elif kind == "not_mcap":
        path.write_text("hello")
    elif kind == "empty_folder":
        path.mkdir()
    for command in ("info", "reindex"):
        proc = bag_tool(command, path)
        lines = [x for x in proc.stderr.splitlines() if x.strip()]
        assert proc.returncode == 2 and len(lines) == 1 and str(path) in lines[0], proc.stderr
        assert "Traceback" not in proc.stderr


def test_export_round_trips_to_the_last_bit(graph_bag, tmp_path):
    proc = bag_tool("export", graph_bag, "--csv", tmp_path / "csv")
    assert proc.returncode == 0, proc.stderr
    bag = read_bag(graph_bag)
    states = bag["/joint_states"]
    with open(tmp_path / "csv" / "joint_states.csv") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == len(states)
    for k, joint in enumerate(("pendulum_1", "pendulum_2", "cart")):
        for fname in ("position", "velocity", "effort"):
            column = [float(r[f"{joint}.{fname}"]) for r in rows]
            assert column == states.field(fname)[:, k].tolist()  # exact, not approx
    assert [int(round(float(r["t"]) * 1e9)) for r in rows] == states.stamp.tolist()
    assert all(r["t"].split(".")[1].__len__() == 9 for r in rows)  # exact nanoseconds
    internals = bag["/controller/internals"]
    with open(tmp_path / "csv" / "controller_internals.csv") as f:
        reader = csv.DictReader(f)
        rows = list(reader)
    assert "alpha" in reader.fieldnames and "lambda" in reader.fieldnames
    assert [float(r["lambda"]) for r in rows] == internals.signal("position", "lambda").tolist()
    assert sorted(p.name for p in (tmp_path / "csv").iterdir()) == sorted(
        ["clock.csv", "controller_internals.csv", "controller_reference.csv",
         "disturbance.csv", "joint_commands.csv", "joint_states.csv", "plant_friction.csv"])


def test_foxglove_reads_every_message_of_a_graph_bag(graph_bag):
    """Foxglove's own npm parsers (pinned in tests/foxglove, installed by scripts/test.sh)."""
    node = shutil.which("node")
    assert node and (FOXGLOVE / "node_modules").is_dir(), "scripts/test.sh installs them"
    mcap_file = next(graph_bag.glob("*.mcap"))
    proc = subprocess.run([node, str(FOXGLOVE / "check_bag.js"), str(mcap_file)],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    result = json.loads(proc.stdout)
    # Foxglove counts messages: a topic with none (no live change) is not in its counts
    assert result["counts"] == {t: c for t, c in read_bag(graph_bag).counts().items() if c}
    assert result["firstPosition"] == [0.6, -0.4, 0.0]


def test_replay_loses_nothing_at_its_start(ros_context, tmp_path):
    """A subscriber that runs before the replay starts receives all 5,000 messages."""
    folder = tmp_path / "bag"
    writer = BagWriter(folder)
    writer.add_topic("/joint_states", "sensor_msgs/msg/JointState")
    for i in range(5000):
        writer.write("/joint_states", serialize_message(joint_state(
            i * 1_000_000, ("a", "b", "c"), (float(i), 0.0, 0.0))), i * 1_000_000)
    writer.close()
    got = []
    listener = Node("listener", context=ros_context)
    # a history deep enough for the whole bag: under load a Python listener falls behind the
    # replay's pace, and keep-last 1000 would then drop in the middle, which is not the start
    listener.create_subscription(JointState, "/joint_states", got.append,
                                 graph_qos(depth=10000))
    with spinning(ros_context, listener):
        replay = start_module("pkg_mcap.replay_node", "-p", f"bag:={folder}",
                              "-p", "rate:=2.0")
        try:
            assert replay.wait(timeout=120) == 0, replay.stderr.read()
        finally:
            replay.kill()
        wait_until(lambda: len(got) >= 5000, 10, "all 5,000 messages")
    assert [m.position[0] for m in got] == [float(i) for i in range(5000)]
