"""The one decorator the numeric core is compiled with: numba's ``njit`` in nopython mode.

The decorated functions are the only implementation: the nodes and the in-process loop call
the same ones. With ``NUMBA_DISABLE_JIT=1`` numba hands back the plain Python functions, so the
same source runs uncompiled (the numerics tests run both ways). Compiled code is cached on
disk beside the source (``cache=True``), so a node compiles once, on its first run, and later
starts load the machine code. No ``fastmath``: IEEE arithmetic in the order written, so that
compiled and uncompiled runs give the same floats.
"""

from __future__ import annotations

import os

import numba

ENABLED = os.environ.get("NUMBA_DISABLE_JIT", "0") in ("", "0")  # what numba itself reads


def compiled(function):
    """``function`` compiled with numba (nopython, cached, releasing the GIL)."""
    return numba.njit(cache=True, nogil=True)(function)
