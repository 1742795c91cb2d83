"""Lockstep speed of the full graph with recording, beside the bare rclpy round-trip rate
measured in the same run (the limit: one state/command round trip per step), for the default
executor and the EventsExecutor. Targets: >= 2x real time, and >= 0.75 of the limit."""

from __future__ import annotations

import os
import re
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import rclpy
from pkg_bringup.experiment import run_experiment
from pkg_common.messages import graph_qos, joint_state
from pkg_common.runner import make_executor
from rclpy.node import Node
from sensor_msgs.msg import JointState


def round_trip_rate(executor: str, n: int = 3000) -> float:
    env = {**os.environ, "LAB_EXECUTOR": executor}
    echo = subprocess.Popen([sys.executable, "-m", "benchmarks.echo_node"], env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    os.environ["LAB_EXECUTOR"] = executor
    context = rclpy.Context()
    rclpy.init(context=context)
    node = Node("pinger", context=context)
    got = threading.Event()
    node.create_subscription(JointState, "/bench/pong", lambda m: got.set(), graph_qos())
    pub = node.create_publisher(JointState, "/bench/ping", graph_qos())
    ex = make_executor(context)
    ex.add_node(node)
    try:
        deadline = time.monotonic() + 30
        while pub.get_subscription_count() < 1 or node.count_publishers("/bench/pong") < 1:
            ex.spin_once(timeout_sec=0.05)
            if time.monotonic() > deadline:
                raise RuntimeError("echo node not found")
        msg = joint_state(0, ("a", "b", "c"), (0, 0, 0), (0, 0, 0), (0, 0, 0))
        for _ in range(50):  # warm up; also completes discovery both ways
            got.clear()
            pub.publish(msg)
            while not got.is_set():
                ex.spin_once(timeout_sec=0.5)
        t0 = time.perf_counter()
        for _ in range(n):
            got.clear()
            pub.publish(msg)
            while not got.is_set():
                ex.spin_once(timeout_sec=0.5)
        return n / (time.perf_counter() - t0)
    finally:
        echo.terminate()
        echo.wait(timeout=10)
        node.destroy_node()
        rclpy.try_shutdown(context=context)


def graph_speed(executor: str, duration: float = 5.0) -> float:
    os.environ["LAB_EXECUTOR"] = executor
    with tempfile.TemporaryDirectory() as tmp:
        result = run_experiment("friction_disturbance", "fpt_svd", "lockstep", duration,
                                Path(tmp) / "run", log=lambda m: None)
        if result.code != 0:
            raise RuntimeError(f"graph run failed: {result.failed}")
        log = (Path(tmp) / "run" / "logs" / "plant.log").read_text()
    return float(re.search(r"\(([\d.]+)x real time\)", log).group(1))


def plant_and_controller_speed(executor: str, duration: float = 5.0) -> float:
    """The same handshake without recorder and disturbance: what the two cores give the
    critical path alone."""
    env = {**os.environ, "LAB_EXECUTOR": executor}
    controller = subprocess.Popen([sys.executable, "-m", "pkg_controllers.controller_node",
                                   "--ros-args", "-p", "law:=fpt_svd"], env=env,
                                  stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        plant = subprocess.run([sys.executable, "-m", "pkg_plant.plant_node", "--ros-args",
                                "-p", f"duration:={duration}", "-p", "friction:=true"],
                               env=env, capture_output=True, text=True, timeout=300)
    finally:
        controller.terminate()
        controller.wait(timeout=30)
    return float(re.search(r"\(([\d.]+)x real time\)", plant.stderr + plant.stdout).group(1))


def main() -> None:
    for executor in ("single", "events"):
        limit_steps = round_trip_rate(executor)
        limit = limit_steps * 1e-3  # simulated seconds per wall second at dt = 1 ms
        pair = plant_and_controller_speed(executor)
        speed = graph_speed(executor)
        print(f"executor {executor:6s}: bare round trip {limit_steps:,.0f}/s = {limit:.2f}x real "
              f"time at dt=1 ms; plant + controller alone {pair:.2f}x (ratio to the limit "
              f"{pair / limit:.2f}); full graph with recording {speed:.2f}x real time; "
              f"ratio to the limit {speed / limit:.2f} (target >= 0.75); "
              f"ratio to 2x real time {speed / 2:.2f}")


if __name__ == "__main__":
    main()
