"""The numeric core built ahead of time (numba.pycc): an extension module of the same kernels
that a node loads in milliseconds, without importing numba.

numba's import and its first cache load cost a process 0.65 s of CPU (measured: import
0.35 s, the first kernel from the cache 0.30 s). The plant and the controller each paid it at
start-up, on two cores shared with the rest of the graph. The extension module holds the same
kernels compiled by the same LLVM from the same source, one export per signature seen in
``python -m pkg_bringup.warm``; :mod:`pkg_common.jit` binds a kernel to it when it is present
and current, and to numba's dispatcher otherwise.

An export takes its arguments on trust: numba.pycc's wrapper reads a list as a tuple and an
int array as a float one without an error, or crashes the process (measured: a list for a
3-tuple segfaults). So each export has a guard, built from its signature: tuples by
length, arrays by dtype, rank and contiguity, and, where a kernel has more than one
signature, scalars by type. A call that no guard admits goes to numba's JIT.

The module is current when the manifest's key matches: the numba and Python versions and the
SHA-256 of every source file that defines a kernel, and of this file and jit.py. A changed
kernel, or another numba, leaves the module unused until ``warm`` builds it again.
"""

from __future__ import annotations

import hashlib
import importlib.util
import json
import os
import shutil
import sys
import tempfile
from pathlib import Path

DIRECTORY = Path(__file__).with_name("_aot")
NAME = "_lab_core"
MANIFEST = DIRECTORY / "manifest.json"
# The whole in-process loop runs where numba is imported anyway (sweeps, tests, scripts):
# building it ahead of time too would double the build for no node.
JIT_ONLY = ("pkg_controllers.compiled_loop",)
DISABLE = "LAB_NO_AOT"  # set to 1: every kernel through numba's JIT


def _numba_version() -> str:
    from importlib.metadata import version

    return version("numba")


def _file_of(module: str) -> Path:
    loaded = sys.modules.get(module)
    if loaded is not None and getattr(loaded, "__file__", None):
        return Path(loaded.__file__)
    spec = importlib.util.find_spec(module)
    if spec is None or spec.origin is None:
        raise FileNotFoundError(module)
    return Path(spec.origin)


def _key(modules: list[str]) -> str:
    digest = hashlib.sha256(f"{_numba_version()}|{sys.version}|{sys.platform}".encode())
    for module in sorted({*modules, "pkg_common.jit", "pkg_common.aot"}):
        digest.update(module.encode() + b"\0" + _file_of(module).read_bytes())
    return digest.hexdigest()


# ---- the guards --------------------------------------------------------------------------

def _spec(numba_type):
    """An argument's type as JSON: "f", "i", "b"; ["t", [...]]; ["a", dtype, ndim]."""
    from numba.core import types

    if isinstance(numba_type, types.Literal):
        raise TypeError(f"a constant, {numba_type}")
    if isinstance(numba_type, types.BaseTuple):
        return ["t", [_spec(t) for t in numba_type.types]]
    if isinstance(numba_type, types.Array):
        if numba_type.layout != "C":
            raise TypeError(f"array layout {numba_type.layout}")
        return ["a", str(numba_type.dtype), numba_type.ndim]
    if isinstance(numba_type, types.Boolean):
        return "b"
    if isinstance(numba_type, types.Integer):
        return "i"
    if isinstance(numba_type, types.Float):
        return "f"
    raise TypeError(f"no guard for {numba_type}")


def _check(spec, strict: bool):
    """A test of one argument against its spec, or None where any value passes."""
    import numpy as np

    if spec == "f":
        return (lambda v: isinstance(v, (float, np.floating))) if strict else None
    if spec == "i":
        return (lambda v: isinstance(v, (int, np.integer)) and
                not isinstance(v, (bool, np.bool_))) if strict else None
    if spec == "b":
        return (lambda v: isinstance(v, (bool, np.bool_))) if strict else None
    if spec[0] == "a":
        dtype, ndim = np.dtype(spec[1]), spec[2]
        return lambda v: (type(v) is np.ndarray and v.dtype == dtype and v.ndim == ndim
                          and v.flags.c_contiguous)
    length = len(spec[1])
    inner = _checks(spec[1], strict)
    if not inner:
        return lambda v: isinstance(v, tuple) and len(v) == length
    return lambda v: isinstance(v, tuple) and len(v) == length and _all(inner, v)


def _checks(specs: list, strict: bool) -> tuple:
    """(position, test) for each item of ``specs`` that has a test."""
    return tuple((k, c) for k, c in enumerate(_check(spec, strict) for spec in specs) if c)


def _all(checks: tuple, values) -> bool:
    for k, check in checks:
        if not check(values[k]):
            return False
    return True


def guard(specs: list, strict: bool):
    """A function of the export's arguments: true where the export reads them as numba
    would type them (tuples by length, arrays by dtype, rank and contiguity, and with
    ``strict`` scalars by type).

    A tuple is immutable, so the last one admitted at each position is admitted again without
    a look inside: a law's trajectory, gains and geometry, and the plant's parameters, are the
    same objects at every call. Holding it keeps its id from being reused."""
    checks, count = _checks(specs, strict), len(specs)
    tuples = frozenset(k for k, spec in enumerate(specs) if spec[0] == "t")
    admitted = [None] * count

    def admits(*args) -> bool:
        if len(args) != count:
            return False
        for k, check in checks:
            value = args[k]
            if value is admitted[k]:
                continue
            if not check(value):
                return False
            if k in tuples:
                admitted[k] = value
        return True

    return admits


# ---- build and load ----------------------------------------------------------------------

def _exportable(dispatcher) -> list:
    """The dispatcher's full signatures that a Python caller can reach, each once. A compiled
    caller that passes a constant (``0``, ``False``) gets an overload typed ``Literal[int](0)``,
    a specialisation for that value that no Python call needs; exported beside the general
    overload, it would also make the kernel's guard check every scalar, at each call."""
    from numba.core import types

    seen = []
    for signature in dispatcher.signatures:
        if any(isinstance(t, types.Literal) for t in signature):
            continue
        full = dispatcher.overloads[signature].signature
        if full not in seen:
            seen.append(full)
    return seen


def build(kernels, log=print) -> Path:
    """The extension module of every kernel's signatures so far (their dispatchers must have
    run: ``warm`` runs every law's loop and its step-by-step Python loop first)."""
    from numba.pycc import CC

    DIRECTORY.mkdir(exist_ok=True)
    cc = CC(NAME)
    # Built aside and renamed into place: a running node keeps the module it mapped.
    staging = Path(tempfile.mkdtemp(dir=DIRECTORY, prefix=".build-"))
    cc.output_dir = str(staging)
    exports, modules = {}, set()
    for kernel in kernels:
        modules.add(kernel.__module__)
        # Only what Python called: a kernel that only compiled code calls is compiled into
        # its callers (a fresh compile also gives it signatures of its own).
        if kernel.__module__ in JIT_ONLY or kernel.dispatcher is None or not kernel.called:
            continue
        entries = []
        for i, full in enumerate(_exportable(kernel.dispatcher)):
            try:
                specs = [_spec(t) for t in full.args]
            except TypeError as err:
                log(f"aot: {kernel.__qualname__} {full}: left to the JIT ({err})")
                continue
            symbol = f"{kernel.__name__}__{i}"
            cc.export(symbol, full)(kernel.py_func)
            entries.append([symbol, specs])
        if entries:
            exports[f"{kernel.__module__}.{kernel.__qualname__}"] = entries
    MANIFEST.unlink(missing_ok=True)  # a half-built module is never current
    try:
        cc.compile()
        os.replace(staging / cc.output_file, DIRECTORY / cc.output_file)
    finally:
        shutil.rmtree(staging, ignore_errors=True)
    manifest = {"key": _key(sorted(modules)), "modules": sorted(modules), "exports": exports}
    with tempfile.NamedTemporaryFile("w", dir=DIRECTORY, delete=False) as out:
        json.dump(manifest, out, indent=1)
    os.replace(out.name, MANIFEST)
    return DIRECTORY / cc.output_file


def load() -> dict:
    """{kernel's qualified name: [(export, guard), ...]} of the current module; empty where
    there is none, it is stale, or LAB_NO_AOT is set."""
    if os.environ.get(DISABLE, "0") not in ("", "0"):
        return {}
    try:
        manifest = json.loads(MANIFEST.read_text())
        if manifest["key"] != _key(manifest["modules"]):
            return {}
        found = sorted(DIRECTORY.glob(f"{NAME}.*.so")) + sorted(DIRECTORY.glob(f"{NAME}.*.pyd"))
        spec = importlib.util.spec_from_file_location(NAME, found[0])
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
    except (OSError, ValueError, KeyError, IndexError, ImportError):
        return {}
    out = {}
    for name, entries in manifest["exports"].items():
        strict = len(entries) > 1
        out[name] = [(getattr(module, symbol), guard(specs, strict)) for symbol, specs in entries]
    return out
