"""What happened during a run, for the figures to mark: law switches (from the bag) and
realtime outages (from the plant's log beside it, where there is one).

A law switch is recorded in the bag by the controller itself: every /controller/internals
message names its law first (``law_<name>``, value 1), so the step at which that name
changes is the switch. Outages are the plant's own log lines ("outage: ... at t=...",
"outage over: ... back after X s ... at t=...").
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

_START = re.compile(r"outage: (\S+) silent .* at t=([\d.]+) s")
_END = re.compile(r"outage over: (\S+) back after ([\d.]+) s of silence at t=([\d.]+) s")


@dataclass(frozen=True)
class Switch:
    t: float  # [s] the first step of the new law
    before: str
    after: str


@dataclass(frozen=True)
class LiveChange:
    t: float  # [s] the state it took effect at
    values: dict  # name -> the value it took


def live_changes(bag) -> list[LiveChange]:
    """Every live parameter change the controller recorded (/controller/live_changes)."""
    from pkg_common.names import LIVE_CHANGES
    from pkg_mcap.live_changes import read_live_changes

    series = bag.topics.get(LIVE_CHANGES)
    if series is None or not len(series):
        return []
    return [LiveChange(stamp / 1e9, values) for stamp, values in read_live_changes(bag.path)]


@dataclass(frozen=True)
class Outage:
    topic: str
    start: float  # [s] sim time when the silence began to count as an outage
    end: float | None  # [s] when the input was back; None: it never was


def law_switches(t: np.ndarray, law_columns: dict) -> list[Switch]:
    """``law_columns``: law name -> (N,) its ``law_<name>`` internals (1 where it ran)."""
    if len(law_columns) < 2:
        return []
    names = list(law_columns)
    table = np.column_stack([np.nan_to_num(law_columns[n], nan=0.0) for n in names])
    running = np.where(table.max(axis=1) > 0, table.argmax(axis=1), -1)
    switches = []
    for i in np.flatnonzero((running[1:] != running[:-1]) & (running[1:] >= 0)
                            & (running[:-1] >= 0)) + 1:
        switches.append(Switch(float(t[i]), names[running[i - 1]], names[running[i]]))
    return switches


def outages(bag_folder: Path) -> list[Outage]:
    """The outages the plant logged beside this bag (``logs/plant.log``); [] without one."""
    log = Path(bag_folder) / "logs" / "plant.log"
    if not log.is_file():
        return []
    found, open_ = [], {}
    for line in log.read_text(errors="replace").splitlines():
        if m := _START.search(line):
            open_[m.group(1)] = float(m.group(2))
        elif (m := _END.search(line)) and m.group(1) in open_:
            found.append(Outage(m.group(1), open_.pop(m.group(1)), float(m.group(3))))
    found += [Outage(topic, start, None) for topic, start in open_.items()]
    return sorted(found, key=lambda o: o.start)
