"""The kernels built ahead of time (pkg_common.aot): the guards keep an export from reading
arguments it would misread, a changed source leaves the module unused, and a node's process
runs on it without numba."""

import json
import subprocess
import sys

import numpy as np
import pytest

from pkg_common import aot

CHILD_PRELUDE = """
import sys
import numpy as np
from pkg_common import jit
from pkg_plant.params import PlantConfig
from pkg_plant.stepper import PlantStepper
import pkg_plant.stepper as stepper
from pkg_disturbance import profiles
args = PlantStepper(PlantConfig(friction_enabled=True)).kernel_args
q, qd, z = (0.1, 0.2, 0.3), (0.4, -0.5, 0.6), (1e-4, -2e-4, 3e-4)
"""


def child(code: str) -> str:
    proc = subprocess.run([sys.executable, "-c", CHILD_PRELUDE + code], capture_output=True,
                          text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return proc.stdout


def test_the_module_is_built_and_current():
    assert aot.load(), (f"no current ahead-of-time module in {aot.DIRECTORY}: "
                        "python -m pkg_bringup.warm builds it")


def test_every_export_of_a_kernel_is_told_apart_by_its_guard():
    """Exports a guard cannot tell apart are one signature twice: the later is never called,
    and the kernel's guard turns strict for nothing (a cold build exported fpt_svd_step and
    rfpt_terms twice, the second for a compiled caller's constants, Literal[int](0))."""
    manifest = json.loads(aot.MANIFEST.read_text())
    for name, entries in manifest["exports"].items():
        specs = [json.dumps(spec) for _, spec in entries]
        assert len(set(specs)) == len(specs), f"{name}: exports with the same guard: {specs}"


def test_only_the_kernels_python_calls_are_exported():
    """A node calls the *_answer kernels; the step kernels and their callees run inside
    compiled code only, so the module has no export of theirs (on a cold build numba gives
    them signatures of their own as it compiles their callers)."""
    exports = json.loads(aot.MANIFEST.read_text())["exports"]
    for called in ("pkg_controllers.fpt_svd.fpt_svd_answer", "pkg_controllers.rfpt.rfpt_answer",
                   "pkg_controllers.slotine_li.slotine_li_answer", "pkg_plant.stepper.euler_step"):
        assert called in exports, sorted(exports)
    for inside in ("pkg_controllers.fpt_svd.fpt_svd_step", "pkg_controllers.rfpt.rfpt_terms",
                   "pkg_controllers.svd_grid.blend_kernel", "pkg_plant.friction.lugre"):
        assert inside not in exports, sorted(exports)


def test_a_compiled_callers_constants_are_not_exported():
    from numba.core import types

    general = (types.float64, types.int64)
    constant = (types.float64, types.IntegerLiteral(0))

    class Overload:
        def __init__(self, args):
            self.signature = types.none(*args)

    class Dispatcher:
        signatures = [general, constant, general]
        overloads = {general: Overload(general), constant: Overload(constant)}

    assert aot._exportable(Dispatcher()) == [types.none(*general)]


def test_a_process_steps_the_plant_without_importing_numba():
    out = child("""
for _ in range(100):
    q, qd, z = stepper.euler_step(q, qd, z, (1.0, 2.0, 3.0), (0.0, 0.0, 0.0), 0.001, *args)[:3]
print(jit.mode(), "numba" in sys.modules)
""")
    assert out.split() == ["ahead", "of", "time", "False"], out


def test_arguments_an_export_would_misread_go_to_numba_with_the_same_numbers():
    """numba.pycc's wrapper crashes on a list for a tuple (a segfault, measured) and reads an
    int64 array as float64 without an error: the guards send such calls to the JIT, which
    types them as they are."""
    out = child("""
class Logger:
    def __init__(self):
        self.lines = []
    def info(self, text):
        self.lines.append(("info", text))
    def warning(self, text):
        self.lines.append(("warning", text))
drive = (1.0, 2.0, 3.0)
good = stepper.euler_step(q, qd, z, drive, (0.0, 0.0, 0.0), 0.001, *args)
assert jit.mode() == "ahead of time"
logger = Logger()
jit.report(logger, "plant")
sines = ((0.5, 0.2, 0.1), (1.0, 2.0, 3.0), (0.0, 0.1, 0.2))
times = np.arange(0, 2_000_000_000, 1_000_000, dtype=np.int64)
table = profiles.sine_table(times, *sines, 0.5, 1.5)
assert jit.mode() == "ahead of time"
listed = stepper.euler_step(list(q), qd, z, drive, (0.0, 0.0, 0.0), 0.001, *args)
print(jit.mode().startswith("jit (numba imported for euler_step(list, (float, float, float)"),
      "numba" in sys.modules)
assert listed == good, (listed, good)
jit.report(logger, "plant")  # the node's last line: a miss is a warning that names the call
assert logger.lines[0] == ("info", "plant: the numeric core ran ahead of time"), logger.lines
assert logger.lines[1][0] == "warning" and "euler_step(list" in logger.lines[1][1], logger.lines
strided = np.repeat(times, 2)[::2]
assert not strided.flags.c_contiguous
assert np.array_equal(profiles.sine_table(strided, *sines, 0.5, 1.5), table)
as_float = profiles.sine_table(times.astype(np.float64), *sines, 0.5, 1.5)
assert np.array_equal(as_float, table)
print("same numbers")
""")
    assert out.split() == ["True", "True", "same", "numbers"], out


@pytest.mark.parametrize("argument, fits", [
    ((1.0, 2.0, 3.0), True), ((1.0, 2.0), False), ([1.0, 2.0, 3.0], False),
    (((1.0, 2.0, 3.0), 2.0, 3.0), True)])
def test_a_guard_admits_tuples_of_the_signatures_length_only(argument, fits):
    assert aot.guard([["t", ["f", "f", "f"]]], strict=False)(argument) is fits


def test_a_guard_admits_contiguous_arrays_of_the_signatures_dtype_and_rank_only():
    fits = aot.guard([["a", "int64", 1]], strict=False)
    assert fits(np.arange(4))
    assert not fits(np.arange(4.0))
    assert not fits(np.arange(4).reshape(2, 2))
    assert not fits(np.arange(8)[::2])
    assert not fits([0, 1, 2])


def test_a_guard_looks_inside_each_new_tuple_and_at_every_array():
    """The last tuple admitted at a position is admitted again by identity (a tuple cannot
    change); another tuple, and every array (whose rank can change in place), is looked at."""
    fits = aot.guard([["t", [["t", ["f", "f"]], "f"]], ["a", "float64", 1]], strict=False)
    nested, array = ((1.0, 2.0), 3.0), np.zeros(3)
    assert fits(nested, array) and fits(nested, array)
    assert not fits(((1.0,), 3.0), array)
    assert not fits(([1.0, 2.0], 3.0), array)
    assert fits(nested, array)
    array.shape = (3, 1)
    assert not fits(nested, array)


def test_a_strict_guard_also_tells_scalars_apart():
    """Where a kernel has several signatures, the scalars choose among them."""
    as_float, as_int = (aot.guard([s], strict=True) for s in ("f", "i"))
    assert as_float(1.0) and as_float(np.float64(1.0)) and not as_float(1)
    assert as_int(1) and as_int(np.int64(1)) and not as_int(1.0) and not as_int(True)


def test_a_changed_kernel_source_leaves_the_module_unused(monkeypatch, tmp_path):
    assert aot.load()
    real = aot._file_of

    def edited(module):
        path = real(module)
        if module != "pkg_plant.friction":
            return path
        copy = tmp_path / path.name
        copy.write_bytes(path.read_bytes().replace(b"sigma", b"sigma ", 1))
        return copy

    monkeypatch.setattr(aot, "_file_of", edited)
    assert aot.load() == {}


def test_lab_no_aot_leaves_it_unused(monkeypatch):
    monkeypatch.setenv(aot.DISABLE, "1")
    assert aot.load() == {}
