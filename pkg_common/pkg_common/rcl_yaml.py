"""YAML values read as rcl reads parameters (``-p NAME:=VALUE`` and ``--params-file``). No rclpy.

PyYAML follows YAML 1.1, where ``1e3`` is a string (a float needs a dot); rcl's parser
(rcl_yaml_param_parser, ``get_value``) takes every unquoted scalar in this order: a boolean
word (``true``/``yes``/``on``/``y`` and their opposites, in three spellings), an integer as
``strtoll(value, &end, 0)`` reads it whole (so ``0x10`` is 16 and ``010`` is 8), a double as
``strtod`` reads it whole (``1e3``, ``.5``, ``inf``) or YAML's ``.inf``/``.nan``, and else a
string. Quoted scalars and ``!!str`` are strings. run_experiment checks the values a node
will get, so it must read them the same way.
"""

from __future__ import annotations

import math
import re

import yaml

_TRUE = {"y", "Y", "yes", "Yes", "YES", "true", "True", "TRUE", "on", "On", "ON"}
_FALSE = {"n", "N", "no", "No", "NO", "false", "False", "FALSE", "off", "Off", "OFF"}
_C_INT = re.compile(r"\s*([+-]?)(0[xX][0-9a-fA-F]+|0[0-7]*|[1-9][0-9]*)")
_C_DOUBLE = re.compile(r"\s*[+-]?((\d+\.?\d*|\.\d+)([eE][+-]?\d+)?|inf(inity)?|nan)",
                       re.IGNORECASE)
_YAML_SPECIAL = {".nan": math.nan, ".NaN": math.nan, ".NAN": math.nan}
for _sign, _factor in (("", 1.0), ("+", 1.0), ("-", -1.0)):
    for _word in (".inf", ".Inf", ".INF"):
        _YAML_SPECIAL[_sign + _word] = _factor * math.inf
INT64 = (-(2 ** 63), 2 ** 63 - 1)
_STR = "tag:yaml.org,2002:str"
_RESOLVER = yaml.resolver.Resolver()  # what PyYAML would make of a plain scalar


class YamlError(ValueError):
    """A YAML syntax error, with the line it is on (1-based) when known."""

    def __init__(self, message: str, line: int | None):
        super().__init__(message)
        self.line = line


def scalar(text: str, quoted: bool = False):
    """One scalar's value as rcl gives it."""
    if quoted:
        return text
    if text in _TRUE:
        return True
    if text in _FALSE:
        return False
    match = _C_INT.fullmatch(text)
    if match:
        sign, digits = match.groups()
        base = 16 if digits[:2] in ("0x", "0X") else 8 if digits[0] == "0" else 10
        value = int(digits, base) * (-1 if sign == "-" else 1)
        if INT64[0] <= value <= INT64[1]:
            return value
    if text in _YAML_SPECIAL:
        return _YAML_SPECIAL[text]
    if _C_DOUBLE.fullmatch(text):
        value = float(text)
        if not math.isinf(value) or "inf" in text.lower():  # strtod's ERANGE: a string
            return value
    return text


def _value(node):
    if isinstance(node, yaml.ScalarNode):
        explicit_str = node.tag == _STR and node.style is None and \
            _RESOLVER.resolve(yaml.ScalarNode, node.value, (True, False)) != _STR
        return scalar(node.value, quoted=node.style in ("'", '"') or explicit_str)
    if isinstance(node, yaml.SequenceNode):
        return [_value(item) for item in node.value]
    if isinstance(node, yaml.MappingNode):
        return {_value(key): _value(item) for key, item in node.value}
    raise YamlError(f"unsupported YAML node {node!r}", None)


def loads(text: str):
    """A YAML document, every scalar read as rcl reads it. Raises YamlError."""
    try:
        node = yaml.compose(text, Loader=yaml.SafeLoader)
    except yaml.MarkedYAMLError as err:
        mark = err.problem_mark or err.context_mark
        problem = " ".join(p for p in (err.context, err.problem) if p)
        raise YamlError(problem or str(err), mark.line + 1 if mark else None) from None
    except yaml.YAMLError as err:
        raise YamlError(str(err).splitlines()[0], None) from None
    return None if node is None else _value(node)
