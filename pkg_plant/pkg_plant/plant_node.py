"""plant_node: integrates the cart + double pendulum at dt and publishes its state.

A thin adapter: :class:`pkg_plant.protocol.PlantRun` decides when to step and what to report;
this node moves CDR bytes (:mod:`pkg_common.wire`) between DDS and it, runs the start gate,
the lockstep watchdog and, in ``sync:=realtime``, the wall-clock loop.
"""

from __future__ import annotations

import json
import threading
import time
from functools import partial
from pathlib import Path

from pkg_common.messages import decode_effort, graph_qos
from pkg_common.names import CLOCK, DISTURBANCE, FRICTION, JOINT_COMMANDS, JOINT_STATES
from pkg_common.parameters import declare
from pkg_common.process_state import cpu_wait_s
from pkg_common.runner import (
    EXIT_FAILURE,
    EXIT_OK,
    apply_fifo_priority,
    run_node,
    set_switch_interval,
    wait_acknowledged,
)
from pkg_common.safe_files import write_text
from pkg_common.sources import SingleSource
from pkg_common.wire import FRICTION_WIRE, STATE_WIRE, encode_clock
from rclpy.node import Node
from rclpy.task import Future
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

from pkg_common import jit

from . import plant_reports as reports
from .lockstep_watch import LockstepWatch
from .protocol import PeriodStats, PlantRun
from .realtime_loop import RealtimeLoop
from .run_settings import configure, defaults
from .stepper import PlantStepper


def parameters() -> dict:
    """The node's parameters and their defaults (docs/parameters.md is generated from it):
    the run settings and physics, and where to write the run's figures at the end."""
    return {**defaults(), "status_file": ""}


class PlantNode(Node):
    NODE_NAME = "plant"
    # Nothing live: the plant's parameters are the experiment's physics, its timing and its
    # paths; every one is read-only, so no participant in the domain can change them.

    def __init__(self, **kwargs):
        super().__init__(self.NODE_NAME, **kwargs)
        self._values = declare(self, parameters())
        settings, config, initial = configure(self._values)
        if settings.fifo_priority:
            apply_fifo_priority(self, settings.fifo_priority)
        self.done = Future()
        self.failure: str | None = None  # why the run stopped early
        # Transient-local outputs: a recorder that matches a moment after the start still
        # receives the first messages; volatile subscribers (the controller) get no history.
        out_qos = graph_qos(transient_local=True)
        self.pub_state = self.create_publisher(JointState, JOINT_STATES, out_qos)
        self.pub_friction = self.create_publisher(JointState, FRICTION, out_qos)
        self.pub_clock = self.create_publisher(Clock, CLOCK, out_qos)
        # Each input from its one publisher (pkg_common.sources): a stranger is named, refused.
        self.sub_command = SingleSource(self, JointState, JOINT_COMMANDS,
                                        partial(self._on_input, JOINT_COMMANDS), graph_qos())
        self.sub_disturbance = None
        if settings.use_disturbance:
            self.sub_disturbance = SingleSource(self, JointState, DISTURBANCE,
                                                partial(self._on_input, DISTURBANCE), graph_qos())
        self.sources = [src for src in (self.sub_command, self.sub_disturbance) if src]
        # After the endpoints: discovery proceeds in the middleware's threads while the
        # compiled stepper loads (ahead of time: 0.1 s; numba's import and cache: 0.65 s).
        self.plant = PlantRun(PlantStepper(config), settings, initial)
        self.periods = PeriodStats(round(settings.late_tolerance * 1e9))
        self._started_wall = None
        self._created = time.monotonic()
        # lockstep: each input's long waits and the timer's own gaps (pkg_plant.lockstep_watch)
        self.watch = LockstepWatch(settings.input_timeout, settings.resend_period,
                                   self._created)
        self.watch.cpu_wait = cpu_wait_s()
        self._lock = threading.Lock()  # the run's end: one _finish
        # PlantRun's inputs, counters and state: in realtime the executor's callbacks offer
        # inputs while the loop thread takes them and steps; each change is made under it
        self._inputs = threading.Lock()
        self._awaiting_answer = False  # realtime: the first state is out, not yet answered
        self.loop = RealtimeLoop(settings.dt_ns, settings.outage_limit, self.periods,
                                 lambda: self.plant.step, self._realtime_step,
                                 lambda message: self._finish(EXIT_FAILURE, message))
        self._progress_steps = max(1, round(5.0 / settings.dt))  # a log line per 5 s simulated
        self.create_timer(0.02, self._on_timer)
        p = config.params
        self.get_logger().info(
            f"plant: model={config.model} friction={config.friction_enabled} "
            f"sync={settings.sync} dt={settings.dt} duration={settings.duration} "
            f"(M={p.M}, m1={p.m1}, m2={p.m2}, L1={p.L1}, L2={p.L2}, g={p.g}); "
            f"waiting for {settings.min_subscribers} /joint_states subscriber(s)")

    @property
    def settings(self):
        return self.plant.settings

    # ---- inputs -------------------------------------------------------------------------
    def _refuse(self, topic: str, reason: str) -> None:
        with self._inputs:
            self.plant.counts["refused"] += 1
            refused = self.plant.counts["refused"]
        self.get_logger().warn(f"refused {topic} message ({refused} so far): {reason}",
                               throttle_duration_sec=1.0)

    def _running(self) -> bool:
        return self._started_wall is not None and not self.done.done()

    def _on_input(self, topic: str, data: bytes) -> None:
        """A command or disturbance: decoded, checked, offered to PlantRun."""
        offer = self.plant.offer_command if topic == JOINT_COMMANDS else \
            self.plant.offer_disturbance
        stamp, effort, reason = decode_effort(data)
        if reason is not None:
            return self._refuse(topic, reason)
        if self.settings.sync == "lockstep" and not self._running():
            return
        with self._inputs:
            reason = offer(stamp, effort, time.monotonic_ns())
        if reason is not None:
            return self._refuse(topic, reason)
        self._try_lockstep_step()
        self._first_answers()

    # ---- stepping ------------------------------------------------------------------------
    def _publish_state(self) -> None:
        plant, t_ns = self.plant, self.plant.t_ns
        self.pub_state.publish(STATE_WIRE.encode(t_ns, plant.state.q, plant.state.qd,
                                                 plant.drive))
        self.pub_clock.publish(encode_clock(t_ns))

    def _advance(self, drive, disturbance) -> bool:
        """Integrate n -> n+1, publish state n+1 and then friction n; False when done."""
        with self._inputs:
            out = self.plant.advance(drive, disturbance)
        if not out.finished:
            self._publish_state()  # first: the controller is waiting for it
        self.pub_friction.publish(FRICTION_WIRE.encode(out.stamp_ns, out.bristle_state, (),
                                                       out.friction))
        step = self.plant.step
        if step % self._progress_steps == 0 and out.failure is None:
            self.get_logger().info(f"plant: t={step * self.settings.dt:.1f} s of "
                                   f"{self.settings.duration or 'unbounded'} s")
        if out.finished:
            self._finish(EXIT_FAILURE if out.failure else EXIT_OK, out.failure)
        return not out.finished

    def _try_lockstep_step(self) -> None:
        if self.settings.sync == "lockstep" and self.plant.ready():
            self.watch.stepped(time.monotonic())
            self._advance(*self.plant.take_lockstep_inputs())

    def _realtime_step(self) -> bool:
        """One period of the realtime loop (pkg_plant.realtime_loop): its inputs, judged, and
        a step; False ends the loop."""
        with self._inputs:
            drive, disturbance, events = self.plant.realtime_inputs(time.monotonic_ns())
        if events and not self._watchdog(events):
            return False
        return self._advance(drive, disturbance)

    def _watchdog(self, events) -> bool:
        """Log the inputs' outage events at once; False when one ends the run."""
        for event in events:
            line = reports.outage_line(event, self.settings, self.sources)
            if event.kind == "fatal":
                self._finish(EXIT_FAILURE, line)
                return False
            if event.kind == "start":
                self.get_logger().warn(line)
            else:
                self.get_logger().info(line)
        return True

    # ---- start gate, watchdog, end -------------------------------------------------------
    def _peers_missing(self) -> str | None:
        missing, fatal = reports.start_gate(
            self.settings, self.sources, self.pub_state.get_subscription_count(),
            self.sub_command, self.sub_disturbance)
        if fatal is not None:
            self._finish(EXIT_FAILURE, fatal)
        return missing

    def _on_timer(self) -> None:
        if self.done.done():
            return
        for source in self.sources:
            for line in source.poll():
                self.get_logger().error(f"plant: {line}")
        now, s = time.monotonic(), self.settings
        stall = self.watch.tick(now, cpu_wait_s(), self.plant.step, self._awaiting,
                                self._started_wall is not None and s.sync == "lockstep")
        if stall is not None:
            self.get_logger().warn(stall)
        if self._started_wall is None:
            missing = self._peers_missing()
            if missing is None:
                self._start()
            elif now - self._created > s.start_timeout:
                self._finish(EXIT_FAILURE, f"no peers after {s.start_timeout} s: waiting for "
                             f"{missing}")
            return
        if s.sync != "lockstep":
            if self._awaiting_answer:
                if now - self._started_wall > s.start_timeout:
                    self._finish(EXIT_FAILURE, reports.unanswered_first_state(self.plant))
                else:
                    with self._inputs:
                        self.plant.counts["resends"] += 1
                    self._publish_state()  # until the command path has matched both ways
            return
        action = self.watch.check(now, self.plant.step, self._awaiting)
        if action == "timeout":
            self._finish(EXIT_FAILURE, reports.lockstep_timeout(self.plant))
        elif action == "resend":
            self.plant.counts["resends"] += 1
            self._publish_state()

    def _awaiting(self) -> dict:
        """The inputs the current step lacks -> the node that publishes each."""
        return {topic: next((src.describe_publishers() for src in self.sources
                             if src.topic == topic), "?") for topic in self.plant.missing()}

    def _start(self) -> None:
        self._started_wall = time.monotonic()
        self.watch.stepped(self._started_wall)
        self.get_logger().info(f"plant: peers present, starting ({self.settings.sync})")
        self._publish_state()
        if self.settings.sync == "realtime":
            # With peers, the wall-clock loop starts once the first state has been answered:
            # the plant's reader can match the controller's writer a moment after the
            # controller's reader matched the plant's, and answers sent before are lost (no-
            # fault runs then began with 0.1-0.2 s of silence, an outage). Open-loop
            # (min_subscribers:=0), at once.
            self._awaiting_answer = self.settings.min_subscribers > 0
            if not self._awaiting_answer:
                self.loop.start()

    def _first_answers(self) -> None:
        """Realtime: start the loop once every input answered the first state."""
        if self._awaiting_answer and not self.done.done() and \
                not reports.first_missing(self.plant):
            self._awaiting_answer = False
            self.get_logger().info("plant: the first state is answered; realtime loop running")
            self.plant.start_watches(time.monotonic_ns())  # silence counts from here
            self.loop.start()

    def _finish(self, code: int, message: str | None) -> None:
        with self._lock, self._inputs:  # in this order everywhere; the loop's counts settle
            if self.done.done():
                return
            self.loop.request_stop()
            wall = time.monotonic() - (self._started_wall or time.monotonic())
            summary = self.plant.summary(wall)
            if self.settings.sync == "realtime":
                summary += self.periods.summary(self.plant.step, self.plant.counts["stale"])
            jit.report(self.get_logger(), "plant")
            if message is None:
                self.get_logger().info(f"plant: done: {summary}")
            else:
                self.get_logger().error(f"plant: {message} ({summary})")
            self.failure = message
            self._write_status(code, message, wall)
            self.done.set_result(code)

    def _write_status(self, code: int, message: str | None, wall_s: float) -> None:
        path = self._values.get("status_file")
        if not path:
            return
        status = reports.status_record(code, message, wall_s, self.plant, self.sources,
                                       self.periods, self.watch)
        try:
            write_text(Path(path).parent, path, json.dumps(status, indent=1) + "\n")
        except OSError as err:
            self.get_logger().error(f"plant: could not write status_file {path}: {err}")

    def shutdown_hook(self) -> None:
        self.loop.stop(timeout=2.0)
        wait_acknowledged(self, (self.pub_state, self.pub_clock, self.pub_friction))


def main(args=None):
    set_switch_interval()
    raise SystemExit(run_node(PlantNode, args))


if __name__ == "__main__":
    main()
