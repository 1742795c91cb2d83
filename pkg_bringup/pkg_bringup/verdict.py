"""One verdict per run: ``ok``, ``degraded`` (finished, but with outages, late periods over a
threshold, or refused messages: each named) or ``failed``; and the realtime figures of merit.

Read from the status files the plant and the controller write at their end (``status_file``,
JSON) and the run's exit code. No rclpy.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

# Late periods above this share make a realtime run ``degraded``. Measured on this two-core
# machine, idle: 0.12-0.46 % late in runs with no fault (docs/faults.md).
LATE_DEGRADED_PCT = 1.0
# Late periods above this share: the plant itself did not keep its 1 kHz, so the machine was
# short of CPU. Watched by Foxglove a run is 2-5 % late (docs/live_view.md); a CI run on a
# machine at half its speed was 93 % late and diverged on held commands (2026-12-17).
MACHINE_BEHIND_PCT = 10.0


STARVED = "starved of CPU"  # a node runnable but waiting for a CPU for most of its gap


def machine_behind(quality: dict) -> str | None:
    """Why a realtime run says more about the machine than the law, or None."""
    if not quality or quality.get("late_pct", 0.0) <= MACHINE_BEHIND_PCT:
        return None
    return (f"the plant itself was late in {quality['late_pct']:.2f} % of its periods (over "
            f"{MACHINE_BEHIND_PCT} %): this machine did not keep real time, so the outcome may "
            "be the machine's, not the law's (rerun it, or use --sync lockstep)")


@dataclass
class Verdict:
    kind: str  # 'ok' | 'degraded' | 'failed'
    reasons: list = field(default_factory=list)
    quality: dict = field(default_factory=dict)  # realtime figures, when the run had them

    def degrade(self, reason: str) -> None:
        """A finished run with one more thing wrong: ``ok`` becomes ``degraded``."""
        if self.kind == "ok":
            self.kind = "degraded"
        self.reasons.append(reason)

    def note(self, reason: str) -> None:
        """Something the run's reader should know that did not change its outcome."""
        self.reasons.append(reason)

    def line(self) -> str:
        return self.kind + (": " + "; ".join(self.reasons) if self.reasons else "")

    def quality_lines(self) -> list[str]:
        q = self.quality
        if not q:
            return []
        lines = [f"realtime: late {q['late']} periods ({q['late_pct']:.2f} %), answered in "
                 f"their period {q['answered_pct']:.2f} %, stale {q['stale']}, periods median "
                 f"{q['period_median_ms']} ms, p99 {q['period_p99_ms']} ms"]
        for topic, watch in q.get("inputs", {}).items():
            lines.append(f"realtime: {topic}: {watch['outages']} outage(s), longest gap "
                         f"between messages {1e3 * watch.get('longest_gap_s', 0):.1f} ms")
        return lines

    def markdown(self) -> str:
        text = ["", "## Run verdict", "", f"**{self.kind}**" + (
            "" if not self.reasons else ": " + "; ".join(self.reasons)), ""]
        text += [f"- {line}" for line in self.quality_lines()]
        return "\n".join(text) + "\n"


def _status(logs: Path, node: str) -> dict:
    try:
        return json.loads((logs / f"{node}.status.json").read_text())
    except (OSError, ValueError):
        return {}


def _own_error(logs: Path, node: str) -> str:
    """The last error line of ``node``'s log, or ''."""
    found = _last_error(logs, node)
    return "" if found.endswith(f"(see logs/{node}.log)") else found


def _last_error(logs: Path, node: str) -> str:
    """The last error line of ``node``'s log, without rcutils' prefix."""
    try:
        lines = (logs / f"{node}.log").read_text(errors="replace").splitlines()
    except OSError:
        lines = []
    errors = [line.split("]: ", 1)[-1] for line in lines if "[ERROR]" in line]
    return errors[-1] if errors else f"{node} failed (see logs/{node}.log)"


def judge(code: int, failed: str, logs: Path, why: str = "") -> Verdict:
    """The run's verdict from its exit code (``failed`` names the node, ``why`` says what the
    orchestrator saw of it: "controller: was killed by SIGKILL before the plant finished") and
    status files. A node that ended before the plant is the cause, whatever the plant then
    said of its silent input."""
    plant, controller = _status(logs, "plant"), _status(logs, "controller")
    quality = dict(plant.get("realtime") or {})
    if quality:
        quality["inputs"] = plant.get("inputs", {})
    if code != 0 and failed == "interrupted":  # no node failed: there is no log to point to
        steps = plant.get("steps")
        return Verdict("failed", ["interrupted (Ctrl-C, SIGTERM or SIGHUP)" + (
            f" after {steps} steps; the bag holds the run up to then" if steps else "")],
            quality)
    if code != 0:
        # a node that ended before the plant is the cause: in its own words (its last error
        # line: "recorder: no space left on ..."), or, killed, as the orchestrator saw it
        first = ""
        if failed and failed != "plant":
            first = why if "was killed by" in why else _own_error(logs, failed) or why
        reason = first or _held_failure(logs, plant) or plant.get("failure") or \
            controller.get("failure") or why or (_last_error(logs, failed) if failed else "")
        behind = machine_behind(quality)
        # a subscriber stopped for seconds can make a writer fail at the end: name it too
        return Verdict("failed", [r for r in (reason, behind) if r] +
                       stall_reasons(logs, plant), quality)
    reasons = []
    for topic, watch in quality.get("inputs", {}).items():
        if watch["outages"]:
            reasons.append(f"{watch['outages']} outage(s) of {topic}, the longest "
                           f"{watch['longest_outage_s']:.3f} s")
    behind = machine_behind(quality)
    if behind:
        reasons.append(behind)
    elif quality and quality["late_pct"] > LATE_DEGRADED_PCT:
        reasons.append(f"{quality['late_pct']:.2f} % of periods late (over "
                       f"{LATE_DEGRADED_PCT} %)")
    refused = plant.get("counts", {}).get("refused", 0) + controller.get("refused", 0)
    if refused:
        reasons.append(f"{refused} malformed or mis-stamped message(s) refused")
    for status in (plant, controller):
        for topic, count in status.get("refused_by_topic", {}).items():
            if count:
                reasons.append(f"{count} message(s) on {topic} refused from a second "
                               "publisher")
    for topic, slow in plant.get("slow_inputs", {}).items():
        reasons.append(f"the plant waited {slow['longest_s']:.2f} s for {topic} at step "
                       f"{slow['step']} (from {slow['from'] or 'no publisher'})")
    reasons += stall_reasons(logs, plant)
    return Verdict("degraded" if reasons else "ok", reasons, quality)


def stall_reasons(logs: Path, plant: dict) -> list[str]:
    """The gaps of the plant's loop, each nodes' own "did not run" lines, and the nodes the
    orchestrator saw stopped by a signal (logs/stops.json, pkg_common.process_state)."""
    stops = _stops(logs)
    reasons, own = [], []
    for stall in plant.get("own_stalls", []):
        if "limit_s" in stall:  # the realtime plant's failure: the verdict's first reason
            continue
        if (held := _held_by(stall, stops)) is None:
            own.append(stall["s"])
            continue
        awaiting = "; ".join(f"for {topic} (from {who or 'no publisher'})"
                             for topic, who in stall.get("awaiting", {}).items())
        reasons.append(f"the plant waited {stall['s']:.2f} s {awaiting or 'in the middleware'}"
                       f" at step {stall['step']} while the {held} was stopped")
    if own:
        reasons.append(f"the plant itself did not run for {max(own):.2f} s ({len(own)} "
                       "time(s))")
    for node in ("disturbance", "recorder", "live_view"):  # the plant names its own
        stalls = node_stalls(logs, node)
        if not stalls and stops.get(node):  # stopped before it could time itself (starting)
            stalls = [(b - a, 0.0) for a, b in stops[node]]
        if stalls:
            starved = all(waited > gap / 2 for gap, waited in stalls)
            reasons.append(f"the {node.replace('_', ' ')} did not run for "
                           f"{max(gap for gap, _ in stalls):.2f} s ({len(stalls)} time(s))"
                           + (f", {STARVED}" if starved else "")
                           + (", nothing lost" if node == "recorder" else ""))
    if stops:
        reasons.append("stopped by a signal: " + ", ".join(
            f"the {node.replace('_', ' ')} for {sum(b - a for a, b in spans):.2f} s"
            for node, spans in sorted(stops.items())))
    return reasons


def _held_failure(logs: Path, plant: dict) -> str | None:
    """A realtime plant that failed on a gap of its own loop while another node was stopped
    (Fast DDS held its writer on the stopped reader's shared memory): that node's stop,
    said as the cause. None where the plant itself did not run."""
    stops = _stops(logs)
    for stall in plant.get("own_stalls", []):
        if "limit_s" in stall and (held := _held_by(stall, stops)) is not None:
            return (f"the plant was held {stall['s']:.2f} s in the middleware at step "
                    f"{stall['step']} while the {held} was stopped, longer than "
                    f"outage_limit={stall['limit_s']} s: the run's timing is lost")
    return None


def _stops(logs: Path) -> dict[str, list]:
    try:
        return json.loads((logs / "stops.json").read_text())
    except (OSError, ValueError):
        return {}


def _held_by(stall: dict, stops: dict) -> str | None:
    """The node whose stop held the plant in ``stall`` (a gap of its loop), or None when the
    plant itself did not run: it was stopped, or starved (over half the gap waiting for a
    CPU), or no other node was stopped then. A writer waits inside Fast DDS for a stopped
    reader's shared memory (pkg_common.process_state)."""
    from pkg_common.process_state import overlapping

    began, ended, gap = stall["ended"] - stall["s"], stall["ended"], stall["s"]
    if stall.get("starved_s", 0.0) > gap / 2 or \
            overlapping(stops.get("plant", []), began, ended) > gap / 2:
        return None
    held = max(((overlapping(spans, began, ended), node) for node, spans in stops.items()
                if node != "plant"), default=(0.0, None))
    return held[1] if held[0] > gap / 2 else None


def node_stalls(logs: Path, node: str) -> list[tuple[float, float]]:
    """([s] the gap, [s] of it waiting for a CPU) each time ``node`` logged that it did not
    run (pkg_common.runner.stall_line; a line without the second figure: 0)."""
    from pkg_common.names import CPU_WAIT, STALLED

    words = f"{node}: {STALLED}"
    try:
        text = (logs / f"{node}.log").read_text(errors="replace")
    except OSError:
        return []
    found = []
    for line in text.splitlines():
        if words in line:
            rest = line.split(words, 1)[1]
            try:
                gap = float(rest.split()[0])
            except (IndexError, ValueError):
                continue
            try:
                waited = float(rest.split(f" s of it {CPU_WAIT}")[0].rsplit("(", 1)[1]) \
                    if CPU_WAIT in rest else 0.0
            except (IndexError, ValueError):
                waited = 0.0
            found.append((gap, waited))
    return found


def udp_drops(hosts: list[dict]) -> list[tuple[str, int]]:
    """(host address, datagrams dropped for a full socket buffer) per host that dropped any,
    from the run's logs/hosts.json records (``udp``: /proc/net/snmp's Udp counters)."""
    return [(h["address"], int(h["udp"].get("RcvbufErrors", 0))) for h in hosts
            if int(h.get("udp", {}).get("RcvbufErrors", 0)) > 0]


def add_udp_drops(verdict: Verdict, hosts: list[dict], sync: str) -> None:
    """Name each host's dropped datagrams. Lockstep waits for every message (DDS resends a
    lost one), so nothing is lost and the verdict stays; in realtime a resent sample may come
    after its period, so the run is degraded."""
    for address, count in udp_drops(hosts):
        text = (f"host {address} dropped {count:,} UDP datagrams (RcvbufErrors: a socket "
                "buffer was full)")
        if sync == "lockstep":
            verdict.note(text + "; DDS resent them, nothing lost in lockstep")
        else:
            verdict.degrade(text + "; their samples came late or not at all")
