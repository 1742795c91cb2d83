"""disturbance_node: one answer per state with the state's stamp; bad parameters exit 2."""

import math

import pytest
from pkg_disturbance.disturbance_node import DisturbanceNode
from pkg_plant.plant_node import PlantNode
from pkg_plant.ros_io import graph_qos, stamp_to_ns
from rclpy.parameter import Parameter
from rostest_util import Responder, run_module, spinning, wait_until
from sensor_msgs.msg import JointState


def test_lockstep_one_answer_per_state_with_its_stamp(ros_context):
    plant = PlantNode(context=ros_context, parameter_overrides=[
        Parameter("duration", value=0.2), Parameter("use_disturbance", value=True),
        Parameter("min_subscribers", value=2)])
    dist = DisturbanceNode(context=ros_context)
    responder = Responder(ros_context)
    seen = []
    responder.create_subscription(JointState, "/disturbance", seen.append,
                                  graph_qos(transient_local=True))
    with spinning(ros_context, plant, dist, responder):
        wait_until(plant.done.done, 60, "the plant to finish")
        wait_until(lambda: len(seen) >= 200, 5, "all disturbances")
    assert plant.done.result() == 0
    stamps = [stamp_to_ns(m.header.stamp) for m in seen]
    assert stamps == [stamp_to_ns(m.header.stamp) for m in responder.states]
    t = stamps[-1] / 1e9
    assert list(seen[-1].effort) == pytest.approx([90 * math.sin(2.1 * t),
                                                   120 * math.sin(1.7 * t + 1),
                                                   150 * math.sin(1.3 * t + 2)])


@pytest.mark.parametrize("arg, name", [
    ("profile:=gust", "profile"), ("amplitude:=[1.0,2.0]", "amplitude"),
    ("omega:=[1.0,.nan,1.0]", "omega"), ("sync:=never", "sync"),
])
def test_bad_parameter_exits_2(ros_domain, arg, name):
    proc = run_module("pkg_disturbance.disturbance_node", "-p", arg, timeout=30)
    assert proc.returncode == 2, proc.stderr
    assert f"'{name}'" in proc.stderr and "Traceback" not in proc.stderr
