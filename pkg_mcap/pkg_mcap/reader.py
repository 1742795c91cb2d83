"""Read a bag (rosbag2 folder, split over any number of files, or one .mcap file) into numpy
arrays, by topic and joint name.

Pure Python, no rclpy. Every file is read whole and checked (:mod:`pkg_mcap.mcap_file`): a
damaged chunk is reported (``Bag.damage``) and its messages left out, never read as data; a
truncated file (a recorder killed before it finished) is read up to its last complete record
and reported as truncated.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from pkg_common.wire import JointStateWire

from .bag_files import BagError, bag_files, read_files
from .cdr import decode_joint_state, stamp_ns
from .mcap_file import MCAP_MAGIC

__all__ = ["BagError", "Bag", "TopicSeries", "read_bag", "read_raw", "bag_files", "MCAP_MAGIC"]

JOINT_STATE = "sensor_msgs/msg/JointState"
CLOCK = "rosgraph_msgs/msg/Clock"


@dataclass
class TopicSeries:
    topic: str
    type: str
    log_time: np.ndarray  # [ns] time of receipt
    stamp: np.ndarray  # [ns] header stamp (Clock: its time; other types: log_time)
    names: tuple = ()  # JointState: the union of the joint/value names, in order of appearance
    arrays: dict = field(default_factory=dict)  # 'position' | 'velocity' | 'effort' -> (N, k)
    raw: list = field(default_factory=list)  # undecoded messages of other types

    @property
    def t(self) -> np.ndarray:
        """Header stamps in seconds."""
        return self.stamp / 1e9

    def field(self, name: str) -> np.ndarray:
        return self.arrays[name]

    def signal(self, field_name: str, name: str) -> np.ndarray:
        """One column, e.g. signal('position', 'pendulum_1') or signal('position', 'alpha')."""
        if name not in self.names:
            raise KeyError(f"{self.topic} has no '{name}' (it has {list(self.names)})")
        return self.arrays[field_name][:, self.names.index(name)]

    def __len__(self) -> int:
        return len(self.log_time)

    def once(self) -> TopicSeries:
        """Each stamp once, its first message: the plant re-sends a state that was not
        answered in time (lockstep after resend_period; realtime until the first answer), and
        the controller answers it again; the bag holds every copy, as they were sent."""
        _, first = np.unique(self.stamp, return_index=True)
        if len(first) == len(self.stamp):
            return self
        keep = np.sort(first)
        return TopicSeries(self.topic, self.type, self.log_time[keep], self.stamp[keep],
                           self.names, {k: v[keep] for k, v in self.arrays.items()},
                           [self.raw[i] for i in keep] if self.raw else [])

    @property
    def resent(self) -> int:
        """How many messages repeat the stamp of an earlier one."""
        return len(self.stamp) - len(np.unique(self.stamp))


@dataclass
class Bag:
    path: Path
    topics: dict  # name -> TopicSeries
    truncated: bool = False
    problem: str = ""  # what stopped the read early
    metadata: dict = field(default_factory=dict)
    damage: list = field(default_factory=list)  # pkg_mcap.mcap_file.Damage, in file order
    files: list = field(default_factory=list)  # the bag's files, in order
    warnings: list = field(default_factory=list)  # e.g. no metadata.yaml, wrong counts

    @property
    def damaged(self) -> bool:
        return bool(self.damage)

    def counts(self) -> dict:
        return {name: len(series) for name, series in self.topics.items()}

    def __getitem__(self, topic: str) -> TopicSeries:
        if topic not in self.topics:
            raise KeyError(f"{self.path} has no topic {topic} (it has {sorted(self.topics)})")
        return self.topics[topic]


class _Collector:
    def __init__(self, topic: str, type_name: str):
        self.topic, self.type = topic, type_name
        self.log_time, self.data = [], []

    def add(self, log_time: int, data: bytes) -> None:
        self.log_time.append(log_time)
        self.data.append(data)

    def series(self) -> TopicSeries:
        out = TopicSeries(self.topic, self.type, np.array(self.log_time, dtype=np.int64),
                          np.array(self.log_time, dtype=np.int64))
        if self.type == JOINT_STATE:
            stamps, names, arrays = _joint_states(self.data)
            out.stamp, out.names, out.arrays = stamps, names, arrays
        elif self.type == CLOCK:
            out.stamp = np.array([stamp_ns(d) for d in self.data], dtype=np.int64)
        else:
            out.raw = self.data
        return out


def _joint_states(datas: list):
    """(stamps, names, arrays) of JointState messages. When they all share one shape (the
    graph's case) they are decoded column-wise with numpy; else message by message."""
    if not datas:
        return np.zeros(0, dtype=np.int64), (), {f: np.zeros((0, 0)) for f in FIELDS}
    _, names, *first = decode_joint_state(datas[0])
    lengths = [len(a) for a in first]
    if any(n not in (0, len(names)) for n in lengths):
        return _joint_states_one_by_one(datas)
    wire = JointStateWire(names, *lengths)
    table = _same_shape(datas, wire)
    if table is None:
        return _joint_states_one_by_one(datas)
    stamps = table[:, 4:8].copy().view("<i4")[:, 0].astype(np.int64) * 1_000_000_000 + \
        table[:, 8:12].copy().view("<u4")[:, 0]
    arrays = {}
    for field_name, offset, count in zip(FIELDS, wire.array_offsets, wire.lengths):
        if count == 0:  # e.g. the empty velocity of a command: no values, NaN
            arrays[field_name] = np.full((len(datas), len(names)), np.nan)
            continue
        block = np.ascontiguousarray(table[:, offset:offset + 8 * count])
        arrays[field_name] = block.view("<f8").reshape(len(datas), count)
    return stamps, tuple(names), arrays


def _same_shape(datas: list, wire: JointStateWire):
    """All messages as rows of one (N, size) byte table, or None when one differs."""
    size = wire.size
    if any(len(d) < size for d in datas):
        return None
    table = np.frombuffer(b"".join(d[:size] for d in datas), dtype=np.uint8).reshape(-1, size)
    if not (table[:, :4] == np.frombuffer(b"\x00\x01\x00\x00", np.uint8)).all():
        return None
    for start, end, block in wire.checked:
        if not (table[:, start:end] == np.frombuffer(block, np.uint8)).all():
            return None
    return table


FIELDS = ("position", "velocity", "effort")


def _joint_states_one_by_one(datas: list):
    rows = [decode_joint_state(d) for d in datas]
    stamps = np.array([r[0] for r in rows], dtype=np.int64)
    names: list[str] = []
    for row_names in dict.fromkeys(tuple(r[1]) for r in rows):
        names += [x for x in row_names if x not in names]
    index = {name: i for i, name in enumerate(names)}
    arrays = {}
    for k, field_name in enumerate(FIELDS):
        table = np.full((len(rows), len(names)), np.nan)
        for i, (_, row_names, *values) in enumerate(rows):
            if len(values[k]) == len(row_names):
                table[i, [index[x] for x in row_names]] = values[k]
        arrays[field_name] = table
    return stamps, tuple(names), arrays


def read_bag(path, topics=None) -> Bag:
    """Load ``topics`` (default: all) of the bag at ``path``, every file of it."""
    contents = read_files(path)
    collectors = {}
    wanted = set(topics) if topics else None
    for f in contents.files:  # a topic's messages over every file, in file order
        by_channel = {}
        for cid, channel in f.channels.items():
            if wanted is None or channel.topic in wanted:
                if channel.topic not in collectors:
                    schema = f.schemas.get(channel.schema_id)
                    collectors[channel.topic] = _Collector(channel.topic,
                                                           schema.name if schema else "")
                by_channel[cid] = collectors[channel.topic]
        for message in f.messages:
            collector = by_channel.get(message[0])
            if collector is not None:
                collector.add(message[1], message[2])
    series = {topic: c.series() for topic, c in collectors.items()}
    problem = contents.truncated or (contents.damage[0].describe() if contents.damage else "")
    return Bag(Path(path), series, bool(contents.truncated), problem, contents.metadata,
               contents.damage, [f.path for f in contents.files], contents.warnings)


@dataclass(frozen=True)
class RawMessage:
    log_time: int  # [ns]
    topic: str
    type: str
    data: bytes  # CDR, as recorded
    transient_local: bool  # the durability the recorded publishers offered


def read_raw(path, topics=None) -> tuple[list[RawMessage], bool]:
    """Every message (of ``topics``) as recorded, from every file of the bag, sorted by log
    time; and whether the bag is truncated or damaged (then only what was readable)."""
    contents = read_files(path)
    out = [RawMessage(m[1], topic, type_name, m[2],
                      "transient_local" in channel.metadata.get("offered_qos_profiles", ""))
           for topic, type_name, channel, m in contents.messages(topics)]
    out.sort(key=lambda m: m.log_time)
    return out, bool(contents.truncated or contents.damage)
