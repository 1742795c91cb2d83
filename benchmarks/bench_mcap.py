"""Recorder throughput without loss (target >= 20,000 messages/s) and the analysis of a 20 s
run (target <= 2 s), measured in one run."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import rclpy
from pkg_controllers.closed_loop import run_closed_loop
from pkg_controllers.laws import ControllerConfig, make_law
from pkg_mcap.analyze import analyse
from pkg_mcap.bag_writer import BagWriter
from pkg_mcap.reader import read_bag
from pkg_plant.params import JOINT_NAMES, ROUGH_MODEL, PlantConfig
from pkg_plant.ros_io import graph_qos, joint_state, ns_to_stamp
from pkg_plant.stepper import PlantState, PlantStepper
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.serialization import serialize_message
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState


def recorder_throughput(n: int = 40000, batch: int = 500) -> tuple[float, int]:
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp) / "bag"
        proc = subprocess.Popen([sys.executable, "-m", "pkg_mcap.recorder_node", "--ros-args",
                                 "-p", f"output:={folder}", "-p", "topics:=[/bench]"],
                                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        context = rclpy.Context()
        rclpy.init(context=context)
        node = Node("bench_talker", context=context)
        pub = node.create_publisher(JointState, "/bench", graph_qos())
        deadline = time.monotonic() + 30
        while pub.get_subscription_count() < 1 and time.monotonic() < deadline:
            rclpy.spin_once(node, timeout_sec=0.05)
        msgs = [joint_state(i * 1000, JOINT_NAMES, (i, 0, 0), (0, 0, 0), (0, 0, 0))
                for i in range(batch)]
        t0 = time.perf_counter()
        for _ in range(n // batch):
            for m in msgs:
                pub.publish(m)
            pub.wait_for_all_acked(Duration(seconds=10))  # flow control: never overrun
        rate = n / (time.perf_counter() - t0)
        node.destroy_node()
        rclpy.try_shutdown(context=context)
        proc.send_signal(signal.SIGINT)
        proc.wait(timeout=60)
        return rate, len(read_bag(folder)["/bench"])


def synthetic_run(folder: Path, duration: float = 20.0) -> None:
    """A 20 s bag of the graph's topics, written from the in-process loop."""
    r = run_closed_loop(PlantStepper(PlantConfig(friction_enabled=True)),
                        make_law(ControllerConfig(law="fpt_svd", estimate=ROUGH_MODEL)),
                        PlantState.make((0.6, -0.4, 0.0)), duration)
    w = BagWriter(folder)
    for topic in ("/joint_states", "/joint_commands", "/plant/friction", "/disturbance",
                  "/controller/reference", "/controller/internals"):
        w.add_topic(topic, "sensor_msgs/msg/JointState")
    w.add_topic("/clock", "rosgraph_msgs/msg/Clock")
    names = ["law_fpt_svd", *r.internals]
    for n in range(len(r.t)):
        t = n * 1_000_000
        w.write("/joint_states", serialize_message(joint_state(t, JOINT_NAMES, r.q[n], r.qd[n],
                                                               r.effort[n])), t, t)
        w.write("/joint_commands", serialize_message(joint_state(t, JOINT_NAMES, (), (),
                                                                 r.effort[n])), t, t)
        w.write("/plant/friction", serialize_message(joint_state(
            t, JOINT_NAMES, r.bristle_state[n], (), r.friction[n])), t, t)
        w.write("/disturbance", serialize_message(joint_state(t, JOINT_NAMES, (), (),
                                                              r.disturbance[n])), t, t)
        w.write("/controller/reference", serialize_message(joint_state(
            t, JOINT_NAMES, r.q_nominal[n], r.qd_nominal[n], (0, 0, 0))), t, t)
        w.write("/controller/internals", serialize_message(joint_state(
            t, names, [1.0, *(v[n] for v in r.internals.values())])), t, t)
        w.write("/clock", serialize_message(Clock(clock=ns_to_stamp(t))), t)
    w.close()


def main() -> None:
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    rate, count = recorder_throughput()
    print(f"recorder: {rate:,.0f} messages/s with flow control, {count} of 40000 in the bag "
          f"({'no loss' if count == 40000 else 'LOSS'}); target >= 20,000/s: ratio "
          f"{rate / 20000:.2f}")
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp) / "run20"
        synthetic_run(folder)
        t0 = time.perf_counter()
        analyse([folder], Path(tmp) / "out", make_figures=False, log=lambda m: None)
        tables = time.perf_counter() - t0
        t0 = time.perf_counter()
        analyse([folder], Path(tmp) / "out2", make_figures=True, log=lambda m: None)
        full = time.perf_counter() - t0
    print(f"analysis of a 20 s run (140,000 messages): metrics {tables:.2f} s (target <= 2 s: "
          f"ratio {2 / tables:.2f}); with the four figures {full:.2f} s")


if __name__ == "__main__":
    main()
