"""A participant allowed only ADDRESS (an outside address of this machine) as its transport
and its discovery peer, for SECONDS; prints '<messages heard on /joint_states>;<nodes seen>'.
ADDRESS '-': plain rclpy with the environment's own ROS 2 variables (no profile of ours)."""

import os
import sys
import tempfile
import time
from pathlib import Path

PROFILE = """<?xml version="1.0" encoding="UTF-8" ?>
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <transport_descriptors>
    <transport_descriptor>
      <transport_id>outside_only</transport_id>
      <type>UDPv4</type>
      <interfaceWhiteList><address>{address}</address></interfaceWhiteList>
    </transport_descriptor>
  </transport_descriptors>
  <participant profile_name="outside_probe" is_default_profile="true">
    <rtps>
      <builtin>
        <initialPeersList>
          <locator><udpv4><address>{address}</address></udpv4></locator>
        </initialPeersList>
      </builtin>
      <userTransports><transport_id>outside_only</transport_id></userTransports>
      <useBuiltinTransports>false</useBuiltinTransports>
    </rtps>
  </participant>
</profiles>
"""


def main(address: str, seconds: float) -> None:
    if address != "-":
        profile = Path(tempfile.mkdtemp()) / "outside.xml"
        profile.write_text(PROFILE.format(address=address))
        os.environ["FASTRTPS_DEFAULT_PROFILES_FILE"] = str(profile)
        os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "SYSTEM_DEFAULT"  # its peers only
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import JointState

    context = rclpy.Context()
    rclpy.init(context=context)
    node = rclpy.create_node("outside_probe", context=context)
    heard = []
    node.create_subscription(JointState, "/joint_states", heard.append,
                             QoSProfile(depth=100, reliability=ReliabilityPolicy.BEST_EFFORT))
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        executor.spin_once(timeout_sec=0.05)
    nodes = sorted(n for n, _ in node.get_node_names_and_namespaces() if n != "outside_probe")
    print(f"{len(heard)};{nodes}", flush=True)
    node.destroy_node()
    rclpy.try_shutdown(context=context)


if __name__ == "__main__":
    main(sys.argv[1], float(sys.argv[2]))
