"""Only the live parameters change while a node runs: every node is started in a process of
its own, and this process (another participant in the domain, as any stranger could be) sets
every parameter the node declares, to the value it holds. rcl refuses the read-only ones;
exactly the live ones (docs/parameters.md, from pkg_bringup.param_docs) are accepted."""

import signal
import subprocess
import sys

import pytest
import rclpy
from pkg_bringup.param_docs import declared
from pkg_common.messages import joint_state
from pkg_common.names import JOINT_NAMES, JOINT_STATES
from pkg_mcap.bag_writer import BagWriter
from rcl_interfaces.srv import GetParameters, ListParameters, SetParameters
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from rclpy.serialization import serialize_message
from rostest_util import start_module

RCLPY_OWN = {"use_sim_time", "start_type_description_service"}  # read-only too

MODULES = {"plant": "pkg_plant.plant_node", "controller": "pkg_controllers.controller_node",
           "disturbance": "pkg_disturbance.disturbance_node",
           "recorder": "pkg_mcap.recorder_node", "replay": "pkg_mcap.replay_node",
           "live_view": "pkg_viz.live_view_node"}


def node_args(node: str, tmp_path) -> list:
    """What each node needs to stay up without its peers."""
    if node == "plant":
        return ["-p", "start_timeout:=120.0"]
    if node == "recorder":
        return ["-p", f"output:={tmp_path / 'bag'}"]
    if node == "replay":
        writer = BagWriter(tmp_path / "source")
        writer.add_topic(JOINT_STATES, "sensor_msgs/msg/JointState")
        for step in range(3):
            writer.write(JOINT_STATES, serialize_message(joint_state(
                step * 1_000_000, JOINT_NAMES, (0.0,) * 3, (0.0,) * 3, (0.0,) * 3)),
                step * 1_000_000)
        writer.close()
        return ["-p", f"bag:={tmp_path / 'source'}", "-p", "wait_for_subscribers:=1",
                "-p", "discovery_timeout:=120.0"]
    if node == "live_view":
        return ["-p", "port:=0"]
    return []


def call(node, executor, srv_type, service, request, timeout=30.0, attempts=3):
    """A service call, tried again when unanswered: a server seen by wait_for_service may not
    have matched this client's response reader yet, and the answer is then lost (seen once
    in a suite run, /plant/list_parameters)."""
    client = node.create_client(srv_type, service)
    assert client.wait_for_service(timeout_sec=timeout), f"no {service}"
    for _ in range(attempts):
        future = client.call_async(request)
        executor.spin_until_future_complete(future, timeout_sec=timeout / attempts)
        if future.done():
            return future.result()
        client.remove_pending_request(future)
    raise AssertionError(f"{service} did not answer {attempts} calls")


@pytest.mark.parametrize("node", list(MODULES))
def test_exactly_the_live_parameters_can_be_set_from_another_process(ros_domain, tmp_path,
                                                                     node):
    defaults, live = declared()[node]
    proc = start_module(MODULES[node], *node_args(node, tmp_path))
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=ros_domain)
    prober = rclpy.create_node("stranger", context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(prober)
    try:
        names = call(prober, executor, ListParameters, f"/{node}/list_parameters",
                     ListParameters.Request()).result.names
        assert set(names) - RCLPY_OWN == set(defaults)  # what the node declares: all listed
        values = call(prober, executor, GetParameters, f"/{node}/get_parameters",
                      GetParameters.Request(names=names)).values
        request = SetParameters.Request(parameters=[
            Parameter.from_parameter_msg(_msg(name, value)).to_parameter_msg()
            for name, value in zip(names, values)])
        results = call(prober, executor, SetParameters, f"/{node}/set_parameters",
                       request).results
        accepted = {name for name, r in zip(names, results) if r.successful}
        refused = {name: r.reason for name, r in zip(names, results) if not r.successful}
        assert accepted == set(live), refused
        assert all("read-only" in reason for reason in refused.values()), refused
        assert proc.poll() is None, proc.communicate()
    finally:
        prober.destroy_node()
        executor.shutdown(timeout_sec=1)
        rclpy.try_shutdown(context=context)
        proc.send_signal(signal.SIGINT)
        try:
            proc.communicate(timeout=30)
        except subprocess.TimeoutExpired:
            proc.kill()
    if node == "controller":
        assert len(live) > 10  # the law, switch_blend and every built-in law's gains


def _msg(name, value):
    from rcl_interfaces.msg import Parameter as ParameterMsg

    return ParameterMsg(name=name, value=value)


def test_set_param_refuses_a_path_or_a_priority_in_one_line(ros_domain, tmp_path):
    """The path and priority a stranger once set on a running controller (a status file
    written over any file as root, SCHED_FIFO 99)."""
    victim = tmp_path / "victim.txt"
    victim.write_text("precious\n")
    proc = start_module(MODULES["controller"], "-p",
                        f"status_file:={tmp_path / 'controller.status.json'}")
    try:
        done = subprocess.run([sys.executable, "-m", "pkg_common.param_client", "controller",
                               f"status_file:={victim}", "fifo_priority:=99",
                               "law:=fpt_svd"], capture_output=True, text=True, timeout=60)
    finally:
        proc.send_signal(signal.SIGINT)
        proc.communicate(timeout=30)
    assert done.returncode == 1, done.stderr
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 2 and all("read-only: fixed for the run" in line for line in lines)
    assert "status_file" in lines[0] and "fifo_priority" in lines[1]
    assert "set controller law = 'fpt_svd'" in done.stdout  # the live one still goes through
    assert victim.read_text() == "precious\n"
    assert (tmp_path / "controller.status.json").is_file()
