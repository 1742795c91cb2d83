"""Realtime input watchdogs, without ROS: when an input went silent, and for how long.

An input (``/joint_commands``, ``/disturbance``) silent for longer than ``timeout`` is in an
*outage* from then on: the plant answers it with ``stale_action`` (commands) or drops it
(disturbances), logs the start at once and the end with its length, and fails the run when the
silence passes ``limit``. Messages that arrive too old to be used (answers to states older than
``timeout``: a controller or a link that lags) do not end the silence, but the events say how
many came and how far behind the newest was, so a lag is not mistaken for a dead peer. Times
are wall-clock nanoseconds passed in by the caller (the plant's loop), never read here.
"""

from __future__ import annotations

from typing import NamedTuple


class OutageEvent(NamedTuple):
    kind: str  # 'start' | 'end' | 'fatal'
    topic: str  # the silent input
    silence_s: float  # since the input was last heard [s]
    last_stamp_ns: int | None  # the stamp of the last message it had, if any
    sim_time_s: float  # the plant's simulated time when the event happened [s]
    too_old: int = 0  # messages that arrived in the silence, each too old to be used
    newest_too_old_ns: int | None = None  # the newest of their stamps

    def _lag(self) -> str:
        if not self.too_old:
            return ""
        behind = self.sim_time_s - self.newest_too_old_ns / 1e9
        return (f"; {self.too_old} arrived meanwhile, each too old to use (the newest answered "
                f"t={self.newest_too_old_ns / 1e9:.3f} s, {behind * 1e3:.0f} ms behind): the "
                "sender or the link lags")

    def describe(self, timeout_s: float, limit_s: float) -> str:
        last = ("nothing received yet" if self.last_stamp_ns is None
                else f"last stamp t={self.last_stamp_ns / 1e9:.3f} s") + self._lag()
        if self.kind == "start":
            return (f"outage: {self.topic} silent for more than command_timeout={timeout_s} s "
                    f"at t={self.sim_time_s:.3f} s ({last})")
        if self.kind == "end":
            return (f"outage over: {self.topic} back after {self.silence_s:.3f} s of silence "
                    f"at t={self.sim_time_s:.3f} s")
        return (f"{self.topic} silent for {self.silence_s:.3f} s at t={self.sim_time_s:.3f} s, "
                f"longer than outage_limit={limit_s} s ({last})")


class InputWatch:
    """One realtime input: when it was last heard, and the outage it is in, if any."""

    __slots__ = ("topic", "timeout_ns", "limit_ns", "heard_ns", "last_stamp_ns", "in_outage",
                 "silent_since_ns", "outages", "longest_s", "longest_gap_s", "too_old",
                 "newest_too_old_ns")

    def __init__(self, topic: str, timeout_s: float, limit_s: float):
        self.topic = topic
        self.timeout_ns, self.limit_ns = round(timeout_s * 1e9), round(limit_s * 1e9)
        self.heard_ns: int | None = None  # wall time of the last message (or the start)
        self.last_stamp_ns: int | None = None
        self.in_outage = False
        self.silent_since_ns = 0  # in an outage: when the input was last heard before it
        self.outages = 0  # outages begun
        self.longest_s = 0.0  # the longest silence that was an outage [s]
        self.longest_gap_s = 0.0  # the longest time between two messages, outage or not [s]
        self.too_old = 0  # since last heard: messages that came too old to be used
        self.newest_too_old_ns: int | None = None

    def start(self, now_ns: int) -> None:
        """The run starts: silence is counted from now."""
        self.heard_ns = now_ns

    def heard(self, now_ns: int, stamp_ns: int) -> None:
        if self.heard_ns is not None and now_ns - self.heard_ns > self.longest_gap_s * 1e9:
            self.longest_gap_s = (now_ns - self.heard_ns) / 1e9
        self.heard_ns, self.last_stamp_ns = now_ns, stamp_ns
        self.too_old, self.newest_too_old_ns = 0, None

    def arrived_too_old(self, stamp_ns: int) -> None:
        """A message came, but answers a state older than the timeout: not heard."""
        self.too_old += 1
        if self.newest_too_old_ns is None or stamp_ns > self.newest_too_old_ns:
            self.newest_too_old_ns = stamp_ns

    def check(self, now_ns: int, sim_time_s: float) -> OutageEvent | None:
        """Once a period: the event this period brings (start, end, fatal), or None."""
        if self.heard_ns is None:
            return None
        silence_ns = now_ns - self.heard_ns
        if silence_ns > self.timeout_ns:
            self.longest_s = max(self.longest_s, silence_ns / 1e9)
            if silence_ns > self.limit_ns:
                return OutageEvent("fatal", self.topic, silence_ns / 1e9, self.last_stamp_ns,
                                   sim_time_s, self.too_old, self.newest_too_old_ns)
            if not self.in_outage:
                self.in_outage, self.silent_since_ns = True, self.heard_ns
                self.outages += 1
                return OutageEvent("start", self.topic, silence_ns / 1e9, self.last_stamp_ns,
                                   sim_time_s, self.too_old, self.newest_too_old_ns)
            return None
        if self.in_outage:
            self.in_outage = False
            silence_s = (self.heard_ns - self.silent_since_ns) / 1e9
            self.longest_s = max(self.longest_s, silence_s)
            return OutageEvent("end", self.topic, silence_s, self.last_stamp_ns, sim_time_s)
        return None
