"""recorder_node: writes every topic (or ``topics``) of the graph to a rosbag2 MCAP bag.

Raw subscriptions, polled: every ``drain_period`` (20 ms) the recorder takes all that the
middleware holds for it, and the CDR bytes go into the file as they are, never re-encoded
(polled, not a callback per message: docs/decisions.md). The subscriptions belong to a
second node that no executor spins, so that only the drain takes from them; their sample-lost
events are handed to the recorder node itself. Topics are
subscribed as their publishers appear, with the durability they offer. The lab's nodes all
offer transient-local (keep-last 10,000), so what they sent while matching was still under way
is delivered too: nothing is missed at the start of a run. Chunks are closed every
``flush_period`` of wall time, so a killed recorder keeps all but the last second.
SIGINT/SIGTERM finish the file properly. Messages the middleware reports lost (a publisher
dropped them from its history before they reached us) are logged as errors per topic, and the
recorder then exits with EXIT_FAILURE. In a process of its own the recorder runs under
SCHED_BATCH (``batch_scheduling``, :func:`pkg_common.runner.batch_scheduling`): it observes
the graph and should not slow the lockstep round trip down.

log_time is the time of receipt, or with ``sim_clock:=true`` the message's own stamp
(:class:`pkg_mcap.recording.LogTimes`; one log time per message, not per drain:
docs/decisions.md).
"""

from __future__ import annotations

import time
from datetime import datetime
from pathlib import Path

from pkg_common.messages import matching_qos
from pkg_common.names import JOINT_STATES, PARAMETER_EVENTS
from pkg_common.parameters import declare
from pkg_common.process_state import cpu_wait_s
from pkg_common.runner import EXIT_FAILURE, EXIT_OK, batch_scheduling, run_node, stall_line
from pkg_common.validation import ParameterError
from rclpy.clock import Clock, ClockType
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, ReliabilityPolicy
from rclpy.task import Future

from . import recording
from .bag_writer import BagWriter, qos_dict
from .graph_provenance import NODES, GraphProvenance
from .msgdefs import DefinitionError, has_header

SKIPPED = {"/rosout", "/parameter_events"}
# The readers' limits (docs/decisions.md, "The recorder's limits"):
RECORDER_DEPTH = 20000  # messages a topic's reader holds: twice a publisher's history
DRAIN_PERIOD_MAX = 0.1  # [s] a drain before a reader is full at the fastest topic's rate
STALL = 1.0  # [s] between two drains: the recorder did not run


def parameters() -> dict:
    """The node's parameters and their defaults (docs/parameters.md is generated from it)."""
    return {"output": "", "topics": [""], "compression": "zstd", "flush_period": 1.0,
            "discovery_period": 0.05, "chunk_size": 4 * 1024 * 1024, "sim_clock": False,
            "drain_period": 0.02, "batch_scheduling": True, "max_publishers": 0,
            "max_bag_size": 0, "max_bag_duration": 0.0, "provenance_file": "", "scenario": ""}


class RecorderNode(Node):
    NODE_NAME = "recorder"

    def __init__(self, **kwargs):
        super().__init__(self.NODE_NAME, **kwargs)
        v = declare(self, parameters())  # nothing live: every one read-only
        recording.check_parameters(v, DRAIN_PERIOD_MAX, RECORDER_DEPTH)
        output = v["output"] or datetime.now().strftime("rosbag2_%Y_%m_%d-%H_%M_%S")
        self.wanted = {t for t in v["topics"] if t}
        custom = recording.read_provenance(v["provenance_file"])
        try:
            self.bag = BagWriter(Path(output), compression=v["compression"],
                                 chunk_size=v["chunk_size"], max_bag_size=v["max_bag_size"],
                                 max_bag_duration=v["max_bag_duration"], custom_data=custom)
        except (FileExistsError, OSError) as err:
            raise ParameterError("output", output, str(err)) from None
        self.subscriptions_by_topic = {}
        # never added to an executor: its subscriptions are only taken from by drain()
        self._reader = Node(f"{self.get_name()}_reader", context=self.context)
        self.lost: dict[str, int] = {}  # topic -> messages the middleware reported lost
        self.sequences: dict[str, recording.SequenceCheck] = {}
        self.exit_code = EXIT_OK  # run_node's, after the shutdown hook
        self.done = Future()  # completed only when the recorder cannot go on (a full disk)
        self._write_error: OSError | None = None
        self._durable = 0  # messages on disk as of the last successful flush
        self._last_drain = None  # monotonic time of the last drain
        self._cpu_wait = 0.0  # [s] this thread's run-queue wait then (process_state)
        self.stalls: list[float] = []  # [s] each time the recorder did not run for long
        # A recorded topic with more publishers than this is a mixed bag (another graph or a
        # stranger in the domain): named once, and the recorder fails. 0 = any number.
        self._max_publishers = v["max_publishers"]
        self._crowded: set[str] = set()
        self._times = recording.LogTimes(v["sim_clock"])
        # no provenance file: the nodes were started by hand; ask them (graph_provenance)
        self._graph = None if custom else GraphProvenance(self, self._provenance_read,
                                                          scenario=v["scenario"])
        wall = Clock(clock_type=ClockType.STEADY_TIME)
        self._discovery = self.create_timer(v["discovery_period"], self._discover, clock=wall)
        self._write_timers = [self.create_timer(v["flush_period"], self._flush, clock=wall),
                        self.create_timer(v["drain_period"], self._drain_safely, clock=wall)]
        if self._max_publishers:  # four times a second, not every drain (every 2 ms in realtime)
            self.create_timer(0.25, self._check_publishers, clock=wall)
        self._discover()
        self.batch_scheduling = v["batch_scheduling"]
        self.get_logger().info(f"recorder: writing {self.bag.folder}")

    def _subscribe(self, topic: str, type_name: str, offered: list) -> None:
        try:
            cls = recording.message_class(type_name)
            self.bag.add_topic(topic, type_name, offered)
            self._times.headers[topic] = has_header(type_name)
        except (ImportError, AttributeError, DefinitionError, ValueError) as err:
            self.get_logger().warn(f"cannot record {topic} ({type_name}): {err}",
                                   throttle_duration_sec=10.0)
            return
        sub = self._reader.create_subscription(  # a deep history absorbs bursts
            cls, topic, lambda data: None, matching_qos(offered, RECORDER_DEPTH), raw=True,
            # the callback is never called: drain() takes
            event_callbacks=SubscriptionEventCallbacks(
                message_lost=lambda info, topic=topic: self._on_lost(topic, info)))
        for handler in sub.event_handlers:  # the lost events run on the spun node
            self._reader.remove_waitable(handler)
            self.add_waitable(handler)
        self.sequences[topic] = recording.SequenceCheck()
        if topic == PARAMETER_EVENTS:  # every node publishes there, volatile: not checked
            self.sequences[topic].several = True
        self.subscriptions_by_topic[topic] = sub

    def _on_lost(self, topic: str, info) -> None:
        """The middleware reports messages that will never arrive (the publisher's history
        dropped them before they reached us): the bag lacks them. Said at once for each
        topic, totalled at shutdown, and the recorder then exits with EXIT_FAILURE."""
        first = topic not in self.lost
        # The running total, not the sum of the changes: Fast DDS's changes are not reliable
        # (docs/decisions.md)
        self.lost[topic] = max(self.lost.get(topic, 0), info.total_count)
        self.exit_code = EXIT_FAILURE
        if first:
            self.get_logger().error(f"recorder: messages on {topic} lost before they reached "
                                    "the recorder (it fell behind the publisher's history); "
                                    "the bag lacks them")

    def _discover(self) -> None:
        for topic, types in self.get_topic_names_and_types():
            if topic in self.subscriptions_by_topic or not types:
                continue
            if self.wanted and topic not in self.wanted:
                continue
            if not self.wanted and topic in SKIPPED:
                continue
            offered = [qos_dict(p.qos_profile.reliability == ReliabilityPolicy.RELIABLE,
                                p.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL,
                                p.qos_profile.depth)
                       for p in self.get_publishers_info_by_topic(topic)]
            if offered:
                self._subscribe(topic, types[0], offered)
        if self.wanted and self.wanted <= self.subscriptions_by_topic.keys():
            # every topic asked for is subscribed; later publishers match by themselves, and the
            # graph is no longer queried (it cost the composed run: docs/decisions.md)
            self._discovery.cancel()

    def _on_message(self, topic: str, data: bytes, received_ns: int) -> None:
        """Write one message, stamped by :class:`LogTimes`."""
        log_time, publish_time = self._times.of(topic, data, received_ns)
        self.bag.write(topic, data, log_time, publish_time)
        if self._graph is not None and topic == JOINT_STATES:  # the run has begun
            self._graph.run_began()

    def _provenance_read(self, custom_data: dict, missing: list) -> None:
        try:
            self.bag.set_custom_data(custom_data)
        except OSError as err:
            return self._cannot_write(err)
        self.get_logger().info("recorder: provenance read from the nodes' parameters ("
                               + ", ".join(n for n in NODES if n not in missing) + ")"
                               + (f"; no answer from {', '.join(missing)}" if missing else ""))

    def _take_all(self, topic: str, sub) -> int:
        """Take every message waiting on ``sub``."""
        return recording.take_all(sub, self.sequences[topic], lambda data, received_ns:
                                  self._on_message(topic, data, received_ns))

    def drain(self) -> int:
        """Take what the middleware holds for us (every drain_period, and at shutdown);
        returns how many were taken."""
        return sum(self._take_all(t, s) for t, s in self.subscriptions_by_topic.items())

    def _check_publishers(self) -> None:
        for topic, sub in self.subscriptions_by_topic.items():
            if topic in self._crowded or topic == PARAMETER_EVENTS or \
                    sub.get_publisher_count() <= self._max_publishers:  # every node has one
                continue
            self._crowded.add(topic)
            self.exit_code = EXIT_FAILURE
            names = ", ".join(f"'{i.node_namespace.rstrip('/')}/{i.node_name}'"
                              for i in self.get_publishers_info_by_topic(topic))
            self.get_logger().error(
                f"recorder: {topic} has {sub.get_publisher_count()} publishers ({names}), more "
                f"than the graph's {self._max_publishers}: the bag mixes their messages")

    def _drain_safely(self) -> None:
        now, cpu_wait = time.monotonic(), cpu_wait_s()
        if self._last_drain is not None and now - self._last_drain > STALL:
            self._stalled(now - self._last_drain, cpu_wait - self._cpu_wait)
        self._last_drain, self._cpu_wait = now, cpu_wait
        try:
            self.drain()
        except OSError as err:
            self._cannot_write(err)

    def _stalled(self, gap: float, cpu_wait: float) -> None:
        """The recorder did not run for ``gap`` s, ``cpu_wait`` of them waiting for a CPU:
        said at once and counted, so that the run's verdict names the recorder
        (pkg_bringup.verdict)."""
        self.stalls.append(gap)
        self.get_logger().warn(stall_line("recorder", gap, cpu_wait) + "; messages the "
                               "writers no longer held are lost and named at the end")

    def _flush(self) -> None:
        try:
            self.bag.flush()
            self._durable = sum(t.count for t in self.bag.topics.values())
        except OSError as err:
            self._cannot_write(err)

    def _cannot_write(self, err: OSError) -> None:
        """The disk is full (or gone): stop writing, say so in one line, and fail."""
        if self._write_error is not None:
            return
        self._write_error = err
        for timer in self._write_timers:
            timer.cancel()
        taken = sum(t.count for t in self.bag.topics.values())
        self.get_logger().error(recording.cannot_write_line(err, self.bag.folder, taken,
                                                            self._durable))
        self.exit_code = EXIT_FAILURE
        if not self.done.done():
            self.done.set_result(EXIT_FAILURE)

    def destroy_node(self) -> None:
        for sub in self.subscriptions_by_topic.values():
            for handler in sub.event_handlers:  # back to their own node, which destroys them
                self.remove_waitable(handler)
                self._reader.add_waitable(handler)
        self._reader.destroy_node()
        super().destroy_node()

    def shutdown_hook(self) -> None:
        if self._write_error is not None:
            return  # said at once; closing would only fail again
        started = time.monotonic()
        if self._graph is not None:
            self._graph.finish()  # what the nodes answered, before the bag is closed
        if self._max_publishers:
            self._check_publishers()  # a publisher that came after the last check
        try:
            drained = self.drain()
            meta = self.bag.close()
        except OSError as err:
            return self._cannot_write(err)
        counts = {t["topic_metadata"]["name"]: t["message_count"]
                  for t in meta["rosbag2_bagfile_information"]["topics_with_message_count"]}
        self.get_logger().info(f"recorder: closed {self.bag.folder} in "
                               f"{time.monotonic() - started:.2f} s ({drained} taken at "
                               f"shutdown); messages per topic: {counts}")
        if self.lost:
            self.get_logger().error(f"recorder: the bag lacks {sum(self.lost.values())} "
                                    f"message(s) the middleware reported lost: {self.lost}")
        skipped = {t: c.missing for t, c in self.sequences.items() if c.missing}
        if skipped:
            self.exit_code = EXIT_FAILURE
            self.get_logger().error(
                f"recorder: the bag lacks {sum(skipped.values())} message(s) whose publication "
                f"sequence numbers were skipped: {skipped}")


def own_process(context) -> RecorderNode:
    """The recorder as the only node of its process: SCHED_BATCH unless told otherwise."""
    node = RecorderNode(context=context)
    if node.batch_scheduling:
        problem = batch_scheduling()
        if problem is not None:
            node.get_logger().warn(f"recorder: keeps the default scheduling ({problem})")
    return node


own_process.NODE_NAME = RecorderNode.NODE_NAME


def main(args=None):
    raise SystemExit(run_node(own_process, args))


if __name__ == "__main__":
    main()
