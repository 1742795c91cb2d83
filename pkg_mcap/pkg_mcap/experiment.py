"""One run of the graph: plant, controller, disturbance (when the scenario has one) and
recorder as separate processes in a private ROS_DOMAIN_ID with localhost discovery.

    python -m pkg_mcap.experiment --scenario NAME --law LAW [--sync lockstep|realtime]
                                  [--duration S] [--out DIR] [--domain N]

DIR gets the bag (metadata.yaml + .mcap) and logs/<node>.log. The plant ends the run; the
controller and disturbance are then stopped with SIGINT (they wait until the recorder has
acknowledged their messages), and the recorder last. A node that fails ends the run with its
name and the tail of its log; Ctrl-C stops everything and keeps the bag readable.
"""

from __future__ import annotations

import argparse
import os
import random
import signal
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import yaml
from pkg_controllers.laws import LAWS

ROOT = Path(__file__).resolve().parents[2]
SCENARIO_DIR = ROOT / "scenarios"
GRAPH_TOPICS = ["/joint_states", "/joint_commands", "/plant/friction", "/disturbance",
                "/controller/reference", "/controller/internals", "/clock"]


class ExperimentError(RuntimeError):
    def __init__(self, node: str, message: str):
        super().__init__(f"{node}: {message}")
        self.node = node


def scenarios() -> list[str]:
    return sorted(p.stem for p in SCENARIO_DIR.glob("*.yaml"))


def scenario_file(name: str) -> Path:
    path = SCENARIO_DIR / f"{name}.yaml"
    if not path.is_file():
        raise ExperimentError("experiment", f"unknown scenario '{name}'; one of "
                              + ", ".join(scenarios()))
    return path


@dataclass
class Node:
    name: str
    args: list
    log: Path
    proc: subprocess.Popen | None = None

    def start(self, env) -> None:
        handle = open(self.log, "w")  # noqa: SIM115 (the child owns it)
        self.proc = subprocess.Popen([sys.executable, "-m", *self.args], stdout=handle,
                                     stderr=subprocess.STDOUT, env=env,
                                     start_new_session=True)  # Ctrl-C reaches us, not them
        handle.close()

    def tail(self, lines: int = 15) -> str:
        text = self.log.read_text(errors="replace").splitlines() if self.log.exists() else []
        return "\n".join("    " + line for line in text[-lines:])

    def stop(self, timeout: float) -> int | None:
        if self.proc is None:
            return None
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGINT)
            try:
                self.proc.wait(timeout=timeout)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(timeout=5)
        return self.proc.returncode


@dataclass
class RunResult:
    out: Path
    code: int
    wall_s: float
    failed: str = ""
    nodes: dict = field(default_factory=dict)


def build_nodes(scenario: str, law: str, sync: str, duration: float, out: Path,
                extra: dict | None = None) -> list[Node]:
    if law not in LAWS:
        raise ExperimentError("experiment", f"unknown law '{law}'; one of {', '.join(LAWS)}")
    params_file = scenario_file(scenario)
    plant_params = yaml.safe_load(params_file.read_text())["plant"]["ros__parameters"]
    disturbed = bool(plant_params.get("use_disturbance"))
    logs = out / "logs"
    logs.mkdir(parents=True, exist_ok=True)
    common = ["--ros-args", "--params-file", str(params_file)]
    sim_time = "true" if sync == "lockstep" else "false"
    extra = extra or {}

    def p(node, **values):
        values |= extra.get(node, {})
        return [a for k, v in values.items() for a in ("-p", f"{k}:={v}")]

    topics = "[" + ",".join(GRAPH_TOPICS) + "]"
    nodes = [Node("recorder", ["pkg_mcap.recorder_node", *common,
                               *p("recorder", output=out, topics=topics,
                                  use_sim_time=sim_time)], logs / "recorder.log"),
             Node("controller", ["pkg_controllers.controller_node", *common,
                                 *p("controller", law=law)], logs / "controller.log")]
    if disturbed:
        nodes.append(Node("disturbance", ["pkg_disturbance.disturbance_node", *common,
                                          *p("disturbance", sync=sync)],
                          logs / "disturbance.log"))
    nodes.append(Node("plant", ["pkg_plant.plant_node", *common,
                                *p("plant", sync=sync, duration=duration,
                                   min_subscribers=len(nodes))], logs / "plant.log"))
    return nodes


def run_experiment(scenario: str, law: str, sync: str = "lockstep", duration: float = 20.0,
                   out: Path = Path("runs/run"), domain: int | None = None,
                   extra: dict | None = None, log=print) -> RunResult:
    out = Path(out)
    if (out / "metadata.yaml").exists():
        raise ExperimentError("experiment", f"{out} already holds a bag; choose another --out")
    nodes = build_nodes(scenario, law, sync, duration, out, extra)
    if domain is None:  # the caller's domain, else a private one
        domain = int(os.environ.get("ROS_DOMAIN_ID") or 0) or random.randint(1, 200)
    env = {**os.environ, "ROS_DOMAIN_ID": str(domain), "PYTHONUNBUFFERED": "1",
           "ROS_AUTOMATIC_DISCOVERY_RANGE": os.environ.get("ROS_AUTOMATIC_DISCOVERY_RANGE",
                                                           "LOCALHOST")}
    log(f"experiment: {scenario} / {law} / {sync}, {duration} s, ROS_DOMAIN_ID={domain}, "
        f"out {out}")
    started = time.monotonic()
    plant = nodes[-1]
    failed, code = "", 0
    try:
        for node in nodes:
            node.start(env)
        while plant.proc.poll() is None:
            for node in nodes[:-1]:
                if node.proc.poll() is not None:
                    raise ExperimentError(node.name, f"exited with {node.proc.returncode} "
                                          f"before the plant finished:\n{node.tail()}")
            try:
                plant.proc.wait(timeout=0.2)
            except subprocess.TimeoutExpired:
                pass
        if plant.proc.returncode != 0:
            raise ExperimentError("plant", f"exited with {plant.proc.returncode}:\n"
                                  f"{plant.tail()}")
    except ExperimentError as err:
        failed, code = err.node, 1
        log(f"experiment: FAILED: {err}")
    except KeyboardInterrupt:
        failed, code = "interrupted", 130
        log("experiment: interrupted; stopping the nodes and closing the bag")
    finally:
        for node in reversed(nodes[:-1]):  # disturbance, controller, then the recorder last
            node.stop(timeout=20)
        plant.stop(timeout=10)
    codes = {n.name: n.proc.returncode if n.proc else None for n in nodes}
    return RunResult(out, code, time.monotonic() - started, failed, codes)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", required=True, help=", ".join(scenarios()))
    parser.add_argument("--law", required=True, help=", ".join(LAWS))
    parser.add_argument("--sync", default="lockstep", choices=("lockstep", "realtime"))
    parser.add_argument("--duration", type=float, default=20.0)
    parser.add_argument("--out", type=Path, default=None)
    parser.add_argument("--domain", type=int, default=None)
    parser.add_argument("--param", action="append", default=[], metavar="NODE:NAME:=VALUE",
                        help="override one node's parameter, e.g. controller:fpt_svd.K:=10.0")
    args = parser.parse_args(argv)
    extra: dict = {}
    for item in args.param:
        node, sep, assignment = item.partition(":")
        name, sep2, value = assignment.partition(":=")
        if not sep or not sep2 or node not in ("plant", "controller", "disturbance",
                                               "recorder"):
            parser.error(f"--param {item!r}: expected NODE:NAME:=VALUE with NODE one of "
                         "plant, controller, disturbance, recorder")
        extra.setdefault(node, {})[name] = value
    out = args.out or Path("runs") / f"{args.scenario}-{args.law}"
    try:
        result = run_experiment(args.scenario, args.law, args.sync, args.duration, out,
                                args.domain, extra, log=lambda m: print(m, file=sys.stderr))
    except ExperimentError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    from .analyze import analyse

    if (out / "metadata.yaml").exists():
        from .reader import BagError
        from .report import table

        try:
            summaries, _, _ = analyse([out], out / "analysis", make_figures=False,
                                      log=lambda m: print(m, file=sys.stderr))
            print(table(summaries))
        except BagError as err:
            print(f"no metrics: {err}", file=sys.stderr)
    print(f"experiment: {'ok' if result.code == 0 else 'failed'} in {result.wall_s:.1f} s; "
          f"bag and logs in {out}", file=sys.stderr)
    return result.code


if __name__ == "__main__":
    raise SystemExit(main())
