"""Messages <-> numbers for the nodes: QoS, stamps, JointState building and checking."""

from __future__ import annotations

import math

from builtin_interfaces.msg import Time
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import JointState

from .names import JOINT_NAMES
from .wire import EFFORT_WIRE, STATE_WIRE, all_finite


def graph_qos(depth: int = 10000, transient_local: bool = False) -> QoSProfile:
    """Reliable, keep-last ``depth``: the lockstep graph must not drop a message. Nothing in
    the handshake waits for the recorder, so the publishers' history is its margin: 10,000
    messages, seconds of the fastest separate run (a recorder stopped for 1 s lost about 1,900
    messages a topic with 1,000 kept, none with 10,000; test_experiment)."""
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=depth,
        reliability=ReliabilityPolicy.RELIABLE,
        durability=(
            DurabilityPolicy.TRANSIENT_LOCAL if transient_local else DurabilityPolicy.VOLATILE
        ),
    )


def matching_qos(offered: list, depth: int) -> QoSProfile:
    """A reader of ``depth`` that matches every offered profile (rosbag2's offered_qos dicts):
    reliable and transient-local only where every publisher offers it."""
    if not all(q["reliability"] == "reliable" for q in offered):
        return QoSProfile(depth=depth, reliability=ReliabilityPolicy.BEST_EFFORT,
                          durability=DurabilityPolicy.VOLATILE)
    return graph_qos(depth, all(q["durability"] == "transient_local" for q in offered))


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


def check_joint_message(msg: JointState, fields: tuple[str, ...], expected=JOINT_NAMES):
    """The named fields of ``msg`` as tuples of floats, or the reason the message is refused.

    Returns ``(values, None)`` or ``(None, reason)``. The joint names must be exactly
    ``expected`` in that order: a reordered message is refused rather than silently permuted.
    """
    if tuple(msg.name) != tuple(expected):
        return None, f"joint names {list(msg.name)} (expected {list(expected)})"
    values = []
    for field in fields:
        data = getattr(msg, field)
        if len(data) != len(expected):
            return None, f"{field} has {len(data)} values (expected {len(expected)})"
        data = tuple(float(v) for v in data)
        if not all(math.isfinite(v) for v in data):
            return None, f"{field} is not finite: {list(data)}"
        values.append(data)
    return tuple(values), None


def decode_effort(data: bytes):
    """(stamp_ns, effort, None) of a command or disturbance, or (None, None, reason)."""
    fast = EFFORT_WIRE.decode(data)
    if fast is not None and all_finite(fast[3]):
        return fast[0], fast[3], None
    msg = deserialize_message(data, JointState)  # another shape: the full checks
    values, reason = check_joint_message(msg, ("effort",))
    if reason is not None:
        return None, None, reason
    return stamp_to_ns(msg.header.stamp), values[0], None


def decode_state(data: bytes):
    """(stamp_ns, q, q̇, applied drive or None, None) or (None, None, None, None, reason)."""
    fast = STATE_WIRE.decode(data)
    if fast is not None and all_finite(fast[1]) and all_finite(fast[2]):
        return fast[0], fast[1], fast[2], fast[3] if all_finite(fast[3]) else None, None
    msg = deserialize_message(data, JointState)  # another shape: the full checks
    values, reason = check_joint_message(msg, ("position", "velocity"))
    if reason is not None:
        return None, None, None, None, reason
    applied, _ = check_joint_message(msg, ("effort",))
    return stamp_to_ns(msg.header.stamp), values[0], values[1], \
        applied[0] if applied else None, None
