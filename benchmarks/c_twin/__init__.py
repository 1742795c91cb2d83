"""The C twin of the compiled loop (``slotine_li_twin.c``): built with the system's C compiler,
fed the very numbers the compiled loop gets, and its output read back. No rclpy.

:func:`loop_inputs` builds a scenario's plant and law as :func:`pkg_bringup.sweep_point.run_loop`
does and returns what :func:`pkg_controllers.compiled_loop.run_compiled` is called with;
:func:`write_inputs` writes them for the twin, every float as a hex float (exact).
"""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import numpy as np

SOURCE = Path(__file__).with_name("slotine_li_twin.c")
FLAGS = ("-std=c99", "-O2")  # -std=c99: no a*b+c contracted into one rounding


def compiler() -> str | None:
    return shutil.which("cc") or shutil.which("gcc") or shutil.which("clang")


def build(folder: Path, flags=FLAGS) -> Path | None:
    """The twin built into ``folder``, or None where the machine has no C compiler."""
    cc = compiler()
    if cc is None:
        return None
    target = Path(folder) / "slotine_li_twin"
    subprocess.run([cc, *flags, "-o", str(target), str(SOURCE), "-lm"], check=True,
                   capture_output=True, text=True)
    return target


def loop_inputs(scenario: str = "friction", law: str = "slotine_li", duration: float = 20.0,
                point: dict | None = None):
    """(kind, law_args, plant_args, settings, initial, disturbance table, effort_limit,
    observe_applied, nominal_dt, steps): run_compiled's arguments for the scenario's loop,
    with ``point``'s parameters (``{"plant:delay_steps": 20}``) as a sweep sets them."""
    from pkg_bringup.sweep_point import loop_parts
    from pkg_bringup.sweep_spec import Spec, point_values
    from pkg_controllers.closed_loop import disturbance_table
    from pkg_controllers.compiled_loop import law_kernel

    values = point_values(Spec((law,), (), scenario, duration, 0.5, 1.0), law, point or {})
    stepper, law_object, initial, settings, disturbance, controller = loop_parts(values)
    kind, law_args = law_kernel(law_object)
    steps = round(settings.duration / settings.dt)
    times_ns = np.arange(steps, dtype=np.int64) * settings.dt_ns
    return (kind, law_args, stepper.kernel_args, settings, initial,
            disturbance_table(disturbance, times_ns), float(controller["effort_limit"]),
            bool(controller["observe_applied"]), float(settings.dt), steps)


def write_inputs(path: Path, inputs) -> None:
    """The twin's input file: run_compiled's numbers, in the order slotine_li_twin.c reads."""
    from pkg_controllers.compiled_loop import SLOTINE_LI

    kind, law_args, plant_args, s, initial, table, effort_limit, _, nominal_dt, steps = inputs
    if kind != SLOTINE_LI:
        raise ValueError("the C twin runs a Slotine-Li law")
    trajectory, gains, geometry, adaptation, p_hat0 = law_args
    adapt, rule, gain_inv = adaptation.on, adaptation.rule, adaptation.gain_inv
    if rule != 0:
        raise ValueError("the C twin runs the gradient rule")
    products, paper, friction_on, axle1, axle2, axle3, substeps = plant_args
    words = [steps, float(s.dt), int(s.dt_ns), float(s.effort_limit),
             float(s.saturation_limit), float(s.max_position), float(s.max_velocity),
             int(s.delay_steps), effort_limit, nominal_dt, *products, int(paper),
             int(friction_on), int(substeps), *axle1, *axle2, *axle3,
             *(x for part in trajectory for x in part), *gains, *geometry[:3],
             int(geometry[3]), *gain_inv, int(adapt), *p_hat0, *initial.q, *initial.qd,
             *initial.bristle_state, *np.asarray(table, dtype=float).ravel()]
    Path(path).write_text(" ".join(w.hex() if isinstance(w, float) else str(int(w))
                                   for w in map(_number, words)) + "\n")


def _number(w):
    return float(w) if isinstance(w, (float, np.floating)) else int(w)


def read_output(path: Path, steps: int) -> dict:
    data = Path(path).read_bytes()
    count, ended = np.frombuffer(data[:16], dtype=np.int64)
    values = np.frombuffer(data[16:], dtype=float)
    rows = values[:8 * steps * 3].reshape(8, steps, 3)
    internals = values[8 * steps * 3:].reshape(steps, 6)
    return {"count": int(count), "ended": int(ended), "rows": rows, "internals": internals}
