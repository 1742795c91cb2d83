"""controller_node: answers each /joint_states with one /joint_commands of the same stamp.

A thin adapter around :class:`pkg_controllers.law_runner.LawRunner`: CDR bytes in and out
(:mod:`pkg_common.wire`), parameters to a law (:mod:`pkg_controllers.laws`). ``law`` picks the
law at start. Only the law, its gains and ``switch_blend`` may change while the node runs
(:func:`pkg_controllers.laws.live_parameters`; the others are read-only): a change is validated
at once and takes effect at the next state, the (new) law restarting from the current state;
the node logs it and publishes it on ``/controller/live_changes`` with that state's stamp, and
``repeat_changes`` makes recorded changes again at their stamps (:mod:`.live_changes`).
``/joint_states`` is taken from its one publisher only (:mod:`pkg_common.sources`); with
``answer_newest`` (default) a node that fell behind answers only the newest of the states queued
for it, not each in turn (realtime: a command for an older state is too old to use). A tracking
error beyond ``max_error`` on any axle ends the node with exit 1, naming the axle, the value
and the time: the run has diverged, whatever the plant's own bounds say.
"""

from __future__ import annotations

import json
from pathlib import Path

from pkg_common.messages import decode_state, graph_qos
from pkg_common.names import (
    INTERNALS,
    JOINT_COMMANDS,
    JOINT_NAMES,
    JOINT_STATES,
    LIVE_CHANGES,
    REFERENCE,
)
from pkg_common.parameters import accept, declare, refuse
from pkg_common.runner import (
    EXIT_FAILURE,
    EXIT_OK,
    apply_fifo_priority,
    run_node,
    wait_acknowledged,
)
from pkg_common.safe_files import write_text
from pkg_common.sources import SingleSource
from pkg_common.validation import ParameterError
from pkg_common.wire import EFFORT_WIRE, REFERENCE_WIRE, JointStateWire
from rcl_interfaces.msg import ParameterEvent
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.task import Future
from sensor_msgs.msg import JointState

from pkg_common import jit

from .law_runner import LawRunner
from .laws import configure, defaults, live_parameters, make_law
from .live_changes import parse_schedule


class ControllerNode(Node):
    NODE_NAME = "controller"

    def __init__(self, **kwargs):
        super().__init__(self.NODE_NAME, **kwargs)
        self._values = declare(self, defaults(), self._on_set_parameters,
                               live=live_parameters())
        self.config = configure(self._values)
        self._schedule = parse_schedule(self._values["repeat_changes"], live_parameters())
        self._unstamped: list[dict] = []  # accepted changes, before the state they act at
        self._notes: list[tuple[str, str]] = []  # (level, line): logged off the 1 kHz path
        if self._values["fifo_priority"]:
            apply_fifo_priority(self, self._values["fifo_priority"])
        self.refused = 0
        self._max_error = self._values["max_error"]
        self.done = Future()  # only a failure completes it: the plant ends a good run
        self.failure: str | None = None
        self._command_bytes = b""  # the last answer, sent again for a re-sent state
        self._internals_wires: dict[tuple, JointStateWire] = {}
        out_qos = graph_qos(transient_local=True)  # a late recorder still gets them
        self.pub_command = self.create_publisher(JointState, JOINT_COMMANDS, out_qos)
        self.pub_reference = self.create_publisher(JointState, REFERENCE, out_qos)
        self.pub_internals = self.create_publisher(JointState, INTERNALS, out_qos)
        self.pub_changes = self.create_publisher(ParameterEvent, LIVE_CHANGES, out_qos)
        self.source = SingleSource(self, JointState, JOINT_STATES, self._on_state, graph_qos(),
                                   newest_only=self._values["answer_newest"])
        self.create_timer(0.1, self._poll_sources)
        # After the endpoints: discovery proceeds in the middleware's threads while the
        # compiled law loads (ahead of time: 0.1 s; numba's import and cache: 0.65 s).
        self.runner = LawRunner(make_law(self.config), self._values["effort_limit"],
                                self._values["nominal_dt"], self._values["observe_applied"],
                                self._values["switch_blend"])
        e = self.config.estimate
        self.get_logger().info(
            f"controller: law={self.runner.law.name}, model estimate M={e.M}, m1={e.m1}, "
            f"m2={e.m2} (the paper's plant: M=5, m1=6, m2=4), variant={self.config.variant}")

    def _on_set_parameters(self, params):
        values = dict(self._values)
        values.update({p.name: p.value for p in params})
        try:
            config = configure(values)
            law = make_law(config)
        except ParameterError as err:
            return refuse(str(err))
        self._values, self.config = values, config
        self.runner.replace(law, values["effort_limit"], values["nominal_dt"],
                            values["observe_applied"], values["switch_blend"])
        self._unstamped.append({p.name: p.value for p in params})
        return accept()

    def _make_scheduled_changes(self, stamp: int) -> None:
        """repeat_changes: the recorded changes due at or before this (new) state."""
        while self._schedule and self._schedule[0][0] <= stamp:
            at, changes = self._schedule.pop(0)
            result = self.set_parameters_atomically(
                [Parameter(name, value=value) for name, value in changes.items()])
            late = "" if at == stamp else f" (recorded at t={at / 1e9:.3f} s)"
            if not result.successful:
                self.get_logger().error(f"controller: the recorded change {changes}{late} was "
                                        f"refused: {result.reason}")
            elif late:
                self.get_logger().warn(f"controller: the recorded change {changes} made at "
                                       f"t={stamp / 1e9:.3f} s{late}: not repeated exactly")

    def _stamp_changes(self, stamp: int) -> None:
        """The changes accepted since the last state act from this one: logged, published."""
        for changes in self._unstamped:
            event = ParameterEvent(node=self.get_fully_qualified_name())
            event.stamp.sec, event.stamp.nanosec = divmod(stamp, 1_000_000_000)
            event.changed_parameters = [Parameter(name, value=value).to_parameter_msg()
                                        for name, value in changes.items()]
            self.pub_changes.publish(event)
            self._notes.append(("info", (
                "controller: live change " + ", ".join(f"{n} = {v!r}" for n, v in changes.items())
                + f" takes effect at the state of t={stamp / 1e9:.3f} s (stamp {stamp} ns)")))
        self._unstamped.clear()

    def _poll_sources(self) -> None:
        for line in self.source.poll():
            self.get_logger().error(f"controller: {line}")
        self._log_notes()

    def _log_notes(self) -> None:
        """The state callback's lines, logged here (every 0.1 s): an rclpy log line costs
        0.3-0.7 ms, and two of them in the state callback at a law switch made a realtime
        plant hold its command for 4-6 ms."""
        notes, self._notes = self._notes, []
        for level, message in notes:
            if level == "info":  # a switch, a live change: each said once
                self.get_logger().info(message)
            else:  # what may come every state (a law out of its region): once a second
                getattr(self.get_logger(), level)(message, throttle_duration_sec=1.0)

    def _fail(self, message: str) -> None:
        if not self.done.done():
            self.failure = message
            self.get_logger().error(f"controller: {message}")
            self.done.set_result(EXIT_FAILURE)

    def _check_error(self, stamp: int, q, q_nominal) -> None:
        limit = self._max_error
        (a, b, c), (an, bn, cn) = q, q_nominal  # every state: one expression, no loop
        if not limit or (-limit <= a - an <= limit and -limit <= b - bn <= limit
                         and -limit <= c - cn <= limit):
            return
        for name, unit, value, nominal in zip(JOINT_NAMES, ("rad", "rad", "m"), q, q_nominal):
            if abs(value - nominal) > limit:
                return self._fail(
                    f"tracking error of {name} {value - nominal:+.4g} {unit} at "
                    f"t={stamp / 1e9:.3f} s, beyond max_error={limit} {unit}: the run diverged")

    def _on_state(self, data: bytes) -> None:
        if self.done.done():
            return
        stamp, q, qd, applied, reason = decode_state(data)
        if reason is not None:
            self.refused += 1
            self.get_logger().warn(f"no command for a /joint_states message ({self.refused} "
                                   f"refused): {reason}", throttle_duration_sec=1.0)
            return
        last = self.runner.last
        if self._schedule and (last is None or stamp != last.stamp_ns):
            self._make_scheduled_changes(stamp)
        answer = self.runner.answer(stamp, q, qd, applied)
        if answer.repeated:  # the plant re-sent a state: answer it again, as is
            self.pub_command.publish(self._command_bytes)
            return
        self._command_bytes = EFFORT_WIRE.encode(stamp, (), (), answer.effort)
        self.pub_command.publish(self._command_bytes)  # first: the plant is waiting for it
        if answer.notes:
            self._notes.extend(answer.notes)
        if self._unstamped:
            self._stamp_changes(stamp)
        out = answer.output
        self._check_error(stamp, q, out.q_nominal)
        self.pub_reference.publish(REFERENCE_WIRE.encode(stamp, out.q_nominal, out.qd_nominal,
                                                         out.qdd_demand))
        key = (self.runner.law.name, *out.internals)
        wire = self._internals_wires.get(key)
        if wire is None:
            wire = self._internals_wires[key] = JointStateWire(
                ("law_" + key[0], *key[1:]), len(key), 0, 0)
        self.pub_internals.publish(wire.encode(stamp, (1.0, *out.internals.values())))

    def shutdown_hook(self) -> None:
        self._log_notes()
        wait_acknowledged(self, (self.pub_command, self.pub_reference, self.pub_internals,
                                 self.pub_changes))
        self.get_logger().info(f"controller: {self.runner.counts}, refused {self.refused}, "
                               f"from strangers {self.source.chain.refused}, passed over for a "
                               f"newer state {self.source.skipped}")
        jit.report(self.get_logger(), "controller")
        if path := self._values.get("status_file"):
            status = {"node": "controller", "failure": self.failure, "refused": self.refused,
                      "refused_by_topic": {JOINT_STATES: self.source.chain.refused},
                      "strangers": self.source.strangers, "counts": self.runner.counts,
                      "passed_over": self.source.skipped}
            try:
                write_text(Path(path).parent, path, json.dumps(status, indent=1) + "\n")
            except OSError as err:
                self.get_logger().error(f"controller: could not write {path}: {err}")


def main(args=None):
    raise SystemExit(run_node(ControllerNode, args) or EXIT_OK)


if __name__ == "__main__":
    main()
