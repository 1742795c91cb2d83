"""Strings from outside (a bag's topic names, its custom_data) made safe to print. No rclpy.

A bag is data: a name holding terminal escape codes must not set the terminal's title or
clear its screen. Control characters (C0, DEL, C1) and lone surrogates are shown escaped, as
Python's ``repr`` would; everything else prints as it is.
"""

from __future__ import annotations

import re

_UNSAFE = re.compile(r"[\x00-\x1f\x7f-\x9f\ud800-\udfff]")


def escaped(text) -> str:
    """``text`` with every control character written as an escape (``\\x1b``, ``\\n``)."""
    text = str(text)
    return _UNSAFE.sub(lambda m: repr(m.group())[1:-1], text)
