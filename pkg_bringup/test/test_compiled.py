"""The compiled core (issue 27) against its own source: the compiled in-process loop equals
the step-by-step Python loop bit for bit, and the whole source run uncompiled
(``NUMBA_DISABLE_JIT=1``, plain Python) agrees with it, every scenario x law over 20 s."""

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from pkg_bringup.sweep import Spec, point_values, run_loop

SCENARIOS = ("exact", "imprecise", "friction", "disturbance", "friction_disturbance")
LAWS = ("slotine_li", "slotine_li_fixed", "fpt_svd", "rfpt", "slotine_li_sigma",
        "slotine_li_emod", "slotine_li_deadzone", "slotine_li_projection")  # every built-in
SERIES = ("q", "qd", "effort", "disturbance", "friction", "bristle_state", "q_nominal",
          "qd_nominal")
UNCOMPILED = """
import sys
import numpy as np
from pkg_common import jit
from pkg_bringup.sweep import Spec, point_values, run_loop
assert not jit.ENABLED
out = {}
for scenario, law in (a.split(":") for a in sys.argv[2:]):
    r = run_loop(point_values(Spec((law,), (), scenario, 20.0, 0.5, 1.0), law, {}))
    out.update({f"{scenario}:{law}:{k}": getattr(r, k) for k in %r})
    out.update({f"{scenario}:{law}:internals:{k}": v for k, v in r.internals.items()})
np.savez(sys.argv[1], **out)
""" % (SERIES,)


def values(scenario: str, law: str) -> dict:
    return point_values(Spec((law,), (), scenario, 20.0, 0.5, 1.0), law, {})


@pytest.mark.parametrize("scenario", SCENARIOS)
@pytest.mark.parametrize("law", LAWS)
def test_the_compiled_loop_equals_the_python_loop_bit_for_bit(scenario, law):
    compiled, stepwise = (run_loop(values(scenario, law), compiled=c) for c in (True, False))
    assert len(compiled.t) == 20000 and compiled.failure is None
    for name in SERIES:
        assert np.array_equal(getattr(compiled, name), getattr(stepwise, name)), name
    assert compiled.internals.keys() == stepwise.internals.keys()
    for name, series in compiled.internals.items():
        assert np.array_equal(series, stepwise.internals[name], equal_nan=True), name


def test_uncompiled_source_agrees_with_the_compiled_within_1e_12(tmp_path):
    """The same source as plain Python: every series within 1e-12 relative of its largest
    value (observed: equal bit for bit; the two run the same IEEE operations in the same
    order, and math.sin / exp / cos are the same libm calls)."""
    target = tmp_path / "uncompiled.npz"
    cases = [f"{s}:{law}" for s in SCENARIOS for law in LAWS]
    env = {**os.environ, "NUMBA_DISABLE_JIT": "1"}
    proc = subprocess.run([sys.executable, "-c", UNCOMPILED, str(target), *cases], env=env,
                          capture_output=True, text=True, timeout=900, cwd=Path(__file__).parent)
    assert proc.returncode == 0, proc.stderr[-3000:]
    plain = np.load(target)
    worst, identical = 0.0, True
    for case in cases:
        scenario, law = case.split(":")
        r = run_loop(values(scenario, law))
        got = {**{k: getattr(r, k) for k in SERIES},
               **{f"internals:{k}": v for k, v in r.internals.items()}}
        for name, series in got.items():
            other = plain[f"{case}:{name}"]
            scale = max(np.nanmax(np.abs(series)), 1e-300)
            difference = np.nanmax(np.abs(series - other)) if series.size else 0.0
            assert difference <= 1e-12 * scale, (case, name, difference / scale)
            assert np.array_equal(np.isnan(series), np.isnan(other)), (case, name)
            worst = max(worst, difference / scale)
            identical &= np.array_equal(series, other, equal_nan=True)
    print(f"uncompiled against compiled: largest relative difference {worst:.3g}, "
          f"{'identical' if identical else 'not identical'}")
