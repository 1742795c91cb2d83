"""One sweep point on a worker: its closed loop (:func:`run_loop`, from the nodes' parameter
values, which the tests reuse) and the row of metrics of its settled window; a Dask task runs
a batch of them. No rclpy."""

from __future__ import annotations

import math

import numpy as np
from pkg_controllers.closed_loop import run_closed_loop
from pkg_controllers.compiled_loop import LoopBuffers

from pkg_analysis import metrics

from .sweep_spec import Axis, Spec, point_values

BEFORE_BREAKDOWN = 0.5  # [s] p̂3 is read this long before a point diverges


COLUMNS = ("rms_1", "rms_2", "rms_3", "max_abs_1", "max_abs_2", "max_abs_3", "tv_1", "tv_2",
           "tv_3", "diverged", "diverged_at", "p_hat_1", "p_hat_2", "p_hat_3",
           "p_hat_3_before_breakdown", "p_hat_3_max", "alpha_at_bound", "worker")


def run_point(spec: Spec, law: str, point: dict, values: dict | None = None,
              buffers: LoopBuffers | None = None) -> dict:
    """One closed loop, as the graph would run it; the metrics of its settled window.
    ``values``: the nodes' parameter values, resolved by the client (``point_values``), so
    that a worker needs the packages alone: no ROS environment, no scenario files.
    ``buffers``: reused from the caller's previous point (the loop's arrays are read here and
    not kept)."""
    values = values if values is not None else point_values(spec, law, point)
    result = run_loop(values, buffers=buffers)
    row = metrics_row(result, spec, metrics.settled_start(result.t, spec.settle))
    row["alpha_at_bound"] = alpha_at_bound(result, values["controller"])
    return row


def alpha_at_bound(result, controller: dict) -> float | None:
    """FPT/SVD: the share of steps whose α estimate exceeds ``fpt_svd.alpha_max`` (the bound
    sets the step); None for another law or the literal α (alpha_max = 0)."""
    raw = result.internals.get("alpha_raw")
    bound = float(controller.get("fpt_svd.alpha_max", 0.0))
    if raw is None or not len(raw) or not bound > 0:
        return None
    return float(np.mean(raw[np.isfinite(raw)] > bound))


def _first_row(mask: np.ndarray) -> int | None:
    """The first row of the (N, k) ``mask`` with a true entry (np.flatnonzero on the flat
    array: a tenth of the time of ``mask.any(axis=1)`` over (N, 3))."""
    flat = np.flatnonzero(mask)
    return int(flat[0]) // mask.shape[1] if len(flat) else None


def metrics_row(result, spec: Spec, start: float) -> dict:
    error = result.q - result.q_nominal
    row = {}
    first = int(np.searchsorted(result.t, start))  # t is increasing: the window is a suffix
    window = slice(first, None)
    lost = ~np.isfinite(error)
    far = _first_row(lost | (np.abs(error) > spec.max_error))
    diverged_at = None
    if result.failure is not None:
        diverged_at = float(result.t[-1] + (result.t[1] - result.t[0] if len(result.t) > 1
                                            else 0.0))
    if far is not None:
        diverged_at = float(result.t[far]) if diverged_at is None else \
            min(diverged_at, float(result.t[far]))
    # the report's own figures, but its integrals
    tracking = metrics.tracking(result.t[window], error[window], integrals=False)
    effort = metrics.effort(result.effort[window])
    for k in range(3):
        row[f"rms_{k + 1}"] = float(tracking["rms"][k])
        row[f"max_abs_{k + 1}"] = float(tracking["max_abs"][k])
        row[f"tv_{k + 1}"] = float(effort["total_variation"][k]) if len(result.t) - first > 1 \
            else math.nan
    row["diverged"] = diverged_at is not None
    row["diverged_at"] = diverged_at
    row["settled_from_s"] = float(start)  # the window used (points.jsonl; the report says it)
    for k in range(3):
        p = result.internals.get(f"p_hat_{k + 1}")
        row[f"p_hat_{k + 1}"] = float(p[-1]) if p is not None and len(p) else None
    p3 = result.internals.get("p_hat_3")  # its drift raises the cart's gain K_D + Λ p̂3
    row["p_hat_3_max"] = float(np.nanmax(p3)) if p3 is not None and len(p3) else None
    row["p_hat_3_before_breakdown"] = None
    if p3 is not None and len(p3) and diverged_at is not None:
        # the breakdown: |e| first beyond a tenth of --max-error (the blow-up's start, which
        # may come seconds before the plant's bounds end the run); p̂3 0.5 s before it
        beyond = _first_row(lost | (np.abs(error) > spec.max_error / 10))
        onset = float(result.t[beyond]) if beyond is not None else diverged_at
        before = np.searchsorted(result.t, onset - BEFORE_BREAKDOWN)
        row["p_hat_3_before_breakdown"] = float(p3[min(before, len(p3) - 1)])
    return row


def run_batch(spec_dict: dict, tasks: list) -> list:
    """Dask task: several (law, point) pairs; rows with the worker's address."""
    try:
        from distributed import get_worker

        where = get_worker().address
    except (ImportError, ValueError):
        where = "local"
    spec = Spec(tuple(spec_dict["laws"]), tuple(Axis(n, tuple(v)) for n, v in
                                                spec_dict["axes"]),
                spec_dict["scenario"], spec_dict["duration"], spec_dict["settle"],
                spec_dict["max_error"])
    rows, buffers = [], LoopBuffers()
    for law, point, values in tasks:
        row = run_point(spec, law, point, values, buffers)
        rows.append({"law": law, **point, **row, "worker": where})
    return rows


def run_loop(values: dict, compiled: bool = True, buffers: LoopBuffers | None = None):
    """The in-process closed loop of the nodes' parameter ``values`` (a LoopResult); a
    built-in law runs it compiled unless ``compiled`` is false (pkg_controllers.closed_loop),
    into ``buffers`` where given."""
    stepper, law, initial, settings, disturbance, controller = loop_parts(values)
    return run_closed_loop(stepper, law, initial, settings.duration, settings.dt, disturbance,
                           effort_limit=controller["effort_limit"], settings=settings,
                           observe_applied=controller["observe_applied"], compiled=compiled,
                           buffers=buffers)


def loop_parts(values: dict):
    """(stepper, law, initial state, plant settings, disturbance profile or None, the
    controller's values): the loop of the nodes' parameter ``values``, built as they build it."""
    from pkg_controllers.laws import configure as configure_controller
    from pkg_controllers.laws import make_law
    from pkg_disturbance.profiles import configure as configure_disturbance
    from pkg_disturbance.profiles import make_profile
    from pkg_plant.run_settings import configure as configure_plant
    from pkg_plant.stepper import PlantStepper

    settings, plant_config, initial = configure_plant(values["plant"])
    disturbance = None
    if settings.use_disturbance:
        config = configure_disturbance(values["disturbance"])
        disturbance = make_profile(config, np.random.default_rng(config.seed))
    controller = values["controller"]
    return (PlantStepper(plant_config), make_law(configure_controller(controller)), initial,
            settings, disturbance, controller)
