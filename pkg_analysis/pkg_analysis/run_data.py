"""A recorded run as aligned arrays: every signal on the time base of /joint_states."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from pkg_common.names import JOINT_NAMES
from pkg_mcap.reader import Bag

from .events import law_switches, live_changes, outages


@dataclass
class RunData:
    name: str
    t: np.ndarray  # (N,) [s] state stamps
    q: np.ndarray  # (N, 3)
    qd: np.ndarray  # (N, 3)
    q_nominal: np.ndarray  # (N, 3), NaN where the controller did not answer
    qd_nominal: np.ndarray  # (N, 3)
    effort: np.ndarray  # (N, 3) commands Q_n
    friction: np.ndarray  # (N, 3) LuGre F_n (NaN when not recorded)
    bristle_state: np.ndarray  # (N, 3)
    disturbance: np.ndarray  # (N, 3) (zeros when not recorded)
    internals: dict = field(default_factory=dict)  # name -> (N,)
    law: str = ""
    truncated: bool = False
    nominal_source: str = "/controller/reference"  # where q^N comes from
    switches: list = field(default_factory=list)  # events.Switch: law switches
    changes: list = field(default_factory=list)  # events.LiveChange: every live change
    outages: list = field(default_factory=list)  # events.Outage: from the plant's log
    provenance: dict = field(default_factory=dict)  # the bag's custom_data: how it was made

    @property
    def error(self) -> np.ndarray:
        return self.q - self.q_nominal


def _aligned(base_stamps: np.ndarray, series, field_name: str, names, fill=np.nan):
    out = np.full((len(base_stamps), len(names)), fill)
    if series is None or len(series) == 0:
        return out
    stamps, first = np.unique(series.stamp, return_index=True)  # repeated stamps: the first
    idx = np.searchsorted(stamps, base_stamps)
    idx_clipped = np.minimum(idx, len(stamps) - 1)
    hit = stamps[idx_clipped] == base_stamps
    columns = [series.names.index(n) if n in series.names else None for n in names]
    table = series.field(field_name)[first]
    for k, col in enumerate(columns):
        if col is not None:
            out[hit, k] = table[idx_clipped[hit], col]
    return out


def design_nominal(t: np.ndarray):
    """q^N and q̇^N of DESIGN's nominal trajectory (the controller's default) at times t."""
    from pkg_controllers.trajectory import NominalTrajectory

    trajectory = NominalTrajectory()
    samples = [trajectory.sample(float(x)) for x in t]
    q = np.array([s[0] for s in samples], dtype=float).reshape(len(t), 3)
    qd = np.array([s[1] for s in samples], dtype=float).reshape(len(t), 3)
    return q, qd


def run_data(bag: Bag, name: str | None = None) -> RunData:
    states = bag["/joint_states"]
    stamps, first = np.unique(states.stamp, return_index=True)  # the plant may re-send one
    q = states.field("position")[first]
    qd = states.field("velocity")[first]
    get = bag.topics.get
    reference, commands = get("/controller/reference"), get("/joint_commands")
    internals_series = get("/controller/internals")
    internals, law, switches = {}, "", []
    if internals_series is not None and len(internals_series):
        values = [n for n in internals_series.names if not n.startswith("law_")]
        laws = [n for n in internals_series.names if n.startswith("law_")]
        table = _aligned(stamps, internals_series, "position", values)
        internals = {n: table[:, k] for k, n in enumerate(values)}
        law = "+".join(n[4:] for n in laws)
        running = _aligned(stamps, internals_series, "position", laws)
        switches = law_switches(stamps / 1e9, {n[4:]: running[:, k]
                                               for k, n in enumerate(laws)})
    source = "/controller/reference"
    if reference is None or len(reference) == 0:
        q_nominal, qd_nominal = design_nominal(stamps / 1e9)
        source = "DESIGN's nominal trajectory (no /controller/reference recorded)"
    else:
        q_nominal = _aligned(stamps, reference, "position", JOINT_NAMES)
        qd_nominal = _aligned(stamps, reference, "velocity", JOINT_NAMES)
    return RunData(
        name=name or bag.path.name, t=stamps / 1e9, q=q, qd=qd,
        q_nominal=q_nominal, qd_nominal=qd_nominal, nominal_source=source,
        effort=_aligned(stamps, commands, "effort", JOINT_NAMES),
        friction=_aligned(stamps, get("/plant/friction"), "effort", JOINT_NAMES),
        bristle_state=_aligned(stamps, get("/plant/friction"), "position", JOINT_NAMES),
        disturbance=_aligned(stamps, get("/disturbance"), "effort", JOINT_NAMES, fill=0.0),
        internals=internals, law=law, truncated=bag.truncated, switches=switches,
        changes=live_changes(bag),
        outages=outages(bag.path if bag.path.is_dir() else bag.path.parent))
