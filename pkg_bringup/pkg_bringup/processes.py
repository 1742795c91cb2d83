"""The graph's processes: each node a child in a session of its own that dies with the
orchestrator, stopped with one SIGINT, its exit put in words. No rclpy."""

from __future__ import annotations

import ctypes
import os
import signal
import subprocess
import sys
from dataclasses import dataclass, field
from pathlib import Path

from pkg_common.hosts import Host
from pkg_common.process_state import StopWatch
from pkg_common.safe_files import open_write

# [s] after SIGKILL: a process in uninterruptible sleep (a page fault or a write on a slow disk)
# ends only when the kernel wakes it. In CI (2026-12-18) a plant still held on 5 s after
# SIGKILL, and the orchestrator ended in a traceback.
KILLED_WAIT_S = 30.0
# [s] between two looks at the nodes' /proc states: a stop the supervision sees is measured to
# within about one period at either end
SAMPLE_PERIOD_S = 0.1


def _die_with_parent() -> None:
    """In the child: SIGTERM when the experiment process dies, even by SIGKILL (Linux)."""
    try:
        ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG
    except OSError:
        pass


def _idle_child() -> None:
    """In the live view's child, before Python starts: SIGTERM with the parent, and
    SCHED_IDLE from the first instruction, so that its 1 s of imports never competes with
    the graph's start (it did not by itself make watched realtime runs keep their deadlines:
    issue 25's note)."""
    _die_with_parent()
    try:
        os.sched_setscheduler(0, os.SCHED_IDLE, os.sched_param(0))
    except (AttributeError, OSError):
        pass  # the node's own idle_scheduling tries again and says why


@dataclass
class Node:
    name: str
    args: list
    log: Path
    proc: subprocess.Popen | None = None
    interrupted: bool = False  # SIGINT sent: a second one would kill it mid-shutdown
    host: Host | None = None  # None: this machine's own network

    def start(self, env) -> None:
        argv = [sys.executable, "-m", *self.args]
        # the child keeps its own descriptor; a link planted at the log's path is refused
        with open_write(self.log.parent, self.log) as handle:
            self.proc = subprocess.Popen(
                self.host.command(argv) if self.host else argv,
                stdout=handle, stderr=subprocess.STDOUT,
                env=env, start_new_session=True,  # Ctrl-C reaches us, not them
                preexec_fn=_idle_child if self.name == "live_view" else _die_with_parent)

    def tail(self, lines: int = 15) -> str:
        text = self.log.read_text(errors="replace").splitlines() if self.log.exists() else []
        return "\n".join("    " + line for line in text[-lines:])

    def interrupt(self) -> None:
        """SIGINT, once: a node that got one is shutting down (waiting for its messages to be
        acknowledged); a second would end it with KeyboardInterrupt after its handler is gone
        (exit -2, seen in 1 of 6 runs)."""
        if self.proc is not None and self.proc.poll() is None and not self.interrupted:
            self.interrupted = True
            self.proc.send_signal(signal.SIGINT)

    def stop(self, timeout: float, after_kill: float = KILLED_WAIT_S) -> int | None:
        """SIGINT, ``timeout`` s for the node to end, then SIGKILL and ``after_kill`` s for the
        kernel to end it; its exit code, or None if it still has not ended (nothing raised:
        the run's other nodes are still to be stopped)."""
        if self.proc is None:
            return None
        if self.proc.poll() is None:
            self.interrupt()
            try:
                self.proc.wait(timeout=timeout)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                try:
                    self.proc.wait(timeout=after_kill)
                except subprocess.TimeoutExpired:
                    return None
        return self.proc.returncode


class Stopped(Exception):
    """SIGTERM or SIGHUP: stop the run as Ctrl-C does."""

    def __init__(self, signum: int):
        super().__init__(signal.Signals(signum).name)
        self.code = 128 + signum


def exit_text(code: int) -> str:
    """'exited with 1', or 'was killed by SIGKILL' for a node a signal ended."""
    if code is not None and code < 0:
        try:
            return f"was killed by {signal.Signals(-code).name}"
        except ValueError:
            return f"was killed by signal {-code}"
    return f"exited with {code}"


def _raise_stopped(signum, frame):
    raise Stopped(signum)


@dataclass
class Supervision:
    """How a supervised run ended: the node that failed ('' none, 'interrupted'), the exit
    code, what was seen of it, the observers that ended during the run, and the spans each
    node spent stopped by a signal (pkg_common.process_state)."""

    failed: str = ""
    code: int = 0
    why: str = ""
    gone: dict = field(default_factory=dict)  # observer -> why it ended
    stops: dict = field(default_factory=dict)  # node -> [[start, end], ...] (monotonic)


def supervise(nodes: list[Node], env_of, log) -> Supervision:
    """Start ``nodes`` (the plant last) with ``env_of(node)``, watch them until the plant
    ends, then stop the others (together; the recorder last) and the plant. A node that ends
    first is the run's failure, but for the live view, which only watches; SIGTERM and SIGHUP
    stop the run as Ctrl-C does. Who was stopped by a signal is sampled ten times a second."""
    from .checks import ExperimentError

    plant, run, stops = nodes[-1], Supervision(), StopWatch()
    previous = {sig: signal.signal(sig, _raise_stopped) for sig in (signal.SIGTERM,
                                                                     signal.SIGHUP)}
    try:
        for node in nodes:
            node.start(env_of(node))
        while plant.proc.poll() is None:
            for node in nodes[:-1]:
                if node.proc.poll() is None or node.name in run.gone:
                    continue
                if node.name == "live_view":  # it only watches: the run goes on without it
                    run.gone[node.name] = f"the live view {exit_text(node.proc.returncode)} " \
                        "during the run (the bag is complete)"
                    log(f"experiment: {run.gone[node.name]}")
                    continue
                raise ExperimentError(node.name, f"{exit_text(node.proc.returncode)} "
                                      f"before the plant finished:\n{node.tail()}")
            stops.sample({n.name: n.proc.pid for n in nodes if n.proc is not None})
            try:
                plant.proc.wait(timeout=SAMPLE_PERIOD_S)
            except subprocess.TimeoutExpired:
                pass
        if plant.proc.returncode != 0:
            raise ExperimentError(plant.name, f"{exit_text(plant.proc.returncode)}:\n"
                                  f"{plant.tail()}")
    except ExperimentError as err:
        run.failed, run.code = err.node, 1
        run.why = str(err).splitlines()[0].rstrip(":")  # "controller: was killed by ..."
        log(f"experiment: FAILED: {err}")
    except (KeyboardInterrupt, Stopped) as err:
        run.failed, run.code = "interrupted", getattr(err, "code", 130)
        log("experiment: interrupted; stopping the nodes and closing the bag")
    finally:
        peers = sorted(nodes[:-1], key=lambda n: n.name == "recorder")  # the recorder last
        for node in peers:
            if node.name != "recorder":  # together: each waits for the recorder's acks
                node.interrupt()
        for node in [*peers, plant]:
            if node.stop(timeout=10 if node is plant else 20) is None and \
                    node.proc is not None:
                log(f"experiment: {node.name} did not end {KILLED_WAIT_S:.0f} s after SIGKILL "
                    f"(pid {node.proc.pid}, in the kernel's uninterruptible sleep?)")
        for sig, handler in previous.items():
            signal.signal(sig, handler)
        run.stops = stops.finish()
    return run
