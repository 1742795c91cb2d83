"""plant_node: integrates the cart + double pendulum at dt and publishes its state.

A thin adapter around :class:`pkg_plant.stepper.PlantStepper`. In ``sync:=lockstep`` the plant
publishes state n, waits for the ``/joint_commands`` (and, with ``use_disturbance``, the
``/disturbance``) stamped t_n, then integrates. In ``sync:=realtime`` a wall-clock loop steps
every dt with the latest command held (zero-order hold).
"""

from __future__ import annotations

import math
import sys
import threading
import time
from collections import deque

import numpy as np
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.task import Future
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

from .params import JOINT_NAMES, ParameterError
from .ros_io import (
    EXIT_FAILURE,
    EXIT_OK,
    accept,
    check_joint_message,
    declare,
    graph_qos,
    joint_state,
    ns_to_stamp,
    refuse,
    run_node,
    stamp_to_ns,
)
from .run_settings import configure, defaults
from .stepper import ZERO3, PlantStepper, saturate


class PlantNode(Node):
    NODE_NAME = "plant"
    LIVE = ("effort_limit", "command_timeout", "resend_period")  # changeable while running

    def __init__(self, **kwargs):
        super().__init__(self.NODE_NAME, **kwargs)
        self._values = declare(self, defaults())
        self.run, config, self.state = configure(self._values)
        self.stepper = PlantStepper(config)
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.done = Future()
        self.failure: str | None = None  # why the run stopped early
        qos = graph_qos()
        # Transient-local outputs: a recorder that matches a moment after the start still
        # receives the first messages; volatile subscribers (the controller) get no history.
        out_qos = graph_qos(transient_local=True)
        self.pub_state = self.create_publisher(JointState, "/joint_states", out_qos)
        self.pub_friction = self.create_publisher(JointState, "/plant/friction", out_qos)
        self.pub_clock = self.create_publisher(Clock, "/clock", out_qos)
        self.sub_command = self.create_subscription(
            JointState, "/joint_commands", self._on_command, qos)
        self.sub_disturbance = None
        if self.run.use_disturbance:
            self.sub_disturbance = self.create_subscription(
                JointState, "/disturbance", self._on_disturbance, qos)
        self.step = 0
        self.drive = ZERO3  # the command applied over the last step (published as effort)
        self.command = None  # lockstep: the answer for t_n; realtime: (stamp, effort) held
        self.disturbance = None
        self.counts = dict(refused=0, stale=0, resends=0, saturated=0, late=0)
        # the last 10 min of realtime periods: bounded, since duration 0 runs until stopped
        self.periods_ns: deque[int] = deque(maxlen=600_000)
        self._started_wall = None
        self._last_progress = time.monotonic()
        self._last_resend = 0.0
        self._created = time.monotonic()
        self._lock = threading.Lock()
        self._thread = None
        self._stop = threading.Event()
        self._progress_steps = max(1, round(5.0 / self.run.dt))  # a log line per 5 s simulated
        self.timer = self.create_timer(0.02, self._on_timer)
        p = config.params
        self.get_logger().info(
            f"plant: model={config.model} friction={config.friction_enabled} "
            f"sync={self.run.sync} dt={self.run.dt} duration={self.run.duration} "
            f"(M={p.M}, m1={p.m1}, m2={p.m2}, L1={p.L1}, L2={p.L2}, g={p.g}); "
            f"waiting for {self.run.min_subscribers} /joint_states subscriber(s)")

    # ---- parameters -------------------------------------------------------------------
    def _on_set_parameters(self, params):
        changed = dict(self._values)
        for param in params:
            if param.name not in self.LIVE and param.value != self._values.get(param.name):
                return refuse(f"'{param.name}' is fixed for the run; allowed live: "
                              + ", ".join(self.LIVE))
            changed[param.name] = param.value
        try:
            run, _, _ = configure(changed)
        except (ParameterError, TypeError) as err:
            return refuse(str(err))
        self._values, self.run = changed, run
        return accept()

    # ---- inputs -------------------------------------------------------------------------
    def _refuse(self, topic: str, reason: str) -> None:
        self.counts["refused"] += 1
        self.get_logger().warn(
            f"refused {topic} message ({self.counts['refused']} so far): {reason}",
            throttle_duration_sec=1.0)

    def _t_ns(self) -> int:
        return self.step * self.run.dt_ns

    def _accept_input(self, msg, topic):
        values, reason = check_joint_message(msg, ("effort",))
        if reason is not None:
            self._refuse(topic, reason)
            return None, None
        return stamp_to_ns(msg.header.stamp), values[0]

    def _on_command(self, msg: JointState) -> None:
        stamp, effort = self._accept_input(msg, "/joint_commands")
        if effort is None:
            return
        if self.run.sync == "realtime":
            self.command = (stamp, effort)
            return
        if self._started_wall is None or self.done.done():
            return
        if stamp < self._t_ns():
            self.counts["stale"] += 1  # an answer to a state we already integrated
            return
        if stamp > self._t_ns():
            self._refuse("/joint_commands", f"stamp {stamp} ns is ahead of the state "
                         f"t_n={self._t_ns()} ns")
            return
        self.command = effort
        self._try_lockstep_step()

    def _on_disturbance(self, msg: JointState) -> None:
        stamp, effort = self._accept_input(msg, "/disturbance")
        if effort is None:
            return
        if self.run.sync == "realtime":
            self.disturbance = effort
            return
        if self._started_wall is None or self.done.done() or stamp != self._t_ns():
            return
        self.disturbance = effort
        self._try_lockstep_step()

    # ---- stepping ----------------------------------------------------------------------
    def _saturate(self, effort):
        clipped, was_clipped = saturate(effort, self.run.effort_limit)
        self.counts["saturated"] += was_clipped
        return clipped

    def _publish_state(self) -> None:
        t_ns = self._t_ns()
        s = self.state
        self.pub_state.publish(joint_state(t_ns, JOINT_NAMES, s.q, s.qd, self.drive))
        self.pub_clock.publish(Clock(clock=ns_to_stamp(t_ns)))

    def _advance(self, drive, disturbance) -> bool:
        """Integrate state n -> n+1; publish friction of n and state n+1. False when done."""
        self.drive = self._saturate(drive)
        result = self.stepper.step(self.state, self.drive, disturbance, self.run.dt)
        friction = joint_state(self._t_ns(), JOINT_NAMES, self.state.bristle_state, (),
                               result.friction)
        nxt = result.state
        values = nxt.q + nxt.qd + nxt.bristle_state
        if not all(math.isfinite(v) for v in values) or \
                max(map(abs, nxt.qd)) > self.run.max_velocity or \
                max(map(abs, nxt.q)) > self.run.max_position:
            self.pub_friction.publish(friction)
            self._finish(EXIT_FAILURE, (
                f"state left its bounds after step {self.step} (t={self.step * self.run.dt:.3f}"
                f" s): q={list(nxt.q)}, qd={list(nxt.qd)}, z={list(nxt.bristle_state)}; "
                f"bounds |q|<={self.run.max_position}, |qd|<={self.run.max_velocity}"))
            return False
        self.state = nxt
        self.step += 1
        done = bool(self.run.total_states) and self.step >= self.run.total_states
        if self.step % self._progress_steps == 0:
            self.get_logger().info(f"plant: t={self.step * self.run.dt:.1f} s of "
                                   f"{self.run.duration or 'unbounded'} s")
        if not done:
            self._publish_state()  # first: the controller is waiting for it
        self.pub_friction.publish(friction)  # ground truth for the recorder only
        if done:
            self._finish(EXIT_OK, None)
            return False
        return True

    def _try_lockstep_step(self) -> None:
        if self.command is None or (self.run.use_disturbance and self.disturbance is None):
            return
        command, disturbance = self.command, self.disturbance or ZERO3
        self.command = self.disturbance = None
        self._last_progress = time.monotonic()
        self._advance(command, disturbance)

    def _realtime_loop(self) -> None:
        period = self.run.dt_ns
        late = round(self.run.late_tolerance * 1e9)
        start = time.perf_counter_ns()
        previous = start
        while not self._stop.is_set():
            deadline = start + (self.step + 1) * period
            remaining = deadline - time.perf_counter_ns()
            if remaining > 0:
                self._stop.wait(remaining / 1e9)  # rate keeping, not synchronisation
            now = time.perf_counter_ns()
            if now - deadline > late:
                self.counts["late"] += 1
            self.periods_ns.append(now - previous)
            previous = now
            held = self.command
            if held is None or held[0] != self._t_ns():
                self.counts["stale"] += 1  # no answer to state n yet: hold the last one
            drive = held[1] if held is not None else ZERO3
            if not self._advance(drive, self.disturbance or ZERO3):
                return

    # ---- start, watchdog, end ---------------------------------------------------------------
    def _peers_missing(self) -> str | None:
        need = self.run.min_subscribers
        if self.pub_state.get_subscription_count() < need:
            return f"{need} subscriber(s) on /joint_states"
        if self.run.sync == "lockstep" and need > 0:
            if self.sub_command.get_publisher_count() < 1:
                return "a publisher on /joint_commands"
            if self.sub_disturbance is not None and self.sub_disturbance.get_publisher_count() < 1:
                return "a publisher on /disturbance"
        return None

    def _on_timer(self) -> None:
        if self.done.done():
            return
        now = time.monotonic()
        if self._started_wall is None:
            missing = self._peers_missing()
            if missing is None:
                self._start()
            elif now - self._created > self.run.start_timeout:
                self._finish(EXIT_FAILURE, f"no peers after {self.run.start_timeout} s: "
                             f"waiting for {missing}")
            return
        if self.run.sync != "lockstep":
            return
        waited = now - self._last_progress
        if waited > self.run.command_timeout:
            topics = []
            if self.command is None:
                topics.append("/joint_commands")
            if self.run.use_disturbance and self.disturbance is None:
                topics.append("/disturbance")
            self._finish(EXIT_FAILURE, (
                f"no {' and '.join(topics)} stamped t={self.step * self.run.dt:.3f} s "
                f"for step {self.step} within command_timeout={self.run.command_timeout} s"))
        elif now - max(self._last_progress, self._last_resend) > self.run.resend_period:
            self._last_resend = now
            self.counts["resends"] += 1
            self._publish_state()  # an answer may have been lost before discovery completed

    def _start(self) -> None:
        self._started_wall = time.monotonic()
        self._last_progress = self._started_wall
        self.get_logger().info(f"plant: peers present, starting ({self.run.sync})")
        self._publish_state()
        if self.run.sync == "realtime":
            # The loop thread must get the GIL as soon as it wakes, not after the default 5 ms
            # switch interval of a busy executor thread.
            sys.setswitchinterval(1e-4)
            self._thread = threading.Thread(target=self._realtime_loop, daemon=True)
            self._thread.start()

    def _finish(self, code: int, message: str | None) -> None:
        with self._lock:
            if self.done.done():
                return
            self._stop.set()
            wall = time.monotonic() - (self._started_wall or time.monotonic())
            sim = self.step * self.run.dt
            c = self.counts
            summary = (f"{self.step} steps, {sim:.3f} s simulated in {wall:.3f} s wall "
                       f"({sim / wall if wall > 0 else float('inf'):.2f}x real time); "
                       f"refused {c['refused']}, stale {c['stale']}, resends {c['resends']}, "
                       f"saturated {c['saturated']}")
            if self.run.sync == "realtime" and self.periods_ns:
                periods = np.array(self.periods_ns)[1:] / 1e6 if len(self.periods_ns) > 1 else \
                    np.array(self.periods_ns) / 1e6
                summary += (f", periods median {np.median(periods):.3f} ms, "
                            f"p99 {np.percentile(periods, 99):.3f} ms, late {c['late']} "
                            f"({100 * c['late'] / max(1, self.step):.2f} %), answered in "
                            f"their period {100 * (1 - c['stale'] / max(1, self.step)):.2f} %")
            if message is None:
                self.get_logger().info(f"plant: done: {summary}")
            else:
                self.get_logger().error(f"plant: {message} ({summary})")
            self.failure = message
            self.done.set_result(code)

    def shutdown_hook(self) -> None:
        self._stop.set()
        if self._thread is not None and self._thread is not threading.current_thread():
            self._thread.join(timeout=2.0)
        for pub in (self.pub_state, self.pub_friction):
            pub.wait_for_all_acked(Duration(seconds=2))


def main(args=None):
    raise SystemExit(run_node(PlantNode, args))


if __name__ == "__main__":
    main()
