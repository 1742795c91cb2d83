"""Metrics of a run, per joint. Integrals use the trapezoidal rule on the sample times.

tracking error e = q - q^N: RMS, max |e|, mean (bias), IAE = ∫|e|, ISE = ∫e², ITAE = ∫t|e|;
control effort Q: RMS and total variation Σ|Q_{n+1} - Q_n| (chattering);
adapted parameters p̂: range and the time spent below zero; friction work ∫ F q̇ dt.

Each tracking and effort figure is given twice: over the whole run, and over the settled
window t >= settle (default 5 s, DESIGN: figures of merit), which leaves out the start
transient of q̇(0) = 0. A run no longer than ``settle`` has its last half as settled window.
"""

from __future__ import annotations

import json
import math

import numpy as np
from pkg_common.names import JOINT_NAMES

SETTLE = 5.0  # [s] start of the settled window


def _integral(y: np.ndarray, t: np.ndarray, axis: int = 0) -> np.ndarray:
    return np.trapezoid(y, t, axis=axis)


def _by_joint(values: np.ndarray, t: np.ndarray | None = None):
    """(k, N) rows of the (N, k) ``values`` with every joint finite (and their times): numpy
    reduces a (k, N) array along its rows 10-25x faster than an (N, k) one along its columns
    (0.02 against 0.3-0.5 ms a figure for a 20 s run)."""
    rows = np.ascontiguousarray(values.T)
    ok = np.isfinite(rows).all(axis=0)
    if ok.all():
        return rows, t
    return rows[:, ok], (t[ok] if t is not None else None)


def tracking(t: np.ndarray, error: np.ndarray, integrals: bool = True) -> dict:
    """Per-joint metrics of the tracking error ``error`` (N, k) at times ``t`` (N,);
    ``integrals`` false leaves out IAE, ISE and ITAE (a sweep point's row has none)."""
    e, t = _by_joint(error, t)
    names = ("rms", "max_abs", "mean") + (("iae", "ise", "itae") if integrals else ())
    if len(t) == 0:
        nan = np.full(error.shape[1], np.nan)
        return {k: nan for k in names}
    a = np.abs(e)
    out = {"rms": np.sqrt(np.mean(e * e, axis=1)), "max_abs": a.max(axis=1),
           "mean": e.mean(axis=1)}
    if integrals:
        out.update({"iae": _integral(a, t, 1), "ise": _integral(e * e, t, 1),
                    "itae": _integral((t - t[0]) * a, t, 1)})
    return out


def effort(values: np.ndarray) -> dict:
    v, _ = _by_joint(values)
    if v.shape[1] == 0:
        nan = np.full(values.shape[1], np.nan)
        return {"rms": nan, "total_variation": nan}
    return {"rms": np.sqrt(np.mean(v * v, axis=1)),
            "total_variation": np.abs(np.diff(v, axis=1)).sum(axis=1)}


def parameter(t: np.ndarray, p: np.ndarray) -> dict:
    """Range of one adapted parameter and the time it spends below zero [s]."""
    ok = np.isfinite(p)
    t, p = t[ok], p[ok]
    dt = np.diff(t, append=t[-1] + (t[-1] - t[-2] if len(t) > 1 else 0.0))
    return {"min": float(p.min()), "max": float(p.max()), "final": float(p[-1]),
            "time_below_zero": float(dt[p < 0].sum())}


def friction_work(t: np.ndarray, force: np.ndarray, velocity: np.ndarray) -> np.ndarray:
    """∫ F q̇ dt per axle [J]: the energy the friction took out of the motion."""
    ok = np.all(np.isfinite(force), axis=1)
    if not ok.any():
        return np.full(force.shape[1], np.nan)
    return _integral(force[ok] * velocity[ok], t[ok])


def estimates(run) -> dict:
    """The adapted parameters p̂1, p̂2, p̂3 of eq (13) and the cart mass they imply,
    M̂ = p̂3 - p̂1 - p̂2 (p = [m1, m2, M + m1 + m2]), by name; empty for a law without p̂."""
    if "p_hat_1" not in run.internals:
        return {}
    p1, p2, p3 = (run.internals[f"p_hat_{k}"] for k in (1, 2, 3))
    return {"p_hat_1": p1, "p_hat_2": p2, "p_hat_3": p3, "M_hat": p3 - p1 - p2}


ALPHA_MAX_DEFAULT = 1.0  # fpt_svd.alpha_max when a bag does not say (pkg_controllers.fpt_svd)


def alpha_bound(run) -> float | None:
    """FPT/SVD's bound α_max of the run (its provenance, else the law's default); None for
    another law, 0 for the literal α (no bound)."""
    if "alpha_raw" not in run.internals:
        return None
    try:  # the controller's parameters, as the recorder wrote them (JSON)
        given = json.loads(getattr(run, "provenance", {}).get("parameters.controller", "{}"))
        value = float(given.get("fpt_svd.alpha_max", ALPHA_MAX_DEFAULT))
    except (AttributeError, TypeError, ValueError):  # a bag is data: malformed = not said
        return ALPHA_MAX_DEFAULT
    return value if math.isfinite(value) and value >= 0 else ALPHA_MAX_DEFAULT


def alpha_bound_share(run) -> float | None:
    """The share of FPT/SVD's steps whose α estimate K_n D_min / (√3 max|c_l|) exceeds α_max,
    so that the bound, not the estimate, sets the step; None for another law."""
    bound = alpha_bound(run)
    if bound is None:
        return None
    raw = run.internals["alpha_raw"]
    raw = raw[np.isfinite(raw)]
    if not len(raw):
        return None
    return float(np.mean(raw > bound)) if bound > 0 else 0.0


def settled_start(t: np.ndarray, settle: float = SETTLE) -> float:
    """Where the settled window starts [s]: ``settle``, or half the run when it is shorter."""
    if len(t) == 0:
        return settle
    return settle if t[-1] > settle else float(t[0] + (t[-1] - t[0]) / 2)


def summarize(run, settle: float = SETTLE) -> dict:
    """Everything above for a :class:`pkg_analysis.run_data.RunData`, as a flat dict; the
    settled-window figures carry the suffix ``_settled``."""
    start = settled_start(run.t, settle)
    out = {"run": run.name, "law": run.law, "duration_s": float(run.t[-1] - run.t[0])
           if len(run.t) > 1 else 0.0, "truncated": run.truncated, "settled_from_s": start}
    window = run.t >= start
    for suffix, mask in (("", slice(None)), ("_settled", window)):
        for key, value in tracking(run.t[mask], run.error[mask]).items():
            for name, v in zip(JOINT_NAMES, value):
                out[f"e_{key}{suffix}.{name}"] = float(v)
        for key, value in effort(run.effort[mask]).items():
            for name, v in zip(JOINT_NAMES, value):
                out[f"Q_{key}{suffix}.{name}"] = float(v)
    for name, v in zip(JOINT_NAMES, friction_work(run.t, run.friction, run.qd)):
        out[f"friction_work.{name}"] = float(v)
    for name, p in estimates(run).items():
        if np.isfinite(p).any():
            for key, v in parameter(run.t, p).items():
                out[f"{name}.{key}"] = v
    share = alpha_bound_share(run)
    if share is not None:
        out["alpha_at_bound_share"] = share
    if "out_of_region" in run.internals:
        out["fpt_out_of_region_steps"] = int(np.nansum(run.internals["out_of_region"]))
    return out
