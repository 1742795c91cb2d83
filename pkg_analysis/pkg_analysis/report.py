"""A markdown report that sets several runs side by side: metrics table and figures."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from pkg_common.names import JOINT_NAMES as JOINTS
from pkg_common.safe_files import write_text
from pkg_common.text import escaped
from pkg_plant.params import PlantParams

COLUMNS = [  # (header, key, format); "settled" = t >= the settled window's start
    ("law", "law", "{}"),
    ("RMS e1 [rad]", "e_rms.pendulum_1", "{:.3e}"), ("RMS e2 [rad]", "e_rms.pendulum_2", "{:.3e}"),
    ("RMS e3 [m]", "e_rms.cart", "{:.3e}"),
    ("settled RMS e1", "e_rms_settled.pendulum_1", "{:.3e}"),
    ("settled RMS e2", "e_rms_settled.pendulum_2", "{:.3e}"),
    ("mean e1", "e_mean.pendulum_1", "{:+.2e}"), ("mean e2", "e_mean.pendulum_2", "{:+.2e}"),
    ("max abs e1", "e_max_abs.pendulum_1", "{:.3e}"), ("max abs e2", "e_max_abs.pendulum_2",
                                                     "{:.3e}"),
    ("ITAE e1", "e_itae.pendulum_1", "{:.3e}"),
    ("TV Q1", "Q_total_variation.pendulum_1", "{:.3g}"),
    ("TV Q2", "Q_total_variation.pendulum_2", "{:.3g}"),
    ("settled TV Q1", "Q_total_variation_settled.pendulum_1", "{:.3g}"),
    ("settled TV Q2", "Q_total_variation_settled.pendulum_2", "{:.3g}"),
    ("p̂1 final", "p_hat_1.final", "{:.2f}"), ("p̂1 min", "p_hat_1.min", "{:.2f}"),
    ("p̂2 final", "p_hat_2.final", "{:.2f}"), ("p̂2 min", "p_hat_2.min", "{:.2f}"),
    ("t(p̂<0) [s]", "p_hat_neg_time", "{:.2f}"),
]


def _cell(summary: dict, key: str, fmt: str) -> str:
    if key == "p_hat_neg_time":
        values = [summary.get(f"p_hat_{k}.time_below_zero") for k in (1, 2)]
        values = [v for v in values if v is not None]
        return fmt.format(max(values)) if values else "–"
    value = summary.get(key)
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "–"
    return fmt.format(value)


def table(summaries: list[dict]) -> str:
    head = "| run | " + " | ".join(h for h, _, _ in COLUMNS) + " |"
    rule = "|" + "---|" * (len(COLUMNS) + 1)
    rows = [f"| {s['run']}{' (truncated)' if s.get('truncated') else ''} | "
            + " | ".join(_cell(s, k, f) for _, k, f in COLUMNS) + " |" for s in summaries]
    return "\n".join([head, rule, *rows])


def truth_line() -> str:
    p = PlantParams()
    return (f"True plant (paper, section 4): M={p.M} kg, m1={p.m1} kg, m2={p.m2} kg, "
            f"so p = [m1, m2, M+m1+m2] = [{p.m1}, {p.m2}, {p.M + p.m1 + p.m2}]; "
            "rough model M̂=2.5, m̂1=2.4, m̂2=1.2.")


PROVENANCE_KEYS = (("scenario", "scenario"), ("law", "law"), ("sync", "sync mode"),
                   ("duration", "duration [s]"), ("lab_version", "lab version (git)"),
                   ("started", "started (UTC)"), ("ros_distro", "ROS distro"),
                   ("machine", "machine"), ("command", "command"),
                   ("interrupted", "**interrupted**"))


def provenance_line(data: dict) -> str:
    """One line: how a run was made (its bag's custom_data)."""
    if not data:
        return "made by: unknown (the bag has no provenance: another tool, or an older lab)"
    return (f"made by: {data.get('scenario', '?')} / {data.get('law', '?')} / "
            f"{data.get('sync', '?')}, {data.get('duration', '?')} s, lab "
            f"{data.get('lab_version', '?')[:19]}, started {data.get('started', '?')}"
            + (f"; INTERRUPTED {data['interrupted']}" if data.get("interrupted") else ""))


def provenance_section(data: dict) -> list[str]:
    if not data:
        return [provenance_line(data), ""]
    lines = ["| made by | |", "|---|---|"]
    lines += [f"| {label} | `{escaped(data[key])}` |" for key, label in PROVENANCE_KEYS
              if key in data]
    params = [k for k in sorted(data) if k.startswith("parameters.")]
    if params:
        lines += ["", "<details><summary>every node's parameters</summary>", ""]
        lines += [f"- `{escaped(k[11:])}`: `{escaped(data[k])}`" for k in params]
        lines += ["", "</details>"]
    return lines + [""]


def write_report(summaries: list[dict], figures: dict, folder: Path, title: str,
                 extra: str = "", settle: float = 5.0, provenances: dict | None = None) -> Path:
    """figures: run name -> list of PNG paths (relative links are written); provenances:
    run name -> its bag's custom_data."""
    starts = sorted({s.get("settled_from_s", settle) for s in summaries})
    window = ", ".join(f"{x:g}" for x in starts)
    lines = [f"# {title}", "", truth_line(), "", extra, "", "## Metrics", "", table(summaries),
             "", "e = q - qN; TV = total variation Σ|Q_{n+1} - Q_n| of the command "
             "(chattering); t(p̂<0) = time a mass estimate spends below zero. Columns without "
             f"'settled' cover the whole run; 'settled' ones cover t ≥ {window} s (the start "
             "transient left out; a run shorter than the window has its last half).", ""]
    if "comparison" in figures:
        lines += [f"![RMS tracking error per run]({figures['comparison'].name})", ""]
    for s in summaries:
        lines += [f"## {s['run']}", ""]
        if provenances is not None:
            lines += provenance_section(provenances.get(s["run"], {}))
        lines += [f"![{p.stem}]({p.relative_to(folder)})" for p in figures.get(s["run"], [])]
        lines.append("")
    path = folder / "report.md"
    write_text(folder, path, "\n".join(lines))
    return path


def physical(run) -> bool | None:
    """Whether every mass estimate stays > 0 over the whole run: m1 = p̂1, m2 = p̂2,
    M = p̂3 - p̂1 - p̂2; None for a law without p̂."""
    if "p_hat_1" not in run.internals:
        return None
    p1, p2, p3 = (run.internals[f"p_hat_{k}"] for k in (1, 2, 3))
    masses = np.stack([p1, p2, p3 - p1 - p2])
    return bool(np.all(masses[np.isfinite(masses)] > 0))


def what_fixes_what(summaries: list[dict], runs: dict) -> str:
    """Per law and scenario: settled RMS e1, e2, settled TV(Q1, Q2), p̂ physical."""
    by_name = {s["run"]: s for s in summaries}
    cells = {}
    for name, run in runs.items():
        scenario, _, law = name.partition("-")
        s = by_name.get(name, {})
        rms = ", ".join(_cell(s, f"e_rms_settled.{j}", "{:.2e}") for j in JOINTS[:2])
        tv = ", ".join(_cell(s, f"Q_total_variation_settled.{j}", "{:.3g}")
                       for j in JOINTS[:2])
        ok = physical(run)
        mark = "–" if ok is None else ("yes" if ok else "**no**")
        cells.setdefault(law, {})[scenario] = f"{rms} / {tv} / {mark}"
    scenarios = sorted({name.partition("-")[0] for name in runs})
    lines = ["| law | " + " | ".join(scenarios) + " |", "|---" * (len(scenarios) + 1) + "|"]
    for law in sorted(cells):
        lines.append(f"| {law} | " + " | ".join(cells[law].get(s, "–") for s in scenarios)
                     + " |")
    return "\n".join(lines)
