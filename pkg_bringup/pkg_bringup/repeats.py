"""A run repeated from its bag: the live changes it recorded, and whether the repeat is the
same run. No rclpy.

The controller publishes each live change on ``/controller/live_changes`` with the stamp of
the state it took effect at; the repeat hands them back as ``repeat_changes``, and in lockstep
it then reproduces ``/joint_states`` and ``/joint_commands`` bit for bit, which
:func:`difference` checks after the run.
"""

from __future__ import annotations

from pathlib import Path

from pkg_common.names import JOINT_COMMANDS, JOINT_STATES
from pkg_common.text import escaped

from .checks import ExperimentError

COMPARED = (JOINT_STATES, JOINT_COMMANDS)


def recorded_changes(bag: Path) -> list[tuple[int, dict]]:
    """[(stamp_ns, {name: value})] of the bag's ``/controller/live_changes``, in order."""
    from pkg_mcap.bag_files import BagError
    from pkg_mcap.live_changes import read_live_changes

    try:
        return read_live_changes(bag)
    except BagError as err:
        raise ExperimentError("experiment", f"--from-bag {bag}: {escaped(err)}") from None


def compare_repeat(original: Path, out: Path, bag, sync: str, same_run: bool) -> list:
    """[(level, line)] on a finished repeat of ``original`` into ``out``: 'degraded' for what
    the verdict must name (a lockstep repeat that differs, live changes in realtime), 'note'
    for the rest. ``bag``: the :class:`pkg_bringup.provenance.Repeat` it ran."""
    if sync != "lockstep":
        if bag.changes:
            return [("degraded", f"a realtime repeat of {original}: its {len(bag.changes)} "
                     "live change(s) were not made at exactly their recorded steps")]
        return [("note", "realtime: not compared with the bag (a realtime run is never "
                 "repeated exactly)")]
    if not same_run or bag.sync != "lockstep":
        return [("note", "not compared with the bag (the command line or the sync changed "
                 "the run)")]
    differs = difference(original, out)
    if differs:
        return [("degraded", f"the repeat differs from {original}: {differs}")]
    return [("note", f"{', '.join(COMPARED)} equal {original}'s, bit for bit")]


def _first_by_stamp(bag: Path) -> dict:
    from pkg_mcap.cdr import CdrError, stamp_ns
    from pkg_mcap.reader import read_raw

    messages, _ = read_raw(bag, list(COMPARED))
    first: dict = {}
    for m in messages:
        try:
            key = (m.topic, stamp_ns(m.data))
        except CdrError:
            key = (m.topic, None)
        first.setdefault(key, m.data)  # a re-sent state, or its answer: the first copy
    return first


def difference(original: Path, repeat: Path) -> str | None:
    """None when the repeat's /joint_states and /joint_commands equal the original's byte for
    byte, stamp for stamp; else what differs, in one line."""
    a, b = _first_by_stamp(original), _first_by_stamp(repeat)
    differ = sorted((key for key in a.keys() & b.keys() if a[key] != b[key]),
                    key=lambda k: (k[1] is None, k[1] or 0))
    only = len(a.keys() ^ b.keys())
    if not differ and not only:
        return None
    parts = []
    if differ:
        topic, stamp = differ[0]
        parts.append(f"{len(differ)} of {len(a.keys() & b.keys())} messages differ, the first "
                     f"on {topic} at t={(stamp or 0) / 1e9:.3f} s")
    if only:
        parts.append(f"{only} messages are in one bag only")
    return "; ".join(parts)
