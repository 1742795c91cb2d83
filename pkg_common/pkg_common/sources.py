"""One expected publisher per input: a stranger on the same topic is named and refused.

rclpy 7.1.6's MessageInfo carries no publisher GID (only timestamps and the publication
sequence number), so messages are told apart by their **publication sequence numbers**: a
DDS writer numbers its samples 1, 2, 3, ... and a reliable reader receives them in order. The
input's own publisher is the one whose numbers the node has been following; a message that
does not continue that chain while more than one publisher is matched is a stranger's, and
is refused. Alone on the topic, the chain may skip (messages lost are another check's
business). Once no publisher is left (a node restarted by hand), the next one starts a new
chain. A stranger's writer starts at 1, far behind the chain, but it can catch up: the
controller answers only the newest state when it falls behind, a stranger that answers every
state does not (CI, 2026-12-17: a stranger's 777 N·m drove the plant for 124 steps once its
numbers had reached the chain's). So the strangers' own chains are followed too, from the
messages refused: when one reaches the input's chain, or a number comes twice, the two can no
longer be told apart, the input is **compromised**, and every message on it is refused until
only the input's own publisher (by GID) is left.
The graph (names and GIDs) is polled to name
strangers in the log. Only :class:`SequenceChain` is pure; :class:`SingleSource` wires it to
an rclpy subscription. With ``newest_only``, a message's callback first takes every message
queued behind it (each through the chain, so the sequence stays whole) and passes on only the
newest: a node that fell behind answers the present, not each old message in turn.
"""

from __future__ import annotations

import time

from rclpy.subscription import Subscription

UNKNOWN = "_NODE_NAME_UNKNOWN_"  # rmw's name for an endpoint whose node is not known yet
NAME_WAIT_S = 1.0  # [s] how long a stranger's log line waits for its node's name


class SequenceChain:
    """The publication sequence numbers accepted on one input. No rclpy."""

    __slots__ = ("last", "refused", "clashes", "heads", "compromised")
    HEADS = 16  # strangers' chains followed at once

    def __init__(self):
        self.last: int | None = None  # the number of the last message accepted
        self.refused = 0
        self.clashes = 0  # a number seen twice, or a stranger's chain at ours
        self.heads: set[int] = set()  # the last number of each stranger's chain seen
        self.compromised = False  # a stranger caught up: nothing is accepted

    def accept(self, number: int, alone: bool) -> bool:
        """Whether the message numbered ``number`` is the input's own; ``alone``: only one
        publisher is matched on the topic."""
        last = self.last
        if self.compromised:
            self.refused += 1
            return False
        if last is None:
            if not alone:  # two writers before any message: no chain to tell them apart
                self.refused += 1
                return False
        elif number == last or (not alone and (number in self.heads or (
                number == last + 1 and last in self.heads))):
            self.clashes += 1  # a number twice, or a stranger's chain at ours: from now on
            # the next number of either writer is the same
            self.compromised = True
            self.refused += 1
            return False
        elif not (number == last + 1 or (alone and number > last)):
            self.refused += 1
            self.heads.discard(number - 1)  # the stranger's chain moves on
            self.heads.add(number)
            if len(self.heads) > self.HEADS:
                self.heads.discard(min(self.heads))
            return False
        if alone:
            self.heads.clear()
        self.last = number
        return True

    def restart(self) -> None:
        """Only a new publisher is left (or none): it is followed from its next message."""
        self.last = None
        self.heads.clear()
        self.compromised = False


def gid_text(gid) -> str:
    return bytes(gid).hex(".", 4)


class SingleSource:
    """A raw subscription whose messages reach ``callback(data)`` only from the input's one
    publisher. ``poll()`` (from a timer) names each stranger once, in ``strangers``."""

    def __init__(self, node, msg_type, topic: str, callback, qos, newest_only: bool = False):
        self.node, self.topic, self._callback = node, topic, callback
        self.msg_type, self.newest_only = msg_type, newest_only
        self.skipped = 0  # newest_only: the input's own messages passed over for a newer one
        self.chain = SequenceChain()
        self.strangers: list[dict] = []  # {'topic', 'node', 'gid'}, in the order they came
        self._known: set[str] = set()
        self._first_seen: dict[str, float] = {}  # a stranger's GID -> when it was seen
        self._own: str | None = None  # the GID of the input's own publisher, once seen alone
        self._said_compromised = False
        self._recovered = False
        self.sub = node.create_subscription(msg_type, topic, self._on_message, qos, raw=True)
        # Ask for the message info: rclpy 7.1.6's EventsExecutor then passes (data, info) as
        # ONE tuple, while the Python executors pass two arguments; _on_message takes either.
        self.sub._callback_type = Subscription.CallbackType.WithMessageInfo

    def _on_message(self, data, info=None) -> None:
        if info is None:
            data, info = data
        if not self._accept(info["publication_sequence_number"]):
            data = None
        if self.newest_only:
            data = self._newest(data)
        if data is not None:
            self._callback(data)

    def _accept(self, number: int) -> bool:
        chain = self.chain
        if chain.last is not None and number == chain.last + 1 and not chain.heads \
                and not chain.compromised:  # the usual case, at once: asking the graph
            chain.last = number  # every message cost the lockstep graph 3-17 % (4
            return True  # interleaved pairs of 10 s runs)
        alone = self.sub.get_publisher_count() <= 1
        if chain.compromised and alone and self._own is not None:
            infos = self.node.get_publishers_info_by_topic(self.topic)
            if len(infos) == 1 and gid_text(infos[0].endpoint_gid) == self._own:
                chain.restart()  # the stranger left: our own publisher again
                self._recovered = True
        if not chain.accept(number, alone):
            return False
        if self._own is None and alone:  # once: who the input's own publisher is
            infos = self.node.get_publishers_info_by_topic(self.topic)
            if len(infos) == 1:
                self._own = gid_text(infos[0].endpoint_gid)
        return True

    def _newest(self, data):
        """Take what is queued behind this message, each through the chain: the newest of the
        input's own is the one answered (an empty take costs 1.4 us)."""
        handle = self.sub.handle
        while (taken := handle.take_message(self.msg_type, True)) is not None:
            if self._accept(taken[1]["publication_sequence_number"]):
                self.skipped += data is not None
                data = taken[0]
        return data

    def publisher_count(self) -> int:
        return self.sub.get_publisher_count()

    def poll(self) -> list[str]:
        """The graph's publishers on the topic: a line for each stranger not named before.
        The graph itself is asked only while there is more than one (a cheap count first)."""
        lines = []
        if self.chain.compromised and not self._said_compromised:
            self._said_compromised = True
            lines.append(f"a second publisher's messages on {self.topic} caught up with the "
                         "input's own (their publication sequence numbers collide): they can "
                         "no longer be told apart, and every message on it is refused until "
                         "only the input's own publisher is left")
        if self._recovered:
            self._recovered, self._said_compromised = False, False
            lines.append(f"{self.topic}: only the input's own publisher is left; its messages "
                         "are accepted again")
        count = self.sub.get_publisher_count()
        if count <= 1:
            if count == 0:
                self.chain.restart()
                self._own = None
            return lines
        infos = self.node.get_publishers_info_by_topic(self.topic)
        gids = {gid_text(i.endpoint_gid): i for i in infos}
        now = time.monotonic()
        for gid, info in gids.items():
            if gid == self._own or gid in self._known or len(gids) == 1:
                continue
            # The node's name travels apart from the endpoint (ros_discovery_info): wait a
            # moment for it, so that the line names the node.
            first = self._first_seen.setdefault(gid, now)
            if info.node_name == UNKNOWN and now - first < NAME_WAIT_S:
                continue
            self._known.add(gid)
            name = f"{info.node_namespace.rstrip('/')}/{info.node_name}"
            self.strangers.append({"topic": self.topic, "node": name, "gid": gid})
            lines.append(f"a second publisher on {self.topic}: node '{name}' (GID {gid}); "
                         "only the input's own publisher is accepted, its messages are "
                         "refused")
        return lines

    def describe_publishers(self) -> str:
        infos = self.node.get_publishers_info_by_topic(self.topic)
        return ", ".join(f"'{i.node_namespace.rstrip('/')}/{i.node_name}' (GID "
                         f"{gid_text(i.endpoint_gid)})" for i in infos)
