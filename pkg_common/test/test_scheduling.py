"""fifo_priority: plant and controller threads under SCHED_FIFO (as ros2/demos'
pendulum_control runs its loop), back to the default live, refused out of range, and a clear
warning where the machine does not permit it."""

import os
import signal
import subprocess
import sys
import threading

import pytest
from rostest_util import run_module, start_module, thread_policies, wait_until

MODULES = {"plant": "pkg_plant.plant_node", "controller": "pkg_controllers.controller_node"}


def policies_once_up(proc, pattern: str) -> set:
    """The node's policies once it logged ``pattern`` (its threads are all there by then;
    later ones inherit). stderr is read by a thread, so the wait is bounded."""
    lines = []
    reader = threading.Thread(target=lambda: lines.extend(proc.stderr), daemon=True)
    reader.start()
    wait_until(lambda: any(pattern in line for line in lines) or proc.poll() is not None, 30,
               f"the node to log {pattern!r}")
    assert proc.poll() is None, "".join(lines)
    proc.lines = lines
    return thread_policies(proc.pid)


@pytest.mark.parametrize("node", ["plant", "controller"])
@pytest.mark.parametrize("args, expected", [(("-p", "fifo_priority:=30"), (os.SCHED_FIFO, 30)),
                                            ((), (os.SCHED_OTHER, 0))])
def test_every_thread_at_the_priority_given_or_the_default(ros_domain, node, args, expected):
    proc = start_module(MODULES[node], *args)
    try:
        policies = policies_once_up(proc, f"{node}: ")
    finally:
        proc.send_signal(signal.SIGINT)
        proc.wait(timeout=30)
    assert policies == {expected}


def test_no_participant_changes_a_running_nodes_priority(ros_domain):
    """The scheduling is the command line's: a set from another process (as any participant
    in the domain could make) is refused by rcl, and the threads keep their priority."""
    proc = start_module(MODULES["controller"], "-p", "fifo_priority:=20")
    try:
        policies_once_up(proc, "controller: law=")
        for value in ("0", "99"):
            refused = subprocess.run([sys.executable, "-m", "pkg_common.param_client",
                                      "controller", f"fifo_priority:={value}"],
                                     capture_output=True, text=True, timeout=60)
            assert refused.returncode == 1, refused.stderr
            assert "fifo_priority" in refused.stderr and "read-only" in refused.stderr
            assert thread_policies(proc.pid) == {(os.SCHED_FIFO, 20)}
    finally:
        proc.send_signal(signal.SIGINT)
        proc.wait(timeout=30)


@pytest.mark.parametrize("node, value", [("plant", "100"), ("plant", "-1"),
                                         ("controller", "100"), ("plant", "2.5")])
def test_out_of_range_exits_2_naming_it(ros_domain, node, value):
    proc = run_module(MODULES[node], "-p", f"fifo_priority:={value}")
    assert proc.returncode == 2
    assert "fifo_priority" in proc.stderr


def test_not_permitted_warns_and_runs_on(ros_domain):
    """Without CAP_SYS_NICE and with an rtprio limit of 0 (what most users have); as root the
    capability is dropped from the bounding set first."""
    drop = ["setpriv", "--bounding-set", "-sys_nice"] if os.geteuid() == 0 else []
    proc = subprocess.Popen(
        [*drop, "prlimit", "--rtprio=0", sys.executable, "-m", MODULES["controller"],
         "--ros-args", "-p", "fifo_priority:=30"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        policies = policies_once_up(proc, "controller: law=")
    finally:
        proc.send_signal(signal.SIGINT)
        proc.wait(timeout=30)
    text = "".join(proc.lines)
    assert "fifo_priority=30: SCHED_FIFO not permitted" in text and "ulimit -r 30" in text
    assert policies == {(os.SCHED_OTHER, 0)}
