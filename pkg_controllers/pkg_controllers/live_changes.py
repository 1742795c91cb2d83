"""Live parameter changes as data: the schedule a repeat applies (``repeat_changes``). No rclpy.

A change accepted while the controller runs takes effect at the next state it answers; the
node publishes it on ``/controller/live_changes`` (``rcl_interfaces/ParameterEvent``) stamped
with that state's stamp, and the recorder records it. ``run_experiment.sh --from-bag`` hands
the recorded changes back as ``repeat_changes``: a JSON list of ``[stamp_ns, {name: value}]``,
each applied, as one atomic set, just before the first state at or after its stamp.
"""

from __future__ import annotations

import json
import math

from pkg_common.validation import ParameterError

NAME = "repeat_changes"


def parse_schedule(text: str, live: tuple) -> list[tuple[int, dict]]:
    """``repeat_changes`` -> [(stamp_ns, {name: value})] in stamp order; raises
    ParameterError naming what is wrong (not JSON, a stamp that is not a count of ns, a
    parameter that may not change live)."""
    if not text:
        return []
    try:
        document = json.loads(text)
    except ValueError as err:
        raise ParameterError(NAME, text[:80], f"must be JSON ({err})") from None
    if not isinstance(document, list):
        raise ParameterError(NAME, text[:80], "must be a JSON list of [stamp_ns, {name: value}]")
    schedule = []
    for entry in document:
        if not (isinstance(entry, list) and len(entry) == 2 and isinstance(entry[0], int)
                and not isinstance(entry[0], bool) and entry[0] >= 0
                and isinstance(entry[1], dict) and entry[1]):
            raise ParameterError(NAME, entry, "each entry must be [stamp_ns >= 0, {name: value}]")
        for name, value in entry[1].items():
            if name not in live:
                raise ParameterError(NAME, name, "names a parameter that cannot change live; "
                                     "live: " + ", ".join(live))
            if isinstance(value, float) and not math.isfinite(value):
                raise ParameterError(NAME, value, f"{name}: must be finite")
        schedule.append((entry[0], dict(entry[1])))
    return sorted(schedule, key=lambda item: item[0])


def schedule_text(changes: list[tuple[int, dict]]) -> str:
    """The inverse of :func:`parse_schedule`."""
    return json.dumps([[stamp, values] for stamp, values in changes], sort_keys=True,
                      separators=(",", ":"))
