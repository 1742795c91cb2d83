"""The one decorator the numeric core is compiled with: numba's ``njit`` in nopython mode.

The decorated functions are the only implementation: the nodes and the in-process loop call
the same ones. With ``NUMBA_DISABLE_JIT=1`` they stay the plain Python functions, so the same
source runs uncompiled (the numerics tests run both ways). Compiled code is cached on disk
beside the source (``cache=True``): it is compiled once, on the first run, and later runs load
it. No ``fastmath``: IEEE arithmetic in the order written, so compiled and uncompiled runs
give the same floats.

numba itself is imported only when a kernel is first called. Importing it costs a process
0.5 s, and most of the graph never computes: the disturbance node, the recorder, the live
view and the orchestrator only import modules that define kernels. At that first call every
kernel defined so far becomes a numba dispatcher, and numba is told to type a Kernel as its
dispatcher: a kernel that calls another is compiled against the callee's dispatcher.

Before that, a kernel is looked up in the ahead-of-time build of the same source
(:mod:`pkg_common.aot`, made by ``python -m pkg_bringup.warm``): where it is current and one
of its exports admits the arguments, the call goes there and numba is never imported. That is
how the plant, the controller and the disturbance node run; the in-process loop, whose
kernels are not built ahead of time, imports numba at its first call, and from then on every
kernel goes through numba's dispatchers.
"""

from __future__ import annotations

import os

ENABLED = os.environ.get("NUMBA_DISABLE_JIT", "0") in ("", "0")  # what numba itself reads
_KERNELS: list[Kernel] = []
_READY = False  # numba imported, every kernel so far a dispatcher
_AHEAD: dict | None = None  # the ahead-of-time exports, once looked for
_MISSED: list[str] = []  # the call that no ahead-of-time export admitted, if one did not


class Kernel:
    """A function to compile, standing in for its numba dispatcher until the first call."""

    def __init__(self, function, inline: bool = False):
        self.py_func, self.dispatcher, self.ahead = function, None, None
        self.inline = inline
        self.called = False  # from Python: what the ahead-of-time build exports
        self.__name__, self.__qualname__ = function.__name__, function.__qualname__
        self.__module__, self.__doc__ = function.__module__, function.__doc__

    @property
    def targetoptions(self) -> dict:
        """The dispatcher's options: numba's inliner reads them off a called global (numba
        typing reads the dispatcher itself through ``typeof_impl``, registered below)."""
        return self._compiled().targetoptions

    def _compiled(self):
        if self.dispatcher is None:
            self.dispatcher = _njit(self.py_func, self.inline)
        return self.dispatcher

    def __call__(self, *args):
        if self.dispatcher is None:
            if self.ahead is None:
                self.ahead = _ahead_of_time().get(f"{self.__module__}.{self.__qualname__}", ())
            for export, fits in self.ahead:
                if fits(*args):
                    return export(*args)
            if not _READY:
                _MISSED.append(f"{self.__qualname__}{_shape(args)}")
            _materialize()
        self.called = True
        return self.dispatcher(*args)


def compiled(function=None, *, inline: bool = False):
    """``function`` compiled with numba (nopython, cached, releasing the GIL) at its first
    call; the plain function when numba is disabled. ``@compiled(inline=True)``: its body is
    copied into every compiled caller (numba's ``inline="always"``), for the small kernels a
    step calls once, where the call itself costs more than the work (docs/decisions.md,
    "Inlined kernels"). Python callers still call it as a function."""
    if function is None:
        return lambda f: compiled(f, inline=inline)
    if not ENABLED:
        return function
    if _READY:
        return _njit(function, inline)
    kernel = Kernel(function, inline)
    _KERNELS.append(kernel)
    return kernel


def kernels() -> list:
    """Every kernel defined so far (the ahead-of-time build's input)."""
    return list(_KERNELS)


def mode() -> str:
    """How kernels run in this process so far: "python" (numba disabled), "ahead of time"
    (the extension module, numba not imported), "jit" (numba's dispatchers), or "unused"."""
    if not ENABLED:
        return "python"
    if _READY:
        return "jit" + (f" (numba imported for {_MISSED[0]}: no ahead-of-time export of "
                        "that signature)" if _MISSED else "")
    return "ahead of time" if any(k.ahead for k in _KERNELS) else "unused"


def report(logger, who: str) -> None:
    """Tell ``logger`` (a node's) how its kernels ran: a warning where a call missed the
    ahead-of-time build and made the process import numba (a slower start, docs/compiled.md)."""
    (logger.warning if _MISSED else logger.info)(f"{who}: the numeric core ran {mode()}")


def _shape(value) -> str:
    """An argument's type as a guard sees it, for the log: (float, (float, float), ...)."""
    if isinstance(value, tuple) and not isinstance(value, str):
        return "(" + ", ".join(_shape(v) for v in value) + ")"
    if hasattr(value, "dtype") and hasattr(value, "ndim"):
        return f"{value.dtype}[{value.ndim}d]"
    return type(value).__name__


def _ahead_of_time() -> dict:
    global _AHEAD
    if _AHEAD is None:
        from . import aot

        _AHEAD = aot.load()
    return _AHEAD


def _njit(function, inline: bool = False):
    import numba

    return numba.njit(cache=True, nogil=True, inline="always" if inline else "never")(function)


def _materialize() -> None:
    """numba imported: every kernel so far gets its dispatcher, and numba learns to type a
    Kernel as its dispatcher (``typeof_impl``), so that a compiled kernel calling another
    through a module global compiles against the callee's dispatcher."""
    global _READY
    from numba.extending import typeof_impl

    @typeof_impl.register(Kernel)
    def _typeof_kernel(kernel, context):
        return typeof_impl(kernel._compiled(), context)

    for kernel in _KERNELS:
        kernel._compiled()
    _READY = True
