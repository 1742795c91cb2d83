"""The paper's claims (DESIGN's table), each measured on the runs of the study.

Every claim returns (statement, measured numbers, holds?). ``runs`` maps
'<scenario>-<law>' to a :class:`pkg_analysis.run_data.RunData`.
"""

from __future__ import annotations

import numpy as np

from . import metrics


def _rms(run, joints=slice(0, 2)):
    return metrics.tracking(run.t, run.error)["rms"][joints]


def _bias(run, joints=slice(0, 2)):
    m = metrics.tracking(run.t, run.error)
    return np.abs(m["mean"][joints]) / m["rms"][joints]


def _fmt(values) -> str:
    return "[" + ", ".join(f"{v:.3g}" for v in np.atleast_1d(values)) + "]"


def exact_adaptive_equals_fixed(runs):
    a, f = runs["exact-slotine_li"], runs["exact-slotine_li_fixed"]
    n = min(len(a.t), len(f.t))
    diff = np.abs(a.q[:n] - f.q[:n]).max(axis=1)
    late = diff[a.t[:n] >= 1.0]
    whole, after = float(diff.max()), float(late.max()) if len(late) else float("nan")
    return ("exact: Slotine-Li adaptive ≈ its fixed-parameter run (Fig. 2)",
            f"max abs(q_adaptive - q_fixed) = {whole:.3g} rad over the run, {after:.3g} rad "
            "after t = 1 s (the start transient of q̇(0)=0)", bool(after < 1e-3))


def imprecise_bias(runs):
    sl, fpt = runs["imprecise-slotine_li"], runs["imprecise-fpt_svd"]
    fixed = runs["imprecise-slotine_li_fixed"]
    compensate = bool(np.all(_rms(sl) < _rms(fixed)) and np.all(_rms(fpt) < _rms(fixed)))
    centred = bool(np.all(_bias(fpt) <= 0.2) and np.all(_bias(sl) > _bias(fpt)))
    return ("imprecise: both compensate; FPT/SVD error centred on zero, Slotine-Li biased "
            "(Figs. 4-6)",
            f"RMS e1,e2: SL {_fmt(_rms(sl))}, FPT {_fmt(_rms(fpt))}, fixed SL "
            f"{_fmt(_rms(fixed))} rad; abs(mean)/RMS: SL {_fmt(_bias(sl))}, FPT "
            f"{_fmt(_bias(fpt))}", compensate and centred)


def disturbance_mirrored(runs):
    sl, fpt = runs["disturbance-slotine_li"], runs["disturbance-fpt_svd"]
    base = runs["imprecise-fpt_svd"]
    n = min(len(fpt.t), len(base.t))
    delta = fpt.effort[:n] - base.effort[:n]  # what the disturbance added to the commands
    corr = [float(np.corrcoef(delta[:, k], -fpt.disturbance[:n, k])[0, 1]) for k in range(3)]
    better = bool(np.all(_rms(fpt) < _rms(sl)))
    return ("disturbance: FPT/SVD works, Slotine-Li deficient; FPT/SVD forces mirror the "
            "disturbance (Figs. 7-10)",
            f"RMS e1,e2: FPT {_fmt(_rms(fpt))}, SL {_fmt(_rms(sl))} rad; correlation of "
            f"ΔQ_FPT with -disturbance per axle {_fmt(corr)}",
            better and min(corr) > 0.9)


def friction_degrades_slotine_li(runs):
    sl, fpt = runs["friction-slotine_li"], runs["friction-fpt_svd"]
    ratio = _rms(sl) / _rms(fpt)
    p_min = min(float(np.nanmin(sl.internals[f"p_hat_{k}"])) for k in (1, 2))
    p1 = float(sl.internals["p_hat_1"][-1])
    return ("friction: Slotine-Li degraded, FPT/SVD precise; p̂ takes unphysical (negative) "
            "values (Figs. 11-13)",
            f"RMS ratio SL/FPT for e1,e2 {_fmt(ratio)}; p̂1 final {p1:.2f} kg (true 6); "
            f"min(p̂1, p̂2) = {p_min:.2f} kg", bool(np.all(ratio >= 3) and p_min < 0))


def friction_disturbance_accurate(runs):
    sl, fpt = runs["friction_disturbance-slotine_li"], runs["friction_disturbance-fpt_svd"]
    ref = runs["imprecise-fpt_svd"]
    return ("friction + disturbance: FPT/SVD still accurate (Figs. 14-15)",
            f"RMS e1,e2: FPT {_fmt(_rms(fpt))} (imprecise-only FPT {_fmt(_rms(ref))}), SL "
            f"{_fmt(_rms(sl))} rad",
            bool(np.all(_rms(fpt) < 2 * _rms(ref)) and np.all(_rms(fpt) < _rms(sl))))


CLAIMS = (exact_adaptive_equals_fixed, imprecise_bias, disturbance_mirrored,
          friction_degrades_slotine_li, friction_disturbance_accurate)


def evaluate(runs) -> list[tuple[str, str, bool | None]]:
    out = []
    for claim in CLAIMS:
        try:
            out.append(claim(runs))
        except KeyError as missing:
            out.append((claim.__name__, f"not measured: run {missing} missing", None))
    return out


def markdown(results) -> str:
    lines = ["| the paper says | measured | holds |", "|---|---|---|"]
    for statement, measured, holds in results:
        mark = "–" if holds is None else ("yes" if holds else "**no**")
        lines.append(f"| {statement} | {measured} | {mark} |")
    return "\n".join(lines)
