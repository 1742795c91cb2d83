"""Parameter checks shared by every struct's ``validate()``. No rclpy.

Each raises :class:`ParameterError` naming the parameter, its value and what is allowed.
"""

from __future__ import annotations

import array
import math


class ParameterError(ValueError):
    """A parameter value that is refused; the message names it, its value and what is allowed."""

    def __init__(self, name: str, value, allowed: str):
        super().__init__(f"parameter '{name}' = {value!r} is invalid: {allowed}")
        self.name = name
        self.value = value
        self.allowed = allowed


def _is_number(value) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def require_positive(name: str, value: float) -> None:
    if not (_is_number(value) and math.isfinite(value) and value > 0):
        raise ParameterError(name, value, "must be a finite number > 0")


def require_nonnegative(name: str, value: float) -> None:
    if not (_is_number(value) and math.isfinite(value) and value >= 0):
        raise ParameterError(name, value, "must be a finite number >= 0")


def require_range(name: str, value: float, low: float, high: float, unit: str = "") -> None:
    """A finite number in [low, high]: bounded away from zero where the physics divides by it
    (a length of 1e-300 m made a ZeroDivisionError), and from the absurdly large."""
    if not (_is_number(value) and math.isfinite(value) and low <= value <= high):
        what = "out of range" if _is_number(value) and math.isfinite(value) else \
            "not a finite number"
        raise ParameterError(name, value, f"{what}: must be a number in {low:g}..{high:g}{unit}")


def require_count(name: str, value, high: int) -> None:
    """An integer in 1..high (sizes of loops the node runs every step)."""
    if isinstance(value, bool) or not isinstance(value, int) or not 1 <= value <= high:
        raise ParameterError(name, value, f"must be an integer in 1..{high}")


def require_choice(name: str, value: str, choices) -> None:
    if value not in choices:
        raise ParameterError(name, value, "must be one of " + ", ".join(choices))


def require_bool(name: str, value) -> None:
    if not isinstance(value, bool):
        raise ParameterError(name, value, "must be true or false")


def require_vector(name: str, value, length: int = 3) -> tuple[float, ...]:
    """One finite number per axle (``length`` of them); returns them as a tuple of floats."""
    try:
        values = tuple(float(v) for v in value)
    except (TypeError, ValueError):
        raise ParameterError(name, value, f"must be a list of {length} finite numbers") from None
    if len(values) != length or not all(math.isfinite(v) for v in values):
        raise ParameterError(name, value, f"must be a list of {length} finite numbers")
    return values


def parameter_kind(default) -> str:
    """The kind of a ROS parameter, from its default value."""
    if isinstance(default, bool):
        return "bool"
    if isinstance(default, int):
        return "int"
    if isinstance(default, float):
        return "float"
    if isinstance(default, str):
        return "str"
    if isinstance(default, (list, tuple, array.array)):
        if default and isinstance(default[0], str):
            return "str_list"
        if default and all(isinstance(v, int) and not isinstance(v, bool) for v in default):
            return "int_list"
        return "float_list"
    raise TypeError(f"no parameter kind for {default!r}")


ALLOWED = {"bool": "must be true or false", "int": "must be an integer",
           "float": "must be a number", "str": "must be a string",
           "str_list": "must be a list of strings", "int_list": "must be a list of integers",
           "float_list": "must be a list of numbers"}


def _is_int(v) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


def coerce(name: str, value, kind: str):
    """``value`` as the parameter's kind (an integer for a float becomes that float); raises
    :class:`ParameterError` for any other type."""
    ok = {"bool": lambda v: isinstance(v, bool), "int": _is_int,
          "float": lambda v: isinstance(v, float) or _is_int(v),
          "str": lambda v: isinstance(v, str)}
    if kind in ok:
        if not ok[kind](value):
            raise ParameterError(name, value, ALLOWED[kind])
        return float(value) if kind == "float" else value
    if not isinstance(value, (list, tuple, array.array)):
        raise ParameterError(name, value, ALLOWED[kind])
    item = {"str_list": "str", "int_list": "int", "float_list": "float"}[kind]
    return [coerce(name, v, item) for v in value] if value else []


FIFO_PRIORITY_MAX = 99  # SCHED_FIFO priorities are 1..99 on Linux


def check_fifo_priority(value) -> int:
    """A node's ``fifo_priority``: 0 (the default scheduling) or a SCHED_FIFO priority."""
    if isinstance(value, bool) or not isinstance(value, int) or \
            not 0 <= value <= FIFO_PRIORITY_MAX:
        raise ParameterError("fifo_priority", value, f"an integer in 0..{FIFO_PRIORITY_MAX} "
                             "(0 = the default scheduling)")
    return value
