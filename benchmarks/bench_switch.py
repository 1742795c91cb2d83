"""A live law switch, FPT/SVD -> Slotine-Li under friction, made from another process
(scripts/set_param.sh) mid-run: the largest command step at the switch (the switch's state and
the three after it) against the largest in the second before, in lockstep and in realtime,
alternated. A ratio near 1 is bumpless; an unblended switch steps by about 73 N·m."""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from pkg_common.domains import private_domain
from pkg_mcap.live_changes import read_live_changes
from pkg_mcap.reader import read_bag

ROOT = Path(__file__).resolve().parents[1]
ROUNDS = 3
DURATION = 8.0  # [s] the switch comes about 3 s after the plant starts


def switch_step(bag: Path) -> tuple[float, float]:
    """(the largest |ΔQ| over the switch's state and the three after, the largest in the
    second before) [N·m]."""
    commands = read_bag(bag)["/joint_commands"]
    stamps, first = np.unique(commands.stamp, return_index=True)
    steps = np.max(np.abs(np.diff(commands.field("effort")[first], axis=0)), axis=1)
    at = read_live_changes(bag)[0][0]
    k = int(np.searchsorted(stamps, at))  # steps[k - 1]: into the switch's state
    before = steps[(stamps[1:] >= at - 1_000_000_000) & (stamps[1:] < at)]
    return float(steps[k - 1:k + 3].max()), float(before.max())


def one_run(sync: str, folder: Path) -> tuple[float, float]:
    env = {**os.environ, "ROS_DOMAIN_ID": str(private_domain())}
    out = folder / f"{sync}-{time.monotonic_ns()}"
    run = subprocess.Popen(["bash", str(ROOT / "scripts" / "run_experiment.sh"), "--scenario",
                            "friction", "--law", "fpt_svd", "--sync", sync, "--duration",
                            str(DURATION if sync == "realtime" else 4 * DURATION), "--out",
                            str(out)], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                           text=True, env=env)
    log = out / "logs" / "plant.log"
    while run.poll() is None and not (log.exists() and "starting" in log.read_text()):
        time.sleep(0.05)  # polling a log file of another process: nothing to wait on
    time.sleep(3.0)  # into the run, past the start transient
    subprocess.run(["bash", str(ROOT / "scripts" / "set_param.sh"), "controller",
                    "law:=slotine_li"], env=env, check=True, capture_output=True)
    _, err = run.communicate(timeout=300)
    if run.returncode != 0:
        raise RuntimeError(f"the {sync} run failed:\n{err[-1500:]}")
    return switch_step(out)


def main() -> int:
    with tempfile.TemporaryDirectory() as tmp:
        found = {"lockstep": [], "realtime": []}
        for _ in range(ROUNDS):
            for sync in found:
                at, before = one_run(sync, Path(tmp))
                found[sync].append(at / before)
                print(f"{sync}: step at the switch {at:.3f} N·m, the largest in the second "
                      f"before {before:.3f} N·m: {at / before:.1f}x", flush=True)
    for sync, ratios in found.items():
        print(f"{sync}: switch step / steps before, {ROUNDS} runs: "
              + ", ".join(f"{r:.1f}x" for r in ratios))
    return 0


if __name__ == "__main__":
    sys.exit(main())
