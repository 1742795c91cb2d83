"""recorder_node: nothing lost in lockstep; independent reader; SIGINT and SIGKILL."""

import os
import signal
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest
import yaml
from pkg_common.messages import graph_qos, joint_state
from pkg_mcap.reader import BagError, read_bag
from rclpy.duration import Duration
from rclpy.node import Node
from rosbags.rosbag2 import Reader
from rosbags.typesys import Stores, get_typestore
from rostest_util import (
    record_lockstep_run,
    run_module,
    spinning,
    start_module,
    thread_policies,
    wait_until,
)
from sensor_msgs.msg import JointState

GRAPH = ("/joint_states", "/joint_commands", "/plant/friction", "/controller/reference",
         "/controller/internals", "/disturbance")


def test_lockstep_run_loses_nothing_and_rosbags_agrees(ros_context, tmp_path):
    folder = tmp_path / "run"
    plant, (controller, disturbance) = record_lockstep_run(ros_context, folder,
                                                           duration=0.4, disturbance=True)
    bag = read_bag(folder)
    assert not bag.truncated
    # 400 states; the disturbance also sent t_400's, with its answer to the last state
    expected = {t: 401 if t == "/disturbance" else 400 for t in GRAPH}
    assert {t: bag.counts()[t] for t in GRAPH} == expected
    assert controller.runner.counts["answered"] == 400 and disturbance.published == 401
    typestore = get_typestore(Stores.ROS2_JAZZY)
    with Reader(folder) as reader:
        assert {c.topic: c.msgcount for c in reader.connections if c.topic in GRAPH} == expected
        positions = [typestore.deserialize_cdr(raw, c.msgtype).position
                     for c, _, raw in reader.messages()
                     if c.topic == "/joint_states"]
    np.testing.assert_array_equal(np.array(positions), bag["/joint_states"].field("position"))
    internals = bag["/controller/internals"]
    assert internals.names[0] == "law_slotine_li"
    assert internals.signal("position", "p_hat_1")[0] == 2.4


class Talker(Node):
    def __init__(self, context):
        super().__init__("talker", context=context)
        self.pub = self.create_publisher(JointState, "/joint_states", graph_qos())

    def send(self, n, start=0):
        for i in range(start, start + n):
            self.pub.publish(joint_state(i * 1_000_000, ("a", "b", "c"), (i, 0, 0)))

    def deliver(self, n):
        """Send ``n`` once the recorder listens, and wait until it acknowledged them all."""
        wait_until(lambda: self.pub.get_subscription_count() >= 1, 30, "the recorder")
        self.send(n)
        assert self.pub.wait_for_all_acked(Duration(seconds=10))


def readable(folder) -> int:
    """Messages a reader can see in the (still growing) bag right now."""
    try:
        return len(read_bag(folder).topics.get("/joint_states", ()))
    except BagError:  # nothing complete yet
        return 0


def start_recorder(folder, *extra):
    return start_module("pkg_mcap.recorder_node", "-p", f"output:={folder}",
                        "-p", "topics:=[/joint_states]", *extra)


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_sigint_and_sigterm_finish_the_file(ros_context, tmp_path, sig):
    folder = tmp_path / "bag"
    proc = start_recorder(folder)
    talker = Talker(ros_context)
    try:
        with spinning(ros_context, talker):
            before = time.time_ns()
            talker.deliver(500)
            after = time.time_ns()
        proc.send_signal(sig)
        proc.wait(timeout=30)
    finally:
        proc.kill()
    assert proc.returncode == 0, proc.stderr.read()
    bag = read_bag(folder)
    assert not bag.truncated and len(bag["/joint_states"]) == 500
    # log_time: when the middleware received each message (system time), not when taken
    log_time = bag["/joint_states"].log_time
    assert before <= log_time.min() and log_time.max() <= after
    assert np.all(np.diff(log_time) >= 0)
    with Reader(folder) as reader:
        assert reader.message_count == 500


def test_sigkill_keeps_what_is_older_than_a_flush_period(ros_context, tmp_path):
    folder = tmp_path / "bag"
    proc = start_recorder(folder, "-p", "flush_period:=0.5")
    talker = Talker(ros_context)
    try:
        with spinning(ros_context, talker):
            talker.deliver(300)
            # the first 300 must reach the file within about a flush period
            wait_until(lambda: readable(folder) >= 300, 10, "a flushed chunk")
            talker.send(50, start=300)  # these may be lost: not yet flushed
        proc.kill()
        proc.wait(timeout=10)
    finally:
        proc.kill()
    bag = read_bag(folder)
    assert bag.truncated  # no footer
    js = bag["/joint_states"]
    assert len(js) >= 300
    np.testing.assert_array_equal(js.signal("position", "a")[:300], np.arange(300))


def test_topics_that_appear_later_are_picked_up(ros_context, tmp_path):
    from pkg_mcap.recorder_node import RecorderNode
    from rostest_util import params
    from std_msgs.msg import String

    recorder = RecorderNode(context=ros_context, parameter_overrides=params(
        output=str(tmp_path / "bag"), discovery_period=0.05))
    late = Node("late_talker", context=ros_context)
    with spinning(ros_context, recorder, late) as spinner:
        pub = late.create_publisher(String, "/appeared_later", graph_qos())
        wait_until(lambda: pub.get_subscription_count() >= 1, 30, "the recorder to subscribe")
        for i in range(20):
            pub.publish(String(data=f"hello {i}"))
        assert pub.wait_for_all_acked(Duration(seconds=10))
        spinner.stop()  # as run_node: no callback runs while the hook closes the file
        recorder.shutdown_hook()
    bag = read_bag(tmp_path / "bag")
    series = bag["/appeared_later"]
    assert series.type == "std_msgs/msg/String" and len(series) == 20
    with Reader(tmp_path / "bag") as reader:
        typestore = get_typestore(Stores.ROS2_JAZZY)
        texts = [typestore.deserialize_cdr(raw, c.msgtype).data
                 for c, _, raw in reader.messages() if c.topic == "/appeared_later"]
    assert texts == [f"hello {i}" for i in range(20)]


def test_chunks_are_zstd_compressed_by_default(ros_context, tmp_path):
    from mcap.reader import make_reader

    record_lockstep_run(ros_context, tmp_path / "run", duration=0.05)
    with open(next((tmp_path / "run").glob("*.mcap")), "rb") as f:
        chunks = make_reader(f).get_summary().chunk_indexes
    assert chunks and all(c.compression == "zstd" for c in chunks)


@pytest.mark.parametrize("enabled", [True, False])
def test_own_process_recorder_threads_are_batch_scheduled(ros_context, tmp_path, enabled):
    """Every thread (rclpy's, Fast DDS's and those started later) under SCHED_BATCH, or all
    under the default policy when ``batch_scheduling:=false``; recording works either way."""
    folder = tmp_path / "bag"
    proc = start_recorder(folder, "-p", f"batch_scheduling:={str(enabled).lower()}")
    talker = Talker(ros_context)
    try:
        with spinning(ros_context, talker):
            talker.deliver(100)
            policies = thread_policies(proc.pid)
        proc.send_signal(signal.SIGINT)
        proc.wait(timeout=30)
    finally:
        proc.kill()
    assert proc.returncode == 0, proc.stderr.read()
    assert policies == {(os.SCHED_BATCH if enabled else os.SCHED_OTHER, 0)}
    assert len(read_bag(folder)["/joint_states"]) == 100


@pytest.mark.parametrize("arg", ["drain_period:=0.0", "drain_period:=0.5"])
def test_a_drain_period_out_of_range_exits_2(ros_domain, tmp_path, arg):
    proc = run_module("pkg_mcap.recorder_node", "-p", f"output:={tmp_path / 'bag'}", "-p", arg,
                      timeout=30)
    assert proc.returncode == 2 and "'drain_period'" in proc.stderr, proc.stderr
    assert "Traceback" not in proc.stderr


def test_messages_lost_before_they_arrive_are_reported_and_fail_the_recorder(ros_context,
                                                                            tmp_path):
    """A stopped recorder (SIGSTOP) cannot take what a shallow publisher sends meanwhile: the
    publisher's history (10 deep) drops what the recorder has not acknowledged. The recorder
    must say how many the middleware reported lost, on which topic, and exit non-zero;
    recorded + reported lost = sent."""
    folder = tmp_path / "bag"
    proc = start_recorder(folder)
    talker = Node("shallow_talker", context=ros_context)
    pub = talker.create_publisher(JointState, "/joint_states", graph_qos(depth=10))
    sent = 3000
    try:
        with spinning(ros_context, talker):
            wait_until(lambda: pub.get_subscription_count() >= 1, 30, "the recorder")
            pub.publish(joint_state(0, ("a", "b", "c"), (0, 0, 0)))
            assert pub.wait_for_all_acked(Duration(seconds=10))
            proc.send_signal(signal.SIGSTOP)
            for i in range(1, sent):
                pub.publish(joint_state(i * 1_000_000, ("a", "b", "c"), (i, 0, 0)))
            proc.send_signal(signal.SIGCONT)
            assert pub.wait_for_all_acked(Duration(seconds=30))
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=30)
    finally:
        proc.kill()
    recorded = len(read_bag(folder)["/joint_states"])
    lost = [line for line in err.splitlines() if "reported lost" in line]
    assert recorded < sent and proc.returncode == 1, (recorded, err[-2000:])
    assert lost and f"'/joint_states': {sent - recorded}" in lost[0], (recorded, lost)
    skipped = [line for line in err.splitlines() if "sequence numbers were skipped" in line]
    assert skipped and f"'/joint_states': {sent - recorded}" in skipped[0], (recorded, skipped)


def test_messages_a_full_reader_overwrote_are_found_by_their_sequence_numbers(ros_context,
                                                                              tmp_path):
    """A topic's reader holds RECORDER_DEPTH messages between drains and then drops the
    oldest without any lost event. Here 100 messages are drained, then depth + 5,000 arrive
    before the next drain (the publisher, in the same process, keeps them all): the bag lacks
    5,000, and the recorder must say so from the skipped publication sequence numbers and exit
    non-zero. The same check counts nothing when two publishers share a topic."""
    from pkg_common.runner import EXIT_FAILURE
    from pkg_mcap.recorder_node import RECORDER_DEPTH, RecorderNode
    from rclpy.parameter import Parameter

    talker = Node("deep_talker", context=ros_context)
    pub = talker.create_publisher(JointState, "/joint_states", graph_qos(RECORDER_DEPTH * 2))
    recorder = RecorderNode(context=ros_context, parameter_overrides=[
        Parameter("output", value=str(tmp_path / "bag")),
        Parameter("topics", value=["/joint_states"])])  # never spun: drain() by hand

    def subscribed():
        recorder._discover()
        return pub.get_subscription_count() >= 1

    def recorded(count):  # a drain, as the recorder's timer would make it
        recorder.drain()
        return recorder.bag.topics["/joint_states"].count >= count

    try:
        wait_until(subscribed, 30, "the recorder to subscribe")
        assert recorder._discovery.is_canceled()  # the only topic asked for is subscribed
        message = joint_state(0, ("a", "b", "c"), (0, 0, 0))
        for _ in range(100):
            pub.publish(message)
        wait_until(lambda: recorded(100), 30, "the first 100")
        for _ in range(RECORDER_DEPTH + 5000):
            pub.publish(message)
        # with Fast DDS's default reader limit (5,000) this never comes: the profile's 20,000
        wait_until(lambda: recorded(100 + RECORDER_DEPTH), 60, "the last RECORDER_DEPTH")
        recorder.shutdown_hook()
        assert recorder.sequences["/joint_states"].missing == 5000
        assert recorder.exit_code == EXIT_FAILURE
    finally:
        recorder.destroy_node()
        talker.destroy_node()
    assert read_bag(tmp_path / "bag").counts() == {"/joint_states": 100 + RECORDER_DEPTH}


def test_the_sequence_check_counts_gaps_of_one_publisher_only():
    from pkg_mcap.recording import SequenceCheck

    one, two = SequenceCheck(), SequenceCheck()
    for number in (1, 2, 5, 6, 9):
        one.see(number)
    for number in (1, 2, 1, 3, 2, 7):  # two publishers interleaved: numbers go back
        two.see(number)
    assert (one.missing, two.missing) == (4, 0)


@pytest.mark.parametrize("split", [{"max_bag_size": 150_000, "chunk_size": 32_000},
                                   {"max_bag_duration": 0.25}], ids=["size", "duration"])
def test_a_split_recording_is_whole_to_rosbag2s_readers_and_foxgloves(ros_context, tmp_path,
                                                                      split):
    """Like ros2 bag record --max-bag-size / --max-bag-duration: numbered files, each complete,
    listed in metadata.yaml; read whole by ours, by rosbags, and file by file by Foxglove's."""
    import json
    import shutil

    from pkg_mcap.bag_files import read_files

    folder = tmp_path / "split"
    record_lockstep_run(ros_context, folder, duration=1.0,
                        recorder_params={"sim_clock": True, **split})
    files = sorted(folder.glob("*.mcap"), key=lambda p: int(p.stem.rsplit("_", 1)[1]))
    meta = yaml.safe_load((folder / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert len(files) >= 3 and meta["relative_file_paths"] == [p.name for p in files]
    assert [f["message_count"] for f in meta["files"]] and sum(
        f["message_count"] for f in meta["files"]) == meta["message_count"]
    bag = read_files(folder)
    assert bag.state() == "complete" and all(f.complete for f in bag.files)
    states = read_bag(folder)["/joint_states"].once()
    assert len(states) == 1000 and states.stamp.tolist() == sorted(states.stamp.tolist())
    with Reader(folder) as reader:  # rosbags: the whole split bag
        counts = {}
        for connection, _, _ in reader.messages():
            counts[connection.topic] = counts.get(connection.topic, 0) + 1
    # the other readers count messages, so a topic with none (no live change) is not theirs
    assert counts == {t: c for t, c in read_bag(folder).counts().items() if c}
    node = shutil.which("node")
    fox = Path(__file__).resolve().parents[2] / "tests" / "foxglove" / "check_bag.js"
    total = {}
    for file in files:
        out = subprocess.run([node, str(fox), str(file)], capture_output=True, text=True,
                             timeout=120)
        assert out.returncode == 0, out.stderr
        for topic, n in json.loads(out.stdout)["counts"].items():
            total[topic] = total.get(topic, 0) + n
    assert total == counts


def test_a_split_recorder_killed_in_file_k_leaves_the_others_complete(ros_context, tmp_path):
    """SIGKILL while the recorder writes its last file: every earlier file is complete, the
    last one truncated, and reindex makes the whole bag complete with nothing lost that was
    flushed."""
    from pkg_mcap.bag_files import read_files

    folder = tmp_path / "bag"
    proc = start_recorder(folder, "-p", "flush_period:=0.2", "-p", "max_bag_duration:=0.5",
                          "-p", "sim_clock:=true")  # log time = the stamps, 0 .. 1.799 s
    talker = Talker(ros_context)
    try:
        with spinning(ros_context, talker):
            talker.deliver(1800)  # stamps 0 .. 1.799 s: files of 0.5 s of log time
            wait_until(lambda: readable(folder) >= 1800, 10, "the flushed messages")
        proc.kill()
        proc.wait(timeout=10)
    finally:
        proc.kill()
    bag = read_files(folder)
    *earlier, last = bag.files
    assert len(earlier) >= 1 and all(f.complete for f in earlier)
    assert not last.footer and bag.state() == "TRUNCATED"
    assert bag_tools_reindex(folder).returncode == 0
    whole = read_files(folder)
    assert whole.state() == "complete" and whole.warnings == []
    positions = read_bag(folder)["/joint_states"].signal("position", "a")
    np.testing.assert_array_equal(positions, np.arange(1800))


def bag_tools_reindex(folder):
    import sys

    return subprocess.run([sys.executable, "-m", "pkg_mcap.bag_tools", "reindex", str(folder)],
                          capture_output=True, text=True, timeout=60)
