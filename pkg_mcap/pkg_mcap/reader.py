"""Read a bag (rosbag2 folder or .mcap file) into numpy arrays, by topic and joint name.

Pure Python on the ``mcap`` stream reader, no rclpy. A truncated file (a recorder killed before
it finished) is read up to its last complete record and reported as truncated.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml
from mcap.records import Channel, Footer, Message, Schema
from mcap.stream_reader import StreamReader

from .cdr import decode_joint_state, stamp_ns

MCAP_MAGIC = b"\x89MCAP0\r\n"
JOINT_STATE = "sensor_msgs/msg/JointState"
CLOCK = "rosgraph_msgs/msg/Clock"


class BagError(Exception):
    """A bag that cannot be read at all: missing, not MCAP, or empty."""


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


@dataclass
class Bag:
    path: Path
    topics: dict  # name -> TopicSeries
    truncated: bool = False
    problem: str = ""  # what stopped the read early
    metadata: dict = field(default_factory=dict)

    def counts(self) -> dict:
        return {name: len(series) for name, series in self.topics.items()}

    def __getitem__(self, topic: str) -> TopicSeries:
        if topic not in self.topics:
            raise KeyError(f"{self.path} has no topic {topic} (it has {sorted(self.topics)})")
        return self.topics[topic]


def resolve(path) -> tuple[Path, dict]:
    """(the .mcap file, metadata.yaml content or {}) of a bag folder or an .mcap file."""
    path = Path(path)
    if not path.exists():
        raise BagError(f"{path}: no such file or folder")
    if path.is_file():
        return path, {}
    meta = {}
    meta_file = path / "metadata.yaml"
    if meta_file.is_file():
        try:
            meta = yaml.safe_load(meta_file.read_text()) or {}
            files = meta["rosbag2_bagfile_information"]["relative_file_paths"]
            candidates = [path / Path(f).name for f in files]
        except (yaml.YAMLError, KeyError, TypeError):
            candidates = []
    else:
        candidates = []
    candidates = [c for c in candidates if c.is_file()] or sorted(path.glob("*.mcap"))
    if not candidates:
        raise BagError(f"{path}: a folder with no .mcap file")
    return candidates[0], meta


class _Collector:
    def __init__(self, topic: str, type_name: str):
        self.topic, self.type = topic, type_name
        self.log_time, self.stamp, self.rows, self.raw = [], [], [], []

    def add(self, log_time: int, data: bytes) -> None:
        self.log_time.append(log_time)
        if self.type == JOINT_STATE:
            stamp, names, *arrays = decode_joint_state(data)
            self.stamp.append(stamp)
            self.rows.append((tuple(names), arrays))
        elif self.type == CLOCK:
            self.stamp.append(stamp_ns(data))
        else:
            self.stamp.append(log_time)
            self.raw.append(data)

    def series(self) -> TopicSeries:
        n = len(self.log_time)
        out = TopicSeries(self.topic, self.type, np.array(self.log_time, dtype=np.int64),
                          np.array(self.stamp, dtype=np.int64), raw=self.raw)
        if self.type != JOINT_STATE:
            return out
        distinct = {row_names for row_names, _ in self.rows}
        names: list[str] = []
        for row_names in dict.fromkeys(row_names for row_names, _ in self.rows):
            names += [x for x in row_names if x not in names]
        out.names = tuple(names)
        for k, fname in enumerate(("position", "velocity", "effort")):
            lengths = {len(arrays[k]) for _, arrays in self.rows}
            if len(distinct) == 1 and lengths == {len(names)}:  # the usual case: one stack
                out.arrays[fname] = np.array([arrays[k] for _, arrays in self.rows],
                                             dtype=float).reshape(n, len(names))
                continue
            table = np.full((n, len(names)), np.nan)
            index = {name: i for i, name in enumerate(names)}
            for i, (row_names, arrays) in enumerate(self.rows):
                values = arrays[k]
                if len(values) == len(row_names):
                    table[i, [index[x] for x in row_names]] = values
            out.arrays[fname] = table
        return out


def read_bag(path, topics=None) -> Bag:
    """Load ``topics`` (default: all) of the bag at ``path``."""
    mcap_file, meta = resolve(path)
    with open(mcap_file, "rb") as stream:
        if stream.read(len(MCAP_MAGIC)) != MCAP_MAGIC:
            raise BagError(f"{mcap_file}: not an MCAP file (bad magic bytes)")
        stream.seek(0)
        schemas, channels, collectors = {}, {}, {}
        truncated, problem, footer = False, "", False
        wanted = set(topics) if topics else None
        try:
            for record in StreamReader(stream, skip_magic=False).records:
                if isinstance(record, Message):
                    collector = collectors.get(record.channel_id)
                    if collector is not None:
                        collector.add(record.log_time, record.data)
                elif isinstance(record, Channel):
                    channels[record.id] = record
                    if (wanted is None or record.topic in wanted) and \
                            record.id not in collectors:
                        schema = schemas.get(record.schema_id)
                        collectors[record.id] = _Collector(
                            record.topic, schema.name if schema else "")
                elif isinstance(record, Schema):
                    schemas[record.id] = record
                elif isinstance(record, Footer):
                    footer = True
        except Exception as err:  # noqa: BLE001 (McapError, EOF, struct, CDR, and the zstd or
            # lz4 errors of a chunk cut in the middle: all mean "the file ends here")
            truncated, problem = True, f"{type(err).__name__}: {err}"
        if not footer and not truncated:
            truncated, problem = True, "the file ends before its footer"
    if not channels and truncated:
        raise BagError(f"{mcap_file}: no readable MCAP records ({problem})")
    series = {c.topic: c.series() for c in collectors.values()}
    return Bag(Path(path), series, truncated, problem, meta)


@dataclass(frozen=True)
class RawMessage:
    log_time: int  # [ns]
    topic: str
    type: str
    data: bytes  # CDR, as recorded
    transient_local: bool  # the durability the recorded publishers offered


def read_raw(path, topics=None) -> tuple[list[RawMessage], bool]:
    """Every message (of ``topics``) as recorded, sorted by log time; and whether truncated."""
    mcap_file, _ = resolve(path)
    wanted = set(topics) if topics else None
    schemas, channels, out = {}, {}, []
    truncated = False
    with open(mcap_file, "rb") as stream:
        if stream.read(len(MCAP_MAGIC)) != MCAP_MAGIC:
            raise BagError(f"{mcap_file}: not an MCAP file (bad magic bytes)")
        stream.seek(0)
        try:
            for record in StreamReader(stream, skip_magic=False).records:
                if isinstance(record, Message) and record.channel_id in channels:
                    topic, type_name, transient = channels[record.channel_id]
                    out.append(RawMessage(record.log_time, topic, type_name, record.data,
                                          transient))
                elif isinstance(record, Channel) and (wanted is None or record.topic in wanted):
                    schema = schemas.get(record.schema_id)
                    qos = record.metadata.get("offered_qos_profiles", "")
                    channels[record.id] = (record.topic, schema.name if schema else "",
                                           "transient_local" in qos)
                elif isinstance(record, Schema):
                    schemas[record.id] = record
        except Exception:  # noqa: BLE001 (a truncated file: keep what was complete)
            truncated = True
    out.sort(key=lambda m: m.log_time)
    return out, truncated
