"""What the live view costs the graph it watches, in one run: lockstep speed (friction_disturbance,
fpt_svd, 10 s, recorded) without it, with it and no client, and with it and Foxglove's client
(tests/foxglove/live_client.js) watching /joint_states, /scene, the tracking error and the
command for the whole run; then realtime (friction, 10 s) answered % and late % without it,
watched, watched with the client itself under SCHED_IDLE, and watched with the controller
answering each queued state in turn. Interleaved rounds, medians, the ratios to the run
without it (lockstep target >= 0.9)."""

from __future__ import annotations

import json
import re
import shutil
import socket
import subprocess
import tempfile
import time
from pathlib import Path

from pkg_common.domains import private_domain

ROOT = Path(__file__).resolve().parents[1]
CLIENT = ROOT / "tests" / "foxglove" / "live_client.js"
REPS = 3


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def run(scenario: str, sync: str, mode: str) -> dict:
    """mode: 'without', 'idle' (the view, no client), 'watched', 'watched, idle client' (the
    Foxglove client itself under SCHED_IDLE: what the view costs apart from its client) or
    'watched, in turn' (the controller answers each queued state in turn:
    ``answer_newest:=false``)."""
    import os

    port = free_port()
    env = {**os.environ, "ROS_DOMAIN_ID": str(private_domain()), "PYTHONUNBUFFERED": "1"}
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "run"
        args = ["bash", str(ROOT / "scripts" / "run_experiment.sh"), "--scenario", scenario,
                "--law", "fpt_svd", "--sync", sync, "--duration", "10", "--out", str(out)]
        if mode != "without":
            args += ["--view", str(port)]
        if mode.endswith("in turn"):
            args += ["--param", "controller:answer_newest:=false"]
        proc = subprocess.Popen(args, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                text=True)
        client = None
        if mode.startswith("watched"):
            deadline = time.monotonic() + 60
            while proc.poll() is None and time.monotonic() < deadline:
                with socket.socket() as probe:
                    if probe.connect_ex(("127.0.0.1", port)) == 0:
                        break
                time.sleep(0.05)  # polling for the port, not synchronising the graph
            idle = ["chrt", "--idle", "0"] if mode.endswith("idle client") else []
            client = subprocess.Popen([*idle, shutil.which("node"), str(CLIENT),
                                       f"ws://127.0.0.1:{port}", "foxglove.sdk.v1", "120"],
                                      stdout=subprocess.PIPE, stderr=subprocess.DEVNULL)
        _, err = proc.communicate(timeout=600)
        if client is not None:
            client.terminate()
            client.wait(timeout=30)
        found = re.search(r"experiment: (ok|degraded|failed)", err)
        status_file = out / "logs" / "plant.status.json"
        if found is None or not status_file.exists():
            raise RuntimeError(err[-2000:])
        log = (out / "logs" / "plant.log").read_text()
        status = json.loads(status_file.read_text())
        view_log = out / "logs" / "live_view.log"
        scenes = re.search(r"(\d+) scenes sent", view_log.read_text()) if \
            view_log.exists() else None
    speed = float(re.search(r"\(([\d.]+)x real time\)", log).group(1))
    return {"speed": speed, "verdict": found.group(1), "scenes": int(scenes.group(1))
            if scenes else 0, **status.get("realtime", {})}


def median(values):
    ordered = sorted(values)
    return ordered[len(ordered) // 2]


def main() -> None:
    modes = ("without", "idle", "watched")
    runs = {m: [] for m in modes}
    for rep in range(REPS):
        for mode in modes:
            runs[mode].append(run("friction_disturbance", "lockstep", mode))
        print(f"lockstep round {rep + 1}/{REPS}: " + ", ".join(
            f"{m} {runs[m][-1]['speed']:.2f}x ({runs[m][-1]['scenes']} scenes)" for m in modes),
            flush=True)
    base = median([r["speed"] for r in runs["without"]])
    for mode in modes[1:]:
        speed = median([r["speed"] for r in runs[mode]])
        print(f"lockstep, {mode}: {speed:.2f}x real time against {base:.2f}x without the view:"
              f" {speed / base:.2f} (target >= 0.9)", flush=True)
    realtime = {"without": [], "watched": [], "watched, idle client": [], "watched, in turn": []}
    for _ in range(REPS):
        for mode in realtime:
            realtime[mode].append(run("friction", "realtime", mode))
    for mode, rs in realtime.items():
        print(f"realtime, {mode}: answered " + ", ".join(f"{r['answered_pct']:.2f}" for r in rs)
              + " %; late " + ", ".join(f"{r['late_pct']:.2f}" for r in rs) + " %", flush=True)
    answered = {mode: median([r["answered_pct"] for r in rs]) for mode, rs in realtime.items()}
    late = {mode: median([r["late_pct"] for r in rs]) for mode, rs in realtime.items()}
    for mode in list(realtime)[1:]:
        ratio = answered[mode] / max(answered["without"], 1e-9)
        print(f"realtime, {mode} / without: answered {answered[mode]:.2f} / "
              f"{answered['without']:.2f} % = {ratio:.3f}; late {late[mode]:.2f} / "
              f"{late['without']:.2f} %", flush=True)


if __name__ == "__main__":
    main()
