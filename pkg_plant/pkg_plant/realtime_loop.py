"""Realtime: one plant step per period of wall time, in a thread that owns the timing. No
rclpy.

The thread sleeps to each period's deadline, measures the period, and calls ``step()`` (the
node's work for one period: take the inputs, judge them, advance; False ends the loop). A
gap of its own longer than the inputs' outage limit (the plant stopped, or starved) is the
plant's failure, named as such through ``fail(message)``: its inputs were silent only because
it did not listen. PlantRun's inputs and state change under the node's lock (plant_node).
"""

from __future__ import annotations

import threading
import time
from typing import Callable


class RealtimeLoop:
    def __init__(self, period_ns: int, outage_limit: float, periods, steps: Callable[[], int],
                 step: Callable[[], bool], fail: Callable[[str], None]):
        self.period_ns = period_ns  # [ns] one step of simulated time
        self.outage_limit = outage_limit  # [s] a longer gap of its own is a failure
        self.periods = periods  # PeriodStats: each period's length and lateness
        self.steps, self.step, self.fail = steps, step, fail
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    def start(self) -> None:
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def request_stop(self) -> None:
        """The loop ends before its next step (from any thread, any lock held)."""
        self._stop.set()

    def stop(self, timeout: float = 2.0) -> None:
        """End the loop and wait for its thread (at shutdown)."""
        self._stop.set()
        if self._thread is not None and self._thread is not threading.current_thread():
            self._thread.join(timeout=timeout)

    def _run(self) -> None:
        period, limit_ns = self.period_ns, round(self.outage_limit * 1e9)
        start = previous = time.perf_counter_ns()
        while not self._stop.is_set():
            deadline = start + (self.steps() + 1) * period
            remaining = deadline - time.perf_counter_ns()
            if remaining > 0:
                self._stop.wait(remaining / 1e9)  # rate keeping, not synchronisation
            now = time.perf_counter_ns()
            if now - previous > limit_ns:  # before the inputs are judged
                self.periods.stalled((now - previous) / 1e9, time.monotonic(), self.steps(),
                                     self.outage_limit)
                self.fail(f"the plant itself did not run for {(now - previous) / 1e9:.3f} s "
                          f"at t={self.steps() * period / 1e9:.3f} s (stopped, or starved of "
                          f"CPU), longer than outage_limit={self.outage_limit} s: the run's "
                          "timing is lost")
                return
            self.periods.record(now - previous, now - deadline)
            previous = now
            if not self.step():
                return
