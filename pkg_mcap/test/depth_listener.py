"""A subscriber of ROS's default depth (10) on /joint_states, in a process of its own; prints
the stamps it received (one per line) once COUNT arrived or nothing came for 3 s, then the
longest gap between two arrivals in ms (a last line "gap <ms>")."""

import sys
import time

import rclpy
from pkg_common.messages import stamp_to_ns
from pkg_common.runner import make_executor, set_default_environment
from sensor_msgs.msg import JointState


def main(count: int) -> None:
    set_default_environment()
    context = rclpy.Context()
    rclpy.init(context=context)
    node = rclpy.create_node("depth_listener", context=context)
    got, last, longest_gap = [], [time.monotonic()], [0.0]

    def on_state(msg):
        now = time.monotonic()
        if got:
            longest_gap[0] = max(longest_gap[0], now - last[0])
        got.append(stamp_to_ns(msg.header.stamp))
        last[0] = now

    node.create_subscription(JointState, "/joint_states", on_state, 10)
    executor = make_executor(context)
    executor.add_node(node)
    print("listening", flush=True)
    deadline = time.monotonic() + 90
    while len(got) < count and time.monotonic() < deadline and (
            not got or time.monotonic() - last[0] < 3.0):
        executor.spin_once(timeout_sec=0.1)
    print("\n".join(map(str, got)), flush=True)
    print(f"gap {1e3 * longest_gap[0]:.3f}", flush=True)
    node.destroy_node()
    rclpy.try_shutdown(context=context)


if __name__ == "__main__":
    main(int(sys.argv[1]))
