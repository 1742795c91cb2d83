"""plant_node in lockstep and realtime, and its answers to bad input."""

import math

import pytest
from pkg_common.messages import joint_state, stamp_to_ns
from pkg_common.names import JOINT_NAMES
from pkg_plant.params import PlantConfig
from pkg_plant.plant_node import PlantNode
from pkg_plant.stepper import PlantState, PlantStepper
from rclpy.parameter import Parameter
from rostest_util import (
    Responder,
    pd_law,
    run_module,
    set_aside_while_behind,
    spinning,
    wait_until,
)


def plant(context, **params):
    overrides = [Parameter(k, value=v) for k, v in params.items()]
    return PlantNode(context=context, parameter_overrides=overrides)


@pytest.mark.parametrize("friction", [False, True])
def test_lockstep_states_equal_the_pure_stepper_bit_for_bit(ros_context, friction):
    node = plant(ros_context, duration=0.3, friction=friction)
    responder = Responder(ros_context)
    with spinning(ros_context, node, responder):
        wait_until(node.done.done, 30, "the plant to finish")
        assert node.done.result() == 0
        wait_until(lambda: len(responder.states) >= 300, 5, "all states")
    states = responder.states
    assert len(states) == 300
    stamps = [stamp_to_ns(m.header.stamp) for m in states]
    assert stamps == [n * 1_000_000 for n in range(300)]
    stepper = PlantStepper(PlantConfig(friction_enabled=friction))
    s = PlantState.make((0.6, -0.4, 0.0))
    for msg in states:
        assert tuple(msg.position) == s.q and tuple(msg.velocity) == s.qd
        assert tuple(msg.name) == JOINT_NAMES
        s = stepper.step(s, pd_law(s.q, s.qd), (0, 0, 0), 1e-3).state
    assert node.plant.counts["refused"] == 0


def test_realtime_steps_every_period_with_the_command_held(ros_context):
    """An attempt spoiled by the machine is set aside (CI, 2026-12-17: a plant 94 % late at
    0.85x real time, its responder in the same process 428 ms behind)."""
    nodes = {}

    def attempt(number):
        node = nodes[number] = plant(ros_context, duration=0.5, sync="realtime")
        responder = Responder(ros_context)
        with spinning(ros_context, node, responder):
            wait_until(node.done.done, 30, "the plant to finish")
            # states 0..499 (the final one is not published); the last may still be in flight
            wait_until(lambda: len(responder.states) >= 500, 10, "every state")
        check_every_period_held(node, responder)

    set_aside_while_behind(attempt, lambda n: 100 * nodes[n].periods.late / max(
        1, nodes[n].plant.step))


def check_every_period_held(node, responder) -> None:
    assert node.done.result() == 0
    stamps = [stamp_to_ns(m.header.stamp) for m in responder.states]
    # State 0 is re-sent until its first answer arrives (resend_period): on a loaded machine
    # (CI, 2026-12-17, the suite at 2.4x its usual time) the responder got it twice.
    while len(stamps) > 1 and stamps[0] == stamps[1] == 0:
        stamps.pop(0)
    assert stamps == [n * 1_000_000 for n in range(500)]
    assert len(node.periods.periods_ns) == 500  # one wall-clock period per step
    # zero-order hold: the effort published with state n+1 is the command held at that step
    assert any(any(e != 0.0 for e in m.effort) for m in responder.states)


def test_realtime_with_a_silent_peer_waits_for_the_first_answer_then_fails(ros_context):
    """The loop starts only once the first state is answered (a command lost while the
    command path was still matching began runs with an outage); a peer that never answers
    ends the run at start_timeout, naming what is missing."""
    node = plant(ros_context, duration=0.2, sync="realtime", start_timeout=1.0)
    silent = Responder(ros_context, law=None)  # subscribes, never answers
    with spinning(ros_context, node, silent):
        wait_until(node.done.done, 30, "the plant to give up")
    assert node.done.result() == 1 and node.plant.step == 0
    assert "no answer to the first state within start_timeout=1.0 s" in node.failure
    assert "/joint_commands" in node.failure and len(silent.states) >= 2  # re-sent


def test_realtime_open_loop_runs_on_the_held_zero_command(ros_context):
    """min_subscribers:=0 (the plant demo): no peers, no watchdog on an input never heard."""
    node = plant(ros_context, duration=0.2, sync="realtime", min_subscribers=0)
    with spinning(ros_context, node):
        wait_until(node.done.done, 30, "the plant to finish")
    assert node.done.result() == 0 and node.plant.step == 200
    assert node.plant.counts["stale"] == 200  # every period ran on the held (zero) command
    assert node.plant.quality()["/joint_commands"]["outages"] == 0


BAD_COMMANDS = {
    "nan": dict(effort=(math.nan, 0.0, 0.0)),
    "inf": dict(effort=(0.0, math.inf, 0.0)),
    "short": dict(effort=(0.0, 0.0)),
    "unknown names": dict(names=("a", "b", "c")),
    "reordered names": dict(names=("cart", "pendulum_1", "pendulum_2")),
}


@pytest.mark.parametrize("case", BAD_COMMANDS)
def test_lockstep_refuses_bad_commands_and_keeps_waiting(ros_context, case):
    node = plant(ros_context, duration=0.01)
    watcher = Responder(ros_context, law=None)
    with spinning(ros_context, node, watcher):
        wait_until(lambda: watcher.states, 30, "state 0")
        bad = {"names": JOINT_NAMES, "effort": (0.0, 0.0, 0.0), **BAD_COMMANDS[case]}
        watcher.pub.publish(joint_state(0, bad["names"], (), (), bad["effort"]))
        wait_until(lambda: node.plant.counts["refused"] >= 1, 10, "the refusal")
        assert node.plant.step == 0 and not node.done.done()
        watcher.pub.publish(joint_state(0, JOINT_NAMES, (), (), (0.0, 0.0, 0.0)))
        wait_until(lambda: node.plant.step == 1, 10, "a step with the valid command")


def test_every_parameter_is_read_only_while_it_runs(ros_context):
    """The plant's parameters are the experiment's physics, timing and paths: none is live
    (tests/test_live_parameters.py sets them from another process)."""
    node = plant(ros_context, duration=0.01)
    for name, value in (("effort_limit", 50.0), ("model", "lagrangian"),
                        ("status_file", "/tmp/elsewhere.json"), ("use_sim_time", True)):
        result = node.set_parameters([Parameter(name, value=value)])[0]
        assert not result.successful and "read-only" in result.reason, name
    assert node.settings.effort_limit == 1e5
    node.destroy_node()


@pytest.mark.parametrize("arg, name", [
    ("M:=-1.0", "M"), ("L2:=0.0", "L2"), ("dt:=0.0", "dt"), ("model:=newton", "model"),
    ("sync:=sometimes", "sync"), ("initial_state.q:=[1.0,2.0]", "initial_state.q"),
    ("lugre.sigma0:=[10.0,-1.0,30.0]", "sigma0"),
])
def test_bad_parameter_exits_2_with_a_message(ros_domain, arg, name):
    proc = run_module("pkg_plant.plant_node", "-p", arg, timeout=30)
    assert proc.returncode == 2, proc.stderr
    assert name in proc.stderr and "Traceback" not in proc.stderr
    assert "must be" in proc.stderr


def test_lockstep_timeout_names_the_topic_and_step(ros_context):
    node = plant(ros_context, duration=1.0, command_timeout=0.3)
    silent = Responder(ros_context, law=None)  # subscribes and has a publisher, never answers
    with spinning(ros_context, node, silent):
        wait_until(node.done.done, 30, "the plant to give up")
    assert node.done.result() == 1
    assert "/joint_commands" in node.failure and "step 0" in node.failure


def test_lockstep_timeout_exit_code_and_message(ros_domain):
    # No peer at all: the start gate gives up and says what it waited for.
    proc = run_module("pkg_plant.plant_node", "-p", "start_timeout:=0.3", timeout=30)
    assert proc.returncode == 1
    assert "/joint_states" in proc.stderr and "Traceback" not in proc.stderr


def test_state_leaving_its_bounds_stops_the_run(ros_context):
    node = plant(ros_context, duration=1.0, max_velocity=0.5)
    pusher = Responder(ros_context, law=lambda q, qd: (5000.0, 0.0, 0.0))
    with spinning(ros_context, node, pusher):
        wait_until(node.done.done, 30, "the plant to stop")
    assert node.done.result() == 1
    assert node.plant.step < 1000 and "left its bounds" in node.failure
