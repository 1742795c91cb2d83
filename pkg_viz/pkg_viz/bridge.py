"""What the live view sends to Foxglove, from the graph's serialized messages. No rclpy.

- every graph topic as a channel with the bag's own encoding and schema (``cdr``,
  ``ros2msg``), its bytes passed on unchanged, so Foxglove's plots read it as they read a bag:
  one message per 1/``forward_rate`` of sim time and topic (every message with 0; the bag
  has them all);
- ``/scene``: the pendulum and its nominal ghost (:mod:`pkg_viz.scene`) at ``scene_rate`` in
  sim time (a state whose stamp reaches the next display tick);
- derived channels (JSON) for what people plot, units in the field names:
  ``/derived/tracking_error`` (e1_rad, e2_rad, e3_m = q - q^N), ``/derived/drive`` (Q1_Nm,
  Q2_Nm, Q3_N: the drive that acted over the step before the state, as the state carries it)
  and ``/derived/adaptation`` (the law's internals; p̂ in kg), at ``forward_rate`` too.

The scene, the error and the drive all come from /joint_states alone: q^N(t) is the
controller's own nominal trajectory (:class:`NominalTrajectory`, its parameters passed in), so
watching them costs one subscription, not three. Measured: with /joint_states,
/controller/reference and /joint_commands (1 kHz each) the view took 5.9 s of CPU in an 18 s
run and a watched lockstep run ran at 0.78 of its speed without the view.

Only what some client is subscribed to is computed: :meth:`LiveBridge.wanted` names the graph
topics that the subscribed channels need, and the node subscribes to those alone. A message
that does not decode is counted and skipped, never raised.
"""

from __future__ import annotations

import threading

import foxglove
from foxglove.channels import SceneUpdateChannel
from pkg_common.names import (
    CLOCK,
    DISTURBANCE,
    FRICTION,
    GRAPH_TOPICS,
    INTERNALS,
    JOINT_COMMANDS,
    JOINT_STATES,
    REFERENCE,
)
from pkg_controllers.trajectory import NominalTrajectory
from pkg_mcap.cdr import CdrError, decode_joint_state, stamp_ns
from pkg_mcap.msgdefs import definition_text
from pkg_plant.params import PlantParams

from .scene import scene

TYPES = {JOINT_STATES: "sensor_msgs/msg/JointState", JOINT_COMMANDS: "sensor_msgs/msg/JointState",
         FRICTION: "sensor_msgs/msg/JointState", DISTURBANCE: "sensor_msgs/msg/JointState",
         REFERENCE: "sensor_msgs/msg/JointState", INTERNALS: "sensor_msgs/msg/JointState",
         CLOCK: "rosgraph_msgs/msg/Clock"}
SCENE = "/scene"
ERROR, DRIVE, ADAPTATION = "/derived/tracking_error", "/derived/drive", "/derived/adaptation"
NEEDS = {SCENE: (JOINT_STATES,), ERROR: (JOINT_STATES,), DRIVE: (JOINT_STATES,),
         ADAPTATION: (INTERNALS,)}
UNITS = {"p_hat_1": "p_hat_1_kg", "p_hat_2": "p_hat_2_kg", "p_hat_3": "p_hat_3_kg"}


def _object_schema(*names: str) -> dict:
    return {"type": "object", "properties": {n: {"type": "number"} for n in names}}


class LiveBridge:
    """The channels and the rules above; ``on_message`` is called from the node's executor,
    ``subscribed`` / ``unsubscribed`` from the server's thread."""

    def __init__(self, params: PlantParams, scene_rate: float, forward_rate: float = 0.0,
                 trajectory: NominalTrajectory | None = None, topics=GRAPH_TOPICS,
                 context: foxglove.Context | None = None):
        self.params, self.trajectory = params, trajectory or NominalTrajectory()
        self.scene_period_ns = round(1e9 / scene_rate)
        self.forward_period_ns = round(1e9 / forward_rate) if forward_rate > 0 else 0
        self._next_forward: dict[str, int] = {}  # topic -> the next stamp passed on
        self.raw = {t: foxglove.Channel(t, message_encoding="cdr", context=context,
                                        schema=foxglove.Schema(
                                            name=TYPES[t], encoding="ros2msg",
                                            data=definition_text(TYPES[t]).encode()))
                    for t in topics if t in TYPES}
        self.scene = SceneUpdateChannel(SCENE, context=context)
        self.derived = {
            ERROR: foxglove.Channel(ERROR, schema=_object_schema("e1_rad", "e2_rad", "e3_m"),
                                    context=context),
            DRIVE: foxglove.Channel(DRIVE, schema=_object_schema("Q1_Nm", "Q2_Nm", "Q3_N"),
                                    context=context),
            ADAPTATION: foxglove.Channel(ADAPTATION, schema={"type": "object"},
                                         context=context)}
        self._lock = threading.Lock()
        self._subscribed: dict[str, int] = {}  # channel topic -> subscribed clients
        self.next_scene_ns = 0
        self.scenes = 0
        self.undecodable = 0
        self.time_callback = None  # called with each scene's stamp (the server's clock)

    # ---- the server's side ----------------------------------------------------------------
    def subscribed(self, topic: str) -> None:
        with self._lock:
            self._subscribed[topic] = self._subscribed.get(topic, 0) + 1

    def unsubscribed(self, topic: str) -> None:
        with self._lock:
            left = self._subscribed.get(topic, 0) - 1
            if left > 0:
                self._subscribed[topic] = left
            else:
                self._subscribed.pop(topic, None)

    def wanted(self) -> set[str]:
        """The graph topics the subscribed channels need."""
        with self._lock:
            channels = set(self._subscribed)
        topics = {t for t in channels if t in self.raw}
        for channel in channels:
            topics.update(NEEDS.get(channel, ()))
        return topics

    def _active(self, channel: str) -> bool:
        return channel in self._subscribed  # a dict lookup: atomic under the GIL

    # ---- the graph's side -----------------------------------------------------------------
    def _due(self, topic: str, stamp: int) -> bool:
        """Whether this stamp is the topic's next to pass on at ``forward_rate``."""
        period = self.forward_period_ns
        if not period:
            return True
        if stamp < self._next_forward.get(topic, 0) and \
                stamp >= self._next_forward[topic] - period:
            return False
        self._next_forward[topic] = stamp - stamp % period + period
        return True

    def on_message(self, topic: str, data: bytes) -> None:
        try:
            stamp = stamp_ns(data)
            due = self._due(topic, stamp)
            if topic == JOINT_STATES:
                self._on_state(stamp, data, due)  # the scene has its own rate
            if not due:
                return
            if topic in self.raw and self._active(topic):
                self.raw[topic].log(data, log_time=stamp)
            if topic == INTERNALS and self._active(ADAPTATION):
                _, names, values, _, _ = decode_joint_state(data)
                self.derived[ADAPTATION].log(
                    {UNITS.get(n, n): v for n, v in zip(names[1:], values[1:])},
                    log_time=stamp)  # the first name is law_<name>, its value 1
        except (CdrError, IndexError, ValueError):
            self.undecodable += 1

    def _on_state(self, stamp: int, data: bytes, due: bool) -> None:
        scene_due = (stamp >= self.next_scene_ns or  # the next tick, or time went back
                     stamp < self.next_scene_ns - self.scene_period_ns) and self._active(SCENE)
        error, drive = due and self._active(ERROR), due and self._active(DRIVE)
        if not (scene_due or error or drive):
            return  # nothing needs this state decoded
        _, _, q, _, effort = decode_joint_state(data)
        if len(q) != 3:
            raise ValueError("not the plant's three joints")
        nominal = self.trajectory.sample(stamp / 1e9)[0]
        if scene_due:
            self.scene.log(scene(stamp, q, nominal, self.params), log_time=stamp)
            self.next_scene_ns = stamp - stamp % self.scene_period_ns + self.scene_period_ns
            self.scenes += 1
            if self.time_callback is not None:
                self.time_callback(stamp)
        if error:
            self.derived[ERROR].log({"e1_rad": q[0] - nominal[0], "e2_rad": q[1] - nominal[1],
                                     "e3_m": q[2] - nominal[2]}, log_time=stamp)
        if drive and len(effort) == 3:
            self.derived[DRIVE].log({"Q1_Nm": effort[0], "Q2_Nm": effort[1],
                                     "Q3_N": effort[2]}, log_time=stamp)
