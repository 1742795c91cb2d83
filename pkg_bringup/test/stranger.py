"""A stranger in the domain, for test_faults: a well-formed second publisher on TOPIC for
SECONDS, offering the lab's own QoS. On /joint_commands it answers every /joint_states with
777 N·m; on /joint_states it invents states (all stamped 0, q = 3 rad) at 1 kHz."""

import sys
import time

import rclpy
from pkg_common.messages import graph_qos, joint_state, stamp_to_ns
from pkg_common.names import JOINT_NAMES
from pkg_common.runner import set_default_environment
from rclpy.executors import SingleThreadedExecutor
from sensor_msgs.msg import JointState


def main(topic: str, seconds: float) -> None:
    set_default_environment()
    context = rclpy.Context()
    rclpy.init(context=context)
    node = rclpy.create_node("stranger", context=context)
    pub = node.create_publisher(JointState, topic, graph_qos(transient_local=True))
    sent = [0]

    def send(stamp_ns: int, **fields) -> None:
        pub.publish(joint_state(stamp_ns, JOINT_NAMES, **fields))
        sent[0] += 1

    if topic == "/joint_states":
        node.create_timer(0.001, lambda: send(0, position=(3.0,) * 3, velocity=(0.0,) * 3))
    else:
        node.create_subscription(JointState, "/joint_states", lambda msg: send(
            stamp_to_ns(msg.header.stamp), effort=(777.0,) * 3), graph_qos())
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        executor.spin_once(timeout_sec=0.05)
    print(f"stranger sent {sent[0]}", flush=True)
    node.destroy_node()
    rclpy.try_shutdown(context=context)


if __name__ == "__main__":
    main(sys.argv[1], float(sys.argv[2]))
