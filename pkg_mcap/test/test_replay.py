"""replay_node: timed replay delivers every message in order; lockstep regression."""

import subprocess
import sys
from pathlib import Path

import pytest
from pkg_common.messages import graph_qos, stamp_to_ns
from pkg_mcap.reader import read_bag
from pkg_mcap.replay_node import ReplayNode
from rclpy.node import Node
from rostest_util import (
    params,
    record_lockstep_run,
    run_module,
    spinning,
    start_module,
    wait_until,
)
from sensor_msgs.msg import JointState

LISTENER = Path(__file__).with_name("depth_listener.py")


@pytest.fixture
def recorded(ros_context, tmp_path):
    folder = tmp_path / "run"
    record_lockstep_run(ros_context, folder, law="slotine_li", duration=0.3)
    return folder


def test_timed_replay_delivers_every_message_in_order(ros_context, recorded):
    got = []
    listener = Node("listener", context=ros_context)
    listener.create_subscription(JointState, "/joint_states", got.append, graph_qos())
    replay = ReplayNode(context=ros_context, parameter_overrides=params(
        bag=str(recorded), rate=4.0, topics=["/joint_states"], wait_for_subscribers=1))
    with spinning(ros_context, replay, listener):
        wait_until(replay.done.done, 30, "the replay to finish")
        wait_until(lambda: len(got) >= 300, 5, "every message")
    assert replay.done.result() == 0
    recorded_states = read_bag(recorded)["/joint_states"]
    assert [stamp_to_ns(m.header.stamp) for m in got] == recorded_states.stamp.tolist()
    assert [list(m.position) for m in got] == recorded_states.field("position").tolist()


def regression(recorded, law):
    controller = start_module(
        "pkg_controllers.controller_node", "-p", f"law:={law}", "-p", "model.M:=2.5",
        "-p", "model.m1:=2.4", "-p", "model.m2:=1.2")
    try:
        return run_module("pkg_mcap.replay_node", "-p", f"bag:={recorded}",
                          "-p", "mode:=lockstep", timeout=120)
    finally:
        controller.terminate()
        controller.wait(timeout=30)


def test_lockstep_regression_same_law_is_identical(ros_domain, recorded):
    proc = regression(recorded, "slotine_li")
    assert proc.returncode == 0, proc.stderr
    assert "300 commands compared, max |dQ| = 0 " in proc.stdout and "identical" in proc.stdout


def test_lockstep_regression_other_law_differs(ros_domain, recorded):
    proc = regression(recorded, "fpt_svd")
    assert proc.returncode == 1
    assert "DIFFERENT" in proc.stdout and "first difference at state 0" in proc.stdout


def test_replay_of_a_missing_bag_exits_2(ros_domain, tmp_path):
    proc = run_module("pkg_mcap.replay_node", "-p", f"bag:={tmp_path / 'none'}", timeout=30)
    assert proc.returncode == 2 and "no such file" in proc.stderr
    assert "Traceback" not in proc.stderr


def test_start_offset_rate_and_clock(ros_context, recorded):
    from rosgraph_msgs.msg import Clock

    bag = read_bag(recorded)["/joint_states"]
    kept = bag.log_time >= bag.log_time[0] + 100_000_000  # the recording's own log times
    got, clock = [], []
    listener = Node("listener", context=ros_context)
    listener.create_subscription(JointState, "/joint_states", got.append, graph_qos())
    listener.create_subscription(Clock, "/clock", clock.append, 10)
    replay = ReplayNode(context=ros_context, parameter_overrides=params(
        bag=str(recorded), rate=2.0, start_offset=0.1, topics=["/joint_states"],
        wait_for_subscribers=1))
    with spinning(ros_context, replay, listener):
        wait_until(replay.done.done, 30, "the replay to finish")
        wait_until(lambda: len(got) >= kept.sum(), 5, "the messages after the offset")
        wait_until(lambda: clock and stamp_to_ns(clock[-1].clock) == int(bag.log_time[-1]), 5,
                   "the last /clock")
    assert [stamp_to_ns(m.header.stamp) for m in got] == bag.stamp[kept].tolist()
    assert 0 < kept.sum() < len(bag)


def test_a_lockstep_bag_replays_one_message_per_period_into_a_depth_10_subscriber(
        ros_context, tmp_path):
    """With sim_clock each message's log time is its own stamp: at rate 1 a lockstep bag
    plays one state per millisecond, and a subscriber of ROS's default depth (10), in a
    process of its own as a user's would be, keeps every one. Stamped with the newest stamp
    of each drain, the same 5 s bag played in bursts and such a subscriber received 957 of
    5,000 (1,997 in this test)."""
    folder = tmp_path / "run"
    record_lockstep_run(ros_context, folder, law="slotine_li", duration=5.0,
                        recorder_params={"sim_clock": True})
    states = read_bag(folder)["/joint_states"]
    assert states.log_time.tolist() == states.stamp.tolist() and len(states) == 5000
    # A gap of 10 ms or more between two arrivals of a 1 kHz stream is a process that did not
    # run for the depth's span: then the machine lost the messages, and the replay is tried
    # again, up to five times in all. CI on machines at a half and a third of their speed: 15
    # of 5,000 lost; then 2 of 5,000 in each of 3 attempts, with gaps of 12-14 ms.
    attempts = []
    for _ in range(5):
        before = machine_jiffies()
        got, gap, paced = replay_into_a_depth_10_listener(folder)
        busy, steal = (100 * share for share in machine_shares(before, machine_jiffies()))
        attempts.append(f"received {len(got)} of 5000, the longest gap {gap} ms; {paced}; "
                        f"the machine busy {busy:.0f} %, stolen by its host {steal:.1f} %")
        if got == states.stamp.tolist() or gap < 10.0:
            break
    assert got == states.stamp.tolist(), "\n".join(attempts)


def machine_jiffies() -> list[int]:
    return [int(v) for v in Path("/proc/stat").read_text().split("\n")[0].split()[1:]]


def machine_shares(before: list[int], after: list[int]) -> tuple[float, float]:
    """The share of the machine's CPU time that was busy, and stolen by a hypervisor."""
    delta = [b - a for a, b in zip(before, after)]
    total = max(1, sum(delta))
    return (total - delta[3] - delta[4]) / total, delta[7] / total  # idle, iowait; steal


def replay_into_a_depth_10_listener(folder) -> tuple[list, float, str]:
    """The stamps depth_listener.py received of ``folder``'s replay at rate 1, the longest
    gap between two of their arrivals (ms) and the replay's own account of its pace."""
    listener = subprocess.Popen([sys.executable, str(LISTENER), "5000"],
                                stdout=subprocess.PIPE, text=True)
    try:
        assert listener.stdout.readline().strip() == "listening"
        replay = run_module("pkg_mcap.replay_node", "-p", f"bag:={folder}", "-p", "rate:=1.0",
                            "-p", "topics:=[/joint_states]", "-p", "wait_for_subscribers:=1")
        assert replay.returncode == 0, replay.stderr
        out, _ = listener.communicate(timeout=60)
    finally:
        if listener.poll() is None:
            listener.kill()
    *stamps, gap_word, gap = out.split()
    assert gap_word == "gap", out[-200:]
    paced = replay.stderr[replay.stderr.index("replay: done"):].splitlines()[0]
    return [int(stamp) for stamp in stamps], float(gap), paced
