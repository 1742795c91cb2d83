"""Helpers shared by the project's nodes: messages <-> numbers, parameters, the main idiom.

This is the only module of pkg_plant that imports rclpy; the physics never does.
"""

from __future__ import annotations

import math
import os
import signal
import sys
import threading
from typing import Callable

import rclpy
from builtin_interfaces.msg import Time
from rcl_interfaces.msg import SetParametersResult
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
from sensor_msgs.msg import JointState

from .params import JOINT_NAMES, ParameterError

EXIT_OK, EXIT_FAILURE, EXIT_BAD_PARAMETER = 0, 1, 2


def graph_qos(depth: int = 1000, transient_local: bool = False) -> QoSProfile:
    """Reliable, keep-last ``depth``: the lockstep graph must not drop a message."""
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=depth,
        reliability=ReliabilityPolicy.RELIABLE,
        durability=(
            DurabilityPolicy.TRANSIENT_LOCAL if transient_local else DurabilityPolicy.VOLATILE
        ),
    )


def ns_to_stamp(ns: int) -> Time:
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def stamp_to_ns(stamp) -> int:
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def joint_state(stamp_ns: int, names, position=(), velocity=(), effort=()) -> JointState:
    msg = JointState()
    msg.header.stamp = ns_to_stamp(stamp_ns)
    msg.name = list(names)
    msg.position = [float(v) for v in position]
    msg.velocity = [float(v) for v in velocity]
    msg.effort = [float(v) for v in effort]
    return msg


def check_joint_message(msg: JointState, fields: tuple[str, ...], names=JOINT_NAMES):
    """The named fields of ``msg`` as tuples of floats, or the reason the message is refused.

    Returns ``(values, None)`` or ``(None, reason)``. The joint names must be exactly ``names``
    in that order: a reordered message is refused rather than silently permuted.
    """
    if tuple(msg.name) != tuple(names):
        return None, f"joint names {list(msg.name)} (expected {list(names)})"
    values = []
    for field in fields:
        data = getattr(msg, field)
        if len(data) != len(names):
            return None, f"{field} has {len(data)} values (expected {len(names)})"
        data = tuple(float(v) for v in data)
        if not all(math.isfinite(v) for v in data):
            return None, f"{field} is not finite: {list(data)}"
        values.append(data)
    return tuple(values), None


def declare(node: Node, defaults: dict) -> dict:
    """Declare every parameter of ``defaults`` and return the values in force."""
    for name, value in defaults.items():
        node.declare_parameter(name, value)
    return {name: node.get_parameter(name).value for name in defaults}


def refuse(reason: str) -> SetParametersResult:
    return SetParametersResult(successful=False, reason=reason)


def accept() -> SetParametersResult:
    return SetParametersResult(successful=True)


def set_default_environment() -> None:
    """Localhost discovery unless the user chose otherwise (DESIGN: Runtime)."""
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")


EXECUTORS = ("single", "events")


def make_executor(context):
    """The executor named by LAB_EXECUTOR: 'events' (rclpy.experimental.EventsExecutor, the
    default: about twice the lockstep speed, see scripts/bench.sh graph) or 'single'
    'events' (rclpy.experimental.EventsExecutor); scripts/bench.sh compares the two."""
    choice = os.environ.get("LAB_EXECUTOR", "events")
    if choice == "events":
        from rclpy.experimental import EventsExecutor

        return EventsExecutor(context=context)
    if choice != "single":
        raise ParameterError("LAB_EXECUTOR", choice, "one of " + ", ".join(EXECUTORS))
    return SingleThreadedExecutor(context=context)


def run_node(factory: Callable[..., Node], args=None, executor_factory=make_executor):
    """The Jazzy main idiom. ``factory(context=...)`` builds the node.

    A node may expose ``done`` (an ``rclpy.task.Future`` whose result is the exit code) and
    ``shutdown_hook()`` (called before destruction, e.g. to flush a file). A ParameterError at
    start-up is logged without a traceback and exits with code 2.

    SIGINT and SIGTERM stop the spinning and run ``shutdown_hook`` while the context is still
    valid (so publishers can wait until the recorder acknowledged their messages); only then
    is the context shut down.
    """
    set_default_environment()
    context = rclpy.Context()
    rclpy.init(args=args, context=context, signal_handler_options=SignalHandlerOptions.NO)
    stop = threading.Event()
    previous = {sig: signal.signal(sig, lambda *_: stop.set())
                for sig in (signal.SIGINT, signal.SIGTERM)}
    node = None
    code = EXIT_OK
    try:
        try:
            node = factory(context=context)
            executor = executor_factory(context)
        except ParameterError as err:
            print(f"[ERROR] {getattr(factory, 'NODE_NAME', factory.__name__)}: {err}",
                  file=sys.stderr, flush=True)
            return EXIT_BAD_PARAMETER
        executor.add_node(node)
        done = getattr(node, "done", None)
        while not stop.is_set() and context.ok() and not (done is not None and done.done()):
            executor.spin_once(timeout_sec=0.1)
        if done is not None and done.done():
            code = done.result()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            hook = getattr(node, "shutdown_hook", None)
            if hook is not None and context.ok():
                hook()
            node.destroy_node()
        rclpy.try_shutdown(context=context)
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    return code
