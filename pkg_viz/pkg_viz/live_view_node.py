"""live_view_node: the graph in Foxglove, over the Foxglove WebSocket protocol (the Foxglove
SDK's server), with a 3D scene of the pendulum (:mod:`pkg_viz.bridge`).

    live_view_node --ros-args -p port:=8765 [-p host:=127.0.0.1] [-p scene_rate:=30.0]
                   [-p forward_rate:=50.0] [-p allow_publish:=false] [-p L1:=2.0 -p L2:=3.0]

Open Foxglove, "Open connection", ``ws://127.0.0.1:8765``, and import the layout
``share/pkg_viz/config/foxglove_layout.json`` once. It listens on loopback unless ``host``
says otherwise. It never holds the graph back: it subscribes best effort, and only to what a
client is watching (a reconcile every 0.1 s), so with no client it takes no message at all.
Clients may publish into the graph only with ``allow_publish:=true`` (the graph's topics).
"""

from __future__ import annotations

import resource
import threading

import foxglove
from foxglove.websocket import Capability
from pkg_common.names import GRAPH_TOPICS
from pkg_common.parameters import declare
from pkg_common.runner import idle_scheduling, run_node, watch_own_stalls
from pkg_common.validation import ParameterError, require_bool, require_range
from pkg_controllers.trajectory import NominalTrajectory
from pkg_plant.params import PlantParams
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

from .bridge import TYPES, LiveBridge

PORT_MAX = 65535


def defaults() -> dict:
    exact, nominal = PlantParams(), NominalTrajectory()
    # port 0: any free port (the log line names it); scene_rate, forward_rate [Hz of sim
    # time]: scenes, and messages per topic passed on (0: every one); L1, L2 [m]: the links
    # trajectory.*: the controller's nominal trajectory (its parameters of the same names), for
    # the ghost and the tracking error
    # idle_scheduling: SCHED_IDLE, so that it runs only on CPU the graph leaves unused
    return {"host": "127.0.0.1", "port": 8765, "scene_rate": 30.0, "forward_rate": 50.0,
            "allow_publish": False, "idle_scheduling": True, "L1": exact.L1, "L2": exact.L2,
            **{f"trajectory.{k}": list(getattr(nominal, k))
               for k in NominalTrajectory.__dataclass_fields__}}


def configure(values: dict) -> dict:
    """The values checked; raises ParameterError naming the parameter."""
    if not values["host"].strip():
        raise ParameterError("host", values["host"], "an address to listen on, "
                             "e.g. 127.0.0.1 (loopback) or 0.0.0.0 (every interface)")
    if not 0 <= values["port"] <= PORT_MAX:
        raise ParameterError("port", values["port"], f"0 (any free port) or 1..{PORT_MAX}")
    require_range("scene_rate", values["scene_rate"], 0.1, 1000.0, "Hz")
    if values["forward_rate"] != 0:
        require_range("forward_rate", values["forward_rate"], 0.1, 1e6, "Hz")
    require_bool("allow_publish", values["allow_publish"])
    require_bool("idle_scheduling", values["idle_scheduling"])
    for name in ("L1", "L2"):
        require_range(name, values[name], 1e-3, 1e3, "m")
    return values


def trajectory(values: dict) -> NominalTrajectory:
    return NominalTrajectory(**{k: tuple(values[f"trajectory.{k}"])
                                for k in NominalTrajectory.__dataclass_fields__}).validate()


class _Listener(foxglove.ServerListener):
    def __init__(self, node: LiveViewNode):
        self.node = node

    def on_subscribe(self, client, channel) -> None:
        self.node.bridge.subscribed(channel.topic)

    def on_unsubscribe(self, client, channel) -> None:
        self.node.bridge.unsubscribed(channel.topic)

    def on_client_advertise(self, client, channel) -> None:
        self.node.client_channels[(client.id, channel.id)] = channel.topic

    def on_client_unadvertise(self, client, client_channel_id) -> None:
        self.node.client_channels.pop((client.id, client_channel_id), None)

    def on_message_data(self, client, client_channel_id, data) -> None:
        self.node.from_client(self.node.client_channels.get((client.id, client_channel_id)),
                              data)


class LiveViewNode(Node):
    NODE_NAME = "live_view"

    def __init__(self, **kwargs):
        super().__init__(self.NODE_NAME, **kwargs)
        self._values = configure(declare(self, defaults()))  # nothing live: all read-only
        v = self._values
        self.bridge = LiveBridge(PlantParams(L1=v["L1"], L2=v["L2"]), v["scene_rate"],
                                 v["forward_rate"], trajectory(v))
        self.client_channels: dict[tuple, str] = {}
        self._client_publishers: dict[str, object] = {}
        self._lock = threading.Lock()
        self.refused_from_clients = 0
        # ClientPublish is offered either way, so that a client's messages reach this node
        # and are counted when refused (the SDK refused them unseen, uncounted)
        capabilities = [Capability.Time, Capability.ClientPublish]
        try:
            self.server = foxglove.start_server(
                name="adaptive_control_lab", host=v["host"], port=v["port"],
                capabilities=capabilities, server_listener=_Listener(self),
                supported_encodings=["cdr"])
        except Exception as err:  # noqa: BLE001 - the SDK raises its own RuntimeError
            raise ParameterError("port", v["port"], f"cannot listen on {v['host']}:"
                                 f"{v['port']} ({err})") from None
        self.bridge.time_callback = self.server.broadcast_time
        self._watching: dict[str, object] = {}
        self._qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.BEST_EFFORT)
        self.create_timer(0.1, self._reconcile)
        # idle-scheduled, it may wait for CPU a while on a busy machine: 1.5 s before it says
        watch_own_stalls(self, "live_view", limit_s=1.5)
        self.get_logger().info(
            f"live_view: serving ws://{v['host']}:{self.server.port} (Foxglove: Open "
            f"connection); scene at {v['scene_rate']} Hz of sim time; clients "
            f"{'may' if v['allow_publish'] else 'may not'} publish into the graph")

    def _reconcile(self) -> None:
        """Subscribe to what the watched channels need, and to nothing else."""
        wanted = self.bridge.wanted()
        for topic in set(self._watching) - wanted:
            self.destroy_subscription(self._watching.pop(topic))
        for topic in wanted - set(self._watching):
            kind = Clock if TYPES[topic].startswith("rosgraph") else JointState
            self._watching[topic] = self.create_subscription(
                kind, topic, lambda data, topic=topic: self.bridge.on_message(topic, data),
                self._qos, raw=True)
        if self._values["allow_publish"]:
            for topic in set(self.client_channels.values()) - set(self._client_publishers):
                if topic in GRAPH_TOPICS:
                    kind = Clock if TYPES[topic].startswith("rosgraph") else JointState
                    with self._lock:
                        self._client_publishers[topic] = self.create_publisher(kind, topic, 10)

    def from_client(self, topic: str | None, data: bytes) -> None:
        """A client's message (the server's thread): into the graph when allowed."""
        with self._lock:
            publisher = self._client_publishers.get(topic)  # only made when allowed
        if publisher is None:
            self.refused_from_clients += 1
            if self.refused_from_clients == 1:
                self.get_logger().warn(
                    f"live_view: a client's message on {topic} refused: clients may not "
                    "publish into the graph (allow_publish:=false); the rest are counted")
            return
        publisher.publish(bytes(data))

    def shutdown_hook(self) -> None:
        self.server.stop()
        usage = resource.getrusage(resource.RUSAGE_SELF)
        self.get_logger().info(f"live_view: {self.bridge.scenes} scenes sent, "
                               f"{usage.ru_utime + usage.ru_stime:.2f} s of CPU; "
                               f"{self.bridge.undecodable} messages not decoded, "
                               f"{self.refused_from_clients} from clients refused")


def own_process(context) -> LiveViewNode:
    """The live view as the only node of its process: SCHED_IDLE for every thread it has
    (the middleware's and the server's too) unless ``idle_scheduling:=false``."""
    node = LiveViewNode(context=context)
    if node._values["idle_scheduling"]:
        problem = idle_scheduling()
        if problem is not None:
            node.get_logger().warn(f"live_view: keeps the default scheduling ({problem})")
    return node


own_process.NODE_NAME = LiveViewNode.NODE_NAME


def main(args=None):
    raise SystemExit(run_node(own_process, args))


if __name__ == "__main__":
    main()
