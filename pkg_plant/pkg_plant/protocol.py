"""The plant's stepping protocol, without ROS: which inputs step the plant and what it reports.

``sync:=lockstep``: state n is answered by the ``/joint_commands`` stamped t_n (and, with
``use_disturbance``, the ``/disturbance`` stamped t_n); only then does the plant integrate.
An answer to an earlier state is stale and dropped; a command stamped ahead of t_n is refused.
A disturbance may come one step early (stamped t_n + dt, kept for the next step): the
disturbance node sends it with its answer to state n, off the plant's round trip.
``sync:=realtime``: every period integrates with the latest command held (zero-order hold);
a period whose command does not answer its own state counts as stale. In both modes the drive
actually applied (after saturation) is what the next state reports as its effort.
"""

from __future__ import annotations

import math
from collections import deque
from typing import NamedTuple

import numpy as np

from .run_settings import RunSettings
from .stepper import ZERO3, PlantState, PlantStepper, saturate


class Advance(NamedTuple):  # built every step: a NamedTuple, not a frozen dataclass
    """What one integration step produced, for the node to publish."""

    stamp_ns: int  # t_n, the stamp of the friction ground truth
    bristle_state: tuple  # z_n
    friction: tuple  # F_n
    finished: bool  # the run is over (duration reached or bounds left)
    failure: str | None = None  # why the run failed, when it did


class PlantRun:
    """Step counter, state and the inputs waiting for the next step."""

    def __init__(self, stepper: PlantStepper, settings: RunSettings, initial: PlantState):
        self.stepper, self.settings, self.state = stepper, settings, initial
        self.step = 0
        self.drive = ZERO3  # the drive applied over the last step (the state's effort)
        self.command = None  # lockstep: the answer for t_n; realtime: (stamp, effort) held
        self.disturbance = None  # realtime: the latest held
        self._disturbances: dict[int, tuple] = {}  # lockstep: by stamp, t_n and t_n + dt
        self.counts = dict(refused=0, stale=0, resends=0, saturated=0, late=0)

    @property
    def t_ns(self) -> int:
        return self.step * self.settings.dt_ns

    # ---- inputs: each returns a refusal reason, or None ---------------------------------
    def offer_command(self, stamp_ns: int, effort) -> str | None:
        if self.settings.sync == "realtime":
            self.command = (stamp_ns, effort)
            return None
        if stamp_ns < self.t_ns:
            self.counts["stale"] += 1  # an answer to a state already integrated
            return None
        if stamp_ns > self.t_ns:
            return f"stamp {stamp_ns} ns is ahead of the state t_n={self.t_ns} ns"
        self.command = effort
        return None

    def offer_disturbance(self, stamp_ns: int, effort) -> str | None:
        if self.settings.sync == "realtime":
            self.disturbance = effort
            return None
        t_ns = self.t_ns
        if stamp_ns < t_ns:
            return None  # for a step already integrated (a re-sent state's answer)
        if stamp_ns > t_ns + self.settings.dt_ns:
            return (f"stamp {stamp_ns} ns is more than one step ahead of the state "
                    f"t_n={t_ns} ns")
        self._disturbances[stamp_ns] = effort
        return None

    def ready(self) -> bool:
        """Lockstep: every input for t_n has arrived."""
        return self.command is not None and (
            not self.settings.use_disturbance or self.t_ns in self._disturbances)

    def missing(self) -> list[str]:
        topics = [] if self.command is not None else ["/joint_commands"]
        if self.settings.use_disturbance and self.t_ns not in self._disturbances:
            topics.append("/disturbance")
        return topics

    def take_lockstep_inputs(self):
        command, self.command = self.command, None
        t_ns, pending = self.t_ns, self._disturbances
        disturbance = pending.pop(t_ns, ZERO3)
        if len(pending) > 1:  # stamps off the step grid (another publisher's): not kept
            next_ns = t_ns + self.settings.dt_ns
            self._disturbances = {stamp: f for stamp, f in pending.items() if stamp >= next_ns}
        return command, disturbance

    def realtime_inputs(self):
        """The held command (counted stale unless it answers state n) and disturbance."""
        held = self.command
        if held is None or held[0] != self.t_ns:
            self.counts["stale"] += 1
        return (held[1] if held is not None else ZERO3), self.disturbance or ZERO3

    # ---- stepping ------------------------------------------------------------------------
    def advance(self, drive, disturbance) -> Advance:
        """Integrate state n -> n+1 under the (saturated) drive, eq (2) via the stepper."""
        s = self.settings
        self.drive, clipped = saturate(drive, s.effort_limit)
        self.counts["saturated"] += clipped
        stamp, bristle = self.t_ns, self.state.bristle_state
        result = self.stepper.step(self.state, self.drive, disturbance, s.dt)
        nxt = result.state
        (q1, q2, q3), (v1, v2, v3), (z1, z2, z3) = nxt.q, nxt.qd, nxt.bristle_state
        qmax, vmax = s.max_position, s.max_velocity  # finite: these also refuse NaN and Inf
        if not (abs(q1) <= qmax and abs(q2) <= qmax and abs(q3) <= qmax and abs(v1) <= vmax
                and abs(v2) <= vmax and abs(v3) <= vmax and math.isfinite(z1)
                and math.isfinite(z2) and math.isfinite(z3)):
            return Advance(stamp, bristle, result.friction, True, (
                f"state left its bounds after step {self.step} (t={self.step * s.dt:.3f} s): "
                f"q={list(nxt.q)}, qd={list(nxt.qd)}, z={list(nxt.bristle_state)}; bounds "
                f"|q|<={s.max_position}, |qd|<={s.max_velocity}"))
        self.state = nxt
        self.step += 1
        return Advance(stamp, bristle, result.friction,
                       bool(s.total_states) and self.step >= s.total_states)

    def summary(self, wall_s: float) -> str:
        sim, c = self.step * self.settings.dt, self.counts
        speed = sim / wall_s if wall_s > 0 else float("inf")
        return (f"{self.step} steps, {sim:.3f} s simulated in {wall_s:.3f} s wall "
                f"({speed:.2f}x real time); refused {c['refused']}, stale {c['stale']}, "
                f"resends {c['resends']}, saturated {c['saturated']}")


class PeriodStats:
    """Realtime periods: the last ``keep`` of them (``duration:=0`` runs until stopped)."""

    def __init__(self, late_tolerance_ns: int, keep: int = 600_000):
        self.late_tolerance_ns = late_tolerance_ns
        self.periods_ns: deque[int] = deque(maxlen=keep)
        self.late = 0

    def record(self, period_ns: int, lateness_ns: int) -> None:
        self.periods_ns.append(period_ns)
        self.late += lateness_ns > self.late_tolerance_ns

    def summary(self, steps: int, stale: int) -> str:
        if not self.periods_ns:
            return ""
        periods = np.array(self.periods_ns)[1:] if len(self.periods_ns) > 1 else \
            np.array(self.periods_ns)
        periods = periods / 1e6
        return (f", periods median {np.median(periods):.3f} ms, p99 "
                f"{np.percentile(periods, 99):.3f} ms, late {self.late} "
                f"({100 * self.late / max(1, steps):.2f} %), answered in their period "
                f"{100 * (1 - stale / max(1, steps)):.2f} %")
