"""Reproduce the paper: every scenario with every law through the ROS graph, then one report.

    python -m pkg_bringup.study [--out DIR] [--duration S] [--sync lockstep|realtime]
                             [--scenarios a,b] [--laws a,b]

One bag folder per run, ``DIR/<scenario>-<law>/``, a progress line per run, and
``DIR/report.md`` with the figures, the metrics table and the paper's claims with the measured
numbers and whether they hold.
"""

from __future__ import annotations

import argparse
import shutil
import sys
import time
from pathlib import Path

from pkg_analysis.analyze import analyse
from pkg_controllers.laws import LAWS

from pkg_analysis import claims

from .checks import ExperimentError, scenarios
from .experiment import run_experiment

PAPER = ("Tar, Rudas, Hermann, Bitó, Tenreiro Machado: On the Robustness of the Slotine-Li and "
         "the FPT/SVD-based Adaptive Controllers (seeds/000_a6fb36e8979d16ab.txt)")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("runs/paper"))
    parser.add_argument("--duration", type=float, default=20.0)
    parser.add_argument("--sync", default="lockstep", choices=("lockstep", "realtime"))
    parser.add_argument("--scenarios", default=",".join(scenarios()))
    parser.add_argument("--laws", default=",".join(LAWS))
    parser.add_argument("--force", action="store_true", help="replace DIR's earlier runs")
    args = parser.parse_args(argv)
    plan = [(s, law) for s in args.scenarios.split(",") for law in args.laws.split(",")]
    args.out.mkdir(parents=True, exist_ok=True)
    done, failed = [], []
    started = time.monotonic()
    for i, (scenario, law) in enumerate(plan, 1):
        out = args.out / f"{scenario}-{law}"
        if out.exists() and args.force:
            shutil.rmtree(out)
        if (out / "metadata.yaml").exists():
            print(f"[{i}/{len(plan)}] {out.name}: kept the earlier run (--force to redo)",
                  flush=True)
            done.append(out)
            continue
        try:
            result = run_experiment(scenario, law, args.sync, args.duration, out,
                                    log=lambda m: None)
        except ExperimentError as err:
            print(f"error: {err}", file=sys.stderr)
            return 2
        status = "ok" if result.code == 0 else f"FAILED ({result.failed}; logs in {out}/logs)"
        print(f"[{i}/{len(plan)}] {out.name}: {status}, {result.wall_s:.1f} s wall "
              f"(total {time.monotonic() - started:.0f} s)", flush=True)
        (done if result.code == 0 else failed).append(out)
    print(f"analysing {len(done)} runs ...", flush=True)
    summaries, report_path, runs = analyse(done, args.out, title="Reproduction of the paper",
                                           log=lambda m: None)
    results = claims.evaluate(runs)
    text = report_path.read_text()
    header = (f"Source: {PAPER}.\n\nEach run: {args.duration} s, sync={args.sync}, dt = 1 ms, "
              "through the ROS 2 graph (plant, controller, disturbance, recorder processes).\n\n"
              "## The paper's claims\n\n" + claims.markdown(results) + "\n")
    if failed:
        header += "\nRuns that failed: " + ", ".join(p.name for p in failed) + "\n"
    report_path.write_text(text.replace("## Metrics", header + "\n## Metrics", 1))
    print(claims.markdown(results))
    print(f"report: {report_path}")
    return 1 if failed else 0


if __name__ == "__main__":
    raise SystemExit(main())
