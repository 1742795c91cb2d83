"""Set parameters of a running node, as ``ros2 param set`` would (there is no ros2 CLI here).

    python -m pkg_common.param_client NODE NAME:=VALUE [NAME:=VALUE ...] [--timeout S]

VALUE is read as rcl reads ``-p NAME:=VALUE`` (:mod:`pkg_common.rcl_yaml`: ``fpt_svd``,
``20.0``, ``1e308`` a float, ``[1.0, 2.0, 3.0]``, ``true``). Only a node's
live parameters change while it runs (docs/parameters.md); the others are read-only and rcl
refuses them. Exits 0 when every change was accepted, 1 with the node's reason, one line per
refused change, 3 when the node did not answer.
"""

from __future__ import annotations

import argparse
import sys

import rclpy
from rcl_interfaces.srv import SetParameters
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter

from . import rcl_yaml
from .domains import stale_ports_warning
from .runner import set_default_environment
from .scripts import script_name


def parse_assignment(text: str) -> Parameter:
    if ":=" not in text:
        raise argparse.ArgumentTypeError(f"'{text}' is not NAME:=VALUE")
    name, raw = text.split(":=", 1)
    try:
        value = rcl_yaml.loads(raw) if raw.strip() else ""
    except rcl_yaml.YamlError as err:
        raise argparse.ArgumentTypeError(f"'{text}': not a YAML value ({err})") from None
    if isinstance(value, list) and value and all(isinstance(v, (int, float)) for v in value) \
            and any(isinstance(v, float) for v in value):
        value = [float(v) for v in value]
    return Parameter(name, value=value)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(
        prog=script_name(), description=__doc__.split("\n\n")[0].replace("\n", " "))
    parser.add_argument("node", help="node name, e.g. controller")
    parser.add_argument("assignments", nargs="+", type=parse_assignment, metavar="NAME:=VALUE")
    parser.add_argument("--timeout", type=float, default=10.0)
    args = parser.parse_args(argv)
    set_default_environment()
    context = rclpy.Context()
    rclpy.init(args=[], context=context)  # our argv is NAME:=VALUE, not ROS arguments
    node = rclpy.create_node("param_client", context=context)
    try:
        service = f"/{args.node.lstrip('/')}/set_parameters"
        client = node.create_client(SetParameters, service)
        if not client.wait_for_service(timeout_sec=args.timeout):
            seen = sorted(name for name in node.get_node_names() if name != node.get_name())
            print(f"error: no node answers {service} within {args.timeout} s "
                  f"(ROS_DOMAIN_ID={context.get_domain_id()}; nodes seen: "
                  f"{', '.join(seen) or 'none'})", file=sys.stderr)
            if warning := stale_ports_warning(context.get_domain_id()):
                print(f"note: {warning}", file=sys.stderr)
            return 3
        request = SetParameters.Request(parameters=[p.to_parameter_msg()
                                                    for p in args.assignments])
        future = client.call_async(request)
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(node)
        executor.spin_until_future_complete(future, timeout_sec=args.timeout)
        if not future.done():
            print(f"error: {service} did not answer within {args.timeout} s", file=sys.stderr)
            return 3
        code = 0
        for param, result in zip(args.assignments, future.result().results):
            if result.successful:
                print(f"set {args.node} {param.name} = {param.value!r}")
            else:
                reason = result.reason
                if reason.startswith("Trying to set a read-only parameter"):
                    reason = ("read-only: fixed for the run (only the live parameters change "
                              "while a node runs: docs/parameters.md)")
                print(f"refused {args.node} {param.name} = {param.value!r}: {reason}",
                      file=sys.stderr)
                code = 1
        return code
    finally:
        node.destroy_node()
        rclpy.try_shutdown(context=context)


if __name__ == "__main__":
    raise SystemExit(main())
