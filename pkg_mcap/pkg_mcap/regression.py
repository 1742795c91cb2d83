"""Lockstep regression of a controller against a bag, without ROS.

The recorded /joint_states go out one at a time; each /joint_commands that answers the current
state (same stamp) is compared with the recorded command of that stamp. The largest absolute
difference decides: identical, within ``tolerance``, or DIFFERENT (with the first state that
differed).
"""

from __future__ import annotations

import numpy as np

from .cdr import stamp_ns
from .reader import RawMessage


class Regression:
    def __init__(self, states: list[RawMessage], recorded: dict, tolerance: float = 0.0):
        """``recorded``: stamp [ns] -> the recorded command (3 efforts)."""
        self.states, self.recorded, self.tolerance = states, recorded, tolerance
        self.index, self.worst, self.compared = 0, 0.0, 0
        self.first_difference = None  # (state index, t [s], |dQ|)

    @property
    def finished(self) -> bool:
        return self.index >= len(self.states)

    def current(self) -> RawMessage:
        return self.states[self.index]

    def on_command(self, stamp: int, effort) -> bool:
        """Take one command; True when it answered the current state (the next is due)."""
        if self.finished:
            return False
        expected = stamp_ns(self.current().data)
        if stamp != expected:
            return False
        recorded = self.recorded.get(expected)
        if recorded is not None:
            diff = float(np.max(np.abs(np.asarray(effort, dtype=float) - recorded)))
            if diff > 0 and self.first_difference is None:
                self.first_difference = (self.index, expected / 1e9, diff)
            self.worst = max(self.worst, diff)
            self.compared += 1
        self.index += 1
        return True

    def report(self) -> tuple[bool, str]:
        ok = self.worst <= self.tolerance
        where = "" if self.first_difference is None else (
            f"; first difference at state {self.first_difference[0]} "
            f"(t={self.first_difference[1]:.3f} s)")
        return ok, (f"regression: {self.compared} commands compared, max |dQ| = "
                    f"{self.worst:.6g} (tolerance {self.tolerance}){where}: "
                    f"{'identical' if self.worst == 0 else 'DIFFERENT'}")
