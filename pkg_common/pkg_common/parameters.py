"""Declaring and checking a node's ROS parameters the way users type them.

ROS users write ``duration:=5`` for a float parameter. rclpy would refuse that integer with a
traceback (InvalidParameterTypeException), so every parameter is declared with dynamic typing
and checked here against the kind of its default: an integer for a float is taken as that
float, at start-up, from a params file and at run time; any other wrong type is refused with a
message that names the parameter, its value and what is allowed. A parameter given to the node
that it does not declare is reported with the nearest declared name.

Only the parameters a node names as ``live`` may change while it runs; every other one is
declared ``read_only`` in its descriptor, so that rcl itself refuses a set from any
participant in the domain (a path, a priority, the timing: what a stranger must not change).
"""

from __future__ import annotations

import difflib
from typing import Callable, Iterable

from rcl_interfaces.msg import ParameterDescriptor, ParameterType, SetParametersResult
from rclpy.node import Node
from rclpy.parameter import Parameter

from .validation import ParameterError, coerce, parameter_kind

IGNORED_OVERRIDES = ("use_sim_time", "start_type_description_service")


def declare(node: Node, defaults: dict,
            on_set: Callable[[list], SetParametersResult] | None = None,
            live: Iterable[str] = ()) -> dict:
    """Declare every parameter of ``defaults``; return the values in force, coerced.

    ``live``: the names that may change at run time; the others are read-only. ``on_set
    (params)`` is called on a change at run time with the parameters already coerced; a
    wrongly typed value is refused before it gets there. Raises ParameterError at start-up.
    """
    live = frozenset(live)
    unknown = live - defaults.keys()
    if unknown:
        raise ValueError(f"live parameters not declared: {sorted(unknown)}")
    kinds = {name: parameter_kind(default) for name, default in defaults.items()}
    overrides = getattr(node, "_parameter_overrides", {}) or {}
    values = {}
    for name, default in defaults.items():
        given = overrides.get(name)
        raw = given.value if given is not None else default
        # coerced before it is declared (5 -> 5.0, [1, 2] -> [1.0, 2.0]): a read-only
        # parameter cannot be set afterwards, and `param get` shows the declared kind
        values[name] = coerce(name, raw, kinds[name])
        node.declare_parameter(name, values[name], ParameterDescriptor(
            dynamic_typing=True, read_only=name not in live), ignore_override=True)
    _warn_unknown(node, defaults)
    # rclpy's own: a stranger switching the node's clock to /clock mid-run is no less a change
    node.set_descriptor("use_sim_time", ParameterDescriptor(
        name="use_sim_time", type=ParameterType.PARAMETER_BOOL, read_only=True))

    def pre_set(params: list) -> list:
        out = []
        for p in params:
            kind = kinds.get(p.name)
            try:
                out.append(Parameter(p.name, value=coerce(p.name, p.value, kind))
                           if kind else p)
            except ParameterError:
                out.append(p)  # refused with its reason in check() below
        return out

    def check(params: list) -> SetParametersResult:
        for p in params:
            if p.name in kinds:
                try:
                    coerce(p.name, p.value, kinds[p.name])
                except ParameterError as err:
                    return refuse(str(err))
        return on_set(params) if on_set is not None else accept()

    node.add_pre_set_parameters_callback(pre_set)
    node.add_on_set_parameters_callback(check)
    return values


def _warn_unknown(node: Node, defaults: dict) -> None:
    overrides = getattr(node, "_parameter_overrides", {}) or {}
    declared = list(defaults)
    for name in overrides:
        if name in defaults or name in IGNORED_OVERRIDES or name.startswith("qos_overrides."):
            continue
        near = difflib.get_close_matches(name, declared, n=1, cutoff=0.6)
        hint = f"; did you mean '{near[0]}'?" if near else ""
        node.get_logger().warn(f"parameter '{name}' is not a parameter of "
                               f"{node.get_name()} and is ignored{hint}")


def refuse(reason: str) -> SetParametersResult:
    return SetParametersResult(successful=False, reason=reason)


def accept() -> SetParametersResult:
    return SetParametersResult(successful=True)
