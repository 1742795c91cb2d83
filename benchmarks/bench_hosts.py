"""The graph across hosts (network namespaces joined by veth links, UDP only) against one
host, in one run (needs root and ``ip netns``):

- the round trip of one JointState (benchmarks.ping against benchmarks.echo_node), on one
  host as the lab runs it (shared memory), in one namespace over UDP alone, and across the
  veth link: median and p99, measured alone before any graph runs;
- lockstep speed (friction_disturbance, fpt_svd, 10 s, recorded): one host, ``--hosts 1``
  (one namespace, UDP alone) and ``--hosts 3`` (plant + recorder, controller, disturbance),
  interleaved, REPS rounds; medians and the ratios to one host;
- realtime (friction, fpt_svd, 10 s): answered % and late % on one host and with the
  controller on a host of its own (``--hosts 2``), interleaved.
"""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
import tempfile
from pathlib import Path

from pkg_common.domains import private_domain
from pkg_common.hosts import HostNetwork

ROOT = Path(__file__).resolve().parents[1]
REPS = 3
TRIPS = 2000


def env(**variables) -> dict:
    return {**os.environ, "ROS_DOMAIN_ID": str(private_domain()), "PYTHONUNBUFFERED": "1",
            **variables}


def round_trip(echo_host, ping_host, **variables) -> tuple[float, float]:
    """(median, p99) in µs; a host of None is this machine's own network."""
    e = env(**variables)

    def argv(host, module, *args):
        cmd = [sys.executable, "-m", module, *args]
        return host.command(cmd) if host else cmd

    echo = subprocess.Popen(argv(echo_host, "benchmarks.echo_node"), env=e,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        out = subprocess.run(argv(ping_host, "benchmarks.ping", str(TRIPS)), env=e,
                             capture_output=True, text=True, timeout=120)
    finally:
        echo.terminate()
        echo.wait(timeout=30)
    found = re.search(r"round trip ([\d.]+) ([\d.]+)", out.stdout)
    if found is None:
        raise RuntimeError(out.stderr[-2000:])
    return float(found.group(1)), float(found.group(2))


def experiment(scenario: str, sync: str, hosts: str | None) -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "run"
        args = ["bash", str(ROOT / "scripts" / "run_experiment.sh"), "--scenario", scenario,
                "--law", "fpt_svd", "--sync", sync, "--duration", "10", "--out", str(out)]
        proc = subprocess.run(args + (["--hosts", hosts] if hosts else []), env=env(),
                              capture_output=True, text=True, timeout=600)
        found = re.search(r"experiment: (ok|degraded|failed)", proc.stderr)
        status_file = out / "logs" / "plant.status.json"
        if found is None or not status_file.exists():  # a realtime run that fails is a figure
            raise RuntimeError(proc.stderr[-2000:])
        verdict = found.group(1)
        log = (out / "logs" / "plant.log").read_text()
        status = json.loads(status_file.read_text())
    if sync == "lockstep" and verdict != "ok":
        raise RuntimeError(f"a lockstep run was {verdict}: {proc.stderr[-2000:]}")
    speed = float(re.search(r"\(([\d.]+)x real time\)", log).group(1))
    return {"speed": speed, "verdict": verdict, **status.get("realtime", {})}


def median(values):
    ordered = sorted(values)
    return ordered[len(ordered) // 2]


def main() -> None:
    with HostNetwork(2, label="bench") as net:
        a, b = net.hosts
        udp = {"ROS_AUTOMATIC_DISCOVERY_RANGE": "SUBNET", "FASTDDS_BUILTIN_TRANSPORTS": "UDPv4"}
        trips = {"one host (shared memory)": round_trip(None, None),
                 "one namespace, UDP alone": round_trip(a, a, **udp),
                 "across the veth link": round_trip(b, a, **udp)}
    for label, (mid, p99) in trips.items():
        print(f"round trip state -> answer, {label}: median {mid:.0f} µs, p99 {p99:.0f} µs",
              flush=True)
    base = trips["one host (shared memory)"][0]
    print(f"round trip across the veth link / one host: "
          f"{trips['across the veth link'][0] / base:.2f}", flush=True)
    modes = {"one host": None, "one namespace (--hosts 1)": "1", "three hosts (--hosts 3)": "3"}
    speeds = {label: [] for label in modes}
    for rep in range(REPS):
        for label, hosts in modes.items():
            speeds[label].append(experiment("friction_disturbance", "lockstep", hosts)["speed"])
        print(f"lockstep round {rep + 1}/{REPS}: " + ", ".join(
            f"{label} {values[-1]:.2f}x" for label, values in speeds.items()), flush=True)
    one = median(speeds["one host"])
    print("lockstep, medians of {}: ".format(REPS) + ", ".join(
        f"{label} {median(v):.2f}x real time ({median(v) / one:.2f} of one host)"
        for label, v in speeds.items()), flush=True)
    realtime = {"one host": [], "controller on its own host (--hosts 2)": []}
    for _ in range(REPS):
        for label, hosts in zip(realtime, (None, "2")):
            realtime[label].append(experiment("friction", "realtime", hosts))
    for label, runs in realtime.items():
        print(f"realtime, {label}: answered " + ", ".join(
            f"{r['answered_pct']:.2f}" for r in runs) + " %; late " + ", ".join(
            f"{r['late_pct']:.2f}" for r in runs) + " %; " + ", ".join(
            r["verdict"] for r in runs), flush=True)
    answered = [median([r["answered_pct"] for r in runs]) for runs in realtime.values()]
    print(f"realtime answered across hosts / one host: {answered[1] / answered[0]:.4f}",
          flush=True)


if __name__ == "__main__":
    main()
