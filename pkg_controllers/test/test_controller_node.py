"""controller_node: one answer per state, same stamp; the graph equals the in-process loop."""

import math

import numpy as np
import pytest
from pkg_common.messages import graph_qos, joint_state, stamp_to_ns
from pkg_common.names import JOINT_NAMES
from pkg_controllers.closed_loop import run_closed_loop
from pkg_controllers.controller_node import ControllerNode
from pkg_controllers.laws import ControllerConfig, make_law
from pkg_plant.params import ROUGH_MODEL, PlantConfig
from pkg_plant.plant_node import PlantNode
from pkg_plant.stepper import PlantState, PlantStepper
from rclpy.node import Node
from rclpy.parameter import Parameter
from rostest_util import run_module, spinning, wait_until
from sensor_msgs.msg import JointState

ROUGH = {"model.M": 2.5, "model.m1": 2.4, "model.m2": 1.2}


def params(**kw):
    return [Parameter(k, value=v) for k, v in kw.items()]


class Tap(Node):
    """Records /joint_states, /joint_commands and /controller/internals; can publish states."""

    def __init__(self, context, publish: bool = False):
        super().__init__("tap", context=context)
        self.states, self.commands, self.internals = [], [], []
        qos = graph_qos()
        self.create_subscription(JointState, "/joint_states", self.states.append, qos)
        self.create_subscription(JointState, "/joint_commands", self.commands.append, qos)
        self.create_subscription(JointState, "/controller/internals", self.internals.append,
                                 graph_qos(transient_local=True))
        # Only where it stands in for the plant: beside a plant it would be a second
        # publisher on /joint_states, whose states the controller refuses.
        self.pub = self.create_publisher(JointState, "/joint_states", qos) if publish else None


@pytest.mark.parametrize("law", ["slotine_li", "fpt_svd"])
def test_lockstep_graph_equals_the_in_process_loop_bit_for_bit(ros_context, law):
    plant = PlantNode(context=ros_context, parameter_overrides=params(
        duration=0.5, friction=True, min_subscribers=2))
    controller = ControllerNode(context=ros_context, parameter_overrides=params(law=law,
                                                                                **ROUGH))
    tap = Tap(ros_context)
    with spinning(ros_context, plant, controller, tap):
        wait_until(plant.done.done, 60, "the plant to finish")
        wait_until(lambda: len(tap.commands) >= 500, 5, "all commands")
    assert plant.done.result() == 0
    oracle = run_closed_loop(PlantStepper(PlantConfig(friction_enabled=True)),
                             make_law(ControllerConfig(law=law, estimate=ROUGH_MODEL)),
                             PlantState.make((0.6, -0.4, 0.0)), 0.5)
    assert [stamp_to_ns(m.header.stamp) for m in tap.commands] == \
        [stamp_to_ns(m.header.stamp) for m in tap.states]
    assert np.array_equal([m.position for m in tap.states], oracle.q)
    assert np.array_equal([m.velocity for m in tap.states], oracle.qd)
    assert np.array_equal([m.effort for m in tap.commands], oracle.effort)
    assert tap.internals[0].name[0] == "law_" + law


def test_switching_law_on_a_running_node_keeps_every_state_answered(ros_context):
    plant = PlantNode(context=ros_context, parameter_overrides=params(duration=3.0,
                                                                      min_subscribers=2))
    controller = ControllerNode(context=ros_context, parameter_overrides=params(**ROUGH))
    tap = Tap(ros_context)
    with spinning(ros_context, plant, controller, tap):
        wait_until(lambda: len(tap.states) >= 300, 60, "300 states")
        result = controller.set_parameters(params(law="fpt_svd"))[0]
        assert result.successful
        refused = controller.set_parameters(params(law="pid"))[0]
        assert not refused.successful and "slotine_li_fixed" in refused.reason
        # the switch was asked for while the run still had states to come (a race otherwise)
        assert not plant.done.done(), "the run ended before the switch could be tested"
        wait_until(plant.done.done, 60, "the plant to finish")
        wait_until(lambda: len(tap.commands) >= 3000, 5, "all commands")
    assert plant.done.result() == 0 and len(tap.states) == 3000
    laws = [m.name[0] for m in tap.internals]
    assert laws[0] == "law_slotine_li" and laws[-1] == "law_fpt_svd"
    errors = np.array([m.position for m in tap.states]) - [0.6, -0.4, 0.0]
    assert np.all(np.isfinite(errors)) and np.abs(errors).max() < 1.0


@pytest.mark.parametrize("bad", [
    dict(position=(math.nan, 0.0, 0.0)), dict(velocity=(0.0, math.inf, 0.0)),
    dict(position=(0.0, 0.0)), dict(names=("pendulum_1", "pendulum_2", "trolley")),
])
def test_bad_state_gets_no_command(ros_context, bad):
    controller = ControllerNode(context=ros_context)
    tap = Tap(ros_context, publish=True)
    msg = {"names": JOINT_NAMES, "position": (0.6, -0.4, 0.0), "velocity": (0.0, 0.0, 0.0),
           **bad}
    with spinning(ros_context, controller, tap):
        wait_until(lambda: tap.pub.get_subscription_count() >= 2, 10, "discovery")
        tap.pub.publish(joint_state(1000, msg["names"], msg["position"], msg["velocity"]))
        wait_until(lambda: controller.refused == 1, 10, "the refusal")
        tap.pub.publish(joint_state(2000, JOINT_NAMES, (0.6, -0.4, 0.0), (0.0, 0.0, 0.0)))
        wait_until(lambda: tap.commands, 10, "the answer to a good state")
    assert [stamp_to_ns(m.header.stamp) for m in tap.commands] == [2000]


def test_a_repeated_state_gets_the_same_answer_without_a_second_update(ros_context):
    controller = ControllerNode(context=ros_context)
    tap = Tap(ros_context, publish=True)
    with spinning(ros_context, controller, tap):
        wait_until(lambda: tap.pub.get_subscription_count() >= 2, 10, "discovery")
        # the second after the first answer: two copies queued together get one answer
        # (answer_newest; pkg_common/test/test_sources.py)
        for count in (1, 2):
            tap.pub.publish(joint_state(0, JOINT_NAMES, (0.6, -0.4, 0.0), (0.0, 0.0, 0.0)))
            wait_until(lambda count=count: len(tap.commands) == count, 10, f"answer {count}")
    assert list(tap.commands[0].effort) == list(tap.commands[1].effort)
    assert controller.runner.counts == {"answered": 1, "repeated": 1, "out_of_region": 0}
    assert controller.refused == 0


@pytest.mark.parametrize("arg, text", [
    ("law:=pid", "slotine_li, slotine_li_fixed, fpt_svd"), ("model.m1:=-2.0", "model.m1"),
    ("slotine_li.gamma:=[0.1,0.1]", "slotine_li.gamma"), ("fpt_svd.beta:=1.0", "fpt_svd.beta"),
])
def test_bad_parameter_at_start_exits_2(ros_domain, arg, text):
    proc = run_module("pkg_controllers.controller_node", "-p", arg, timeout=30)
    assert proc.returncode == 2 and text in proc.stderr and "Traceback" not in proc.stderr
