"""Figures in the paper's style, as PNG: phase trajectories, tracking errors, generalized and
friction forces, the adapted parameters p̂ (Slotine-Li), α_n and λ_n (FPT/SVD)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from pkg_common.names import JOINT_NAMES  # noqa: E402
from pkg_plant.params import PlantParams  # noqa: E402

COLORS = ("black", "tab:blue", "tab:green")  # axes 1, 2, 3 as in the paper's Fig. 5
UNITS = ("rad", "rad", "m")


def _save(fig, path: Path) -> Path:
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


def phase(run, path: Path) -> Path:
    fig, axes = plt.subplots(1, 3, figsize=(12, 3.6), layout="constrained")
    for k, ax in enumerate(axes):
        ax.plot(run.q_nominal[:, k], run.qd_nominal[:, k], "--", color="tab:red", lw=1,
                label="nominal")
        ax.plot(run.q[:, k], run.qd[:, k], color=COLORS[k], lw=0.8, label="actual")
        ax.set_xlabel(f"q{k + 1} [{UNITS[k]}]")
        ax.set_ylabel(f"q̇{k + 1} [{UNITS[k]}/s]")
        ax.set_title(JOINT_NAMES[k])
    axes[0].legend(fontsize=8)
    fig.suptitle(f"{run.name}: phase trajectories")
    return _save(fig, path)


def errors(run, path: Path) -> Path:
    fig, ax = plt.subplots(figsize=(10, 3.4), layout="constrained")
    for k in range(3):
        ax.plot(run.t, run.error[:, k], color=COLORS[k], lw=0.8,
                label=f"{JOINT_NAMES[k]} [{UNITS[k]}]")
    ax.axhline(0, color="grey", lw=0.5)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("q - qN")
    ax.legend(fontsize=8)
    ax.set_title(f"{run.name}: tracking errors")
    return _save(fig, path)


def forces(run, path: Path) -> Path:
    fig, axes = plt.subplots(3, 1, figsize=(10, 7), sharex=True, layout="constrained")
    for k, ax in enumerate(axes):
        ax.plot(run.t, run.effort[:, k], color=COLORS[k], lw=0.8, label="Q (controller)")
        if np.isfinite(run.friction[:, k]).any() and np.nanmax(np.abs(run.friction[:, k])) > 0:
            ax.plot(run.t, run.friction[:, k], color="tab:orange", lw=0.8, label="F (LuGre)")
        if np.abs(run.disturbance[:, k]).max() > 0:
            ax.plot(run.t, run.disturbance[:, k], color="tab:purple", lw=0.8,
                    label="disturbance")
        ax.set_ylabel(f"{JOINT_NAMES[k]} [{'N' if k == 2 else 'N·m'}]")
        ax.legend(fontsize=7, loc="upper right")
    axes[-1].set_xlabel("t [s]")
    fig.suptitle(f"{run.name}: generalized forces")
    return _save(fig, path)


def adaptation(run, path: Path) -> Path | None:
    if "p_hat_1" in run.internals:
        true = PlantParams()
        truth = (true.m1, true.m2, true.M + true.m1 + true.m2)
        fig, axes = plt.subplots(1, 3, figsize=(12, 3.4), layout="constrained")
        for k, ax in enumerate(axes):
            ax.plot(run.t, run.internals[f"p_hat_{k + 1}"], color=COLORS[k], lw=0.8)
            ax.axhline(truth[k], color="tab:red", ls="--", lw=0.8, label=f"true {truth[k]:g}")
            ax.axhline(0, color="grey", lw=0.5)
            ax.set_title(f"p̂{k + 1}")
            ax.set_xlabel("t [s]")
            ax.legend(fontsize=8)
        fig.suptitle(f"{run.name}: Slotine-Li parameter tuning")
        return _save(fig, path)
    if "alpha" in run.internals:  # Fig. 15: Q, α_n and λ_n against time
        fig, axes = plt.subplots(3, 1, figsize=(10, 7.5), sharex=True, layout="constrained")
        for k in range(3):
            axes[0].plot(run.t, run.effort[:, k], color=COLORS[k], lw=0.6,
                         label=f"Q{k + 1} [{'N' if k == 2 else 'N·m'}]")
        axes[0].set_ylabel("Q")
        axes[0].legend(fontsize=7, loc="upper right")
        axes[1].plot(run.t, run.internals["alpha"], lw=0.6)
        if "alpha_raw" in run.internals:
            axes[1].plot(run.t, run.internals["alpha_raw"], lw=0.4, color="grey", alpha=0.6,
                         label="estimate before the bound")
            axes[1].legend(fontsize=7, loc="upper right")
            axes[1].set_yscale("log")
        axes[1].set_ylabel("α_n")
        axes[2].plot(run.t, run.internals["lambda"], lw=0.6, color="tab:orange")
        axes[2].set_ylabel("λ_n")
        axes[2].set_xlabel("t [s]")
        fig.suptitle(f"{run.name}: FPT/SVD forces, α_n and regulating factor λ_n (Fig. 15)")
        return _save(fig, path)
    return None


def comparison(summaries: list[dict], path: Path) -> Path:
    """RMS tracking error per run and joint: the whole run (left) and the settled window."""
    fig, axes = plt.subplots(1, 2, figsize=(2 * max(6, 0.6 * len(summaries) + 2), 4.2),
                             sharey=True, layout="constrained")
    x = np.arange(len(summaries))
    for ax, suffix, label in ((axes[0], "", "whole run"), (axes[1], "_settled", "settled")):
        for k, name in enumerate(JOINT_NAMES):
            ax.bar(x + (k - 1) * 0.27, [s.get(f"e_rms{suffix}.{name}", np.nan)
                                         for s in summaries], 0.27, color=COLORS[k], label=name)
        ax.set_xticks(x, [s["run"] for s in summaries], rotation=45, ha="right", fontsize=8)
        ax.set_yscale("log")
        start = summaries[0].get("settled_from_s") if suffix else None
        ax.set_title(label + (f" (t ≥ {start:g} s)" if start is not None else ""))
    axes[0].set_ylabel("RMS tracking error [rad | m]")
    axes[0].legend(fontsize=8)
    return _save(fig, path)


def all_figures(run, folder: Path) -> list[Path]:
    folder.mkdir(parents=True, exist_ok=True)
    made = [phase(run, folder / f"{run.name}-phase.png"),
            errors(run, folder / f"{run.name}-errors.png"),
            forces(run, folder / f"{run.name}-forces.png"),
            adaptation(run, folder / f"{run.name}-adaptation.png")]
    return [p for p in made if p is not None]
