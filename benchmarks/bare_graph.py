"""The limit of the graph's message pattern: the same seven topics and the same lockstep
handshake, with pre-serialized bytes and raw subscriptions, and no work at all.

    python -m benchmarks.bare_graph ROLE [ROLE ...] [--steps N]

ROLE is plant, controller, disturbance or recorder; several roles run composed in one process
on one executor (as ``run_experiment.sh --compose`` runs the graph). The plant prints
``steps/s N`` at the end. ROLE ``echo`` is a controller that does nothing but answer each
state with a zero command carrying the state's stamp: beside the real plant node in realtime
it gives the floor of "answered in their period" (``benchmarks.bench_realtime``). A recorder
in its own process runs under SCHED_BATCH, as ``recorder_node`` does; ``--fifo P`` puts the
process under SCHED_FIFO as a node's ``fifo_priority`` does (not used by the benchmarks: the
product does not use it by default).
"""

from __future__ import annotations

import argparse
import time

from pkg_common.messages import graph_qos
from pkg_common.names import (
    CLOCK,
    DISTURBANCE,
    FRICTION,
    INTERNALS,
    JOINT_COMMANDS,
    JOINT_NAMES,
    JOINT_STATES,
    REFERENCE,
)
from pkg_common.runner import batch_scheduling, fifo_scheduling, run_nodes
from pkg_common.wire import JointStateWire, encode_clock, header_stamp_ns
from rclpy.node import Node
from rclpy.task import Future
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

FULL = JointStateWire(JOINT_NAMES, 3, 3, 3).encode(0, (0.0,) * 3, (0.0,) * 3, (0.0,) * 3)
EFFORT = JointStateWire(JOINT_NAMES, 0, 0, 3).encode(0, (), (), (0.0,) * 3)
INTERNAL_VALUES = JointStateWire(("law_x", "a", "b", "c", "d", "e", "f", "g", "h", "i"), 10, 0,
                                 0).encode(0, (0.0,) * 10)


class BarePlant(Node):
    NODE_NAME = "plant"

    def __init__(self, steps: int, peers: int, **kwargs):
        super().__init__(self.NODE_NAME, **kwargs)
        self.steps, self.peers, self.step = steps, peers, 0
        self.done, self.started = Future(), None
        out = graph_qos(transient_local=True)
        self.pub_state = self.create_publisher(JointState, JOINT_STATES, out)
        self.pub_clock = self.create_publisher(Clock, CLOCK, out)
        self.pub_friction = self.create_publisher(JointState, FRICTION, out)
        # As the plant node: step n needs command n and the disturbance for t_n, which came
        # with the answer to state n-1 (the first state is answered twice).
        self.disturbed = peers >= 3
        self.command, self.disturbances = False, 0
        self.create_subscription(JointState, JOINT_COMMANDS, self.on_command, graph_qos(),
                                 raw=True)
        self.create_subscription(JointState, DISTURBANCE, self.on_disturbance, graph_qos(),
                                 raw=True)
        self.create_timer(0.05, self.on_timer)

    def on_timer(self):
        if self.started is None and self.pub_state.get_subscription_count() >= self.peers:
            self.started = time.perf_counter()
            self.publish()

    def publish(self):
        self.pub_state.publish(FULL)
        self.pub_clock.publish(encode_clock(self.step))

    def on_command(self, data):
        if self.started is not None:
            self.command = True
            self.try_step()

    def on_disturbance(self, data):
        if self.started is not None:
            self.disturbances += 1
            self.try_step()

    def try_step(self):
        if not self.command or (self.disturbed and self.disturbances <= self.step):
            return
        self.command = False
        self.step += 1
        if self.step >= self.steps:
            rate = self.steps / (time.perf_counter() - self.started)
            print(f"steps/s {rate:.0f}", flush=True)
            self.done.set_result(0)
            return
        self.publish()
        self.pub_friction.publish(FULL)


class BareController(Node):
    NODE_NAME = "controller"

    def __init__(self, **kwargs):
        super().__init__(self.NODE_NAME, **kwargs)
        out = graph_qos(transient_local=True)
        self.pubs = [self.create_publisher(JointState, t, out)
                     for t in (JOINT_COMMANDS, REFERENCE, INTERNALS)]
        self.create_subscription(JointState, JOINT_STATES, self.on_state, graph_qos(), raw=True)

    def on_state(self, data):
        command, reference, internals = self.pubs
        command.publish(EFFORT)
        reference.publish(FULL)
        internals.publish(INTERNAL_VALUES)


class EchoController(Node):
    NODE_NAME = "controller"

    def __init__(self, **kwargs):
        super().__init__(self.NODE_NAME, **kwargs)
        self.wire = JointStateWire(JOINT_NAMES, 0, 0, 3)
        self.pub = self.create_publisher(JointState, JOINT_COMMANDS,
                                         graph_qos(transient_local=True))
        self.create_subscription(JointState, JOINT_STATES, self.on_state, graph_qos(), raw=True)

    def on_state(self, data):
        self.pub.publish(self.wire.encode(header_stamp_ns(data), (), (), (0.0, 0.0, 0.0)))


class BareDisturbance(Node):
    NODE_NAME = "disturbance"

    def __init__(self, **kwargs):
        super().__init__(self.NODE_NAME, **kwargs)
        self.pub = self.create_publisher(JointState, DISTURBANCE, graph_qos(transient_local=True))
        self.first = True
        self.create_subscription(JointState, JOINT_STATES, self.on_state, graph_qos(), raw=True)

    def on_state(self, data):
        if self.first:  # its own, as the disturbance node answers the first state
            self.first = False
            self.pub.publish(EFFORT)
        self.pub.publish(EFFORT)  # the next step's


class BareRecorder(Node):
    NODE_NAME = "recorder"

    def __init__(self, **kwargs):
        super().__init__(self.NODE_NAME, **kwargs)
        self.count = 0
        # As recorder_node: subscriptions of a node no executor spins (their callback is
        # never called), polled every 20 ms.
        self.reader = Node("recorder_reader", context=self.context)
        qos = graph_qos(10000, transient_local=True)
        self.subs = [self.reader.create_subscription(JointState, topic, print, qos, raw=True)
                     for topic in (JOINT_STATES, JOINT_COMMANDS, FRICTION, DISTURBANCE,
                                   REFERENCE, INTERNALS)]
        self.subs.append(self.reader.create_subscription(Clock, CLOCK, print, qos, raw=True))
        self.create_timer(0.02, self.drain)

    def drain(self):
        for sub in self.subs:
            while True:
                with sub.handle:
                    result = sub.handle.take_message(sub.msg_type, sub.raw)
                if result is None or result[0] is None:
                    break
                self.count += 1


def main(argv=None) -> int:
    parser = argparse.ArgumentParser()
    parser.add_argument("roles", nargs="+", choices=("plant", "controller", "disturbance",
                                                      "recorder", "echo"))
    parser.add_argument("--steps", type=int, default=5000)
    parser.add_argument("--peers", type=int, default=3, help="subscribers the plant waits for")
    parser.add_argument("--fifo", type=int, default=0,
                        help="SCHED_FIFO priority of the process, as fifo_priority gives")
    args = parser.parse_args(argv)
    classes = {"controller": BareController, "disturbance": BareDisturbance,
               "recorder": BareRecorder, "echo": EchoController}
    factories = []
    for role in args.roles:
        if role == "plant":
            def plant(context, steps=args.steps, peers=args.peers):
                return BarePlant(steps, peers, context=context)
            plant.NODE_NAME = "plant"
            factories.append(plant)
        else:
            factories.append(classes[role])
    # Set before rclpy starts a thread: every thread inherits it from this one.
    if args.roles == ["recorder"]:  # in its own process, as recorder_node runs it
        batch_scheduling()
    if args.fifo:
        fifo_scheduling(args.fifo)
    return run_nodes(factories, args=[])


if __name__ == "__main__":
    raise SystemExit(main())
