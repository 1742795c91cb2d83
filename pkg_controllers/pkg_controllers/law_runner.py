"""The per-state logic of a controller, shared by ``controller_node`` and the in-process loop.

For each measured state (stamp t_n, q, q̇, and the drive the plant applied): a repeated stamp
is answered again as before; a pending law or configuration takes over, restarted from this
state; dt is the difference of the stamps (``nominal_dt`` at a (re)start, and a restart when a
stamp goes back); the command is saturated to ``effort_limit``; a non-finite command becomes
zeros and the law restarts at the next state. Because the graph and the oracle both run this,
"the lockstep graph equals the in-process loop" holds by construction. No rclpy.
"""

from __future__ import annotations

import math
from typing import NamedTuple

from pkg_common.jit import compiled
from pkg_plant.stepper import clip_kernel

from .law import LawOutput

ZERO3 = (0.0, 0.0, 0.0)


def runner_command(effort, limit: float):
    """(the command sent, restart the law): a finite command saturated to ±limit; a non-finite
    one becomes zeros, and the law restarts at the next state. Checked before clipping,
    which would turn NaN into -limit."""
    if math.isfinite(effort[0]) and math.isfinite(effort[1]) and math.isfinite(effort[2]):
        return clip_kernel(float(effort[0]), float(effort[1]), float(effort[2]),
                           float(limit))[0], False
    return (0.0, 0.0, 0.0), True


# The same rule compiled, for the compiled loop; LawRunner calls it in Python (it only
# compares and calls clip_kernel, so both forms answer alike).
runner_command_kernel = compiled(inline=True)(runner_command)


class Answer(NamedTuple):  # a NamedTuple: built every step, cheaper than a frozen dataclass
    stamp_ns: int  # the stamp of the state it answers
    effort: tuple  # Q_n after saturation [N·m, N·m, N]
    output: LawOutput  # everything else the law returned
    repeated: bool = False  # a re-sent state: the same answer again
    notes: tuple = ()  # (level, message) worth logging: 'info' | 'warn' | 'error'


class LawRunner:
    """``observe_applied``: hand the law the drive the plant applied (its ``observe_applied``,
    where it has one) before each update; off, the law sees only its own commands.

    A law switch (:meth:`replace`) is bumpless: the new law is restarted from the state and,
    where it has ``seed(effort, previous_qd, previous_law)``, seeded from the last command
    (FPT/SVD and RFPT continue their iteration from it, Slotine-Li takes the previous law's
    p̂ where it has one); then for ``switch_blend`` seconds both laws run on every state and
    the command goes linearly from the old law's to the new one's (internal ``switch_blend``,
    0 to 1)."""

    def __init__(self, law, effort_limit: float = 1.0e5, nominal_dt: float = 0.001,
                 observe_applied: bool = True, switch_blend: float = 0.0):
        self.law, self.effort_limit, self.nominal_dt = law, effort_limit, nominal_dt
        self.observe_applied, self.switch_blend = observe_applied, switch_blend
        self._observe = self._observer(law)
        self._pending = None  # (law, effort_limit, nominal_dt, observe, blend): the next state
        self._blend = None  # (old law, its observer, start [ns], length [ns]) while blending
        clip_kernel(0.0, 0.0, 0.0, 1.0)  # compiled (or loaded from the cache) now
        self._last_qd = None
        self._needs_reset = True
        self.last: Answer | None = None
        self.counts = {"answered": 0, "repeated": 0, "out_of_region": 0}

    def _observer(self, law):
        return getattr(law, "observe_applied", None) if self.observe_applied else None

    def replace(self, law, effort_limit: float, nominal_dt: float,
                observe_applied: bool = True, switch_blend: float = 0.0) -> None:
        """Switch to ``law`` (and limits) at the next state, restarted from it."""
        self._pending = (law, effort_limit, nominal_dt, observe_applied, switch_blend)

    def answer(self, stamp_ns: int, q, qd, applied=None) -> Answer:
        last = self.last
        if last is not None and stamp_ns == last.stamp_ns:
            self.counts["repeated"] += 1
            return Answer(stamp_ns, last.effort, last.output, repeated=True)
        t = stamp_ns / 1e9
        notes = ()
        previous = None
        if self._pending is not None:
            previous = self.law
            (self.law, self.effort_limit, self.nominal_dt, self.observe_applied,
             self.switch_blend), self._pending = self._pending, None
            self._observe = self._observer(self.law)
            self._needs_reset = True
            notes += (("info", f"controller: {previous.name} -> {self.law.name} at "
                               f"t={t:.3f} s"),)
        dt = self.nominal_dt
        if self._needs_reset or last is None:
            self.law.reset(t, q, qd)
            self._needs_reset = False
            if previous is not None and last is not None:
                self._bumpless(previous, last, stamp_ns)
        elif stamp_ns <= last.stamp_ns:
            notes += (("warn", f"state stamp went back in time ({stamp_ns} ns); "
                               "restarting the law"),)
            self.law.reset(t, q, qd)
        else:
            dt = (stamp_ns - last.stamp_ns) / 1e9
            if applied is not None and self._observe is not None:
                self._observe(applied)
        out = self.law.update(t, dt, q, qd)
        if self._blend is not None:  # the old law goes on as if there were no switch
            gap = (stamp_ns - last.stamp_ns) / 1e9 if last is not None and \
                stamp_ns > last.stamp_ns else dt
            out = self._blended(out, stamp_ns, t, gap, q, qd, applied)
        self._last_qd = qd
        effort, restart = runner_command(out.effort, self.effort_limit)
        if restart:
            notes += (("error", f"law {self.law.name} gave a non-finite command at "
                                f"t={t} s; sending zeros and restarting it"),)
            self._needs_reset = True
        if out.internals.get("out_of_region"):
            self.counts["out_of_region"] += 1
            notes += (("warn", f"{self.law.name} left its region of convergence at "
                               f"t={t:.3f} s ({self.counts['out_of_region']} steps so far); "
                               "iteration restarted, command clipped"),)
        self.counts["answered"] += 1
        self.last = Answer(stamp_ns, effort, out, False, notes)
        return self.last

    def _bumpless(self, previous, last: Answer, stamp_ns: int) -> None:
        """At a switch: seed the new law from the last command; start the blend."""
        seed = getattr(self.law, "seed", None)
        if seed is not None:
            seed(last.effort, self._last_qd, previous)
        self._blend = None
        if self.switch_blend > 0 and previous is not self.law:
            self._blend = (previous, self._observer(previous), stamp_ns,
                           round(self.switch_blend * 1e9))

    def _blended(self, out: LawOutput, stamp_ns: int, t: float, dt: float, q, qd, applied):
        """(1 - w) the old law's command + w the new one's, w = elapsed / switch_blend. The
        old law runs on as if there were no switch: the stamps' own dt and the applied drive
        from the switch's state on (the new law restarts there with nominal_dt). At the switch
        it once got nominal_dt and no applied drive: in realtime, after a missed state, its
        command then stepped by 1.2-5 N·m against 0.14-0.33 N·m before."""
        old, observe, start, length = self._blend
        weight = (stamp_ns - start) / length
        if not 0 <= weight < 1:
            self._blend = None
            return out
        if applied is not None and observe is not None:
            observe(applied)
        before = old.update(t, dt, q, qd).effort
        if not all(map(math.isfinite, before)):
            self._blend = None  # the old law gave up: the new one alone
            return out
        effort = tuple((1 - weight) * a + weight * b for a, b in zip(before, out.effort))
        return out._replace(effort=effort, internals={**out.internals, "switch_blend": weight})
