"""The plant's stepping protocol, without ROS: which inputs step the plant and what it reports.

``sync:=lockstep``: state n is answered by the ``/joint_commands`` stamped t_n (and, with
``use_disturbance``, the ``/disturbance`` stamped t_n); only then does the plant integrate.
An answer to an earlier state is stale and dropped; a command stamped ahead of t_n is refused.
A disturbance may come one step early (stamped t_n + dt, kept for the next step): the
disturbance node sends it with its answer to state n, off the plant's round trip.
``sync:=realtime``: every period integrates with the latest command held (zero-order hold);
a period whose command does not answer its own state counts as stale. A command (or
disturbance) is accepted only for one of the states published within ``command_timeout``
(its stamp on the step grid, not ahead of t_n, not older than the one held); an input silent
for longer is in an outage (:mod:`pkg_plant.watchdog`): the command is then held or zeroed
(``stale_action``), the disturbance dropped, and past ``outage_limit`` the run fails. In both
modes the drive actually applied (after saturation) is what the next state reports as its
effort, and a drive at ``effort_limit`` for longer than ``saturation_limit`` fails the run.
"""

from __future__ import annotations

from collections import deque
from typing import NamedTuple

import numpy as np
from pkg_common.names import DISTURBANCE, JOINT_COMMANDS, JOINT_NAMES

from .run_settings import RunSettings
from .stepper import (
    ZERO3,
    PlantState,
    PlantStepper,
    limit_steps,
    saturate,
    through_delay,
    within_bounds,
)
from .watchdog import InputWatch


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
        self._at_limit_steps = 0  # consecutive steps with a drive at effort_limit
        # command_delay: the commands in flight, oldest first (the first k steps act on zero)
        self._in_flight = np.zeros((settings.delay_steps, 3))
        timeout = settings.input_timeout
        self.watches = {topic: InputWatch(topic, timeout, settings.outage_limit)
                        for topic in (JOINT_COMMANDS, DISTURBANCE)
                        if topic == JOINT_COMMANDS or settings.use_disturbance}

    @property
    def t_ns(self) -> int:
        return self.step * self.settings.dt_ns

    # ---- inputs: each returns a refusal reason, or None ---------------------------------
    def _not_a_state(self, stamp_ns: int) -> str | None:
        """Realtime: why ``stamp_ns`` cannot be a state the plant published, or None."""
        t_ns = self.t_ns
        if stamp_ns > t_ns:
            return f"stamp {stamp_ns} ns is ahead of the state t_n={t_ns} ns"
        if stamp_ns % self.settings.dt_ns:
            return f"stamp {stamp_ns} ns is not on the step grid (dt={self.settings.dt} s)"
        return None

    def _too_old(self, stamp_ns: int) -> bool:
        return stamp_ns < self.t_ns - round(self.settings.input_timeout * 1e9)

    def offer_command(self, stamp_ns: int, effort, now_ns: int = 0) -> str | None:
        """``now_ns``: the wall time of receipt (realtime's watchdog)."""
        if self.settings.sync == "realtime":
            reason = self._not_a_state(stamp_ns)
            if reason is not None:
                return reason
            held = self.command
            if self._too_old(stamp_ns) or (held is not None and stamp_ns < held[0]):
                self.counts["stale"] += 1  # older than command_timeout, or overtaken
                if self._too_old(stamp_ns):
                    self.watches[JOINT_COMMANDS].arrived_too_old(stamp_ns)
                return None
            self.command = (stamp_ns, effort)
            self.watches[JOINT_COMMANDS].heard(now_ns, stamp_ns)
            return None
        if stamp_ns < self.t_ns:
            self.counts["stale"] += 1  # an answer to a state already integrated
            return None
        if stamp_ns > self.t_ns:
            return f"stamp {stamp_ns} ns is ahead of the state t_n={self.t_ns} ns"
        self.command = effort
        return None

    def offer_disturbance(self, stamp_ns: int, effort, now_ns: int = 0) -> str | None:
        if self.settings.sync == "realtime":
            reason = self._not_a_state(stamp_ns)
            if reason is not None:
                return reason
            if self._too_old(stamp_ns):
                self.watches[DISTURBANCE].arrived_too_old(stamp_ns)
                return None
            self.disturbance = effort
            self.watches[DISTURBANCE].heard(now_ns, stamp_ns)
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

    def start_watches(self, now_ns: int) -> None:
        """Realtime: the run starts now; an input's silence counts from here."""
        for watch in self.watches.values():
            watch.start(now_ns)

    def realtime_inputs(self, now_ns: int = 0):
        """(drive, disturbance, watchdog events) for this period: the held command (counted
        stale unless it answers state n; in an outage held or zeroed by ``stale_action``) and
        the held disturbance (dropped in an outage)."""
        sim_s = self.step * self.settings.dt
        events = [e for e in (w.check(now_ns, sim_s) for w in self.watches.values()) if e]
        held = self.command
        if held is None or held[0] != self.t_ns:
            self.counts["stale"] += 1
        drive = held[1] if held is not None else ZERO3
        if self.settings.stale_action == "zero" and self.watches[JOINT_COMMANDS].in_outage:
            drive = ZERO3
        watch = self.watches.get(DISTURBANCE)
        disturbance = ZERO3 if watch is None or watch.in_outage else self.disturbance or ZERO3
        return drive, disturbance, events

    def quality(self) -> dict:
        """Realtime: each input's outages (count, the longest silence [s])."""
        return {topic: {"outages": w.outages, "longest_outage_s": round(w.longest_s, 6),
                        "longest_gap_s": round(w.longest_gap_s, 6)}
                for topic, w in self.watches.items()}

    # ---- stepping ------------------------------------------------------------------------
    def advance(self, drive, disturbance) -> Advance:
        """Integrate state n -> n+1 under the (saturated) drive, eq (2) via the stepper."""
        s = self.settings
        if s.delay_steps:  # transport delay: step n acts on the answer to state n - k
            drive = through_delay(self._in_flight, self.step, drive)
        self.drive, clipped = saturate(drive, s.effort_limit)
        self.counts["saturated"] += clipped
        self._at_limit_steps = limit_steps(self.drive, s.effort_limit, self._at_limit_steps)
        if self._at_limit_steps and self._at_limit_steps * s.dt > s.saturation_limit:
            return Advance(self.t_ns, self.state.bristle_state, ZERO3, True,
                           saturation_failure(s, self.drive, self._at_limit_steps, self.step))
        stamp, bristle = self.t_ns, self.state.bristle_state
        result = self.stepper.step(self.state, self.drive, disturbance, s.dt)
        nxt = result.state
        if not within_bounds(nxt.q, nxt.qd, nxt.bristle_state, s.max_position,
                             s.max_velocity):
            return Advance(stamp, bristle, result.friction, True,
                           bounds_failure(s, nxt, self.step))
        self.state = nxt
        self.step += 1
        return Advance(stamp, bristle, result.friction,
                       bool(s.total_states) and self.step >= s.total_states)

    def summary(self, wall_s: float) -> str:
        sim, c = self.step * self.settings.dt, self.counts
        # A run that never started (no peers) has no speed to report.
        speed = f" in {wall_s:.3f} s wall ({sim / wall_s:.2f}x real time)" if wall_s > 0 else ""
        return (f"{self.step} steps, {sim:.3f} s simulated{speed}; refused {c['refused']}, "
                f"stale {c['stale']}, resends {c['resends']}, saturated {c['saturated']}")


def saturation_failure(s: RunSettings, drive, at_limit_steps: int, step: int) -> str:
    axle = JOINT_NAMES[max(range(3), key=lambda i: abs(drive[i]))]
    return (f"drive of {axle} at effort_limit={s.effort_limit:g} for {at_limit_steps} "
            f"steps ({at_limit_steps * s.dt:.3f} s, longer than "
            f"saturation_limit={s.saturation_limit} s) at t={step * s.dt:.3f} s")


def bounds_failure(s: RunSettings, nxt: PlantState, step: int) -> str:
    return (f"state left its bounds after step {step} (t={step * s.dt:.3f} s): "
            f"q={list(nxt.q)}, qd={list(nxt.qd)}, z={list(nxt.bristle_state)}; bounds "
            f"|q|<={s.max_position}, |qd|<={s.max_velocity}")


class PeriodStats:
    """Realtime periods: the last ``keep`` of them (``duration:=0`` runs until stopped)."""

    def __init__(self, late_tolerance_ns: int, keep: int = 600_000):
        self.late_tolerance_ns = late_tolerance_ns
        self.periods_ns: deque[int] = deque(maxlen=keep)
        self.late = 0
        self.stalls: list[dict] = []  # the loop's own gap over its outage limit (its failure)

    def stalled(self, gap_s: float, ended_s: float, step: int, limit_s: float) -> None:
        """The loop did not run for ``gap_s`` up to ``ended_s`` (monotonic, the clock of
        logs/stops.json): the verdict tells a plant held by a stopped peer from one that did
        not run itself."""
        self.stalls.append({"s": round(gap_s, 3), "ended": round(ended_s, 3), "step": step,
                            "limit_s": limit_s})

    def record(self, period_ns: int, lateness_ns: int) -> None:
        self.periods_ns.append(period_ns)
        self.late += lateness_ns > self.late_tolerance_ns

    def quality(self, steps: int, stale: int) -> dict:
        """The realtime figures of merit, for the run's status and report."""
        periods = np.array(self.periods_ns)[1:] / 1e6 if len(self.periods_ns) > 1 else None
        return {"late": self.late, "late_pct": round(100 * self.late / max(1, steps), 3),
                "stale": stale,
                "answered_pct": round(100 * max(0.0, 1 - stale / max(1, steps)), 3),
                "period_median_ms": None if periods is None else
                round(float(np.median(periods)), 4),
                "period_p99_ms": None if periods is None else
                round(float(np.percentile(periods, 99)), 4)}

    def summary(self, steps: int, stale: int) -> str:
        if not self.periods_ns:
            return ""
        periods = np.array(self.periods_ns)[1:] if len(self.periods_ns) > 1 else \
            np.array(self.periods_ns)
        periods = periods / 1e6
        return (f", periods median {np.median(periods):.3f} ms, p99 "
                f"{np.percentile(periods, 99):.3f} ms, late {self.late} "
                f"({100 * self.late / max(1, steps):.2f} %), answered in their period "
                f"{100 * max(0.0, 1 - stale / max(1, steps)):.2f} %")
