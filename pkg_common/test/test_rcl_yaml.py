"""run_experiment reads parameter values as rcl does: checked against rcl's own parser (the
overrides a node is given on its command line), not against our reading of its source."""

import math

import pytest
import rclpy
from pkg_common.rcl_yaml import YamlError, loads

TEXTS = ["1e3", "1.0", "10", "010", "0x1F", "-5", "yes", "off", "y", "True", "2.", ".5",
         "-.inf", "abc", "[0.1, 1e-3]", "[1, 2]", "'1e3'", "1e999", "1_000", "0o7"]


def rcl_values(context_args) -> dict:
    context = rclpy.Context()
    rclpy.init(args=context_args, context=context)
    try:
        node = rclpy.create_node("yaml_probe", context=context,
                                 automatically_declare_parameters_from_overrides=True)
        values = {p.name: p.value for p in node._parameters.values() if p.name.startswith("v")}
        node.destroy_node()
        return values
    finally:
        rclpy.try_shutdown(context=context)


def same(a, b) -> bool:
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a):
        return math.isnan(b)
    if isinstance(a, (list, tuple)) or hasattr(a, "tolist"):
        a = list(a)
        b = list(b) if isinstance(b, (list, tuple)) else b
    return type(a) is type(b) and a == b if not isinstance(a, list) else \
        len(a) == len(b) and all(same(x, y) for x, y in zip(a, b))


def test_every_value_reads_as_rcl_reads_it(ros_domain):
    args = ["probe", "--ros-args"]
    for i, text in enumerate(TEXTS):
        args += ["-p", f"v{i}:={text}"]
    rcl = rcl_values(args)
    for i, text in enumerate(TEXTS):
        ours = loads(text)
        assert same(list(rcl[f"v{i}"]) if isinstance(rcl[f"v{i}"], (list, tuple)) or
                    hasattr(rcl[f"v{i}"], "tolist") else rcl[f"v{i}"], ours), \
            f"{text!r}: rcl {rcl[f'v{i}']!r}, ours {ours!r}"


def test_a_yaml_error_names_its_line():
    with pytest.raises(YamlError) as err:
        loads("plant:\n  ros__parameters:\n    dt: [0.001\n")
    assert err.value.line in (3, 4)
