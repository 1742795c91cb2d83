"""Round trip of one JointState: publish on /bench/ping, wait for benchmarks.echo_node's answer
on /bench/pong, COUNT times one after the other (the lockstep pattern), on the executor the
nodes use; prints 'round trip median_us p99_us' over the COUNT after a warm-up of WARMUP.

    python -m benchmarks.ping COUNT
"""

from __future__ import annotations

import sys
import time

import numpy as np
from pkg_common.messages import graph_qos
from pkg_common.names import JOINT_NAMES
from pkg_common.runner import make_executor, set_default_environment

WARMUP = 200


def main(count: int) -> None:
    set_default_environment()
    import rclpy
    from rclpy.task import Future
    from sensor_msgs.msg import JointState

    context = rclpy.Context()
    rclpy.init(context=context)
    node = rclpy.create_node("ping", context=context)
    pending = [Future()]
    node.create_subscription(JointState, "/bench/pong",
                             lambda _: pending[0].done() or pending[0].set_result(True),
                             graph_qos())
    pub = node.create_publisher(JointState, "/bench/ping", graph_qos())
    executor = make_executor(context)
    executor.add_node(node)
    msg = JointState(name=list(JOINT_NAMES), position=[0.0] * 3, velocity=[0.0] * 3,
                     effort=[0.0] * 3)

    def trip(timeout: float) -> bool:
        pending[0] = Future()
        pub.publish(msg)
        executor.spin_until_future_complete(pending[0], timeout_sec=timeout)
        return pending[0].done()

    deadline = time.monotonic() + 30
    while not trip(0.1):  # discovery, and both directions matched
        if time.monotonic() > deadline:
            raise SystemExit("ping: no answer from benchmarks.echo_node within 30 s")
    executor.spin_until_future_complete(Future(), timeout_sec=0.3)  # late answers of the loop
    trips = []
    for _ in range(WARMUP + count):
        start = time.perf_counter_ns()
        if not trip(5.0):
            raise SystemExit("ping: an answer was lost (5 s)")
        trips.append(time.perf_counter_ns() - start)
    us = np.array(trips[WARMUP:]) / 1e3
    print(f"round trip {np.median(us):.1f} {np.percentile(us, 99):.1f}", flush=True)
    node.destroy_node()
    rclpy.try_shutdown(context=context)


if __name__ == "__main__":
    main(int(sys.argv[1]))
