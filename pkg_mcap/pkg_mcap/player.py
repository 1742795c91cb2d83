"""The timed schedule of a replay, without ROS: which recorded messages are due at a time.

Messages go out at their recorded log time, scaled by ``rate``, from ``start_offset`` s into
the bag; ``loop`` starts again at the end. Times are the caller's (monotonic seconds).
"""

from __future__ import annotations

from .reader import RawMessage


class TimedPlayer:
    def __init__(self, messages: list[RawMessage], rate: float = 1.0, loop: bool = False,
                 start_offset: float = 0.0):
        first = messages[0].log_time + round(start_offset * 1e9) if messages else 0
        self.messages = [m for m in messages if m.log_time >= first]
        self.bag_start, self.rate, self.loop = first, rate, loop
        self.index, self.started_at = 0, None
        self.published = 0
        # How well the caller kept pace: the most messages one call returned, and the longest
        # time between two calls [s] (a subscriber of depth d at 1 kHz loses messages when a
        # burst exceeds d, as it does after a gap of d ms).
        self.largest_burst, self.longest_gap, self._called_at = 0, 0.0, None

    def start(self, now: float) -> None:
        self.started_at = self._called_at = now

    @property
    def finished(self) -> bool:
        return self.index >= len(self.messages) and not self.loop

    def due(self, now: float) -> list[RawMessage]:
        """The messages due by ``now``, in order; empty before ``start``."""
        if self.started_at is None:
            return []
        limit = self.bag_start + (now - self.started_at) * 1e9 * self.rate
        out = []
        messages = self.messages
        while self.index < len(messages) and messages[self.index].log_time <= limit:
            out.append(messages[self.index])
            self.index += 1
        self.published += len(out)
        self.largest_burst = max(self.largest_burst, len(out))
        self.longest_gap = max(self.longest_gap, now - self._called_at)
        self._called_at = now
        if self.index >= len(messages) and self.loop:
            self.index, self.started_at = 0, now
        return out
