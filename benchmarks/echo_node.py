"""The bare rclpy limit: a node that answers every /bench/ping JointState on /bench/pong."""

from pkg_common.messages import graph_qos
from pkg_common.runner import run_node
from rclpy.node import Node
from sensor_msgs.msg import JointState


class Echo(Node):
    NODE_NAME = "echo"

    def __init__(self, **kwargs):
        super().__init__(self.NODE_NAME, **kwargs)
        self.pub = self.create_publisher(JointState, "/bench/pong", graph_qos())
        self.create_subscription(JointState, "/bench/ping", self.pub.publish, graph_qos())


if __name__ == "__main__":
    raise SystemExit(run_node(Echo))
