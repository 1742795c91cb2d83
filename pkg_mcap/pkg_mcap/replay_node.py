"""replay_node: publishes a bag back, or replays its states to a controller in lockstep.

``mode:=timed`` (default): every recorded message (of ``topics``) at its recorded time, scaled
by ``rate``, from ``start_offset`` s into the bag; ``loop`` repeats; with ``publish_clock`` the
recorded log time goes out on /clock (the bag's own /clock is then not replayed).

``mode:=lockstep`` is a regression test of a controller: each recorded /joint_states goes out
alone, the node waits for the /joint_commands with its stamp and compares it with the recorded
one. It prints the largest difference and exits 1 when it exceeds ``tolerance``.
"""

from __future__ import annotations

import time

import numpy as np
from pkg_plant.params import ParameterError
from pkg_plant.ros_io import (
    EXIT_FAILURE,
    EXIT_OK,
    declare,
    graph_qos,
    ns_to_stamp,
    refuse,
    run_node,
    stamp_to_ns,
)
from rclpy.clock import Clock as RosClock
from rclpy.clock import ClockType
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.task import Future
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

from .reader import BagError, read_bag, read_raw
from .recorder_node import message_class

MODES = ("timed", "lockstep")


class ReplayNode(Node):
    NODE_NAME = "replay"

    def __init__(self, **kwargs):
        super().__init__(self.NODE_NAME, **kwargs)
        v = self.values = declare(self, {
            "bag": "", "rate": 1.0, "loop": False, "topics": [""], "start_offset": 0.0,
            "publish_clock": True, "mode": "timed", "tolerance": 0.0, "timeout": 5.0,
            "wait_for_subscribers": 0})
        self.add_on_set_parameters_callback(lambda p: refuse("replay parameters are fixed"))
        if not v["bag"]:
            raise ParameterError("bag", v["bag"], "a bag folder or .mcap file is required")
        if v["mode"] not in MODES:
            raise ParameterError("mode", v["mode"], "must be one of " + ", ".join(MODES))
        if not v["rate"] > 0:
            raise ParameterError("rate", v["rate"], "must be > 0")
        if v["start_offset"] < 0 or v["timeout"] <= 0:
            raise ParameterError("start_offset", v["start_offset"], "must be >= 0")
        self.done = Future()
        self.published = 0
        wall = RosClock(clock_type=ClockType.STEADY_TIME)
        try:
            if v["mode"] == "timed":
                self._setup_timed(v)
            else:
                self._setup_lockstep(v)
        except BagError as err:
            raise ParameterError("bag", v["bag"], str(err)) from None
        self.timer = self.create_timer(0.001, self._tick, clock=wall)

    # ---- timed ------------------------------------------------------------------------------
    def _setup_timed(self, v) -> None:
        topics = [t for t in v["topics"] if t]
        messages, truncated = read_raw(v["bag"], topics or None)
        if truncated:
            self.get_logger().warn(f"{v['bag']} is truncated: replaying its complete part")
        if v["publish_clock"]:
            messages = [m for m in messages if m.topic != "/clock"]
        if not messages:
            raise ParameterError("bag", v["bag"], "no messages to replay (topics: "
                                 f"{topics or 'all'})")
        first = messages[0].log_time + round(v["start_offset"] * 1e9)
        self.messages = [m for m in messages if m.log_time >= first]
        self.bag_start = first
        self.pubs = {}
        for m in self.messages:
            if m.topic not in self.pubs:
                self.pubs[m.topic] = self.create_publisher(
                    message_class(m.type), m.topic, graph_qos(transient_local=m.transient_local))
        self.clock_pub = self.create_publisher(Clock, "/clock", 10) if v["publish_clock"] \
            else None
        self.index, self.play_start = 0, None
        self.get_logger().info(f"replay: {len(self.messages)} messages on {len(self.pubs)} "
                               f"topics from {v['bag']} at rate {v['rate']}")

    def _tick(self) -> None:
        if self.done.done():
            return
        if self.values["mode"] == "lockstep":
            return self._lockstep_tick()
        if self.play_start is None:
            need = self.values["wait_for_subscribers"]
            if any(p.get_subscription_count() < need for p in self.pubs.values()):
                return
            self.play_start = time.monotonic()
        elapsed_ns = (time.monotonic() - self.play_start) * 1e9 * self.values["rate"]
        due = self.bag_start + elapsed_ns
        last = None
        while self.index < len(self.messages) and self.messages[self.index].log_time <= due:
            m = self.messages[self.index]
            self.pubs[m.topic].publish(m.data)  # the recorded CDR bytes, as they are
            self.index += 1
            self.published += 1
            last = m.log_time
        if last is not None and self.clock_pub is not None:
            self.clock_pub.publish(Clock(clock=ns_to_stamp(last)))
        if self.index >= len(self.messages):
            if self.values["loop"]:
                self.index, self.play_start = 0, time.monotonic()
            else:
                for pub in [*self.pubs.values(), self.clock_pub]:
                    if pub is not None:
                        pub.wait_for_all_acked(Duration(seconds=2))
                self.get_logger().info(f"replay: done, {self.published} messages published")
                self.done.set_result(EXIT_OK)

    # ---- lockstep regression ---------------------------------------------------------------
    def _setup_lockstep(self, v) -> None:
        bag = read_bag(v["bag"], ["/joint_states", "/joint_commands"])
        raw, _ = read_raw(v["bag"], ["/joint_states"])
        if not raw or "/joint_commands" not in bag.topics:
            raise ParameterError("bag", v["bag"], "lockstep replay needs /joint_states and "
                                 "/joint_commands")
        commands = bag["/joint_commands"]
        self.recorded = dict(zip(commands.stamp.tolist(), commands.field("effort")))
        self.states = raw
        self.pub_state = self.create_publisher(JointState, "/joint_states", graph_qos())
        self.create_subscription(JointState, "/joint_commands", self._on_command, graph_qos())
        self.index, self.sent_at, self.worst, self.compared = 0, None, 0.0, 0
        self.first_difference = None
        self.get_logger().info(f"replay: lockstep regression over {len(raw)} states")

    def _send(self) -> None:
        self.pub_state.publish(self.states[self.index].data)
        self.sent_at = time.monotonic()

    def _lockstep_tick(self) -> None:
        if self.sent_at is None:
            if self.pub_state.get_subscription_count() >= 1:
                self._send()
            return
        waited = time.monotonic() - self.sent_at
        if waited > self.values["timeout"]:
            self.get_logger().error(f"replay: no /joint_commands for state {self.index} within "
                                    f"{self.values['timeout']} s")
            self.done.set_result(EXIT_FAILURE)
        elif waited > 0.2:
            self._send()  # lost before discovery completed; the controller answers repeats

    def _on_command(self, msg: JointState) -> None:
        if self.done.done() or self.sent_at is None:
            return
        from .cdr import stamp_ns

        expected_stamp = stamp_ns(self.states[self.index].data)
        if stamp_to_ns(msg.header.stamp) != expected_stamp:
            return
        recorded = self.recorded.get(expected_stamp)
        if recorded is not None:
            diff = float(np.max(np.abs(np.asarray(msg.effort) - recorded)))
            if diff > 0 and self.first_difference is None:
                self.first_difference = (self.index, expected_stamp / 1e9, diff)
            self.worst = max(self.worst, diff)
            self.compared += 1
        self.index += 1
        if self.index < len(self.states):
            self._send()
            return
        ok = self.worst <= self.values["tolerance"]
        where = "" if self.first_difference is None else (
            f"; first difference at state {self.first_difference[0]} "
            f"(t={self.first_difference[1]:.3f} s)")
        report = (f"regression: {self.compared} commands compared, max |dQ| = {self.worst:.6g} "
                  f"(tolerance {self.values['tolerance']}){where}: "
                  f"{'identical' if self.worst == 0 else 'DIFFERENT'}")
        print(report, flush=True)
        (self.get_logger().info if ok else self.get_logger().error)(report)
        self.done.set_result(EXIT_OK if ok else EXIT_FAILURE)


def main(args=None):
    raise SystemExit(run_node(ReplayNode, args))


if __name__ == "__main__":
    main()
