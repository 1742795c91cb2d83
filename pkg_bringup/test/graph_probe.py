"""A plain rclpy participant (no lab profile: the environment's own ROS 2 variables) that
listens on /joint_states for SECONDS; prints '<messages heard>;<other nodes seen>'."""

import sys
import time


def main(seconds: float) -> None:
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import JointState

    context = rclpy.Context()
    rclpy.init(context=context)
    node = rclpy.create_node("graph_probe", context=context)
    heard = []
    node.create_subscription(JointState, "/joint_states", heard.append,
                             QoSProfile(depth=100, reliability=ReliabilityPolicy.BEST_EFFORT))
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        executor.spin_once(timeout_sec=0.05)
    nodes = sorted(n for n, _ in node.get_node_names_and_namespaces() if n != "graph_probe")
    print(f"{len(heard)};{nodes}", flush=True)
    node.destroy_node()
    rclpy.try_shutdown(context=context)


if __name__ == "__main__":
    main(float(sys.argv[1]))
